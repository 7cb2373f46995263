// The bridge's configuration: defaults, the shipped preset, errors naming the key, the value and
// the limit, and the tension floor taken from the controllers' allocation.
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "config/config.hpp"
#include "controller/controller_params.hpp"
#include "motor_bridge/bridge_config.hpp"

namespace cdcr::bridge {
namespace {

TEST(BridgeConfig, DefaultsAndErrorsNameTheKeyValueAndLimit) {
  const BridgeConfig d = BridgeConfig::from_config(config::ConfigFile::load(""));
  EXPECT_DOUBLE_EQ(d.logic.spool_radius_m, 0.015);
  EXPECT_DOUBLE_EQ(d.logic.pretension_N, 2.0);
  EXPECT_EQ(d.logic.fallback_after_cycles, 3);
  EXPECT_DOUBLE_EQ(d.model.rest_length_m, 0.30);
  EXPECT_EQ(d.backend, "sim");
  auto message = [](const char* text) {
    try {
      BridgeConfig::from_config(config::ConfigFile::parse(text, "test.yaml"));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message("motor_bridge: {motor_efficiency: 0}").find("motor_bridge.motor_efficiency"), std::string::npos);
  EXPECT_NE(message("motor_bridge: {failsafe: {hold_s: -1}}").find("motor_bridge.failsafe.hold_s"), std::string::npos);
  EXPECT_NE(message("motor_bridge: {failsafe: {hodl_s: 1}}").find("hodl_s"), std::string::npos);
  EXPECT_NE(message("motor_bridge: {backend: can}").find("motor_bridge.backend"), std::string::npos);
  // Backend hardware at the 1 ms default with reads every cycle: over the CAN bus budget.
  EXPECT_NE(message("motor_bridge: {backend: hardware}").find("CAN bus"), std::string::npos);
  EXPECT_NE(message("motor_bridge: {hardware: {addresses: [1, 2, 2, 4]}}").find("motor_bridge.hardware.addresses"),
            std::string::npos);
  EXPECT_NE(message("motor_bridge: {pretension_N: 500}").find("pretension_N"), std::string::npos);
  EXPECT_NE(message("motor_bridge: {spool_radius: 1}").find("spool_radius"), std::string::npos);
  // At most the drive's peak torque (issue 14: 1000 N m was accepted).
  EXPECT_NE(message("motor_bridge: {torque_limit_Nm: 1000}").find("motor_bridge.torque_limit_Nm"), std::string::npos);
  EXPECT_NE(message("motor_bridge: {torque_limit_Nm: 1000}").find("19.8"), std::string::npos)
      << message("motor_bridge: {torque_limit_Nm: 1000}");
  // The failsafe's spring: beyond what a 1 kHz loop on the encoders damps (bridge_config.hpp).
  const std::string stiff = message("motor_bridge: {failsafe: {stiffness_N_per_m: 1e6}}");
  EXPECT_NE(stiff.find("motor_bridge.failsafe.stiffness_N_per_m"), std::string::npos) << stiff;
  EXPECT_NE(stiff.find("100000"), std::string::npos) << stiff;
  EXPECT_NE(message("motor_bridge: {failsafe: {relax_mps: 1}}").find("relax_mps"), std::string::npos);
  // deploy/config/motor_bridge.yaml mirrors the code defaults one to one.
  const BridgeConfig f = config::load_service_config<BridgeConfig>(CDCR_MOTOR_BRIDGE_YAML);
  EXPECT_EQ(f.logic.spool_radius_m, d.logic.spool_radius_m);
  EXPECT_EQ(f.logic.motor_efficiency, d.logic.motor_efficiency);
  EXPECT_EQ(f.logic.torque_limit_Nm, d.logic.torque_limit_Nm);
  EXPECT_EQ(f.logic.pretension_N, d.logic.pretension_N);
  EXPECT_EQ(f.logic.max_tension_N, d.logic.max_tension_N);
  EXPECT_EQ(f.logic.fallback_after_cycles, d.logic.fallback_after_cycles);
  EXPECT_EQ(f.logic.failsafe_hold_s, d.logic.failsafe_hold_s);
  EXPECT_EQ(f.logic.failsafe_ramp_s, d.logic.failsafe_ramp_s);
  EXPECT_EQ(f.logic.failsafe_stiffness_N_per_m, d.logic.failsafe_stiffness_N_per_m);
  EXPECT_EQ(f.logic.failsafe_damping_N_s_per_m, d.logic.failsafe_damping_N_s_per_m);
  EXPECT_EQ(f.logic.failsafe_max_spring_N, d.logic.failsafe_max_spring_N);
  EXPECT_EQ(f.logic.failsafe_relax_mps, d.logic.failsafe_relax_mps);
  EXPECT_EQ(f.logic.max_tension_spread_N, d.logic.max_tension_spread_N);
  EXPECT_EQ(f.input_timeout_s, d.input_timeout_s);
  EXPECT_EQ(f.backend, d.backend);
  // The failsafe's pretension is the controllers' allocation floor, its ceiling theirs.
  const control::AllocationParams allocation;
  EXPECT_EQ(d.logic.pretension_N, allocation.pretension_N);
  EXPECT_EQ(d.logic.max_tension_N, allocation.max_tension_N);
  const BridgeConfig m =
      BridgeConfig::from_config(config::ConfigFile::parse("model: {rest_length_m: 0.25}", "test.yaml"));
  EXPECT_DOUBLE_EQ(m.model.rest_length_m, 0.25);
}

}  // namespace
}  // namespace cdcr::bridge
