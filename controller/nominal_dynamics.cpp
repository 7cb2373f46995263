#include "controller/nominal_dynamics.hpp"

#include <array>
#include <cmath>

#include <Eigen/LU>

namespace cdcr::control {
namespace {

// Below this bending angle the closed forms of the second derivatives lose too many digits (their
// numerators cancel like t^6 against terms of order t^2: relative error ~ 400 eps / t^4, 2e-12 at
// 0.5); the Taylor series in tau = t^2 up to tau^kSeriesTerms is exact to round-off there (the first
// neglected term of C1'' is below 1e-25 relative).
constexpr double kSeriesAngle = 0.5;
constexpr int kSeriesTerms = 10;

/// Taylor coefficients in tau of C0 = sum (-1)^n tau^n / (2n+1)! and C1 = sum (-1)^n tau^n / (2n+2)!.
struct SeriesCoefficients {
  std::array<double, kSeriesTerms + 1> c0{}, c1{};
};
constexpr SeriesCoefficients series_coefficients() {
  SeriesCoefficients k;
  double factorial = 1.0;  // (2n)!
  for (int n = 0; n <= kSeriesTerms; ++n) {
    if (n > 0) factorial *= (2.0 * n - 1.0) * (2.0 * n);
    const double sign = n % 2 == 0 ? 1.0 : -1.0;
    k.c0[static_cast<std::size_t>(n)] = sign / (factorial * (2.0 * n + 1.0));
    k.c1[static_cast<std::size_t>(n)] = sign / (factorial * (2.0 * n + 1.0) * (2.0 * n + 2.0));
  }
  return k;
}
constexpr SeriesCoefficients kSeries = series_coefficients();

/// P(x), P'(x), P''(x) of the polynomial with coefficients a (Horner, all three at once).
void horner(const std::array<double, kSeriesTerms + 1>& a, double x, double& p, double& d, double& dd) noexcept {
  p = a[kSeriesTerms];
  d = 0.0;
  double half_dd = 0.0;
  for (int i = kSeriesTerms - 1; i >= 0; --i) {
    half_dd = half_dd * x + d;
    d = d * x + p;
    p = p * x + a[static_cast<std::size_t>(i)];
  }
  dd = 2.0 * half_dd;
}

}  // namespace

NominalDynamics::NominalDynamics(const model::NominalModel& model) noexcept {
  const model::NominalParams& p = model.params();
  points_ = p.mass_points < 1 ? 1 : (p.mass_points > kMaxMassPoints ? kMaxMassPoints : p.mass_points);
  point_mass_kg_ = p.moving_mass_kg / points_;
  point_weight_N_ = p.net_weight_N / points_;
  bending_stiffness_ = p.bending_stiffness_Nm_per_rad;
  axial_stiffness_ = p.axial_stiffness_N_per_m;
  rest_length_m_ = p.rest_length_m;
  const Mat43& cable = model.cable_jacobian();
  const double r2 = p.spool_radius_m * p.spool_radius_m;
  motor_mass_ = (p.motor_inertia_kg_m2 / r2) * cable.transpose() * cable;
  damping_ = (p.motor_viscous_friction_Nms_per_rad / r2) * cable.transpose() * cable;
  damping_.diagonal() += Vec3(p.bending_damping_Nms_per_rad, p.bending_damping_Nms_per_rad, p.axial_damping_Ns_per_m);
}

void NominalDynamics::arcs(double theta, Arc* out) const noexcept {
  const double step = theta / points_;
  const double sin_step = std::sin(step), cos_step = std::cos(step);
  double s = 0.0, c = 1.0;  // sin, cos of k * step, by angle addition (error grows like k eps)
  for (int k = 1; k <= points_; ++k) {
    const double s_next = s * cos_step + c * sin_step;
    c = c * cos_step - s * sin_step;
    s = s_next;
    const double t = k * step;
    Arc& a = out[k - 1];
    if (t < kSeriesAngle) {
      const double tau = t * t;
      horner(kSeries.c0, tau, a.c0, a.c0_d, a.c0_dd);
      horner(kSeries.c1, tau, a.c1, a.c1_d, a.c1_dd);
      continue;
    }
    const double inv_t = 1.0 / t, inv_t2 = inv_t * inv_t, one_minus_c = 1.0 - c;
    const double inv_t4 = inv_t2 * inv_t2;
    // d/dtau = (1 / 2t) d/dt applied to sin t / t and (1 - cos t) / t^2.
    a.c0 = s * inv_t;
    a.c1 = one_minus_c * inv_t2;
    a.c0_d = 0.5 * (t * c - s) * inv_t2 * inv_t;
    a.c1_d = 0.5 * (t * s - 2.0 * one_minus_c) * inv_t4;
    a.c0_dd = 0.25 * (3.0 * s - 3.0 * t * c - t * t * s) * inv_t4 * inv_t;
    a.c1_dd = 0.25 * (t * t * c - 5.0 * t * s + 8.0 * one_minus_c) * inv_t4 * inv_t2;
  }
}

namespace {

// A point at arc fraction f sits at p = l g(u) with u = f theta (theta = (theta_x, theta_y)), l = f L,
// g(u) = (u C1, C0) and tau = |u|^2 (C1, C0 of tau). Its Jacobian is J = [f l A | f g] with
// A = dg/du = [C1 I + 2 C1' u u^T; 2 C0' u^T] (3 x 2). Everything below is a scalar multiple of theta,
// theta_dot or a 2x2 identity / theta theta^T, so the sums over the points are scalar sums.

// The tip (f = 1): J = [L A | g].
template <class Arc>
Mat3 tip_jacobian_of(const Vec3& q, const Arc& a) noexcept {
  const double ux = q.x(), uy = q.y(), len = q.z();
  const double c1_d2 = 2.0 * a.c1_d, c0_d2 = 2.0 * a.c0_d;
  Mat3 jac;
  jac.col(0) << len * (a.c1 + ux * ux * c1_d2), len * ux * uy * c1_d2, len * ux * c0_d2;
  jac.col(1) << len * ux * uy * c1_d2, len * (a.c1 + uy * uy * c1_d2), len * uy * c0_d2;
  jac.col(2) << ux * a.c1, uy * a.c1, a.c0;
  return jac;
}

}  // namespace

NominalDynamics::Sums NominalDynamics::sums(const Vec3& q, const Vec3* q_dot, const Arc* arcs) const noexcept {
  const double len = q.z();
  const double tau0 = q.x() * q.x() + q.y() * q.y();
  const double sigma0 = q_dot ? q.x() * q_dot->x() + q.y() * q_dot->y() : 0.0;
  const double omega0 = q_dot ? q_dot->x() * q_dot->x() + q_dot->y() * q_dot->y() : 0.0;
  const double len_dot0 = q_dot ? q_dot->z() : 0.0;
  // M = [L^2 (m_iso I + m_aniso theta theta^T), L m_cross theta; ., m_axial] + motors.
  double m_iso = 0, m_aniso = 0, m_cross = 0, m_axial = 0;
  // C q_dot = (c_rate theta_dot + c_theta theta, c_axial); gravity = (L g_theta theta, g_axial).
  double c_rate = 0, c_theta = 0, c_axial = 0, g_theta = 0, g_axial = 0;
  double tip_p = 0, tip_q = 0, tip_r = 0;  // tip J_dot q_dot = (P theta_dot + Q theta, R)
  for (int k = 1; k <= points_; ++k) {
    const Arc& a = arcs[k - 1];
    const double f = static_cast<double>(k) / points_, f2 = f * f, f4 = f2 * f2;
    const double tau = f2 * tau0;
    // A^T A = alpha I + beta u u^T, A^T g = gamma u, g^T g = delta.
    const double alpha = a.c1 * a.c1;
    const double beta = 4.0 * (a.c1 * a.c1_d + a.c1_d * a.c1_d * tau + a.c0_d * a.c0_d);
    const double gamma = alpha + 2.0 * (a.c1 * a.c1_d * tau + a.c0 * a.c0_d);
    const double delta = alpha * tau + a.c0 * a.c0;
    m_iso += f4 * alpha;
    m_aniso += f4 * f2 * beta;
    m_cross += f4 * gamma;
    m_axial += f2 * delta;
    g_theta += 2.0 * f2 * f * a.c0_d;
    g_axial += f * a.c0;
    if (!q_dot) continue;
    // p_ddot = J_dot q_dot = d^2/ds^2 p(q + s q_dot) = 2 l_dot Dg[u_dot] + l D^2g[u_dot, u_dot] (l is linear
    // in s) = (P u_dot + Q u, R), with sigma = u . u_dot, omega = |u_dot|^2 (tau_dot = 2 sigma, tau_ddot = 2 omega).
    const double l = f * len, l_dot = f * len_dot0, sigma = f2 * sigma0, omega = f2 * omega0;
    const double p = 2.0 * l_dot * a.c1 + 4.0 * l * sigma * a.c1_d;
    const double qq = 4.0 * l_dot * sigma * a.c1_d + l * (4.0 * sigma * sigma * a.c1_dd + 2.0 * omega * a.c1_d);
    const double r = 4.0 * l_dot * sigma * a.c0_d + l * (4.0 * sigma * sigma * a.c0_dd + 2.0 * omega * a.c0_d);
    // J^T p_ddot = (f l (C1 P u_dot + x u), f (C1 (P sigma + Q tau) + C0 R)), x = C1 Q + 2 C1' (P sigma + Q tau) + 2 C0' R.
    const double along_u = p * sigma + qq * tau;
    const double x = a.c1 * qq + 2.0 * a.c1_d * along_u + 2.0 * a.c0_d * r;
    c_rate += f2 * l * a.c1 * p;  // u = f theta, u_dot = f theta_dot
    c_theta += f2 * l * x;
    c_axial += f * (a.c1 * along_u + a.c0 * r);
    if (k == points_) {
      tip_p = p;
      tip_q = qq;
      tip_r = r;
    }
  }
  Sums out;
  const Eigen::Vector2d theta(q.x(), q.y());
  out.mass.topLeftCorner<2, 2>() =
      (point_mass_kg_ * len * len) * (m_iso * Eigen::Matrix2d::Identity() + m_aniso * theta * theta.transpose());
  out.mass.topRightCorner<2, 1>() = (point_mass_kg_ * len * m_cross) * theta;
  out.mass.bottomLeftCorner<1, 2>() = out.mass.topRightCorner<2, 1>().transpose();
  out.mass(2, 2) = point_mass_kg_ * m_axial;
  out.mass += motor_mass_;
  out.potential_N << (bending_stiffness_ + point_weight_N_ * len * g_theta) * theta,
      -axial_stiffness_ * (rest_length_m_ - len) + point_weight_N_ * g_axial;
  if (q_dot) {
    const Eigen::Vector2d theta_dot(q_dot->x(), q_dot->y());
    out.coriolis_N << point_mass_kg_ * (c_rate * theta_dot + c_theta * theta), point_mass_kg_ * c_axial;
    out.tip_bias_mps2 << tip_p * theta_dot + tip_q * theta, tip_r;
  } else {
    out.coriolis_N.setZero();
    out.tip_bias_mps2.setZero();
  }
  return out;
}

model::TaskDynamics NominalDynamics::task_space(const Sums& s, const Mat3& jac_inv, const Vec3& q_dot) const noexcept {
  // M q_ddot + C q_dot + D q_dot + G = J^T T0 with q_ddot = J^-1 (a_ddot - J_dot q_dot).
  model::TaskDynamics dyn;
  const Mat3 jac_inv_t = jac_inv.transpose();
  const Mat3 mass_jac_inv = s.mass * jac_inv;
  dyn.I_hat.noalias() = jac_inv_t * mass_jac_inv;
  dyn.K_hat_a_dot_N.noalias() = jac_inv_t * (s.coriolis_N + damping_ * q_dot - mass_jac_inv * s.tip_bias_mps2);
  dyn.G_hat_N.noalias() = jac_inv_t * s.potential_N;
  return dyn;
}

bool NominalDynamics::evaluate(const Vec3& q, const Vec3& v_WT_mps, NominalCycle& out) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  out.tip_jacobian = tip_jacobian_of(q, a[points_ - 1]);
  Mat3 jac_inv;
  bool invertible = false;
  out.tip_jacobian.computeInverseWithCheck(jac_inv, invertible, 1e-12);
  if (!invertible) return false;
  out.q_dot = jac_inv * v_WT_mps;
  out.dyn = task_space(sums(q, &out.q_dot, a), jac_inv, out.q_dot);
  return out.dyn.I_hat.allFinite() && out.dyn.K_hat_a_dot_N.allFinite() && out.dyn.G_hat_N.allFinite();
}

model::TaskDynamics NominalDynamics::task_dynamics(const Vec3& q, const Vec3& q_dot) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  return task_space(sums(q, &q_dot, a), tip_jacobian_of(q, a[points_ - 1]).inverse(), q_dot);
}

Mat3 NominalDynamics::tip_jacobian(const Vec3& q) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  return tip_jacobian_of(q, a[points_ - 1]);
}

Mat3 NominalDynamics::mass_matrix(const Vec3& q) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  return sums(q, nullptr, a).mass;
}

Vec3 NominalDynamics::potential_force(const Vec3& q) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  return sums(q, nullptr, a).potential_N;
}

Vec3 NominalDynamics::coriolis_force(const Vec3& q, const Vec3& q_dot) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  return sums(q, &q_dot, a).coriolis_N;
}

Vec3 NominalDynamics::tip_jacobian_rate_times(const Vec3& q, const Vec3& q_dot) const noexcept {
  Arc a[kMaxMassPoints];
  arcs(std::hypot(q.x(), q.y()), a);
  return sums(q, &q_dot, a).tip_bias_mps2;
}

}  // namespace cdcr::control
