#pragma once
/// @file
/// The rig's constants that several components use: declared once here (the defaults) and once in a
/// configuration file: in its `rig:` section (config::apply_rig_constants), or for the pretension in
/// controllers.allocation, which the bridge takes. No Eigen, no YAML: the bridge's logic includes it.

namespace cdcr {

/// The radius of the motors' cable spools, m: cable length = rest length - spool radius * shaft angle;
/// tension = torque * efficiency / spool radius. The model, the plant, the estimator and the bridge
/// all use this one value.
inline constexpr double kSpoolRadius_m = 0.015;

/// The cables' tension floor, N: the controllers' allocation never goes below it and the motor
/// bridge's failsafe holds it. A file declares it once, as controllers.allocation.pretension_N, and
/// the bridge takes it from there (motor_bridge/bridge_config.cpp).
inline constexpr double kPretension_N = 2.0;

}  // namespace cdcr
