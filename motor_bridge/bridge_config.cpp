#include "motor_bridge/bridge_config.hpp"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "model/nominal_model.hpp"
#include "config/config.hpp"

namespace cdcr::bridge {

namespace {
constexpr double kMaxCanBusLoad = 0.8;
// The failsafe's collocated spring and damper on a cable (BridgeParams). Measured on the simulated
// robot at 1 kHz (motor_bridge/test/failsafe_test.cpp's plant): without damping, 1e5 N/m
// still held the tip within 0.17 cm, 3e5 rang (0.32 cm) and 1e6 moved it 0.8 cm; damping up to 3000
// N s/m stayed stable with any of them.
constexpr double kMaxFailsafeStiffness_N_per_m = 1e5;
constexpr double kMaxFailsafeDamping_N_s_per_m = 3e3;
// Bits of a CAN 2.0A frame with n data bytes before stuffing, and the stuffing allowance.
constexpr double frame_bits(int data_bytes) { return 47.0 + 8.0 * data_bytes; }
constexpr double kStuffing = 1.2;
}  // namespace

double BridgeConfig::can_bus_load() const noexcept {
  const innfos::MotorGroupConfig& h = hardware;
  const double read_period_s = std::max(h.feedback_period_s, period_s);
  // Command byte + IQ24 parameter = 5 bytes; requests are the command byte alone; the heartbeat reply
  // carries 1 parameter byte, the alarm reply 2.
  const double bits_per_s = 4.0 / period_s * frame_bits(5) +
                            3.0 * 4.0 / read_period_s * (frame_bits(1) + frame_bits(5)) +
                            4.0 / h.heartbeat_period_s * (frame_bits(1) + frame_bits(2)) +
                            4.0 / h.alarm_poll_period_s * (frame_bits(1) + frame_bits(3));
  return bits_per_s * kStuffing / 1e6;
}

BridgeConfig BridgeConfig::from_yaml(const YAML::Node& root, const std::string& origin) {
  const config::ConfigSection s(root, "motor_bridge", origin);
  s.allow_only({"spool_radius_m", "motor_efficiency", "torque_limit_Nm", "pretension_N", "max_tension_N",
                "max_tension_step_N", "max_tension_spread_N", "fallback_after_cycles", "command_max_age_cycles", "failsafe", "input_timeout_s", "backend", "period_s", "hardware"});
  BridgeConfig c;
  BridgeParams& p = c.logic;
  p.spool_radius_m = s.number("spool_radius_m", p.spool_radius_m, 1e-4, 1.0);
  p.motor_efficiency = s.number("motor_efficiency", p.motor_efficiency, 0.05, 1.0);
  // At most the QDD-NU80-6's peak torque (docs/hardware.md): 1000 N m was accepted (issue 14).
  p.torque_limit_Nm = s.number("torque_limit_Nm", p.torque_limit_Nm, 1e-3, 19.8);
  // The failsafe holds the controllers' tension floor: declared once, as controllers.allocation.
  // pretension_N, and taken from there. The bridge's own key is for a file without controllers (the
  // emulated rig's drives hold no cable: 0); beside a different controllers' value it is refused.
  const config::ConfigSection allocation = config::ConfigSection(root, "controllers", origin).section("allocation");
  const bool own = s.has("pretension_N"), theirs = allocation.has("pretension_N");
  p.pretension_N = s.number("pretension_N", p.pretension_N, 0.0, 1e4);
  if (theirs) {
    const double floor_N = allocation.number("pretension_N", p.pretension_N, 0.0, 1e4);
    if (own && floor_N != p.pretension_N)
      throw std::invalid_argument(fmt::format(
          "{} = {} differs from {} = {}: the failsafe holds the controllers' floor; remove motor_bridge.pretension_N",
          s.where("pretension_N"), p.pretension_N, allocation.where("pretension_N"), floor_N));
    p.pretension_N = floor_N;
  }
  p.max_tension_N = s.number("max_tension_N", p.max_tension_N, 1e-3, 1e5);
  p.max_tension_step_N = s.number("max_tension_step_N", p.max_tension_step_N, 0.0, 1e4);
  p.max_tension_spread_N = s.number("max_tension_spread_N", p.max_tension_spread_N, 0.0, p.max_tension_N);
  p.fallback_after_cycles = static_cast<int>(s.integer("fallback_after_cycles", p.fallback_after_cycles, 1, 100000));
  p.command_max_age_cycles = static_cast<int>(s.integer("command_max_age_cycles", p.command_max_age_cycles, 0, 1000));
  c.input_timeout_s = s.number("input_timeout_s", c.input_timeout_s, 1e-4, 60.0);
  c.backend = s.choice("backend", c.backend, {"sim", "hardware"});
  c.period_s = s.number("period_s", c.period_s, 1e-4, 0.1);
  // Read (and checked) also with backend sim, so a rig file is validated on the workstation too.
  c.hardware = innfos::MotorGroupConfig::from_yaml(s.has("hardware") ? s.node("hardware") : YAML::Node(), origin);

  // failsafe: {hold_s, ramp_s} as a section of its own, so messages read "motor_bridge.failsafe.hold_s".
  YAML::Node wrapper(YAML::NodeType::Map);
  if (s.has("failsafe")) wrapper["motor_bridge.failsafe"] = s.node("failsafe");
  const config::ConfigSection f(wrapper, "motor_bridge.failsafe", origin);
  f.allow_only({"hold_s", "ramp_s", "stiffness_N_per_m", "damping_N_s_per_m", "max_spring_N", "relax_mps"});
  p.failsafe_hold_s = f.number("hold_s", p.failsafe_hold_s, 0.0, 3600.0);
  p.failsafe_ramp_s = f.number("ramp_s", p.failsafe_ramp_s, 0.0, 3600.0);
  p.failsafe_stiffness_N_per_m = f.number("stiffness_N_per_m", p.failsafe_stiffness_N_per_m, 0.0, kMaxFailsafeStiffness_N_per_m);
  p.failsafe_damping_N_s_per_m = f.number("damping_N_s_per_m", p.failsafe_damping_N_s_per_m, 0.0, kMaxFailsafeDamping_N_s_per_m);
  p.failsafe_max_spring_N = f.number("max_spring_N", p.failsafe_max_spring_N, 0.0, p.max_tension_N);
  // At most 1 cm/s of cable: tens of cm/s of tip, no longer a slow relax.
  p.failsafe_relax_mps = f.number("relax_mps", p.failsafe_relax_mps, 1e-6, 1e-2);

  if (p.pretension_N > p.max_tension_N)
    throw std::invalid_argument(fmt::format("{}: motor_bridge.pretension_N = {} is above max_tension_N = {}", origin,
                                            p.pretension_N, p.max_tension_N));
  const double pretension_torque_Nm = p.pretension_N * p.spool_radius_m / p.motor_efficiency;
  if (pretension_torque_Nm > p.torque_limit_Nm)
    throw std::invalid_argument(fmt::format(
        "{}: motor_bridge.pretension_N = {} needs {} N m, above torque_limit_Nm = {}", origin, p.pretension_N,
        pretension_torque_Nm, p.torque_limit_Nm));

  if (c.backend == "hardware" && c.can_bus_load() > kMaxCanBusLoad)
    throw std::invalid_argument(fmt::format(
        "{}: motor_bridge.period_s = {} s with motor_bridge.hardware.feedback_period_s = {} s needs ~{:.2f} of the "
        "1 Mbit/s CAN bus, above {}: raise feedback_period_s (reads) or period_s", origin, c.period_s,
        c.hardware.feedback_period_s, c.can_bus_load(), kMaxCanBusLoad));

  const YAML::Node model_section = root && root.IsMap() ? root["model"] : YAML::Node();
  c.rest_length_m = config::in_file(origin, [&] { return model::NominalParams::from_yaml(model_section); }).rest_length_m;
  return c;
}

}  // namespace cdcr::bridge
