#include "model/nominal_model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

namespace cdcr::model {
namespace {

// Below this bending angle the closed forms lose digits; their Taylor series are exact to 1e-16 there.
constexpr double kSmallAngle = 1e-3;

// c1 = (1 - cos t)/t^2, c0 = sin t / t, and their derivatives divided by t (all smooth in t^2).
struct ArcCoefficients {
  double c0, c1, d0, d1;
};

ArcCoefficients arc_coefficients(double t) noexcept {
  const double t2 = t * t;
  if (t < kSmallAngle) {
    return {1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            -1.0 / 3.0 + t2 / 30.0, -1.0 / 12.0 + t2 / 180.0};
  }
  const double s = std::sin(t), c = std::cos(t);
  return {s / t, (1.0 - c) / t2, (t * c - s) / (t2 * t), (t * s - 2.0 * (1.0 - c)) / (t2 * t2)};
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("model." + what);
}

}  // namespace

void NominalParams::validate() const {
  require(rest_length_m > 0.0, "rest_length_m = " + std::to_string(rest_length_m) + " must be > 0");
  require(cable_radius_m > 0.0, "cable_radius_m = " + std::to_string(cable_radius_m) + " must be > 0");
  require(bending_stiffness_Nm_per_rad > 0.0,
          "bending_stiffness_Nm_per_rad = " + std::to_string(bending_stiffness_Nm_per_rad) + " must be > 0");
  require(axial_stiffness_N_per_m > 0.0,
          "axial_stiffness_N_per_m = " + std::to_string(axial_stiffness_N_per_m) + " must be > 0");
  require(bending_damping_Nms_per_rad >= 0.0,
          "bending_damping_Nms_per_rad = " + std::to_string(bending_damping_Nms_per_rad) + " must be >= 0");
  require(axial_damping_Ns_per_m >= 0.0,
          "axial_damping_Ns_per_m = " + std::to_string(axial_damping_Ns_per_m) + " must be >= 0");
  require(moving_mass_kg > 0.0, "moving_mass_kg = " + std::to_string(moving_mass_kg) + " must be > 0");
  require(mass_points >= 1 && mass_points <= 64,
          "mass_points = " + std::to_string(mass_points) + " must be in [1, 64]");
  require(std::isfinite(net_weight_N), "net_weight_N must be finite");
  require(motor_inertia_kg_m2 >= 0.0, "motor_inertia_kg_m2 = " + std::to_string(motor_inertia_kg_m2) + " must be >= 0");
  require(motor_viscous_friction_Nms_per_rad >= 0.0,
          "motor_viscous_friction_Nms_per_rad = " + std::to_string(motor_viscous_friction_Nms_per_rad) + " must be >= 0");
  require(spool_radius_m > 0.0, "spool_radius_m = " + std::to_string(spool_radius_m) + " must be > 0");
  // Upper bounds: a CDCR of this class, not any number (rest_length_m: 1e6 was accepted, issue 14).
  require(rest_length_m <= 2.0, "rest_length_m = " + std::to_string(rest_length_m) + " is above the maximum 2 m");
  require(cable_radius_m <= 0.5 * rest_length_m, "cable_radius_m = " + std::to_string(cable_radius_m) +
                                                     " is above the maximum rest_length_m / 2");
  require(spool_radius_m <= 0.1, "spool_radius_m = " + std::to_string(spool_radius_m) + " is above the maximum 0.1 m");
  require(moving_mass_kg <= 10.0, "moving_mass_kg = " + std::to_string(moving_mass_kg) + " is above the maximum 10 kg");
  require(std::abs(net_weight_N) <= 100.0,
          "net_weight_N = " + std::to_string(net_weight_N) + " is beyond the maximum magnitude 100 N");
  // The allocation needs the cables to span both bending axes: (sum cos^2)(sum sin^2) - (sum cos sin)^2 > 0.
  double cc = 0, ss = 0, cs = 0;
  for (double a : cable_angle_rad) {
    cc += std::cos(a) * std::cos(a);
    ss += std::sin(a) * std::sin(a);
    cs += std::cos(a) * std::sin(a);
  }
  require(cc * ss - cs * cs > 1e-6, "cable_angle_rad: the cables do not span both bending axes");
}

NominalModel::NominalModel(const NominalParams& params) : params_(params) {
  params_.validate();
  for (int i = 0; i < kNumCables; ++i) {
    const double a = params_.cable_angle_rad[static_cast<std::size_t>(i)];
    cable_jacobian_.row(i) << -params_.cable_radius_m * std::cos(a), -params_.cable_radius_m * std::sin(a), 1.0;
  }
}

Vec3 NominalModel::point_position(const Vec3& q, double fraction) const noexcept {
  const double ux = fraction * q.x(), uy = fraction * q.y(), len = fraction * q.z();
  const ArcCoefficients k = arc_coefficients(std::hypot(ux, uy));
  return {len * ux * k.c1, len * uy * k.c1, len * k.c0};
}

Mat3 NominalModel::point_jacobian(const Vec3& q, double fraction) const noexcept {
  const double f = fraction;
  const double ux = f * q.x(), uy = f * q.y(), len = f * q.z();
  const ArcCoefficients k = arc_coefficients(std::hypot(ux, uy));
  Mat3 jac;
  // Columns: d/dtheta_x, d/dtheta_y (chain rule through u = f theta), d/dL.
  jac.col(0) << len * f * (k.c1 + ux * ux * k.d1), len * f * ux * uy * k.d1, len * f * ux * k.d0;
  jac.col(1) << len * f * ux * uy * k.d1, len * f * (k.c1 + uy * uy * k.d1), len * f * uy * k.d0;
  jac.col(2) << f * ux * k.c1, f * uy * k.c1, f * k.c0;
  return jac;
}

bool NominalModel::configuration_from_tip(const Vec3& p, Vec3& q) const noexcept {
  if (!p.allFinite()) return false;
  const double r = std::hypot(p.x(), p.y());
  const double chord = p.norm();
  if (chord < 1e-9) return false;
  const double theta = 2.0 * std::atan2(r, p.z());  // tan(theta/2) = r / z for a circular arc
  if (theta >= std::numbers::pi - 1e-6) return false;
  const double half = 0.5 * theta;
  // chord = L sin(theta/2) / (theta/2)
  const double sinc_half = half < kSmallAngle ? 1.0 - half * half / 6.0 : std::sin(half) / half;
  const double length = chord / sinc_half;
  if (r < 1e-12) {
    q << 0.0, 0.0, length;
  } else {
    q << theta * p.x() / r, theta * p.y() / r, length;
  }
  return true;
}

Vec4 NominalModel::cable_lengths(const Vec3& q) const noexcept { return cable_jacobian_ * q; }

Vec3 NominalModel::coriolis_by_differences(const Vec3& q, const Vec3& q_dot) const noexcept {
  // M is smooth and O(1) in q: a 1e-6 central difference leaves ~1e-12 truncation and ~1e-10 relative
  // round-off.
  constexpr double kStep = 1e-6;
  const Vec3 m_dot_q_dot = (mass_matrix(q + kStep * q_dot) - mass_matrix(q - kStep * q_dot)) / (2.0 * kStep) * q_dot;
  Vec3 grad;
  for (int k = 0; k < 3; ++k) {
    Vec3 dq = Vec3::Zero();
    dq(k) = kStep;
    grad(k) = q_dot.dot((mass_matrix(q + dq) - mass_matrix(q - dq)) / (2.0 * kStep) * q_dot);
  }
  return m_dot_q_dot - 0.5 * grad;
}

Vec3 NominalModel::configuration_from_cable_lengths(const Vec4& lengths_m) const noexcept {
  // cable_lengths is linear in q: least squares through the normal equations (3x3, fixed size).
  const Eigen::Matrix3d normal = cable_jacobian_.transpose() * cable_jacobian_;
  return normal.inverse() * (cable_jacobian_.transpose() * lengths_m);
}

Mat3 NominalModel::mass_matrix(const Vec3& q) const noexcept {
  const int n = params_.mass_points;
  const double m = params_.moving_mass_kg / n;
  Mat3 mass = Mat3::Zero();
  for (int k = 1; k <= n; ++k) {
    const Mat3 jac = point_jacobian(q, static_cast<double>(k) / n);
    mass.noalias() += m * jac.transpose() * jac;
  }
  // Motor angle rate = -(dl/dq q_dot) / r_spool for every cable.
  const double r2 = params_.spool_radius_m * params_.spool_radius_m;
  mass.noalias() += (params_.motor_inertia_kg_m2 / r2) * cable_jacobian_.transpose() * cable_jacobian_;
  return mass;
}

Vec3 NominalModel::potential_force(const Vec3& q) const noexcept {
  const NominalParams& p = params_;
  Vec3 force(p.bending_stiffness_Nm_per_rad * q.x(), p.bending_stiffness_Nm_per_rad * q.y(),
             -p.axial_stiffness_N_per_m * (p.rest_length_m - q.z()));
  // Gravity: d/dq of sum_k w_k z_k(q).
  const int n = p.mass_points;
  const double w = p.net_weight_N / n;
  for (int k = 1; k <= n; ++k) force += w * point_jacobian(q, static_cast<double>(k) / n).row(2).transpose();
  return force;
}

TaskDynamics NominalModel::task_dynamics(const Vec3& q, const Vec3& q_dot) const noexcept {
  const Mat3 jac = tip_jacobian(q);
  const Eigen::PartialPivLU<Mat3> lu(jac);
  const Mat3 jac_inv = lu.inverse();
  const Mat3 mass = mass_matrix(q);

  // Coriolis and centrifugal generalized force from the Christoffel symbols of M(q), with central
  // differences of M along each coordinate (fixed size, no allocation).
  constexpr double kStep = 1e-6;
  Mat3 dmass[3];
  for (int k = 0; k < 3; ++k) {
    Vec3 dq = Vec3::Zero();
    dq(k) = kStep;
    dmass[k] = (mass_matrix(q + dq) - mass_matrix(q - dq)) / (2.0 * kStep);
  }
  Vec3 coriolis = Vec3::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        coriolis(i) += (dmass[k](i, j) - 0.5 * dmass[i](j, k)) * q_dot(j) * q_dot(k);
  const double r2 = params_.spool_radius_m * params_.spool_radius_m;
  const Vec3 damping =
      Vec3(params_.bending_damping_Nms_per_rad * q_dot.x(), params_.bending_damping_Nms_per_rad * q_dot.y(),
           params_.axial_damping_Ns_per_m * q_dot.z()) +
      (params_.motor_viscous_friction_Nms_per_rad / r2) * (cable_jacobian_.transpose() * (cable_jacobian_ * q_dot));
  // J_dot q_dot as a directional derivative of J along q_dot.
  const double h = kStep;
  const Vec3 jac_dot_q_dot = (tip_jacobian(q + h * q_dot) - tip_jacobian(q - h * q_dot)) / (2.0 * h) * q_dot;

  // M q_ddot + C q_dot + D q_dot + G = J^T T0 with q_ddot = J^-1 (a_ddot - J_dot q_dot).
  TaskDynamics dyn;
  const Mat3 jac_inv_t = jac_inv.transpose();
  dyn.I_hat = jac_inv_t * mass * jac_inv;
  dyn.K_hat_a_dot_N = jac_inv_t * (coriolis + damping - mass * jac_inv * jac_dot_q_dot);
  dyn.G_hat_N = jac_inv_t * potential_force(q);
  return dyn;
}

}  // namespace cdcr::model
