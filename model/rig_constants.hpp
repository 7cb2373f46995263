#pragma once
/// @file
/// The rig's physical constants that several components use: declared once here (the defaults) and,
/// in a configuration file, once in its `rig:` section (config::apply_rig_constants). No Eigen, no
/// YAML: the motor bridge's logic includes it too.

namespace cdcr {

/// The radius of the motors' cable spools, m: cable length = rest length - spool radius * shaft angle;
/// tension = torque * efficiency / spool radius. The model, the plant, the estimator and the bridge
/// all use this one value.
inline constexpr double kSpoolRadius_m = 0.015;

}  // namespace cdcr
