#pragma once
/// @file
/// The motor bridge's configuration: the `motor_bridge:` section (deploy/config/motor_bridge.yaml)
/// and the nominal model (the `model:` section), whose rest length maps encoder angles to cable lengths.

#include <string>

#include "hardware/innfos/motor_group.hpp"
#include "model/nominal_model.hpp"
#include "motor_bridge/bridge_logic.hpp"

namespace cdcr::config { class ConfigFile; }

namespace cdcr::bridge {

struct BridgeConfig {
  BridgeParams logic;
  double input_timeout_s = 0.05;   ///< lockstep: give up on a cycle this long after motor_raw(k)
  /// "sim": rig/motor_raw in, rig/motor_torque_cmd out (cdcr-plant). "hardware": the INNFOS drives
  /// of `hardware` (wall clock only); the bridge then numbers the cycles itself every period_s and
  /// still publishes rig/motor_raw and rig/motor_torque_cmd (the IMU driver and the recorder read them).
  std::string backend = "sim";
  double period_s = 1e-3;           ///< hardware: the control cycle
  innfos::MotorGroupConfig hardware;
  /// The `model:` section; model.rest_length_m is the cable length at motor angle 0.
  model::NominalParams model;
  /// Where logic.pretension_N came from: print() writes it back there, so that a printed file never
  /// declares it twice, and never hands a controller the bridge-only 0 of a file without controllers.
  enum class PretensionFrom : std::uint8_t { kDefault, kBridgeKey, kControllers };
  PretensionFrom pretension_from = PretensionFrom::kDefault;

  /// Backend hardware: the estimated share of the 1 Mbit/s CAN bus (behind the ECB gateway too) the
  /// bridge's traffic takes: current setpoints every period_s, three reads per drive every
  /// max(feedback_period_s, period_s), heartbeats and alarm reads (docs/hardware_motors.md, "Bus budget").
  double can_bus_load() const noexcept;

  // The failsafe's collocated spring and damper on a cable (BridgeParams), at most. Measured on the
  // simulated robot at 1 kHz (motor_bridge/test/failsafe_test.cpp's plant): without damping, 1e5 N/m
  // still held the tip within 0.17 cm, 3e5 rang (0.32 cm) and 1e6 moved it 0.8 cm; damping up to 3000
  // N s/m stayed stable with any of them.
  static constexpr double kMaxFailsafeStiffness_N_per_m = 1e5;
  static constexpr double kMaxFailsafeDamping_N_s_per_m = 3e3;

  /// The `failsafe:` keys of the section, stored in `logic` (BridgeParams keeps them flat).
  struct FailsafeKeys {
    BridgeParams& p;
    template <class Archive>
    void serialize(Archive& a) {
      a.visit("hold_s", p.failsafe_hold_s, "s of plant time: the last tensions and a spring on each cable's length",
              0.0, 3600.0);
      a.visit("ramp_s", p.failsafe_ramp_s, "s of plant time, linear: the tensions to the pretension", 0.0, 3600.0);
      a.visit("stiffness_N_per_m", p.failsafe_stiffness_N_per_m,
              "N/m on a cable's length from its motor angle (0: the tensions alone)", 0.0,
              kMaxFailsafeStiffness_N_per_m);
      a.visit("damping_N_s_per_m", p.failsafe_damping_N_s_per_m, "N s/m on its rate from the motor speed", 0.0,
              kMaxFailsafeDamping_N_s_per_m);
      a.visit("max_spring_N", p.failsafe_max_spring_N, "N the spring and damper add or take at most, per cable", 0.0,
              p.max_tension_N);
      // At most 1 cm/s of cable: tens of cm/s of tip, no longer a slow relax.
      a.visit("relax_mps", p.failsafe_relax_mps,
              "m/s of cable: after the hold the spring's set point follows the pose no faster, also once the "
              "pretension is reached", 1e-6, 1e-2);
    }
  };

  /// The `motor_bridge:` section's keys (config/archive.hpp), bounds included; from_config reads
  /// them, print() prints them.
  template <class Archive>
  void serialize(Archive& a) {
    BridgeParams& p = logic;
    // A rig constant: the file sets it as rig.spool_radius_m only (within [1e-4, 0.1], config.cpp).
    a.visit("spool_radius_m", p.spool_radius_m,
            "motor spool radius, m: cable length = rest length - radius * angle (ours)");
    a.visit("motor_efficiency", p.motor_efficiency, "torque = tension * spool_radius_m / motor_efficiency", 0.05, 1.0);
    // At most the QDD-NU80-6's peak torque (docs/hardware.md): 1000 N m was accepted (issue 14).
    a.visit("torque_limit_Nm", p.torque_limit_Nm, "N m, output side; beyond it the setpoint is clamped and counted",
            1e-3, 19.8);
    // For a file without controllers (from_config); printed only if it came from here.
    if (Archive::kReads || pretension_from == PretensionFrom::kBridgeKey)
      a.visit("pretension_N", p.pretension_N,
              "N, the failsafe's floor; a file with controllers declares it as controllers.allocation.pretension_N",
              0.0, 1e4);
    a.visit("max_tension_N", p.max_tension_N, "N, cable commands with a tension outside [0, max] are refused", 1e-3,
            1e5);
    a.visit("max_tension_step_N", p.max_tension_step_N,
            "N per cycle an applied command may move a cable's tension (0: off; the controllers' largest step "
            "is 1.4 N: this stops a forged jump)", 0.0, 1e4);
    a.visit("max_tension_spread_N", p.max_tension_spread_N,
            "N the highest applied tension may be above the lowest (0: off): the simulated robot diverges at "
            "40 N on one cable; the demo's largest is 12.6 N", 0.0, p.max_tension_N);
    a.visit("fallback_after_cycles", p.fallback_after_cycles,
            "consecutive cycles without the applied controller's cable_cmd", 1, 100000);
    a.visit("command_max_age_cycles", p.command_max_age_cycles,
            "wall clock only: a command this many cycles old still counts (0 in lockstep)", 0, 1000);
    a.visit("input_timeout_s", input_timeout_s, "s of wall time, lockstep only: give up on a cycle's cable_cmd", 1e-4,
            60.0);
    a.choice("backend", backend, {{"sim", "sim"}, {"hardware", "hardware"}},
             "sim: the rig/* topics of cdcr-plant; hardware: the INNFOS drives of `hardware:`");
    a.visit("period_s", period_s, "s, backend hardware only: the bridge numbers the cycles at this period", 1e-4, 0.1);
    a.section("hardware", hardware, "the drives (hardware/innfos/motor_group.hpp), checked with backend sim too");
    FailsafeKeys failsafe{p};
    a.section("failsafe", failsafe, "nobody commands: hold the pose, then relax it slowly (docs/services.md)");
  }
  /// What the bounds above cannot say: the hardware's lists, a pretension above max_tension_N or
  /// whose torque exceeds the limit, and (backend hardware) a CAN bus load above 0.8. Throws
  /// std::invalid_argument naming "motor_bridge.key", the value and the limit.
  void validate() const;

  /// From a configuration file (built-in defaults: every default). The failsafe's pretension is
  /// controllers.allocation.pretension_N when the file has one (motor_bridge.pretension_N beside a
  /// different one is refused). Throws std::invalid_argument naming "file: motor_bridge.key", the
  /// value and the limit.
  static BridgeConfig from_config(const config::ConfigFile& file);
  /// The sections it reads (motor_bridge, model; controllers.allocation.pretension_N when it came
  /// from there), as YAML with every key's documentation.
  std::string print() const;
};

}  // namespace cdcr::bridge
