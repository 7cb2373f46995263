// MotorGroup over the ECB UDP transport against the emulator on loopback (an ephemeral port). Expected values
// are computed from the configuration (torque constant, gear ratio, direction, zero) and the emulator's model.
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <thread>

#include <gtest/gtest.h>

#include "config/archive.hpp"
#include "hardware/innfos/emulator.hpp"
#include "hardware/innfos/motor_group.hpp"

namespace cdcr::innfos {
namespace {

using Clock = std::chrono::steady_clock;

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
}

constexpr std::array<int, 4> kAddresses{3, 5, 7, 9};

class MotorGroupTest : public ::testing::Test {
 protected:
  void SetUp() override {
    EmulatorConfig ec;
    ec.addresses.assign(kAddresses.begin(), kAddresses.end());
    emulator_ = std::make_unique<Emulator>(ec);
    emulator_->start();
    config_.transport = "udp";
    config_.gateway_host = "127.0.0.1";
    config_.gateway_port = emulator_->port();
    config_.addresses = kAddresses;
    config_.direction = {1, -1, 1, -1};
    config_.zero_position_rev = {0.5, -1.0, 2.0, 0.0};
    config_.heartbeat_period_s = 0.02;
    config_.heartbeat_timeout_s = 0.15;  // margin for a loaded machine
    config_.alarm_poll_period_s = 0.02;
    config_.response_timeout_s = 0.5;  // generous: a loaded 2-core machine
    config_.handshake_timeout_s = 1.0;
  }
  std::unique_ptr<MotorGroup> make_group() {
    return std::make_unique<MotorGroup>(open_transport(config_), config_);
  }
  // Polls the group every 2 ms until pred() or the deadline; returns the seconds it took (or -1).
  double poll_until(MotorGroup& g, const std::function<bool()>& pred, double timeout_s) {
    const auto start = Clock::now();
    while (Clock::now() - start < std::chrono::duration<double>(timeout_s)) {
      g.poll(now_ns());
      if (pred()) return std::chrono::duration<double>(Clock::now() - start).count();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return -1.0;
  }
  std::unique_ptr<Emulator> emulator_;
  MotorGroupConfig config_;
};

TEST_F(MotorGroupTest, EnablesInCurrentMode) {
  auto g = make_group();
  for (const int a : kAddresses) EXPECT_FALSE(emulator_->drive(a).enabled);
  g->enable_current_mode();
  EXPECT_TRUE(g->enabled());
  for (const int a : kAddresses) {
    const EmulatedDrive d = emulator_->drive(a);
    EXPECT_TRUE(d.enabled) << a;
    EXPECT_EQ(d.mode, static_cast<std::uint8_t>(Mode::current)) << a;
    EXPECT_EQ(d.current_fraction, 0.0) << a;
  }
  EXPECT_EQ(g->fault_flags(), 0u);
}

TEST_F(MotorGroupTest, TorqueBecomesTheCurrentTheDriveReceives) {
  config_.max_current_A = 10.0;
  auto g = make_group();
  g->enable_current_mode();
  const std::array<double, 4> torque_Nm{1.2, 0.6, -3.0, 9.0};
  g->command_torque(torque_Nm);
  std::array<double, 4> expected_A{};
  for (int c = 0; c < 4; ++c) {
    expected_A[c] = config_.direction[c] * torque_Nm[c] / config_.torque_constant_Nm_per_A;
    if (std::abs(expected_A[c]) > config_.max_current_A) expected_A[c] = std::copysign(config_.max_current_A, expected_A[c]);
  }
  EXPECT_EQ(g->counters().clamps, 1u);  // 9 N m / 0.6 N m/A = 15 A > 10 A
  const double lsb_A = config_.current_full_scale_A / 16777216.0;
  const double t = poll_until(*g, [&] {
    for (int c = 0; c < 4; ++c)
      if (std::abs(emulator_->drive(kAddresses[c]).current_fraction * config_.current_full_scale_A - expected_A[c]) >
          lsb_A)
        return false;
    return true;
  }, 2.0);
  EXPECT_GE(t, 0.0) << "the emulator never received the expected currents";
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(g->commanded_current_A(c), expected_A[c], 1e-12);
}

TEST_F(MotorGroupTest, FeedbackAppliesZeroGearAndDirection) {
  auto g = make_group();
  g->enable_current_mode();
  const std::array<double, 4> device_rev{1.75, -4.0, 2.0, 12.5};
  for (int c = 0; c < 4; ++c) emulator_->set_position(kAddresses[c], device_rev[c]);
  std::array<double, 4> expected_rad{};
  for (int c = 0; c < 4; ++c)
    expected_rad[c] = config_.direction[c] * (device_rev[c] - config_.zero_position_rev[c]) / config_.gear_ratio *
                      2.0 * std::numbers::pi;
  const double t = poll_until(*g, [&] {
    for (int c = 0; c < 4; ++c)
      if (std::abs(g->feedback()[c].angle_rad - expected_rad[c]) > 1e-6) return false;
    return true;
  }, 2.0);
  EXPECT_GE(t, 0.0);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(g->feedback()[c].angle_rad, expected_rad[c], 1e-6) << c;

  // A constant torque: the emulator's damped inertia settles at ω = kt I / b = τ / b on the output side, the
  // same sign as τ whatever the direction (direction applied on the way in and out); torque reads back as τ.
  const std::array<double, 4> torque_Nm{0.3, -0.3, 0.15, 0.6};
  const double damping_Nms = EmulatorConfig{}.damping_Nms;
  const double t2 = poll_until(*g, [&] {
    g->command_torque(torque_Nm);
    for (int c = 0; c < 4; ++c)
      if (std::abs(g->feedback()[c].speed_radps - torque_Nm[c] / damping_Nms) > 0.02 * std::abs(torque_Nm[c] / damping_Nms))
        return false;
    return true;
  }, 3.0);
  EXPECT_GE(t2, 0.0);
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(g->feedback()[c].speed_radps, torque_Nm[c] / damping_Nms, 0.02 * std::abs(torque_Nm[c] / damping_Nms)) << c;
    EXPECT_NEAR(g->feedback()[c].torque_Nm, torque_Nm[c], 1e-6) << c;
  }
}

constexpr std::uint32_t kAllDriveFaults = MotorGroup::kDriveFault * 0x01010101u;

TEST_F(MotorGroupTest, DroppedGatewayIsADriveFaultUntilTheDrivesAreEnabledAgain) {
  auto g = make_group();
  g->enable_current_mode();
  ASSERT_GE(poll_until(*g, [&] { return g->fault_flags() == 0; }, 1.0), 0.0);
  std::uint32_t all_faults = 0;
  for (int c = 0; c < 4; ++c) all_faults |= (MotorGroup::kDriveFault | MotorGroup::kEncoderStale) << (8 * c);
  emulator_->set_dropped(true);
  const double t = poll_until(*g, [&] { return g->fault_flags() == all_faults; }, 2.0);
  ASSERT_GE(t, 0.0) << "no fault after the gateway stopped answering";
  // Within the heartbeat timeout plus one heartbeat period (the last reply can be that old), and a margin for
  // replies still in flight and a loaded machine.
  EXPECT_LE(t, config_.heartbeat_timeout_s + config_.heartbeat_period_s + 0.1);
  EXPECT_GE(t, config_.heartbeat_timeout_s - config_.heartbeat_period_s);
  EXPECT_GE(g->counters().heartbeat_losses, 4u);
  emulator_->set_dropped(false);
  // The heartbeats and the positions come back, the drive fault stays latched: the drives may have lost
  // power or their mode meanwhile. Only enabling them again (which checks each) clears it.
  ASSERT_GE(poll_until(*g, [&] { return (g->fault_flags() & all_faults & ~kAllDriveFaults) == 0; }, 2.0), 0.0)
      << "positions did not come back";
  EXPECT_EQ(g->fault_flags(), kAllDriveFaults);
  g->disable_all();
  g->enable_current_mode();
  EXPECT_GE(poll_until(*g, [&] { return g->fault_flags() == 0; }, 2.0), 0.0) << "no recovery after enabling again";
}

TEST_F(MotorGroupTest, AlarmIsAFaultWithItsCode) {
  auto g = make_group();
  g->enable_current_mode();
  ASSERT_GE(poll_until(*g, [&] { return g->fault_flags() == 0; }, 1.0), 0.0);
  emulator_->inject_alarm(kAddresses[1], alarm::stall);
  ASSERT_GE(poll_until(*g, [&] { return g->alarm_code(1) == alarm::stall; }, 2.0), 0.0);
  EXPECT_EQ(g->fault_flags(), MotorGroup::kDriveFault << 8);
  EXPECT_EQ(g->alarm_code(0), 0u);
  EXPECT_EQ(g->counters().alarms, 1u);
}

TEST_F(MotorGroupTest, CorruptRepliesAreCountedAndGoStale) {
  auto g = make_group();
  g->enable_current_mode();
  ASSERT_GE(poll_until(*g, [&] { return g->fault_flags() == 0; }, 1.0), 0.0);
  const std::uint64_t replies = g->counters().replies;
  emulator_->set_corrupt_crc(true);  // position/speed/current/alarm replies now fail the CRC; heartbeats have none
  std::uint32_t stale = 0;
  for (int c = 0; c < 4; ++c) stale |= MotorGroup::kEncoderStale << (8 * c);
  ASSERT_GE(poll_until(*g, [&] { return (g->fault_flags() & stale) == stale; }, 2.0), 0.0);
  EXPECT_GT(g->counters().bad_frames, 0u);
  EXPECT_EQ(g->counters().bad_frames, g->transport().counters().bad_frames);
  EXPECT_EQ(g->fault_flags() & ~stale, 0u) << "heartbeats (no data, no CRC) still answer";
  EXPECT_GT(g->counters().replies, replies);
  emulator_->set_corrupt_crc(false);
  EXPECT_GE(poll_until(*g, [&] { return g->fault_flags() == 0; }, 2.0), 0.0);
}

TEST_F(MotorGroupTest, EnableRefusesADriveInAlarm) {
  emulator_->inject_alarm(kAddresses[2], alarm::over_temperature);
  auto g = make_group();
  try {
    g->enable_current_mode();
    FAIL() << "enabled despite an alarm";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("drive 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0x0008"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(g->enabled());
  // The drives before the one in alarm were enabled on the way: they are disabled again.
  for (const int a : kAddresses) EXPECT_FALSE(emulator_->drive(a).enabled) << a;
}

TEST_F(MotorGroupTest, EnableNamesADriveThatDoesNotAnswer) {
  config_.addresses = {3, 5, 7, 11};  // 11 is not emulated
  config_.response_timeout_s = 0.1;
  auto g = make_group();
  try {
    g->enable_current_mode();
    FAIL() << "enabled a missing drive";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("drive 11"), std::string::npos) << e.what();
  }
}

TEST_F(MotorGroupTest, DisableAllAndDestructorDisableEveryDrive) {
  auto g = make_group();
  g->enable_current_mode();
  g->command_torque({0.6, 0.6, 0.6, 0.6});
  g->disable_all();
  g->disable_all();  // idempotent
  EXPECT_FALSE(g->enabled());
  for (const int a : kAddresses) {
    EXPECT_FALSE(emulator_->drive(a).enabled) << a;
    EXPECT_EQ(emulator_->drive(a).current_fraction, 0.0) << a;
  }
  const std::uint64_t before = emulator_->drive(kAddresses[0]).current_setpoints;
  g->command_torque({1.0, 1.0, 1.0, 1.0});
  EXPECT_EQ(g->counters().commands_while_disabled, 1u);
  EXPECT_EQ(g->counters().failed_acks, 0u);

  g->enable_current_mode();
  for (const int a : kAddresses) EXPECT_TRUE(emulator_->drive(a).enabled);
  g.reset();
  for (const int a : kAddresses) EXPECT_FALSE(emulator_->drive(a).enabled) << a;
  EXPECT_GE(emulator_->drive(kAddresses[0]).current_setpoints, before);
}

// The watchdog's last words for a hung bridge: sent from another thread, no reply awaited, and every
// drive ends at current 0 and disabled.
TEST_F(MotorGroupTest, EmergencyDisableFromAnotherThreadLeavesNoDrivePowered) {
  auto g = make_group();
  g->enable_current_mode();
  g->command_torque({0.6, 0.6, 0.6, 0.6});
  ASSERT_GE(poll_until(*g, [&] { return emulator_->drive(kAddresses[3]).current_fraction != 0.0; }, 2.0), 0.0);
  std::thread([&] { g->emergency_disable(); }).join();
  const auto all_off = [&] {
    for (const int a : kAddresses)
      if (emulator_->drive(a).enabled || emulator_->drive(a).current_fraction != 0.0) return false;
    return true;
  };
  const auto start = Clock::now();
  while (!all_off() && Clock::now() - start < std::chrono::seconds(2)) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  for (const int a : kAddresses) {
    EXPECT_FALSE(emulator_->drive(a).enabled) << a;
    EXPECT_EQ(emulator_->drive(a).current_fraction, 0.0) << a;
  }
}

TEST_F(MotorGroupTest, SilentGatewayFailsTheHandshake) {
  emulator_->set_dropped(true);
  config_.handshake_timeout_s = 0.2;
  try {
    auto t = open_transport(config_);
    FAIL() << "a silent gateway passed the handshake";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("handshake"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(std::to_string(emulator_->port())), std::string::npos) << e.what();
  }
}

/// `hardware` (a flow map) as the motor_bridge.hardware section of a file "rig.yaml".
MotorGroupConfig from_rig_file(const std::string& hardware) {
  const config::ConfigFile file = config::ConfigFile::parse("motor_bridge: {hardware: " + hardware + "}", "rig.yaml");
  return config::read_params<MotorGroupConfig>(file.section("motor_bridge").section("hardware"));
}

TEST(MotorGroupConfigTest, ReadsAndChecksTheSection) {
  const MotorGroupConfig c = from_rig_file(
      "{transport: socketcan, can_interface: vcan3, addresses: [4, 3, 2, 1], direction: [1, -1, -1, 1],"
      " zero_position_rev: [0.1, 0.2, 0.3, 0.4], max_current_A: 5}");
  EXPECT_EQ(c.transport, "socketcan");
  EXPECT_EQ(c.can_interface, "vcan3");
  EXPECT_EQ(c.addresses, (std::array<int, 4>{4, 3, 2, 1}));
  EXPECT_EQ(c.direction[1], -1);
  EXPECT_DOUBLE_EQ(c.zero_position_rev[3], 0.4);
  EXPECT_DOUBLE_EQ(c.max_current_A, 5.0);
  EXPECT_DOUBLE_EQ(c.current_full_scale_A, 33.0);
  const auto d = config::params_from_text<MotorGroupConfig>("", "motor_bridge.hardware");
  EXPECT_EQ(d.gateway_host, "192.168.1.30");
  EXPECT_EQ(d.gateway_port, 2000);

  auto error_of = [](const std::string& yaml) {
    try {
      (void)from_rig_file(yaml);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("{addresses: [1, 2, 2, 4]}").find("rig.yaml: motor_bridge.hardware.addresses"), std::string::npos);
  EXPECT_NE(error_of("{addresses: [1, 2, 3]}").find("list of 4"), std::string::npos);
  EXPECT_NE(error_of("{addresses: [0, 2, 3, 4]}").find("[1, 254]"), std::string::npos);
  EXPECT_NE(error_of("{direction: [1, 2, 1, 1]}").find("direction[1] = 2"), std::string::npos);
  EXPECT_NE(error_of("{max_current_A: 40}").find("max_current_A = 40"), std::string::npos);
  EXPECT_NE(error_of("{heartbeat_period_s: 0.3}").find("heartbeat_timeout_s"), std::string::npos);
  EXPECT_NE(error_of("{transport: ethercat}").find("transport"), std::string::npos);
  EXPECT_NE(error_of("{gear_ration: 6}").find("unknown key"), std::string::npos);
}

}  // namespace
}  // namespace cdcr::innfos
