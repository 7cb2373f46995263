#pragma once
/// @file
/// Linearised modes of the simulated rig about a static equilibrium: the pose that a constant torque
/// command holds (straight for four equal torques), found by dynamic relaxation and polished by
/// Newton's method; the state matrix by central finite differences of the plant's generalised
/// accelerations (Plant::generalized_accelerations); its eigenvalues by Eigen::EigenSolver. The water
/// current is a disturbance input and is set to zero: the modes are those in still water.

#include <complex>
#include <string>
#include <vector>

#include "model/types.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::plant {

/// Where a mode's kinetic energy is (fractions summing to 1), split in each disk's body frame.
struct ModeShares {
  double bend_x = 0.0;  ///< translation along the disk's x and rotation about its y
  double bend_y = 0.0;  ///< translation along the disk's y and rotation about its x
  double twist = 0.0;   ///< rotation about the disk's axis
  double axial = 0.0;   ///< translation along the disk's axis
  double motor = 0.0;   ///< the motors' rotors and spools
};

struct Mode {
  std::complex<double> eigenvalue;       ///< of the state matrix, 1/s (the one with Im > 0)
  double natural_frequency_radps = 0.0;  ///< |eigenvalue|
  double frequency_Hz = 0.0;             ///< natural frequency / (2 pi)
  double damping_ratio = 0.0;            ///< -Re / |eigenvalue|
  ModeShares shares;
  std::string shape;                     ///< the largest share: "bend-x", "bend-y", "twist", "axial", "motor"
};

struct ModesOptions {
  Vec4 torque_Nm = Vec4::Constant(0.03);  ///< default: 2 N per cable, straight and every cable taut
  double relaxation_time_s = 30.0;        ///< simulated time of the dynamic relaxation, at most
  double max_frequency_radps = 200.0;     ///< modes above it are left out of the result
};

struct ModesResult {
  std::vector<Mode> modes;                ///< oscillatory modes up to max_frequency_radps, by frequency
  int overdamped_count = 0;               ///< real eigenvalues (of all, any frequency)
  Vec3 tip_W_m = Vec3::Zero();            ///< the equilibrium's tip position
  Vec4 tension_N = Vec4::Zero();          ///< and cable tensions
  double residual = 0.0;                  ///< max |generalised acceleration| left at the equilibrium (SI)
  int newton_iterations = 0;
};

/// Throws std::invalid_argument for a non-finite torque or one beyond the motors' limit (naming value
/// and limit), and std::runtime_error when no equilibrium is found (residual above 1e-6 after Newton).
ModesResult linear_modes(const PlantParams& params, const ModesOptions& options);

/// The modes of `plant` about its present state, which must be static (velocities zero, accelerations
/// zero: the caller's responsibility). step_q and step_v: finite-difference steps of the coordinates
/// (m, rad) and velocities.
ModesResult modes_about(const Plant& plant, double max_frequency_radps, double step_q = 1.0e-6,
                        double step_v = 1.0e-6);

}  // namespace cdcr::plant
