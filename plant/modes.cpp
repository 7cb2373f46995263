#include "plant/modes.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace cdcr::plant {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

/// Kinetic energy of the generalised velocity v at the plant's (static) configuration: the energy
/// with v minus the energy at rest; the potential part is the same in both.
double kinetic_energy(const Plant& at_rest, double e_rest, const VectorXd& v) {
  Plant p = at_rest;
  p.set_generalized_velocities(v);
  return p.mechanical_energy_J() - e_rest;
}

/// The energy split of one mode by the velocity part of its eigenvector (real and imaginary parts:
/// the cycle average of the kinetic energy is their sum).
ModeShares shares_of(const Plant& at_rest, double e_rest, const Eigen::VectorXcd& v_mode) {
  const int n = static_cast<int>(at_rest.disk_positions_W_m().size());
  const std::vector<Quat> q = at_rest.disk_orientations_WB();
  double sums[5] = {0, 0, 0, 0, 0};
  for (const VectorXd& u : {VectorXd(v_mode.real()), VectorXd(v_mode.imag())}) {
    VectorXd g[5];
    for (auto& x : g) x = VectorXd::Zero(u.size());
    for (int k = 0; k < n; ++k) {
      const Mat3 R = q[k].toRotationMatrix();
      const Vec3 t = u.segment<3>(6 * k), w = u.segment<3>(6 * k + 3);
      g[0].segment<3>(6 * k) = R.col(0) * R.col(0).dot(t);
      g[0][6 * k + 4] = w.y();
      g[1].segment<3>(6 * k) = R.col(1) * R.col(1).dot(t);
      g[1][6 * k + 3] = w.x();
      g[2][6 * k + 5] = w.z();
      g[3].segment<3>(6 * k) = R.col(2) * R.col(2).dot(t);
    }
    g[4].tail<kNumCables>() = u.tail<kNumCables>();
    for (int i = 0; i < 5; ++i) sums[i] += kinetic_energy(at_rest, e_rest, g[i]);
  }
  double total = 0.0;
  for (double s : sums) total += s;
  if (!(total > 0.0)) return {};
  return {sums[0] / total, sums[1] / total, sums[2] / total, sums[3] / total, sums[4] / total};
}

/// The largest share; bending counts both planes together (at a straight pose the two planes'
/// modes have one frequency and their eigenvectors mix them arbitrarily) and is named after a plane
/// only when that plane holds 80 % of it.
std::string dominant(const ModeShares& s) {
  const double bend = s.bend_x + s.bend_y;
  const double v[4] = {bend, s.twist, s.axial, s.motor};
  const int i = static_cast<int>(std::max_element(v, v + 4) - v);
  if (i == 0) return s.bend_x >= 0.8 * bend ? "bend-x" : s.bend_y >= 0.8 * bend ? "bend-y" : "bend";
  const char* names[4] = {"bend", "twist", "axial", "motor"};
  return names[i];
}

VectorXd accelerations_at(const Plant& base, const VectorXd& dq) {
  Plant p = base;
  p.displace(dq);
  return p.generalized_accelerations();
}

/// d accelerations / d coordinates at zero velocity, central differences.
MatrixXd stiffness_jacobian(const Plant& base, double h) {
  const int N = base.generalized_dof();
  MatrixXd J(N, N);
  for (int j = 0; j < N; ++j) {
    VectorXd dq = VectorXd::Zero(N);
    dq[j] = h;
    J.col(j) = (accelerations_at(base, dq) - accelerations_at(base, -dq)) / (2.0 * h);
  }
  return J;
}

}  // namespace

ModesResult modes_about(const Plant& plant, double max_frequency_radps, double step_q, double step_v) {
  const int N = plant.generalized_dof();
  MatrixXd A = MatrixXd::Zero(2 * N, 2 * N);
  A.block(0, N, N, N).setIdentity();  // d(coordinates)/dt = velocities (exactly, at zero velocity)
  A.block(N, 0, N, N) = stiffness_jacobian(plant, step_q);
  for (int j = 0; j < N; ++j) {
    Plant up = plant, down = plant;
    VectorXd v = VectorXd::Zero(N);
    v[j] = step_v;
    up.set_generalized_velocities(v);
    down.set_generalized_velocities(-v);
    A.block(N, N + j, N, 1) = (up.generalized_accelerations() - down.generalized_accelerations()) / (2.0 * step_v);
  }
  Eigen::EigenSolver<MatrixXd> solver(A);
  if (solver.info() != Eigen::Success) throw std::runtime_error("modes: the eigen-decomposition failed");
  ModesResult r;
  const double e_rest = plant.mechanical_energy_J();
  for (int i = 0; i < 2 * N; ++i) {
    const std::complex<double> lambda = solver.eigenvalues()[i];
    const double mag = std::abs(lambda);
    // A real eigenvalue is an overdamped or static motion; of a complex pair keep the one with Im > 0.
    if (std::abs(lambda.imag()) <= 1.0e-9 * std::max(1.0, mag)) {
      ++r.overdamped_count;
      continue;
    }
    if (lambda.imag() < 0.0 || mag > max_frequency_radps) continue;
    Mode m;
    m.eigenvalue = lambda;
    m.natural_frequency_radps = mag;
    m.frequency_Hz = mag / (2.0 * std::numbers::pi);
    m.damping_ratio = -lambda.real() / mag;
    m.shares = shares_of(plant, e_rest, solver.eigenvectors().col(i).tail(N));
    m.shape = dominant(m.shares);
    r.modes.push_back(m);
  }
  std::sort(r.modes.begin(), r.modes.end(),
            [](const Mode& a, const Mode& b) { return a.natural_frequency_radps < b.natural_frequency_radps; });
  r.tip_W_m = plant.tip_truth().p_WT_m;
  r.tension_N = plant.cable_tension_N();
  r.residual = plant.generalized_accelerations().cwiseAbs().maxCoeff();
  return r;
}

ModesResult linear_modes(const PlantParams& params_in, const ModesOptions& options) {
  const double limit = params_in.motors.torque_limit_Nm;
  for (int i = 0; i < kNumCables; ++i) {
    const double t = options.torque_Nm[i];
    if (!std::isfinite(t) || std::abs(t) > limit)
      throw std::invalid_argument("torque[" + std::to_string(i) + "] = " + fmt(t) +
                                  " N m is beyond the motors' torque limit " + fmt(limit) + " N m");
  }
  if (!(options.relaxation_time_s > 0.0) || !(options.max_frequency_radps > 0.0))
    throw std::invalid_argument("modes: relaxation_time_s and max_frequency_radps must be > 0");
  PlantParams params = params_in;
  params.water.current.mean_mps.setZero();
  params.water.current.amplitude_mps.setZero();
  params.water.current.noise_sigma_mps = 0.0;
  // The static pose is found on a copy without the motors' and cables' friction: it vanishes at rest,
  // so the equilibrium is the same, but its linearised slope (coulomb / smoothing speed = 1 N m s/rad)
  // lets the pose creep for tens of seconds towards it.
  PlantParams relax_params = params;
  relax_params.motors.coulomb_friction_Nm = 0.0;
  relax_params.motors.viscous_friction_Nms_per_rad = 0.0;
  relax_params.cables.friction_enabled = false;
  Plant relax(relax_params, 1);
  relax.set_torque_command(options.torque_Nm);
  const int N = relax.generalized_dof();

  // Dynamic relaxation (kinetic damping): whenever the kinetic energy has passed a maximum, stop
  // every velocity. It converges on the static pose whatever the plant's own damping.
  double ke_prev = 0.0;
  const int steps = static_cast<int>(std::ceil(options.relaxation_time_s / 1.0e-3));
  for (int s = 0; s < steps; ++s) {
    relax.step(1.0e-3);
    if (relax.diverged()) throw std::runtime_error("modes: the plant diverged while relaxing to the equilibrium");
    const double e = relax.mechanical_energy_J();
    Plant still = relax;
    still.set_generalized_velocities(VectorXd::Zero(N));
    const double ke = e - still.mechanical_energy_J();
    if (ke < ke_prev) {
      relax = still;
      ke_prev = 0.0;
    } else {
      ke_prev = ke;
    }
    if (s % 100 == 99 && relax.generalized_velocities().cwiseAbs().maxCoeff() < 1.0e-7 &&
        relax.generalized_accelerations().cwiseAbs().maxCoeff() < 1.0e-4)
      break;
  }

  // The plant with its own parameters, moved to the relaxed pose (from its reset pose).
  Plant plant(params, 1);
  plant.set_torque_command(options.torque_Nm);
  {
    VectorXd dq(N);
    const std::vector<Vec3> p_to = relax.disk_positions_W_m(), p_from = plant.disk_positions_W_m();
    const std::vector<Quat> q_to = relax.disk_orientations_WB(), q_from = plant.disk_orientations_WB();
    for (std::size_t k = 0; k < p_to.size(); ++k) {
      dq.segment<3>(6 * k) = p_to[k] - p_from[k];
      const Eigen::AngleAxisd aa(q_from[k].conjugate() * q_to[k]);
      dq.segment<3>(6 * k + 3) = aa.angle() * aa.axis();
    }
    dq.tail<kNumCables>() = relax.motor_angles_rad() - plant.motor_angles_rad();
    plant.displace(dq);
    plant.set_generalized_velocities(VectorXd::Zero(N));
  }

  // Newton on the static equations a(q) = 0 (the stiff cables' geometric nonlinearity makes a full
  // step overshoot far from the pose: backtrack on |a|^2).
  int it = 0;
  double residual = plant.generalized_accelerations().cwiseAbs().maxCoeff();
  double merit = plant.generalized_accelerations().squaredNorm();
  for (; it < 20 && residual > 1.0e-9; ++it) {
    const MatrixXd J = stiffness_jacobian(plant, 1.0e-6);
    const VectorXd dq = J.fullPivLu().solve(-plant.generalized_accelerations());
    bool improved = false;
    for (double scale = 1.0; scale > 1.0e-4 && !improved; scale *= 0.5) {
      Plant trial = plant;
      trial.displace(scale * dq);
      const VectorXd a = trial.generalized_accelerations();
      if (a.squaredNorm() < merit) {
        plant = trial;
        merit = a.squaredNorm();
        residual = a.cwiseAbs().maxCoeff();
        improved = true;
      }
    }
    if (!improved) break;
  }
  if (!(residual <= 1.0e-6))
    throw std::runtime_error("modes: no static equilibrium found (residual acceleration " + fmt(residual) + ")");
  ModesResult r = modes_about(plant, options.max_frequency_radps);
  r.newton_iterations = it;
  return r;
}

}  // namespace cdcr::plant
