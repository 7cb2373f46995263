#include "tools/sim/nominal_plant.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <fmt/format.h>

namespace cdcr::study {
namespace {

void require_finite(const Vec3& v, const char* key) {
  if (!v.allFinite()) throw std::invalid_argument(fmt::format("nominal_plant.{} must be finite", key));
}

}  // namespace

void NominalPlantParams::validate() const {
  require_finite(disturbance_mean_mps2, "disturbance_mean_mps2");
  require_finite(disturbance_amplitude_mps2, "disturbance_amplitude_mps2");
  require_finite(disturbance_frequency_radps, "disturbance_frequency_radps");
  require_finite(disturbance_phase_rad, "disturbance_phase_rad");
  require_finite(start_offset_m, "start_offset_m");
  if ((disturbance_amplitude_mps2.array() < 0.0).any())
    throw std::invalid_argument(fmt::format("nominal_plant.disturbance_amplitude_mps2 = [{}, {}, {}] must be >= 0",
                                            disturbance_amplitude_mps2.x(), disturbance_amplitude_mps2.y(),
                                            disturbance_amplitude_mps2.z()));
  // Above 1 ms a substep no longer resolves the 1 kHz sensor period it is called at; below 1 us the
  // runs take hours.
  if (!(max_substep_s >= 1e-6 && max_substep_s <= 1e-3))
    throw std::invalid_argument(
        fmt::format("nominal_plant.max_substep_s = {} must be in [1e-6, 1e-3] s", max_substep_s));
}

NominalPlant::NominalPlant(const model::NominalModel& model, const NominalPlantParams& params,
                           const plant::MotorParams& motors, double efficiency, std::uint64_t seed)
    : model_(model), params_(params), motors_(motors), efficiency_(efficiency), rng_(seed) {
  params_.validate();
  if (!(efficiency > 0.0 && efficiency <= 1.0))
    throw std::invalid_argument(fmt::format("nominal plant: motor efficiency = {} must be in (0, 1]", efficiency));
  if (!(motors.torque_limit_Nm > 0.0))
    throw std::invalid_argument(
        fmt::format("nominal plant: plant.motors.torque_limit_Nm = {} must be > 0", motors.torque_limit_Nm));
  if (motors.encoder_bits < 1 || motors.encoder_bits > 30)
    throw std::invalid_argument(
        fmt::format("nominal plant: plant.motors.encoder_bits = {} must be in [1, 30]", motors.encoder_bits));
  const model::NominalParams& p = model_.params();
  const Mat43& cable = model_.cable_jacobian();
  damping_ = Vec3(p.bending_damping_Nms_per_rad, p.bending_damping_Nms_per_rad, p.axial_damping_Ns_per_m).asDiagonal();
  damping_ += (p.motor_viscous_friction_Nms_per_rad / (p.spool_radius_m * p.spool_radius_m)) * cable.transpose() * cable;
  // The encoder counts output revolutions (the physical plant's default, EncoderLocation::kOutput).
  encoder_step_rad_ = 2.0 * std::numbers::pi / std::ldexp(1.0, motors.encoder_bits);
  reset();
}

void NominalPlant::reset() {
  const model::NominalParams& p = model_.params();
  // Straight: the mass points at arc fractions k/n have z = (k/n) L, so gravity's generalized axial force
  // is W (n + 1) / (2n), held by the axial spring alone.
  const int n = p.mass_points;
  const double compression_m = p.net_weight_N * (n + 1) / (2.0 * n) / p.axial_stiffness_N_per_m;
  q_ << 0.0, 0.0, p.rest_length_m - compression_m;
  q_dot_.setZero();
  t_s_ = 0.0;
  torque_Nm_.setZero();
  torque_clamps_ = 0;
  negative_tension_steps_ = 0;
}

void NominalPlant::set_state(const Vec3& q, const Vec3& q_dot, double t_s) noexcept {
  q_ = q;
  q_dot_ = q_dot;
  t_s_ = t_s;
}

void NominalPlant::set_torque_command(const Vec4& torque_Nm) noexcept {
  for (int i = 0; i < kNumCables; ++i) {
    double tau = std::isfinite(torque_Nm(i)) ? torque_Nm(i) : 0.0;
    if (tau < 0.0 || tau > motors_.torque_limit_Nm || !std::isfinite(torque_Nm(i))) {
      tau = std::clamp(tau, 0.0, motors_.torque_limit_Nm);
      ++torque_clamps_;
    }
    torque_Nm_(i) = tau;
  }
}

Vec3 NominalPlant::disturbance_mps2(double t_s) const noexcept {
  const NominalPlantParams& p = params_;
  return p.disturbance_mean_mps2 +
         p.disturbance_amplitude_mps2
             .cwiseProduct((p.disturbance_frequency_radps * t_s + p.disturbance_phase_rad).array().sin().matrix());
}

Vec3 NominalPlant::acceleration(const Vec3& q, const Vec3& q_dot, double t_s) const noexcept {
  const Mat3 mass = model_.mass_matrix(q);
  const Vec4 drive_N = (efficiency_ / model_.params().spool_radius_m) * torque_Nm_;
  Vec3 rhs = model_.generalized_force(drive_N) - damping_ * q_dot - model_.coriolis_by_differences(q, q_dot) - model_.potential_force(q);
  if (disturbance_on_) {
    // F = I_hat d in task space is J^T F = M J^-1 d in configuration space.
    rhs += mass * model_.tip_jacobian(q).partialPivLu().solve(disturbance_mps2(t_s));
  }
  return mass.llt().solve(rhs);
}

Vec4 NominalPlant::tension_N(const Vec3& q_dot, const Vec3& q_ddot) const noexcept {
  const model::NominalParams& p = model_.params();
  const Mat43& cable = model_.cable_jacobian();
  // theta = (L0 - l) / r: theta_dot = -C q_dot / r, theta_ddot = -C q_ddot / r.
  const Vec4 motor_side_Nm = efficiency_ * torque_Nm_ + (p.motor_viscous_friction_Nms_per_rad * (cable * q_dot) +
                                                         p.motor_inertia_kg_m2 * (cable * q_ddot)) /
                                                            p.spool_radius_m;
  return motor_side_Nm / p.spool_radius_m;
}

Vec4 NominalPlant::cable_tension_N() const noexcept { return tension_N(q_dot_, acceleration(q_, q_dot_, t_s_)); }

void NominalPlant::rk4(double h) noexcept {
  const Vec3 a1 = acceleration(q_, q_dot_, t_s_);
  if ((tension_N(q_dot_, a1).array() < 0.0).any()) ++negative_tension_steps_;
  const Vec3 v2 = q_dot_ + 0.5 * h * a1;
  const Vec3 a2 = acceleration(q_ + 0.5 * h * q_dot_, v2, t_s_ + 0.5 * h);
  const Vec3 v3 = q_dot_ + 0.5 * h * a2;
  const Vec3 a3 = acceleration(q_ + 0.5 * h * v2, v3, t_s_ + 0.5 * h);
  const Vec3 v4 = q_dot_ + h * a3;
  const Vec3 a4 = acceleration(q_ + h * v3, v4, t_s_ + h);
  q_ += h / 6.0 * (q_dot_ + 2.0 * v2 + 2.0 * v3 + v4);
  q_dot_ += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
  t_s_ += h;
}

void NominalPlant::step(double dt_s) noexcept {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return;
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / params_.max_substep_s - 1e-9)));
  const double h = dt_s / n;
  for (int k = 0; k < n; ++k) rk4(h);
}

TipState NominalPlant::tip_truth() const noexcept {
  TipState s;
  s.t_s = t_s_;
  s.p_WT_m = model_.tip_position(q_);
  const Mat3 jac = model_.tip_jacobian(q_);
  s.v_WT_mps = jac * q_dot_;
  // a = J q_ddot + J_dot q_dot, J_dot q_dot as the directional derivative of J along q_dot.
  constexpr double kStep = 1e-6;
  const Vec3 jac_dot_q_dot =
      (model_.tip_jacobian(q_ + kStep * q_dot_) - model_.tip_jacobian(q_ - kStep * q_dot_)) / (2.0 * kStep) * q_dot_;
  s.a_WT_mps2 = jac * acceleration(q_, q_dot_, t_s_) + jac_dot_q_dot;
  // A constant-curvature arc's tip frame: the base frame turned by theta about the axis normal to the
  // bending plane, (-theta_y, theta_x, 0) / theta (no torsion in this model).
  const double theta = std::hypot(q_.x(), q_.y());
  s.q_WT = theta > 0.0 ? Quat(Eigen::AngleAxisd(theta, Vec3(-q_.y(), q_.x(), 0.0) / theta)) : Quat::Identity();
  return s;
}

MotorReading NominalPlant::read_motors() noexcept {
  const model::NominalParams& p = model_.params();
  MotorReading r;
  r.t_s = t_s_;
  const Vec4 lengths_m = model_.cable_lengths(q_);
  const Vec4 speed_radps = -(model_.cable_jacobian() * q_dot_) / p.spool_radius_m;
  for (int i = 0; i < kNumCables; ++i) {
    const double angle_rad = (p.rest_length_m - lengths_m(i)) / p.spool_radius_m;
    r.angle_rad(i) = std::round(angle_rad / encoder_step_rad_) * encoder_step_rad_;
    r.speed_radps(i) = speed_radps(i) + motors_.speed_noise_radps * unit_(rng_);
  }
  r.torque_Nm = torque_Nm_;
  return r;
}

bool NominalPlant::diverged() const noexcept {
  // Not a robot any more: non-finite, the backbone of no length, or the tip beyond twice its rest length.
  if (!q_.allFinite() || !q_dot_.allFinite() || !(q_.z() > 0.0)) return true;
  return model_.tip_position(q_).norm() > 2.0 * model_.params().rest_length_m;
}

double NominalPlant::mechanical_energy_J() const noexcept {
  const model::NominalParams& p = model_.params();
  const double kinetic = 0.5 * q_dot_.dot(model_.mass_matrix(q_) * q_dot_);
  const double compression_m = p.rest_length_m - q_.z();
  const double elastic = 0.5 * p.bending_stiffness_Nm_per_rad * (q_.x() * q_.x() + q_.y() * q_.y()) +
                         0.5 * p.axial_stiffness_N_per_m * compression_m * compression_m;
  double gravity = 0.0;
  for (int k = 1; k <= p.mass_points; ++k)
    gravity += p.net_weight_N / p.mass_points * model_.point_position(q_, static_cast<double>(k) / p.mass_points).z();
  return kinetic + elastic + gravity;
}

}  // namespace cdcr::study
