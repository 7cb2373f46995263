// PlantService over DDS with in-process peers (fake bridge, fake services), domains 13-15 and 18 (the rig
// helper's range is 10-19).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "config/config.hpp"
#include "plant/service/plant_service.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::plant_service {
namespace {

using dds::test::wait_until;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

PlantServiceConfig config_of(const char* yaml) {
  return PlantServiceConfig::from_config(config::ConfigFile::parse(yaml, "test"));
}

class RunningPlant {
 public:
  RunningPlant(const dds::NodeOptions& options, const PlantServiceConfig& config)
      : service_(options, config), thread_([this] {
          rc_ = service_.run();
          finished_ = true;
        }) {}
  ~RunningPlant() { stop(); }
  int stop() {
    if (thread_.joinable()) {
      service_.request_stop();
      thread_.join();
    }
    return rc_;
  }
  bool finished() const { return finished_; }
  PlantServiceStats stats() const { return service_.stats(); }

 private:
  PlantService service_;
  int rc_ = -1;
  std::atomic<bool> finished_{false};
  std::thread thread_;
};

/// The plant's peers in one participant: the bridge's and every service's side of the topics.
struct Peers {
  explicit Peers(std::uint32_t domain)
      : participant(domain, "cdcr_local", CDCR_QOS_FILE),
        motor_raw(participant, dds::topics::kMotorRaw),
        imu(participant, dds::topics::kImuRaw),
        truth(participant, dds::topics::kGroundTruth),
        clock(participant, dds::topics::kSimClock),
        torque(participant, dds::topics::kMotorTorqueCmd),
        acks(participant, dds::topics::kStepAck) {}

  bool matched(bool lockstep) const {
    return motor_raw.matched_writers() > 0 && imu.matched_writers() > 0 && truth.matched_writers() > 0 &&
           clock.matched_writers() > 0 && torque.matched_readers() > 0 && (!lockstep || acks.matched_readers() > 0);
  }
  void ack(std::uint32_t id, std::uint64_t step) {
    msg::StepAck a;
    a.service_id(id);
    a.step(step);
    a.header().cycle(step);
    ASSERT_EQ(acks.write_stamped(a), dds::Result::kOk);
  }
  /// origin_stamp_ns: the stamp of the sample the command answers (as a controller's command carries).
  void send_torque(std::uint64_t k, double torque_Nm, std::uint64_t origin_stamp_ns = 0) {
    msg::MotorTorqueCmd c;
    c.header().cycle(k);
    c.header().origin_stamp_ns(origin_stamp_ns);
    for (int i = 0; i < 4; ++i) c.torque_Nm()[i] = torque_Nm;
    c.bridge_mode(msg::BRIDGE_APPLYING);
    ASSERT_EQ(torque.write_stamped(c), dds::Result::kOk);
  }
  /// Waits for motor_raw(k) (skipping older ones).
  bool raw_of(std::uint64_t k, std::chrono::milliseconds timeout) {
    return wait_until([&] { return motor_raw.take(raw) == dds::Result::kOk && raw.header().cycle() == k; }, timeout);
  }
  /// True if motor_raw of a cycle > k arrives within `window` (it must not: the plant waits).
  bool raw_after(std::uint64_t k, std::chrono::milliseconds window) {
    return wait_until([&] { return motor_raw.take(raw) == dds::Result::kOk && raw.header().cycle() > k; }, window);
  }

  dds::Participant participant;
  dds::Reader<msg::MotorRaw> motor_raw;
  dds::Reader<msg::ImuRaw> imu;
  dds::Reader<msg::GroundTruth> truth;
  dds::Reader<msg::SimClock> clock;
  dds::Writer<msg::MotorTorqueCmd> torque;
  dds::Writer<msg::StepAck> acks;
  msg::MotorRaw raw;
};

constexpr std::uint32_t kBridge = msg::SERVICE_ID_MOTOR_BRIDGE;
constexpr std::uint32_t kSupervisor = msg::SERVICE_ID_SUPERVISOR;
constexpr std::uint32_t kEstimator = msg::SERVICE_ID_IMU_ESTIMATOR;

TEST(PlantServiceDds, LockstepPublishesTheNextCycleOnlyAfterTorqueAndEveryAck) {
  const PlantServiceConfig config = config_of(
      "plant_service: {water: false, lockstep: {require: [motor_bridge, supervisor], min_controllers: 0}}");
  Peers peers(13);
  RunningPlant plant(dds::test::node_options(13, dds::ClockMode::kLockstep), config);
  ASSERT_TRUE(wait_until([&] { return peers.matched(true); }, 5s));

  peers.ack(kBridge, 0);
  EXPECT_FALSE(peers.raw_after(0, 300ms)) << "started without the supervisor's hello";
  peers.ack(kSupervisor, 0);
  ASSERT_TRUE(peers.raw_of(1, 3s));

  constexpr double kTorque = 0.3;
  constexpr std::uint64_t kCycles = 8;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    EXPECT_NEAR(peers.raw.t_s(), static_cast<double>(k - 1) * config.period_s, 1e-12) << k;
    msg::ImuRaw imu;
    msg::SimClock clock;
    if (k > 1) {   // by cycle 2 every writer of the plant knows our readers (cycle 1 may race discovery)
      EXPECT_TRUE(wait_until([&] { return peers.imu.take(imu) == dds::Result::kOk && imu.header().cycle() == k; }, 1s));
      EXPECT_TRUE(wait_until([&] { return peers.clock.take(clock) == dds::Result::kOk && clock.step() == k; }, 1s));
      EXPECT_NEAR(clock.sim_time_s(), peers.raw.t_s(), 1e-12);
      EXPECT_NEAR(imu.t_s(), peers.raw.t_s(), 1e-12);
      EXPECT_EQ(clock.step_s(), config.period_s);
    }
    const std::uint64_t origin = peers.raw.header().stamp_ns();
    if (k % 2 == 1) {   // torque and the bridge's ack first, the supervisor's ack missing
      peers.send_torque(k, kTorque, origin);
      peers.ack(kBridge, k);
      EXPECT_FALSE(peers.raw_after(k, 100ms)) << "cycle " << k + 1 << " before the supervisor's ack";
      peers.ack(kSupervisor, k);
    } else {            // every ack first, the torque command missing
      peers.ack(kSupervisor, k);
      peers.ack(kBridge, k);
      EXPECT_FALSE(peers.raw_after(k, 100ms)) << "cycle " << k + 1 << " before the torque command";
      peers.send_torque(k, kTorque, origin);
    }
    ASSERT_TRUE(peers.raw_of(k + 1, 2s)) << k + 1;
  }
  // The torque was applied: the drives report it rising toward the command (1 ms current loop).
  for (int i = 0; i < 4; ++i) EXPECT_GT(peers.raw.torque_Nm()[i], 0.5 * kTorque) << i;
  const PlantServiceStats s = plant.stats();
  EXPECT_EQ(s.cycle, kCycles + 1);
  EXPECT_EQ(s.torque_timeouts_total, 0u);
  EXPECT_EQ(s.member_drops_total, 0u);
  // Lockstep steps cycle k with k's command: every step's command is of its own cycle's sample.
  EXPECT_EQ(s.steps_by_command_age[0], kCycles);
  for (std::size_t a = 1; a < s.steps_by_command_age.size(); ++a) EXPECT_EQ(s.steps_by_command_age[a], 0u) << a;
  EXPECT_EQ(s.commands_beyond_delay_total, 0u);
  EXPECT_EQ(plant.stop(), cdcr::exit_code::kOk);
}

// Issue 14: one torque command for cycle 2^62 used to be latched as the newest for ever, and the
// plant ran on its torque while the real commands were taken for old. The plant numbers the cycles:
// a command for one it has not published is ignored and counted.
TEST(PlantServiceDds, ATorqueCommandForACycleNotYetPublishedIsIgnored) {
  const PlantServiceConfig config = config_of(
      "plant_service: {water: false, lockstep: {require: [motor_bridge, supervisor], min_controllers: 0}}");
  Peers peers(19);
  RunningPlant plant(dds::test::node_options(19, dds::ClockMode::kLockstep), config);
  ASSERT_TRUE(wait_until([&] { return peers.matched(true); }, 5s));
  peers.ack(kBridge, 0);
  peers.ack(kSupervisor, 0);
  ASSERT_TRUE(peers.raw_of(1, 3s));
  constexpr double kTorque = 0.3, kForgedTorque = 5.0;
  constexpr std::uint64_t kCycles = 12;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    if (k == 3) {
      peers.send_torque(1ull << 62, kForgedTorque);
      // Taken on its own before the real one (the reader keeps one sample), however slow the host.
      ASSERT_TRUE(wait_until([&] { return plant.stats().torque_ahead_total == 1; }, 2s));
    }
    peers.send_torque(k, kTorque);
    peers.ack(kBridge, k);
    peers.ack(kSupervisor, k);
    ASSERT_TRUE(peers.raw_of(k + 1, 2s)) << k + 1;
  }
  // The drives follow the real command (0.3 N m), not the forged one (5 N m).
  for (int i = 0; i < 4; ++i) {
    EXPECT_GT(peers.raw.torque_Nm()[i], 0.5 * kTorque) << i;
    EXPECT_LT(peers.raw.torque_Nm()[i], 2.0 * kTorque) << i;
  }
  EXPECT_EQ(plant.stats().torque_ahead_total, 1u);
  EXPECT_EQ(plant.stop(), cdcr::exit_code::kOk);
}

TEST(PlantServiceDds, LockstepDropsAMemberThatNeverAcksAfterTheTimeout) {
  constexpr double kTimeoutS = 0.3;
  const PlantServiceConfig config = config_of(
      "plant_service: {water: false, lockstep: {require: [motor_bridge, supervisor], min_controllers: 0, "
      "ack_timeout_s: 0.3}}");
  Peers peers(14);
  RunningPlant plant(dds::test::node_options(14, dds::ClockMode::kLockstep), config);
  ASSERT_TRUE(wait_until([&] { return peers.matched(true); }, 5s));
  peers.ack(kEstimator, 0);   // says hello, then never acknowledges a step
  peers.ack(kBridge, 0);
  peers.ack(kSupervisor, 0);
  ASSERT_TRUE(peers.raw_of(1, 3s));
  auto answer = [&](std::uint64_t k) {
    peers.send_torque(k, 0.1);
    peers.ack(kBridge, k);
    peers.ack(kSupervisor, k);
  };
  const auto t1 = Clock::now();
  answer(1);
  ASSERT_TRUE(peers.raw_of(2, 3s));
  const double waited_s = std::chrono::duration<double>(Clock::now() - t1).count();
  // The plant's timer started when it published cycle 1, a little before we received it.
  EXPECT_GE(waited_s, 0.8 * kTimeoutS) << "cycle 2 came before the silent member's timeout";
  EXPECT_EQ(plant.stats().member_drops_total, 1u);
  // Dropped: the following cycles no longer wait for it.
  for (std::uint64_t k = 2; k <= 5; ++k) {
    const auto t = Clock::now();
    answer(k);
    ASSERT_TRUE(peers.raw_of(k + 1, 3s));
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t).count(), kTimeoutS) << k;
  }
  // It rejoins with its next ack and is waited for again from the cycle after next.
  const std::uint64_t joins = plant.stats().member_joins_total;
  peers.ack(kEstimator, 5);
  answer(6);
  ASSERT_TRUE(peers.raw_of(7, 3s));
  EXPECT_EQ(plant.stats().member_joins_total, joins + 1);
  EXPECT_EQ(plant.stats().member_drops_total, 1u);
  EXPECT_EQ(plant.stats().torque_timeouts_total, 0u);
  EXPECT_EQ(plant.stop(), cdcr::exit_code::kOk);
}

TEST(PlantServiceDds, WallModeRunsAtAboutOneKilohertzAndStopsAfterItsDuration) {
  constexpr double kDurationS = 1.0;
  const PlantServiceConfig config = config_of("plant_service: {water: false, duration_s: 1.0}");
  Peers peers(15);
  const auto t0 = Clock::now();
  RunningPlant plant(dds::test::node_options(15, dds::ClockMode::kWall), config);
  ASSERT_TRUE(wait_until([&] { return plant.finished(); }, 10s)) << "did not stop after duration_s";
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(plant.stop(), cdcr::exit_code::kOk);
  const PlantServiceStats s = plant.stats();
  const auto expected_cycles = static_cast<std::uint64_t>(std::llround(kDurationS / config.period_s));
  EXPECT_EQ(s.cycle, expected_cycles);
  const double rate_hz = static_cast<double>(s.cycle) / wall_s;
  EXPECT_GT(rate_hz, 200.0) << wall_s << " s of wall time";
  EXPECT_LT(rate_hz, 2000.0) << wall_s << " s of wall time";
  EXPECT_EQ(s.torque_missing_total, s.cycle) << "nobody sent a torque command";
}

// A plant that diverges stops with an error (exit 1, logged) instead of publishing states that are no
// physics: a solid contact too stiff for the integrator (4e5 N/m, the value before 99cbe7f) under a full
// pull in air.
TEST(PlantServiceDds, ADivergedPlantStopsWithAnError) {
  const PlantServiceConfig config = config_of(
      "plant_service: {water: false, duration_s: 5.0}\nplant: {springs: {contact_stiffness_N_per_m: 4.0e5}}");
  Peers peers(18);
  RunningPlant plant(dds::test::node_options(18, dds::ClockMode::kWall), config);
  ASSERT_TRUE(wait_until([&] { return peers.matched(false); }, 5s));
  const auto give_up = Clock::now() + 20s;
  for (std::uint64_t k = 1; !plant.finished() && Clock::now() < give_up; ++k) {
    peers.send_torque(k, config.plant.motors.torque_limit_Nm);   // the newest command applies in wall mode
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(plant.finished()) << "still running at cycle " << plant.stats().cycle;
  EXPECT_EQ(plant.stop(), cdcr::exit_code::kRuntimeError);
  const PlantServiceStats s = plant.stats();
  std::printf("[ figures ] diverged plant stopped at cycle %llu (t %.3f s)\n", static_cast<unsigned long long>(s.cycle),
              s.sim_time_s);
  EXPECT_LT(s.cycle, 5000u);   // before its duration: the divergence ended it
  EXPECT_GT(s.cycle, 100u);    // not at start-up: the pull takes about half a second to get there
}

}  // namespace
}  // namespace cdcr::plant_service
