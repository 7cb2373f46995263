// MotorBridgeService with backend hardware against the INNFOS drive emulator on loopback (UDP, ECB
// framing): the drives are enabled in current mode, tensions become the currents the drives receive,
// feedback comes back as rig/motor_raw and cdcr/motor_state, an alarm is a drive fault, an e-stop
// disables and its reset enables again, shutdown disables. Domain 13 (the bridge's range is 10-19).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "config/config.hpp"
#include "hardware/innfos/emulator.hpp"
#include "services/controller_names.hpp"
#include "motor_bridge/motor_bridge_service.hpp"
#include "motor_bridge/test/running_bridge.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::bridge {
namespace {

using dds::test::wait_until;
using namespace std::chrono_literals;

constexpr std::uint32_t kDomain = 13;
constexpr std::array<int, 4> kAddresses{11, 12, 13, 14};
constexpr std::array<int, 4> kDirection{1, -1, 1, -1};
const std::uint32_t kA = dds::controller_id_of("a");

/// A rig's file: backend hardware pointed at the emulator, every other key at the code default (as
/// in deploy/config/motor_bridge.yaml: bridge_logic_test checks that it holds the defaults).
struct RigFile {
  RigFile(int emulator_port, double pretension) : port(emulator_port), pretension_N(pretension) {}

  int port;
  double pretension_N;
  std::string backend = "hardware";
  double period_s = 0.0025;            // the rig's (a CAN bus budget the configuration accepts)
  double feedback_period_s = 0.005;
  std::string more_hardware;           // further lines of motor_bridge.hardware

  BridgeConfig read(const std::string& origin) const {
    const auto four = [](const auto& v) { return fmt::format("[{}, {}, {}, {}]", v[0], v[1], v[2], v[3]); };
    const std::string text = fmt::format(
        "motor_bridge:\n"
        "  backend: {}\n"
        "  pretension_N: {}\n"
        "  period_s: {}\n"
        "  hardware:\n"
        "    transport: udp\n"
        "    gateway_host: 127.0.0.1\n"
        "    gateway_port: {}\n"
        "    addresses: {}\n"
        "    direction: {}\n"
        "    zero_position_rev: [0.0, 0.25, 0.5, 0.75]\n"   // 0.25 c
        "    feedback_period_s: {}\n"
        "    heartbeat_period_s: 0.05\n"
        "    heartbeat_timeout_s: 0.2\n"
        "    alarm_poll_period_s: 0.05\n"
        "    response_timeout_s: 0.5\n"   // generous: a loaded 2-core machine
        "    handshake_timeout_s: 1.0\n"
        "{}",
        backend, pretension_N, period_s, port, four(kAddresses), four(kDirection), feedback_period_s, more_hardware);
    return BridgeConfig::from_config(config::ConfigFile::parse(text, origin));
  }
};

using test::RunningBridge;

struct Peers {
  Peers()
      : participant(kDomain, "cdcr_local", CDCR_QOS_FILE),
        motor_raw(participant, dds::topics::kMotorRaw),
        cable_cmd(participant, dds::topics::kCableCmd, dds::controller_partition("a")),
        active(participant, dds::topics::kActiveController),
        torque(participant, dds::topics::kMotorTorqueCmd),
        state(participant, dds::topics::kMotorState) {}

  void decide(bool estop) {
    msg::ActiveController d;
    d.active_id(kA);
    d.effective_cycle(0);
    d.flags(estop ? msg::ACTIVE_ESTOP : 0u);
    ASSERT_EQ(active.write_stamped(d), dds::Result::kOk);
  }
  /// Answers every motor_state with controller A's tensions of that cycle, for `duration`.
  void command_for(const std::array<double, 4>& tension_N, std::chrono::milliseconds duration) {
    const auto end = std::chrono::steady_clock::now() + duration;
    msg::MotorState s;
    while (std::chrono::steady_clock::now() < end) {
      if (state.take(s) != dds::Result::kOk) {
        std::this_thread::sleep_for(100us);
        continue;
      }
      last_state = s;
      msg::CableCmd c;
      c.controller_id(kA);
      c.header().cycle(s.header().cycle());
      c.role(msg::ROLE_ACTIVE);
      c.update_status(msg::UPDATE_OK);
      c.tension_N(tension_N);
      cable_cmd.write_stamped(c);
    }
  }
  /// The newest motor_state, waiting up to `timeout` for one that satisfies pred.
  template <class Pred>
  bool state_until(Pred pred, std::chrono::milliseconds timeout) {
    return wait_until(
        [&] {
          msg::MotorState s;
          while (state.take(s) == dds::Result::kOk) last_state = s;
          return pred(last_state);
        },
        timeout, 1ms);
  }

  dds::Participant participant;
  dds::Reader<msg::MotorRaw> motor_raw;
  dds::Writer<msg::CableCmd> cable_cmd;
  dds::Writer<msg::ActiveController> active;
  dds::Reader<msg::MotorTorqueCmd> torque;
  dds::Reader<msg::MotorState> state;
  msg::MotorState last_state;
};

TEST(MotorBridgeHardware, DrivesTheEmulatedMotorsAndReportsTheirState) {
  innfos::EmulatorConfig ec;
  ec.addresses.assign(kAddresses.begin(), kAddresses.end());
  innfos::Emulator emulator(ec);
  emulator.start();
  // No pretension: idle means zero current, so the emulated shafts stay where the test puts them.
  const BridgeConfig config = RigFile{emulator.port(), 0.0}.read("test");
  const innfos::MotorGroupConfig& hw = config.hardware;
  Peers peers;
  auto bridge = std::make_unique<RunningBridge>(dds::test::node_options(kDomain, dds::ClockMode::kWall), config);

  // The constructor enabled every drive in current mode.
  for (const int a : kAddresses) {
    EXPECT_TRUE(emulator.drive(a).enabled) << a;
    EXPECT_EQ(emulator.drive(a).mode, static_cast<std::uint8_t>(innfos::Mode::current)) << a;
  }
  ASSERT_TRUE(wait_until([&] { return peers.state.matched_writers() > 0 && peers.cable_cmd.matched_readers() > 0 &&
                                      peers.active.matched_readers() > 0 && peers.motor_raw.matched_writers() > 0; },
                         10s));

  // Encoders: device revolutions -> output angle from the rest pose, direction applied.
  const std::array<double, 4> position_rev{1.5, -0.75, 3.0, 0.6};
  for (int c = 0; c < 4; ++c) emulator.set_position(kAddresses[c], position_rev[c]);
  auto angle_of = [&](int c) {
    return kDirection[c] * (position_rev[c] - hw.zero_position_rev[c]) / hw.gear_ratio * 2.0 * std::numbers::pi;
  };
  ASSERT_TRUE(peers.state_until(
      [&](const msg::MotorState& s) {
        for (int c = 0; c < 4; ++c)
          if (std::abs(s.angle_rad()[c] - angle_of(c)) > 1e-6) return false;
        return true;
      },
      5s))
      << "motor_state angles " << peers.last_state.angle_rad()[0] << " " << peers.last_state.angle_rad()[1];
  for (int c = 0; c < 4; ++c)
    EXPECT_NEAR(peers.last_state.cable_length_m()[c],
                config.model.rest_length_m - config.logic.spool_radius_m * angle_of(c), 1e-9);
  EXPECT_EQ(peers.last_state.fault_flags(), 0u);
  // rig/motor_raw carries the cycles the bridge numbers itself (the IMU driver's clock).
  msg::MotorRaw raw_a, raw_b;
  ASSERT_TRUE(wait_until([&] { return peers.motor_raw.take(raw_a) == dds::Result::kOk; }, 2s));
  ASSERT_TRUE(wait_until([&] { return peers.motor_raw.take(raw_b) == dds::Result::kOk; }, 2s));
  EXPECT_GT(raw_b.header().cycle(), raw_a.header().cycle());
  EXPECT_NEAR(raw_b.t_s() - raw_a.t_s(),
              static_cast<double>(raw_b.header().cycle() - raw_a.header().cycle()) * config.period_s, 0.5);

  // Tensions of the active controller -> current setpoints: T r / eff / kt, direction applied.
  peers.decide(false);
  const std::array<double, 4> tension_N{10.0, 15.0, 20.0, 25.0};   // within the spread limit
  auto current_fraction_of = [&](int c) {
    const double torque_Nm = tension_N[c] * config.logic.spool_radius_m / config.logic.motor_efficiency;
    return kDirection[c] * torque_Nm / hw.torque_constant_Nm_per_A / hw.current_full_scale_A;
  };
  bool currents_match = false;
  for (int attempt = 0; attempt < 20 && !currents_match; ++attempt) {
    peers.command_for(tension_N, 100ms);
    currents_match = true;
    for (int c = 0; c < 4; ++c)
      currents_match = currents_match &&
                       std::abs(emulator.drive(kAddresses[c]).current_fraction - current_fraction_of(c)) < 1e-6;
  }
  EXPECT_TRUE(currents_match);
  for (int c = 0; c < 4; ++c)
    EXPECT_NEAR(emulator.drive(kAddresses[c]).current_fraction, current_fraction_of(c), 1e-6) << c;
  EXPECT_EQ(peers.last_state.applied_controller_id(), kA);

  // E-stop: the drives are disabled; its reset enables them in current mode again.
  peers.decide(true);
  EXPECT_TRUE(wait_until([&] {
    for (const int a : kAddresses)
      if (emulator.drive(a).enabled) return false;
    return true;
  }, 5s));
  peers.decide(false);
  EXPECT_TRUE(wait_until([&] {
    for (const int a : kAddresses)
      if (!emulator.drive(a).enabled || emulator.drive(a).mode != static_cast<std::uint8_t>(innfos::Mode::current))
        return false;
    return true;
  }, 5s));

  // An alarm on cable 2's drive: MOTOR_DRIVE_FAULT on cable 2 in motor_state (the supervisor's fault).
  emulator.inject_alarm(kAddresses[2], 0x0001);
  EXPECT_TRUE(peers.state_until(
      [](const msg::MotorState& s) { return (s.fault_flags() >> 16 & msg::MOTOR_DRIVE_FAULT) != 0; }, 5s))
      << "fault flags 0x" << std::hex << peers.last_state.fault_flags();
  EXPECT_EQ(peers.last_state.fault_flags() & ~(0xffu << 16) & (msg::MOTOR_DRIVE_FAULT * 0x01010101u), 0u);
  emulator.inject_alarm(kAddresses[2], 0);

  // The gateway stops answering: every drive's heartbeat is lost, a fault on all four cables.
  emulator.set_dropped(true);
  EXPECT_TRUE(peers.state_until(
      [](const msg::MotorState& s) {
        return (s.fault_flags() & (msg::MOTOR_DRIVE_FAULT * 0x01010101u)) == msg::MOTOR_DRIVE_FAULT * 0x01010101u;
      },
      5s))
      << "fault flags 0x" << std::hex << peers.last_state.fault_flags();
  emulator.set_dropped(false);
  // The gateway answers again: the positions come back, the drive fault stays (latched) until an
  // e-stop and its reset have enabled, and so checked, every drive again.
  EXPECT_TRUE(peers.state_until(
      [](const msg::MotorState& s) { return (s.fault_flags() & (msg::MOTOR_ENCODER_STALE * 0x01010101u)) == 0; }, 5s))
      << "fault flags 0x" << std::hex << peers.last_state.fault_flags();
  EXPECT_EQ(peers.last_state.fault_flags() & (msg::MOTOR_DRIVE_FAULT * 0x01010101u), msg::MOTOR_DRIVE_FAULT * 0x01010101u);
  peers.decide(true);
  ASSERT_TRUE(wait_until([&] { return !emulator.drive(kAddresses[0]).enabled; }, 5s));
  peers.decide(false);
  EXPECT_TRUE(peers.state_until(
      [](const msg::MotorState& s) { return (s.fault_flags() & (msg::MOTOR_DRIVE_FAULT * 0x01010101u)) == 0; }, 5s))
      << "fault flags 0x" << std::hex << peers.last_state.fault_flags();

  // A command for a cycle the drives have not reached (the previous run's, replayed to a restarted
  // bridge, or forged) is ignored: it must not displace the active controller's real commands.
  {
    msg::CableCmd stale;
    stale.controller_id(kA);
    stale.header().cycle(peers.last_state.header().cycle() + 100000);
    stale.role(msg::ROLE_ACTIVE);
    stale.update_status(msg::UPDATE_OK);
    stale.tension_N({1.0, 1.0, 1.0, 1.0});
    ASSERT_EQ(peers.cable_cmd.write_stamped(stale), dds::Result::kOk);
  }
  const std::array<double, 4> later_N{12.0, 14.0, 16.0, 18.0};
  bool applied = false;
  for (int attempt = 0; attempt < 20 && !applied; ++attempt) {
    peers.command_for(later_N, 100ms);
    const double torque0_Nm = later_N[0] * config.logic.spool_radius_m / config.logic.motor_efficiency;
    applied = std::abs(emulator.drive(kAddresses[0]).current_fraction -
                       torque0_Nm / hw.torque_constant_Nm_per_A / hw.current_full_scale_A) < 1e-6;
  }
  EXPECT_TRUE(applied) << "the real commands after a future-cycle one were not applied";

  // Shutdown disables every drive.
  EXPECT_EQ(bridge->stop(), cdcr::exit_code::kOk);
  for (const int a : kAddresses) EXPECT_FALSE(emulator.drive(a).enabled) << a;
}

TEST(MotorBridgeHardware, ConfigurationErrorsNameTheKeyAndTheHardwareNeedsTheWallClock) {
  innfos::EmulatorConfig ec;
  ec.addresses.assign(kAddresses.begin(), kAddresses.end());
  innfos::Emulator emulator(ec);
  emulator.start();
  const BridgeConfig config = RigFile{emulator.port(), 2.0}.read("test");
  try {
    MotorBridgeService service(dds::test::node_options(kDomain, dds::ClockMode::kLockstep), config);
    ADD_FAILURE() << "lockstep with backend hardware was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--clock wall"), std::string::npos) << e.what();
  }
  // Nothing was enabled by the refused service.
  for (const int a : kAddresses) EXPECT_FALSE(emulator.drive(a).enabled) << a;

  RigFile bad{emulator.port(), 2.0};
  bad.more_hardware = "    torque_constant_Nm_per_A: -1.0\n";
  try {
    (void)bad.read("rig.yaml");
    ADD_FAILURE() << "a negative torque constant was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rig.yaml: motor_bridge.hardware.torque_constant_Nm_per_A"),
              std::string::npos)
        << e.what();
  }
  // Reads every 1 ms cycle: far beyond the 1 Mbit/s bus (the estimate names both periods).
  RigFile busy{emulator.port(), 2.0};
  busy.period_s = 0.001;
  busy.feedback_period_s = 0.0;
  try {
    (void)busy.read("rig.yaml");
    ADD_FAILURE() << "reads every millisecond were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("motor_bridge.hardware.feedback_period_s"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CAN bus"), std::string::npos) << e.what();
  }
  RigFile unknown{emulator.port(), 2.0};
  unknown.backend = "can";
  EXPECT_THROW((void)unknown.read("rig.yaml"), std::invalid_argument);
}

TEST(MotorBridgeHardware, RigPresetSelectsTheDrivesAndItsLimitsAgree) {
  // Tests run in the source tree (cdcr_add_tests' working directory).
  const std::string file = "deploy/config/rig_hardware.yaml";
  const BridgeConfig c = config::load_service_config<BridgeConfig>(file);
  EXPECT_EQ(c.backend, "hardware");
  // The drive-side current clamp and the bridge's torque clamp are the same limit.
  EXPECT_NEAR(c.hardware.max_current_A * c.hardware.torque_constant_Nm_per_A, c.logic.torque_limit_Nm, 1e-9);
  // The pretension's current is well inside the clamp and the drives' full scale.
  const double pretension_A =
      c.logic.pretension_N * c.logic.spool_radius_m / c.logic.motor_efficiency / c.hardware.torque_constant_Nm_per_A;
  EXPECT_LT(pretension_A, 0.1 * c.hardware.max_current_A);
  EXPECT_LE(c.hardware.max_current_A, c.hardware.current_full_scale_A);
  // A missing heartbeat is noticed within a few cycles' worth of heartbeats, not after seconds.
  EXPECT_LT(c.hardware.heartbeat_timeout_s, c.logic.failsafe_hold_s);
  EXPECT_GE(c.hardware.feedback_period_s, c.period_s);
  EXPECT_LT(c.can_bus_load(), 0.7);
  std::printf("rig_hardware.yaml: CAN bus load ~%.2f of 1 Mbit/s\n", c.can_bus_load());
}

}  // namespace
}  // namespace cdcr::bridge
