// MotorBridgeService over DDS with in-process peers (plant, two controllers, supervisor, a rogue),
// domains 11 and 12 (the rig helper's range is 10-19).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include <gtest/gtest.h>

#include "config/config.hpp"
#include "services/controller_names.hpp"
#include "motor_bridge/motor_bridge_service.hpp"
#include "motor_bridge/test/running_bridge.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::bridge {
namespace {

using dds::test::wait_until;

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

/// Takes from `reader` until a sample of `cycle` arrives (older ones are skipped).
template <class T>
bool take_cycle(dds::Reader<T>& reader, T& out, std::uint64_t cycle, std::chrono::milliseconds timeout) {
  return wait_until([&] { return reader.take(out) == dds::Result::kOk && out.header().cycle() == cycle; }, timeout);
}

using test::RunningBridge;

// Each controller writes in its own partition, under its own id (the bridge takes no other).
const std::uint32_t kA = dds::controller_id_of("a");
const std::uint32_t kB = dds::controller_id_of("b");
const std::uint32_t kRogue = dds::controller_id_of("rogue");

/// The bridge's peers in one participant.
struct Peers {
  explicit Peers(std::uint32_t domain)
      : participant(domain, "cdcr_local", CDCR_QOS_FILE),
        motor_raw(participant, dds::topics::kMotorRaw),
        cable_a(participant, dds::topics::kCableCmd, dds::controller_partition("a")),
        cable_b(participant, dds::topics::kCableCmd, dds::controller_partition("b")),
        cable_rogue(participant, dds::topics::kCableCmd, dds::controller_partition("rogue")),
        active(participant, dds::topics::kActiveController),
        torque(participant, dds::topics::kMotorTorqueCmd),
        state(participant, dds::topics::kMotorState),
        acks(participant, dds::topics::kStepAck) {}

  bool matched() const {
    return motor_raw.matched_readers() > 0 && cable_a.matched_readers() > 0 && cable_b.matched_readers() > 0 &&
           cable_rogue.matched_readers() > 0 && active.matched_readers() > 0 &&
           torque.matched_writers() > 0 && state.matched_writers() > 0;
  }
  void send_raw(std::uint64_t k, double angle0) {
    msg::MotorRaw raw;
    raw.header().cycle(k);
    raw.t_s(static_cast<double>(k - 1) * 1e-3);
    for (int i = 0; i < kCables; ++i) {
      raw.angle_rad()[i] = angle0 + 0.1 * i;
      raw.speed_radps()[i] = -0.5 * i;
      raw.torque_Nm()[i] = 0.2 * i;
    }
    ASSERT_EQ(motor_raw.write_stamped(raw), dds::Result::kOk);
  }
  void send_cmd(std::uint32_t id, std::uint64_t k, double tension0, std::uint32_t role) {
    msg::CableCmd c;
    c.controller_id(id);
    c.header().cycle(k);
    c.role(role);
    c.update_status(msg::UPDATE_OK);
    for (int i = 0; i < kCables; ++i) c.tension_N()[i] = tension0 + i;
    c.task_force_N()[0] = tension0 / 2;
    ASSERT_EQ(cable_cmd_of(id).write_stamped(c), dds::Result::kOk);
  }

  /// Matched on our side is not matched on the bridge's (its writers may not know our readers yet):
  /// send cycles from `k` on until one comes back as motor_state and torque. Returns the next cycle.
  std::uint64_t handshake(std::uint64_t k) {
    msg::MotorState s;
    msg::MotorTorqueCmd t;
    for (int attempt = 0; attempt < 50; ++attempt, ++k) {
      send_raw(k, 0.0);
      if (take_cycle(state, s, k, 200ms) && take_cycle(torque, t, k, 500ms)) return k + 1;
    }
    ADD_FAILURE() << "no motor_state/motor_torque_cmd came back";
    return k;
  }

  dds::Participant participant;
  dds::Writer<msg::MotorRaw> motor_raw;
  /// The writer of controller `id`'s partition (the rogue's for any other id).
  dds::Writer<msg::CableCmd>& cable_cmd_of(std::uint32_t id) { return id == kA ? cable_a : id == kB ? cable_b : cable_rogue; }

  dds::Writer<msg::CableCmd> cable_a, cable_b, cable_rogue;
  dds::Writer<msg::ActiveController> active;
  dds::Reader<msg::MotorTorqueCmd> torque;
  dds::Reader<msg::MotorState> state;
  dds::Reader<msg::StepAck> acks;
};

constexpr int kMaxProbeCycles = 200;

TEST(MotorBridgeDds, LockstepAppliesTheActiveControllerFallsBackAndRejectsRogueCommands) {
  // The tensions below jump by tens of newtons: the step limit (tested in bridge_logic_test) is off.
  const BridgeConfig config =
      BridgeConfig::from_config(config::ConfigFile::parse("motor_bridge: {max_tension_step_N: 0}", "the test"));
  const BridgeParams& p = config.logic;
  Peers peers(11);
  RunningBridge bridge(dds::test::node_options(11, dds::ClockMode::kLockstep), config);
  ASSERT_TRUE(wait_until([&] { return peers.matched(); }, 5s));

  msg::ActiveController decision;
  decision.active_id(kA);
  decision.standby_id(kB);
  decision.effective_cycle(1);
  ASSERT_EQ(peers.active.write_stamped(decision), dds::Result::kOk);

  msg::StepAck ack;
  ASSERT_TRUE(wait_until([&] { return peers.acks.take(ack) == dds::Result::kOk && ack.step() == 0; }, 3s))
      << "no hello once every input topic has a writer";
  EXPECT_EQ(ack.service_id(), msg::SERVICE_ID_MOTOR_BRIDGE);

  msg::MotorState state;
  msg::MotorTorqueCmd torque;
  auto tension_of = [](std::uint32_t id, std::uint64_t k) { return (id == kA ? 10.0 : 100.0) + 0.5 * k; };
  const double torque_per_newton = p.spool_radius_m / p.motor_efficiency;

  // The latched decision travels on its own topic: run cycles until the bridge applies A (it has the
  // decision), then check cycles k0 .. k0 + 4 exactly.
  const std::uint64_t first = peers.handshake(1);
  std::uint64_t k0 = 0;
  for (std::uint64_t k = first; k0 == 0 && k <= first + kMaxProbeCycles; ++k) {
    peers.send_raw(k, 0.0);
    ASSERT_TRUE(take_cycle(peers.state, state, k, 2s)) << k;
    peers.send_cmd(kA, k, tension_of(kA, k), msg::ROLE_ACTIVE);
    peers.send_cmd(kB, k, tension_of(kB, k), msg::ROLE_SHADOW);
    ASSERT_TRUE(take_cycle(peers.torque, torque, k, 2s)) << k;
    if (torque.source_controller_id() == kA) k0 = k + 1;
  }
  ASSERT_NE(k0, 0u) << "the bridge never applied the active controller";
  for (std::uint64_t k = k0; k < k0 + 5; ++k) {
    peers.send_raw(k, 0.01 * k);
    ASSERT_TRUE(take_cycle(peers.state, state, k, 2s)) << k;
    for (int i = 0; i < kCables; ++i)
      EXPECT_NEAR(state.cable_length_m()[i], config.model.rest_length_m - p.spool_radius_m * (0.01 * k + 0.1 * i),
                  1e-12);
    EXPECT_DOUBLE_EQ(state.speed_radps()[1], -0.5);
    // What was applied in cycle k - 1.
    EXPECT_EQ(state.applied_controller_id(), kA);
    EXPECT_EQ(state.applied_cycle(), k - 1);
    EXPECT_EQ(state.bridge_mode(), msg::BRIDGE_APPLYING);
    EXPECT_DOUBLE_EQ(state.applied_tension_N()[2], tension_of(kA, k - 1) + 2);
    EXPECT_DOUBLE_EQ(state.applied_task_force_N()[0], tension_of(kA, k - 1) / 2);
    peers.send_cmd(kA, k, tension_of(kA, k), msg::ROLE_ACTIVE);
    peers.send_cmd(kB, k, tension_of(kB, k), msg::ROLE_SHADOW);
    ASSERT_TRUE(take_cycle(peers.torque, torque, k, 2s)) << k;
    EXPECT_EQ(torque.source_controller_id(), kA);
    EXPECT_EQ(torque.bridge_mode(), msg::BRIDGE_APPLYING);
    for (int i = 0; i < kCables; ++i)
      EXPECT_NEAR(torque.torque_Nm()[i], (tension_of(kA, k) + i) * torque_per_newton, 1e-12);
    ASSERT_TRUE(take_cycle(peers.acks, ack, k, 2s)) << "step_ack after the torque of cycle " << k;
  }

  // A rogue NaN command in cycle 6 is refused (whatever its id); A's command still applies.
  const std::uint64_t k_rogue = k0 + 5;
  {
    peers.send_raw(k_rogue, 0.06);
    ASSERT_TRUE(take_cycle(peers.state, state, k_rogue, 2s));
    msg::CableCmd rogue;
    rogue.controller_id(kRogue);
    rogue.header().cycle(k_rogue);
    rogue.role(msg::ROLE_ACTIVE);
    rogue.tension_N()[1] = std::numeric_limits<double>::quiet_NaN();
    ASSERT_EQ(peers.cable_rogue.write_stamped(rogue), dds::Result::kOk);
    peers.send_cmd(kA, k_rogue, tension_of(kA, k_rogue), msg::ROLE_ACTIVE);
    peers.send_cmd(kB, k_rogue, tension_of(kB, k_rogue), msg::ROLE_SHADOW);
    ASSERT_TRUE(take_cycle(peers.torque, torque, k_rogue, 2s));
    EXPECT_EQ(torque.source_controller_id(), kA);
    EXPECT_NEAR(torque.torque_Nm()[1], (tension_of(kA, k_rogue) + 1) * torque_per_newton, 1e-12);
  }

  // A valid command under A's id from another controller's partition (the rogue's writer): refused as
  // not its writer's id, counted, though it comes first (in lockstep the bridge would complete the
  // cycle on it); A's own command of the cycle applies.
  const std::uint64_t k_forged = k_rogue + 1;
  {
    peers.send_raw(k_forged, 0.07);
    ASSERT_TRUE(take_cycle(peers.state, state, k_forged, 2s));
    const std::uint64_t rejected_before = state.commands_rejected_total();
    msg::CableCmd forged;
    forged.controller_id(kA);
    forged.header().cycle(k_forged);
    forged.role(msg::ROLE_ACTIVE);
    forged.update_status(msg::UPDATE_OK);
    forged.tension_N({50.0, 50.0, 50.0, 50.0});
    ASSERT_EQ(peers.cable_rogue.write_stamped(forged), dds::Result::kOk);
    std::this_thread::sleep_for(20ms);   // time to complete the cycle on it, well inside input_timeout_s (50 ms)
    peers.send_cmd(kA, k_forged, tension_of(kA, k_forged), msg::ROLE_ACTIVE);
    peers.send_cmd(kB, k_forged, tension_of(kB, k_forged), msg::ROLE_SHADOW);
    ASSERT_TRUE(take_cycle(peers.torque, torque, k_forged, 2s));
    EXPECT_EQ(torque.source_controller_id(), kA);
    EXPECT_NEAR(torque.torque_Nm()[0], tension_of(kA, k_forged) * torque_per_newton, 1e-12);
    EXPECT_EQ(rejected_before, 1u);   // the NaN one; the forged one shows in the next motor_state
  }

  // From then on A is silent: hold A's last tensions, fall back to B after fallback_after_cycles.
  const std::uint64_t first_missing = k_forged + 1;
  std::uint64_t k = first_missing;
  for (; k < first_missing + static_cast<std::uint64_t>(p.fallback_after_cycles) + 2; ++k) {
    peers.send_raw(k, 0.01 * k);
    ASSERT_TRUE(take_cycle(peers.state, state, k, 2s)) << k;
    if (k == first_missing) {
      EXPECT_EQ(state.commands_rejected_total(), 2u);   // the NaN one and the forged one
    }
    const bool fell_back = k >= first_missing + static_cast<std::uint64_t>(p.fallback_after_cycles);
    // B takes over (ROLE_ACTIVE) once motor_state names it.
    const bool b_active = state.applied_controller_id() == kB;
    peers.send_cmd(kB, k, tension_of(kB, k), b_active ? msg::ROLE_ACTIVE : msg::ROLE_SHADOW);
    ASSERT_TRUE(take_cycle(peers.torque, torque, k, 2s)) << k;   // after input_timeout_s in lockstep
    if (!b_active) {
      EXPECT_EQ(torque.bridge_mode(), msg::BRIDGE_FAILSAFE_HOLD) << k;
      EXPECT_EQ(torque.source_controller_id(), 0u);
      // A's last tensions, and the failsafe's spring on the pose of its first cycle: cable 0 winds in
      // by 0.01 rad a cycle here (send_raw), so the spring lets go of some tension (bounded).
      const double wound_in_m = p.spool_radius_m * 0.01 * static_cast<double>(k - first_missing);
      const double spring_N = std::clamp(-p.failsafe_stiffness_N_per_m * wound_in_m, -p.failsafe_max_spring_N,
                                         p.failsafe_max_spring_N);
      EXPECT_NEAR(torque.torque_Nm()[0], (tension_of(kA, k_forged) + spring_N) * torque_per_newton, 1e-12) << "held";
    } else {
      EXPECT_TRUE(fell_back);
      EXPECT_EQ(torque.bridge_mode(), msg::BRIDGE_APPLYING) << k;
      EXPECT_EQ(torque.source_controller_id(), kB);
      EXPECT_NEAR(torque.torque_Nm()[0], tension_of(kB, k) * torque_per_newton, 1e-12);
    }
  }
  peers.send_raw(k, 0.01 * k);
  ASSERT_TRUE(take_cycle(peers.state, state, k, 2s));
  EXPECT_EQ(state.applied_controller_id(), kB);
  EXPECT_EQ(state.fallbacks_total(), 1u);
  EXPECT_EQ(state.bridge_mode(), msg::BRIDGE_APPLYING);
  EXPECT_EQ(state.cycles_without_command_total(), static_cast<std::uint64_t>(p.fallback_after_cycles));
  EXPECT_EQ(state.commands_rejected_total(), 2u);
  EXPECT_EQ(state.torque_clamps_total(), 0u);
  EXPECT_EQ(bridge.stop(), cdcr::exit_code::kOk);
}

TEST(MotorBridgeDds, WallModeGivesUpOnANewerCycleAndObeysTheEstop) {
  const BridgeConfig config =
      BridgeConfig::from_config(config::ConfigFile::parse("motor_bridge: {max_tension_step_N: 0}", "the test"));
  const double torque_per_newton = config.logic.spool_radius_m / config.logic.motor_efficiency;
  Peers peers(12);
  RunningBridge bridge(dds::test::node_options(12, dds::ClockMode::kWall), config);
  ASSERT_TRUE(wait_until([&] { return peers.matched(); }, 5s));
  // Before the decision: with nobody to wait for, every cycle's torque comes back at once.
  const std::uint64_t first = peers.handshake(1);
  msg::ActiveController decision;
  decision.active_id(kA);
  decision.standby_id(kB);
  decision.effective_cycle(1);
  ASSERT_EQ(peers.active.write_stamped(decision), dds::Result::kOk);
  msg::MotorState state;
  msg::MotorTorqueCmd torque;

  // Until the latched decision is in, the bridge has nobody to wait for and writes pretension.
  std::uint64_t k = first;
  for (; k <= first + kMaxProbeCycles; ++k) {
    peers.send_raw(k, 0.0);
    ASSERT_TRUE(take_cycle(peers.state, state, k, 2s));
    peers.send_cmd(kA, k, 30.0, msg::ROLE_ACTIVE);
    ASSERT_TRUE(take_cycle(peers.torque, torque, k, 2s));
    if (torque.source_controller_id() == kA) break;
  }
  ASSERT_LE(k, first + kMaxProbeCycles);
  EXPECT_NEAR(torque.torque_Nm()[3], 33.0 * torque_per_newton, 1e-12);

  // Cycle k + 1 gets no command: in wall mode the bridge waits (no timeout) until motor_raw(k + 2).
  peers.send_raw(k + 1, 0.0);
  ASSERT_TRUE(take_cycle(peers.state, state, k + 1, 2s));
  EXPECT_FALSE(wait_until([&] { return peers.torque.take(torque) == dds::Result::kOk; }, 100ms))
      << "wrote cycle " << k + 1 << " before giving up";
  peers.send_raw(k + 2, 0.0);
  ASSERT_TRUE(take_cycle(peers.torque, torque, k + 1, 2s));
  // Given up: cycle k's command is at most command_max_age_cycles old, so it stands in (the same
  // torque, still from A) and the miss does not count towards a fallback.
  ASSERT_GE(config.logic.command_max_age_cycles, 1);
  EXPECT_EQ(torque.bridge_mode(), msg::BRIDGE_APPLYING);
  EXPECT_EQ(torque.source_controller_id(), kA);
  EXPECT_NEAR(torque.torque_Nm()[3], 33.0 * torque_per_newton, 1e-12);
  peers.send_cmd(kA, k + 2, 30.0, msg::ROLE_ACTIVE);
  ASSERT_TRUE(take_cycle(peers.torque, torque, k + 2, 2s));
  EXPECT_EQ(torque.bridge_mode(), msg::BRIDGE_APPLYING);

  // E-stop: zero torque although the controller keeps commanding, from the cycle the decision lands.
  decision.flags(msg::ACTIVE_ESTOP);
  ASSERT_EQ(peers.active.write_stamped(decision), dds::Result::kOk);
  bool stopped = false;
  std::uint64_t j = k + 3;
  for (; !stopped && j < k + 3 + kMaxProbeCycles; ++j) {
    peers.send_raw(j, 0.0);
    ASSERT_TRUE(take_cycle(peers.state, state, j, 2s));
    peers.send_cmd(kA, j, 30.0, msg::ROLE_ACTIVE);
    ASSERT_TRUE(take_cycle(peers.torque, torque, j, 2s));
    if (torque.bridge_mode() != msg::BRIDGE_ESTOP) {
      EXPECT_EQ(torque.bridge_mode(), msg::BRIDGE_APPLYING);
      continue;
    }
    stopped = true;
    for (int i = 0; i < kCables; ++i) EXPECT_EQ(torque.torque_Nm()[i], 0.0);
    EXPECT_EQ(torque.source_controller_id(), 0u);
  }
  EXPECT_TRUE(stopped);
  // The next cycle (a jump beyond the cycle rule's lead would be ignored: services/cycle_guard.hpp).
  peers.send_raw(j, 0.0);
  ASSERT_TRUE(take_cycle(peers.state, state, j, 2s));
  EXPECT_GE(state.estop_cycles_total(), 1u);

  // The plant restarts (issue 14): its cycles count from 1 again. The bridge ignored them until they
  // passed the old count; now it starts over at once, keeps the decision and applies A again.
  decision.flags(0);
  ASSERT_EQ(peers.active.write_stamped(decision), dds::Result::kOk);
  bool resumed = false;
  std::uint64_t r = 1;
  for (; !resumed && r <= kMaxProbeCycles; ++r) {
    peers.send_raw(r, 0.0);
    ASSERT_TRUE(take_cycle(peers.state, state, r, 2s)) << "cycle " << r << " after the restart";
    peers.send_cmd(kA, r, 40.0, msg::ROLE_ACTIVE);
    ASSERT_TRUE(take_cycle(peers.torque, torque, r, 2s)) << "cycle " << r << " after the restart";
    resumed = torque.bridge_mode() == msg::BRIDGE_APPLYING && torque.source_controller_id() == kA;
  }
  EXPECT_TRUE(resumed);
  EXPECT_NEAR(torque.torque_Nm()[3], 43.0 * torque_per_newton, 1e-12);

  // A restarted plant first heard at a cycle other than 1 (its first samples came within the
  // handover silence, services/endpoint.hpp): a new writer of rig/motor_raw is a restart too. On the
  // old code its cycles up to the old count were ignored as old.
  const std::uint64_t old_count = r + 20;
  for (; r <= old_count; ++r) {
    peers.send_raw(r, 0.0);
    ASSERT_TRUE(take_cycle(peers.state, state, r, 2s)) << "cycle " << r;
  }
  std::this_thread::sleep_for(std::chrono::nanoseconds(dds::kWriterHandoverSilenceNs) + 100ms);
  {
    const dds::Participant restarted(12, "cdcr_local", CDCR_QOS_FILE);
    peers.motor_raw = dds::Writer<msg::MotorRaw>(restarted, dds::topics::kMotorRaw);
  }
  ASSERT_TRUE(wait_until([&] { return peers.motor_raw.matched_readers() > 0; }, 5s));
  bool heard = false;
  std::uint64_t c = 3;
  for (; !heard && c < old_count; ++c) {
    peers.send_raw(c, 0.0);
    heard = take_cycle(peers.state, state, c, 200ms);
  }
  ASSERT_TRUE(heard) << "the bridge took the new plant's cycles 3.." << old_count - 1 << " for old";
  peers.send_raw(c, 0.0);
  ASSERT_TRUE(take_cycle(peers.state, state, c, 2s));
  peers.send_cmd(kA, c, 40.0, msg::ROLE_ACTIVE);
  ASSERT_TRUE(take_cycle(peers.torque, torque, c, 2s));
  EXPECT_EQ(torque.source_controller_id(), kA);
  EXPECT_EQ(bridge.stop(), cdcr::exit_code::kOk);
}

}  // namespace
}  // namespace cdcr::bridge
