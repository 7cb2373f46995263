// ImuDriverService over DDS (domains 80-84) with the fake MTi on a pty and a test writer of
// rig/motor_raw standing in for the motor bridge: imu_raw(k) per motor_raw(k), the emulator's
// values, the t_s rule, cycles without a fresh sample, and an unplug + replug while cycles run.
#include <stdlib.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <thread>
#include <utility>

#include <gtest/gtest.h>

#include "hardware/imu_driver/imu_driver_service.hpp"
#include "hardware/xbus/emulator/mti_emulator.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::imu_driver {
namespace {

using dds::test::wait_until;
using namespace std::chrono_literals;

class RunningDriver {
 public:
  RunningDriver(const dds::NodeOptions& options, const ImuDriverConfig& config)
      : service_(options, config), thread_([this] { rc_ = service_.run(); }) {}
  ~RunningDriver() { stop(); }
  int stop() {
    if (thread_.joinable()) {
      service_.request_stop();
      thread_.join();
    }
    return rc_;
  }
  ImuDriverStats stats() const { return service_.stats(); }

 private:
  ImuDriverService service_;
  int rc_ = -1;
  std::thread thread_;
};

struct Bridge {
  explicit Bridge(std::uint32_t domain)
      : participant(domain, "cdcr_local_udp", CDCR_QOS_FILE),
        motor_raw(participant, dds::topics::kMotorRaw),
        imu_raw(participant, dds::topics::kImuRaw) {}
  // motor_raw(k) at t_s = 10 + k ms; returns its stamp.
  std::uint64_t send(std::uint64_t k) {
    msg::MotorRaw raw;
    raw.header().cycle(k);
    raw.t_s(10.0 + static_cast<double>(k) * 1e-3);
    EXPECT_EQ(motor_raw.write_stamped(raw), dds::Result::kOk);
    stamps[k] = raw.header().stamp_ns();
    t_s[k] = raw.t_s();
    return raw.header().stamp_ns();
  }
  // The imu reader keeps the last 8 only: drain between cycles.
  void drain() {
    msg::ImuRaw s;
    while (imu_raw.take(s) == dds::Result::kOk) received.push_back(s);
  }
  dds::Participant participant;
  dds::Writer<msg::MotorRaw> motor_raw;
  dds::Reader<msg::ImuRaw> imu_raw;
  std::map<std::uint64_t, std::uint64_t> stamps;
  std::map<std::uint64_t, double> t_s;
  std::vector<msg::ImuRaw> received;
};

// Removed also when an assertion ends the test early.
struct TempDir {
  TempDir() : path((std::filesystem::temp_directory_path() / "cdcr_imu_driver_XXXXXX").string()) {
    if (!::mkdtemp(path.data())) throw std::runtime_error("mkdtemp");
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string path;
};

TEST(ImuDriverDds, OneImuRawPerCycleAcrossAnUnplug) {
  const TempDir tmp;
  const std::string& dir = tmp.path;
  xbus::EmulatorOptions eo;
  eo.link_path = dir + "/mti0";
  xbus::MtiEmulator emulator(eo);   // no noise: the values are exact
  emulator.start();

  ImuDriverConfig c;
  c.device = eo.link_path;
  c.baud_rate = 921600;
  c.output_rate_hz = 200;
  c.reconnect_period_s = 0.05;
  c.read_timeout_s = 0.5;   // above the test's hold of the stream
  c.ack_timeout_s = 0.3;
  c.stats_period_s = 0.5;
  constexpr std::uint32_t kDomain = 80;
  Bridge bridge(kDomain);
  RunningDriver driver(dds::test::node_options(kDomain, dds::ClockMode::kWall), c);
  ASSERT_TRUE(wait_until([&] { return bridge.motor_raw.matched_readers() > 0 && bridge.imu_raw.matched_writers() > 0; },
                         5000ms));
  ASSERT_TRUE(wait_until([&] { return driver.stats().connects == 1 && driver.stats().samples_received > 2; }, 5000ms));

  // Warm-up: cycles until an imu_raw comes back. Our reader having matched the driver's writer does not
  // mean that writer has matched our reader yet, and a best-effort sample written before that is lost
  // (a loaded run lost the first 6 of 31).
  std::uint64_t k = 0;
  for (bool back = false; !back; back = !bridge.received.empty()) {
    ASSERT_LT(k, 500u) << "no imu_raw came back in 5 s";
    bridge.send(++k);
    std::this_thread::sleep_for(10ms);
    bridge.drain();
  }
  ASSERT_TRUE(wait_until([&] { return driver.stats().last_cycle >= k; }, 2000ms));
  std::this_thread::sleep_for(50ms);
  bridge.drain();
  const std::uint64_t published_at_warm = driver.stats().cycles_published;
  const std::size_t received_at_warm = bridge.received.size();

  // Phase 1: a cycle every 10 ms (100 Hz) against a 200 Hz IMU: every cycle has a fresh sample.
  for (int i = 0; i < 30; ++i) {
    bridge.send(++k);
    std::this_thread::sleep_for(10ms);
    bridge.drain();
  }
  ASSERT_TRUE(wait_until([&] { return driver.stats().last_cycle >= k; }, 2000ms));
  // The stream held: the first cycle takes what is left, the next one has no fresh sample.
  emulator.set_streaming(false);
  std::uint64_t seen = driver.stats().samples_received;   // wait until the last bytes in flight are read
  ASSERT_TRUE(wait_until([&] {
    std::this_thread::sleep_for(30ms);
    const std::uint64_t now = driver.stats().samples_received;
    return std::exchange(seen, now) == now;
  }, 1000ms));
  const std::uint64_t after_hold = ++k;   // takes the last sample before the hold: an old one
  bridge.send(after_hold);
  ASSERT_TRUE(wait_until([&] { return driver.stats().last_cycle >= k; }, 2000ms));
  const std::uint64_t starved = ++k;
  const std::uint64_t without_before = driver.stats().cycles_without_sample_total;
  bridge.send(starved);
  ASSERT_TRUE(wait_until([&] { return driver.stats().last_cycle >= k; }, 2000ms));
  emulator.set_streaming(true);
  bridge.drain();
  const ImuDriverStats s1 = driver.stats();
  EXPECT_EQ(s1.cycles_without_sample_total, without_before + 1);
  EXPECT_EQ(s1.cycles_published + s1.cycles_without_sample_total, s1.cycles_received);
  EXPECT_EQ(s1.cycles_received + s1.cycles_missed_total, k);   // a cycle replaced before it was taken is counted

  const std::uint64_t published_since_warm = s1.cycles_published - published_at_warm;
  wait_until([&] { bridge.drain(); return bridge.received.size() - received_at_warm >= published_since_warm; }, 2000ms);
  ASSERT_EQ(bridge.received.size() - received_at_warm, published_since_warm);
  std::uint64_t previous_cycle = 0;
  std::uint32_t previous_counter = 0;
  for (const msg::ImuRaw& m : bridge.received) {
    const std::uint64_t cycle = m.header().cycle();
    ASSERT_TRUE(bridge.stamps.count(cycle)) << cycle;
    EXPECT_GT(cycle, previous_cycle);   // at most one imu_raw per cycle, in order
    EXPECT_NE(cycle, starved);
    if (previous_cycle != 0) {
      EXPECT_GT(m.counter(), previous_counter);   // a newer sample every cycle
    }
    previous_cycle = cycle;
    previous_counter = m.counter();
    // The still emulator: float32 9.81 on +z, identity orientation, filter valid.
    EXPECT_EQ(m.specific_force_B_mps2()[2], static_cast<double>(9.81f));
    EXPECT_EQ(m.specific_force_B_mps2()[0], 0.0);
    EXPECT_EQ(m.rate_of_turn_B_radps()[1], 0.0);
    EXPECT_EQ(m.q_WB()[0], 1.0);
    EXPECT_EQ(m.status_flags(), 0u);
    EXPECT_EQ(m.header().origin_stamp_ns(), m.header().stamp_ns());
    // t_s rule: t_s = motor t_s + (receive - motor stamp). The receive time it implies lies before
    // this sample was published and within two IMU periods (+ scheduling slack) before the cycle.
    const double implied_receive_ns =
        static_cast<double>(bridge.stamps[cycle]) + (m.t_s() - bridge.t_s[cycle]) * 1e9;
    EXPECT_LE(implied_receive_ns, static_cast<double>(m.header().stamp_ns()) + 1e3);
    if (cycle != after_hold) {
      // (+ 100 ms: a stalled serial thread on a loaded 2-core machine; the arithmetic is unit-tested)
      EXPECT_GE(implied_receive_ns, static_cast<double>(bridge.stamps[cycle]) - 2 * 5e6 - 100e6) << cycle;
    } else {
      EXPECT_LT(implied_receive_ns, static_cast<double>(bridge.stamps[cycle]));   // received before the cycle
    }
  }

  // Phase 2: unplug while cycles run; nothing is published, the driver retries; then replug.
  emulator.disconnect();
  ASSERT_TRUE(wait_until([&] { return driver.stats().disconnects == 1; }, 2000ms));
  const std::uint64_t published_at_unplug = driver.stats().cycles_published;
  for (int i = 0; i < 15; ++i) {
    bridge.send(++k);
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_TRUE(wait_until([&] { return driver.stats().last_cycle >= k; }, 2000ms));
  const ImuDriverStats s2 = driver.stats();
  EXPECT_FALSE(s2.connected);
  EXPECT_GE(s2.connect_failures, 1u);   // the path is gone: open fails, retried every 50 ms
  EXPECT_LE(s2.cycles_published - published_at_unplug, 1u);   // at most a sample read just before the unplug
  const std::uint64_t cycle_at_replug = k;
  emulator.reconnect();
  ASSERT_TRUE(wait_until([&] { return driver.stats().connects == 2; }, 3000ms));
  bridge.drain();
  bridge.received.clear();
  for (int i = 0; i < 10; ++i) {
    bridge.send(++k);
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_TRUE(wait_until([&] { bridge.drain(); return !bridge.received.empty() &&
                                                      bridge.received.back().header().cycle() > cycle_at_replug; },
                         2000ms));
  EXPECT_EQ(bridge.received.back().specific_force_B_mps2()[2], static_cast<double>(9.81f));
  EXPECT_EQ(emulator.stats().go_to_measurement, 2u);
  EXPECT_EQ(driver.stop(), cdcr::exit_code::kOk);
  emulator.stop();
}

TEST(ImuDriverDds, LockstepIsRefused) {
  ImuDriverConfig c;
  EXPECT_THROW(ImuDriverService(dds::test::node_options(81, dds::ClockMode::kLockstep), c), std::invalid_argument);
}

}  // namespace
}  // namespace cdcr::imu_driver
