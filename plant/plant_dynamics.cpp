// The simulated rig's dynamics: the rod, spring, cable, water and motor forces, the semi-implicit
// substep, the mechanical energy and the generalised accelerations (Plant::Impl, plant_impl.hpp).
#include "plant/plant_impl.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "plant/plant_params.hpp"

namespace cdcr::plant {
namespace {

constexpr double kPi = std::numbers::pi;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

/// psi = log(q) as a rotation vector, |psi| <= pi.
Vec3 so3_log(const Quat& q_in) {
  Quat q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Vec3 v = q.vec();
  const double n = v.norm();
  if (n < 1.0e-7) return v * (2.0 / q.w());
  return v * (2.0 * std::atan2(n, q.w()) / n);
}

/// Coefficient of [psi]x^2 in the inverse SO(3) Jacobians: 1/a^2 - (1 + cos a) / (2 a sin a).
double jacobian_inverse_coefficient(double a) {
  if (a < 1.0e-3) return 1.0 / 12.0 + a * a / 720.0;
  return 1.0 / (a * a) - (1.0 + std::cos(a)) / (2.0 * a * std::sin(a));
}

/// The rest chord of a rod segment of length h whose end frame is rotated by psi relative to its start,
/// and `d_chord` = d chord / d psi: the chord of the arc that a segment of constant curvature and twist
/// forms, h J_l(psi) e_z (J_l the left SO(3) Jacobian). Shear and axial strain are measured from it, so
/// pure bending strains neither, the chord points along the segment's mid-tangent and is shorter than
/// h by h psi^2 / 24. A rest chord fixed along the proximal disk's axis (h e_z) instead made every
/// segment hinge at its distal disk: half a gap's bend lost in every gap, -6 % on a 24-disk cantilever,
/// and the circle's strongly bent pose out of reach under water. The chord's shortening also
/// lets the rod's compression soften its bending (P-delta), as in a real column.
void arc_chord(const Vec3& psi, double h, Vec3& chord, Mat3& d_chord) {
  const double t2 = psi.squaredNorm(), t = std::sqrt(t2);
  double A, B, a1, b1;  // A = (1 - cos t)/t^2, B = (t - sin t)/t^3, a1 = A'(t)/t, b1 = B'(t)/t
  if (t < 0.05) {
    A = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
    B = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
    a1 = -1.0 / 12.0 + t2 / 180.0;
    b1 = -1.0 / 60.0 + t2 / 1260.0;
  } else {
    const double c = std::cos(t), s = std::sin(t);
    A = (1.0 - c) / t2;
    B = (t - s) / (t2 * t);
    a1 = s / (t2 * t) - 2.0 * (1.0 - c) / (t2 * t2);
    b1 = (1.0 - c) / (t2 * t2) - 3.0 * (t - s) / (t2 * t2 * t);
  }
  const double x = psi.x(), y = psi.y(), z = psi.z();
  chord = h * Vec3(A * y + B * x * z, -A * x + B * y * z, 1.0 - B * (x * x + y * y));
  const Vec3 ex = Vec3::UnitX(), ey = Vec3::UnitY(), ez = Vec3::UnitZ();
  d_chord.row(0) = (y * a1 + x * z * b1) * psi.transpose() + A * ey.transpose() + B * (z * ex + x * ez).transpose();
  d_chord.row(1) = (-x * a1 + y * z * b1) * psi.transpose() - A * ex.transpose() + B * (z * ey + y * ez).transpose();
  d_chord.row(2) = -(x * x + y * y) * b1 * psi.transpose() - 2.0 * B * (x * ex + y * ey).transpose();
  d_chord *= h;
}

/// Tension-only cable force law; one function for step() and mechanical_energy_J(). The strain is
/// referred to the cable's rest length (not the current free length, which winding shrinks towards
/// zero), and a slack cable carries no force at all: its damper acts only while it is stretched.
double cable_tension(double stiffness_N, double rest_length_m, double stretch_m, double stretch_rate_mps,
                     double damping_Ns_per_m) {
  if (stretch_m <= 0.0) return 0.0;
  return std::max(0.0, stiffness_N / rest_length_m * stretch_m + damping_Ns_per_m * stretch_rate_mps);
}

double clamped_spring_energy(const ClampedSpringRates& k, const Vec3& v, const Vec3& psi, Vec3& f, Vec3& m) {
  f = Vec3(k.k_vv * v.x() + k.k_vt * psi.y(), k.k_vv * v.y() - k.k_vt * psi.x(), 0.0);
  m = Vec3(-k.k_vt * v.y() + k.k_tt * psi.x(), k.k_vt * v.x() + k.k_tt * psi.y(), k.k_twist * psi.z());
  return 0.5 * (k.k_vv * (v.x() * v.x() + v.y() * v.y()) + 2.0 * k.k_vt * (v.x() * psi.y() - v.y() * psi.x()) +
                k.k_tt * (psi.x() * psi.x() + psi.y() * psi.y()) + k.k_twist * psi.z() * psi.z());
}

}  // namespace

ClampedSpringRates clamped_spring_rates(const SpringParams& s, double L) {
  const double E = s.wire_youngs_modulus_Pa, G = s.wire_shear_modulus_Pa;
  const double I = kPi * std::pow(s.wire_diameter_m, 4) / 64.0;
  const double R = 0.5 * s.mean_coil_diameter_m, n = s.active_coils;
  const double alpha0 = 2.0 * E * G * I * L / (kPi * n * R * (E + 2.0 * G));
  const double beta0 = E * I * L / (kPi * n * R * R * R);
  const double phi = 12.0 * alpha0 / (beta0 * L * L);
  const double c = alpha0 / (L * L * L * (1.0 + phi));
  return {12.0 * c, -6.0 * L * c, (4.0 + phi) * L * L * c, E * I / (2.0 * kPi * R * n)};
}

/// Energy of one clamped spring (see clamped_spring_rates) with distal attachment offset v (proximal
/// frame, only x and y used) and relative rotation psi; its gradients in f (d/dv) and m (d/dpsi).
/// The pairs (v_x, psi_y) and (v_y, -psi_x) bend it in its two planes.

LinearDrag linear_drag_coefficients(const WaterParams& w, double disk_radius_m, double disk_thickness_m,
                                    double rod_diameter_m) {
  LinearDrag d;
  const double rho = w.density_kg_per_m3, nu = w.kinematic_viscosity_m2_per_s;
  const double R = disk_radius_m, t = disk_thickness_m;
  d.c_A = rho * std::sqrt(0.5 * nu * w.linear_drag_reference_frequency_radps);
  d.disk_lateral = 2.0 * kPi * R * R * d.c_A;
  d.disk_axial = 16.0 * rho * nu * R;
  d.rod_per_m = 2.0 * kPi * rod_diameter_m * d.c_A;
  d.disk_spin = (kPi * std::pow(R, 4) + 2.0 * kPi * std::pow(R, 3) * t) * d.c_A;
  d.disk_rock = kPi * std::pow(R, 3) * t * d.c_A;
  return d;
}

void Plant::Impl::compute_forces() noexcept {
  const double g = params.gravity_mps2;
  const bool water = params.water.enabled;
  const double rho = params.water.density_kg_per_m3;
  for (int k = 0; k < n; ++k) {
    Body& b = bodies[k];
    const double buoyant_mass = water ? rho * volume_m3[k] : 0.0;
    b.force_W_N = Vec3(0.0, 0.0, -(mass_kg[k] - buoyant_mass) * g);
    b.torque_B_Nm.setZero();
  }
  bodies[n - 1].force_W_N += external_tip_force_W;

  // Rod segments: U = 1/2 psi^T K_r psi + 1/2 e^T K_t e, psi = log(R_a^T R_b), e = R_a^T (p_b - p_a) - c(psi),
  // c(psi) the arc's chord (arc_chord); its dependence on psi adds -dc^T f to the moment.
  for (int k = 0; k < n; ++k) {
    Mat3 Ra;
    Vec3 pa, va, wa;
    frame(k - 1, Ra, pa, va, wa);
    Body& b = bodies[k];
    const Quat q_a = (k == 0) ? Quat::Identity() : bodies[k - 1].q_WB;
    const Quat q_rel = q_a.conjugate() * b.q_WB;
    const Mat3 R_rel = q_rel.toRotationMatrix();
    const Vec3 psi = so3_log(q_rel);
    const Mat3 S = skew(psi);
    const double c = jacobian_inverse_coefficient(psi.norm());
    const Mat3 S2 = S * S;
    const Mat3 Jr_inv = Mat3::Identity() + 0.5 * S + c * S2;
    const Mat3 Jl_inv = Mat3::Identity() - 0.5 * S + c * S2;
    const Vec3 psi_dot = Jr_inv * (b.w_B_radps - R_rel.transpose() * wa);
    Vec3 chord;
    Mat3 d_chord;
    arc_chord(psi, gap_m, chord, d_chord);
    const Vec3 d = Ra.transpose() * (b.p_W_m - pa);
    const Vec3 e = d - chord;
    const Vec3 e_dot = Ra.transpose() * (b.v_W_mps - va) - wa.cross(d) - d_chord * psi_dot;
    const Vec3 f = k_trans.cwiseProduct(e) + c_trans.cwiseProduct(e_dot);
    Vec3 m = k_rot.cwiseProduct(psi) + c_rot.cwiseProduct(psi_dot) - d_chord.transpose() * f;
    if (params.springs.clamped) {
      // Clamped springs: U(v_j, psi) with v_j = R_a^T (B_j - A_j) the attachment offset in frame a.
      // Its gradient f_s acts as -R_a f_s on b at B_j and, through the lever to B_j, on a; m_s joins
      // the rod's moment on psi.
      for (const Vec3& s : spring_attach_B) {
        const Vec3 v = d + R_rel * s - s;
        Vec3 f_s, m_s;
        clamped_spring_energy(spring_rates, v, psi, f_s, m_s);
        m += m_s;
        const Vec3 f_s_W = Ra * f_s;
        b.force_W_N -= f_s_W;
        b.torque_B_Nm -= s.cross(R_rel.transpose() * f_s);
        if (k > 0) {
          Body& a = bodies[k - 1];
          a.force_W_N += f_s_W;
          a.torque_B_Nm += (v + s).cross(f_s);
        }
      }
    }
    b.torque_B_Nm -= Jr_inv.transpose() * m;

    const Vec3 f_W = Ra * f;
    b.force_W_N -= f_W;
    if (k > 0) {
      Body& a = bodies[k - 1];
      a.torque_B_Nm += Jl_inv.transpose() * m + d.cross(f);
      a.force_W_N += f_W;
    }
  }

  // Support springs, point to point.
  const double ks = params.springs.stiffness_N_per_m, cs = params.springs.damping_Ns_per_m;
  const double solid_m = params.springs.solid_length_fraction * gap_m;
  for (int k = 0; k < n && !spring_attach_B.empty(); ++k) {
    Mat3 Ra;
    Vec3 pa, va, wa;
    frame(k - 1, Ra, pa, va, wa);
    Body& b = bodies[k];
    const Mat3 Rb = b.q_WB.toRotationMatrix();
    for (const Vec3& s : spring_attach_B) {
      const Vec3 A = pa + Ra * s, B = b.p_W_m + Rb * s;
      const Vec3 VA = va + Ra * wa.cross(s), VB = b.v_W_mps + Rb * b.w_B_radps.cross(s);
      const Vec3 delta = B - A;
      const double len = delta.norm();
      const Vec3 u = len > 1e-9 ? Vec3(delta / len) : Vec3::UnitZ();
      // Below its solid length the spring is a stack of touching coils: a stiff contact, which is
      // what stops full cable pull from folding the rod through itself.
      const double f = ks * (len - gap_m) + cs * u.dot(VB - VA) +
                       (len < solid_m ? params.springs.contact_stiffness_N_per_m * (len - solid_m) : 0.0);
      const Vec3 fB_W = -f * u;
      b.force_W_N += fB_W;
      b.torque_B_Nm += s.cross(Rb.transpose() * fB_W);
      if (k > 0) {
        Body& a = bodies[k - 1];
        a.force_W_N -= fB_W;
        a.torque_B_Nm -= s.cross(Ra.transpose() * fB_W);
      }
    }
  }

  // Cables: straight segments between consecutive hole points, frictionless through every disk.
  bool any_slack = false;
  const double r_spool = params.motors.spool_radius_m;
  for (int i = 0; i < kNumCables; ++i) {
    hole_W[0] = hole_B[i];
    hole_v_W[0].setZero();
    for (int k = 0; k < n; ++k) {
      const Body& b = bodies[k];
      const Mat3 R = b.q_WB.toRotationMatrix();
      hole_W[k + 1] = b.p_W_m + R * hole_B[i];
      hole_v_W[k + 1] = b.v_W_mps + R * b.w_B_radps.cross(hole_B[i]);
    }
    double l = 0.0, l_dot = 0.0;
    for (int k = 1; k <= n; ++k) {
      const Vec3 delta = hole_W[k] - hole_W[k - 1];
      const double len = std::max(delta.norm(), 1e-9);  // coincident holes cannot happen with solid springs
      seg_u[k] = delta / len;
      l += len;
      l_dot += seg_u[k].dot(hole_v_W[k] - hole_v_W[k - 1]);
    }
    seg_u[n + 1].setZero();
    const double l_free = l_free0_m[i] - r_spool * motor_angle_rad[i];
    const double T = cable_tension(params.cables.axial_stiffness_N, l_free0_m[i], l - l_free,
                                   l_dot + r_spool * motor_speed_radps[i], params.cables.damping_Ns_per_m);
    path_length_m[i] = l;
    tension_N[i] = T;
    if (T <= 0.0) {
      any_slack = true;
      continue;
    }
    if (!params.cables.friction_enabled) {
      for (int k = 1; k <= n; ++k) {
        Body& b = bodies[k - 1];
        const Vec3 F = T * (seg_u[k + 1] - seg_u[k]);
        b.force_W_N += F;
        b.torque_B_Nm += hole_B[i].cross(b.q_WB.conjugate() * F);
      }
      continue;
    }
    // Capstan friction in every hole: the elastic law gives the tension of the last segment (at the
    // termination); through hole k (disk k, k = n-1 .. 1, then the base plate) the tension changes by
    // exp(-mu theta_k tanh(v_k / v_s)), v_k the cable's sliding speed through the hole towards the tip
    // (the rate of the path length beyond it: the cable is fixed to the last disk) and theta_k the
    // angle between the segments meeting there. The motor feels the tension below the base plate.
    // (The few percent of strain difference along the cable are not fed back into the stretch.)
    const double mu = params.cables.friction_coefficient, v_s = params.cables.friction_smoothing_speed_mps;
    auto wrap = [](const Vec3& u1, const Vec3& u2) { return std::atan2(u1.cross(u2).norm(), u1.dot(u2)); };
    seg_T[n] = T;
    double v_beyond = 0.0;
    for (int k = n - 1; k >= 1; --k) {
      v_beyond += seg_u[k + 1].dot(hole_v_W[k + 1] - hole_v_W[k]);
      seg_T[k] = seg_T[k + 1] * std::exp(-mu * wrap(seg_u[k], seg_u[k + 1]) * std::tanh(v_beyond / v_s));
    }
    // Below the base plate the cable runs along +z to its spool.
    tension_N[i] = seg_T[1] * std::exp(-mu * wrap(Vec3::UnitZ(), seg_u[1]) * std::tanh(l_dot / v_s));
    seg_T[n + 1] = 0.0;
    for (int k = 1; k <= n; ++k) {
      Body& b = bodies[k - 1];
      const Vec3 F = seg_T[k + 1] * seg_u[k + 1] - seg_T[k] * seg_u[k];
      b.force_W_N += F;
      b.torque_B_Nm += hole_B[i].cross(b.q_WB.conjugate() * F);
    }
  }
  slack_now = any_slack;

  if (water) {
    const Vec3 u = current_W(t_s);
    const Vec3 u_dot = current_rate_W(t_s);
    const auto& w = params.water;
    for (int k = 0; k < n; ++k) {
      Body& b = bodies[k];
      const Mat3 R = b.q_WB.toRotationMatrix();
      const Vec3 z = R.col(2);
      const Vec3 v_rel = b.v_W_mps - u;
      const double v_ax = z.dot(v_rel);
      const Vec3 v_lat = v_rel - v_ax * z;
      const double lat_cd_area = w.disk_lateral_drag_coefficient * disk_lateral_area_m2 +
                                 w.rod_drag_coefficient * rod_drag_area_m2[k];
      b.force_W_N -= 0.5 * rho * (w.disk_axial_drag_coefficient * disk_axial_area_m2 * std::abs(v_ax) * v_ax * z +
                                  lat_cd_area * v_lat.norm() * v_lat);
      // Froude-Krylov plus the added-mass part of the current's acceleration.
      const Vec3 u_dot_B = R.transpose() * u_dot;
      b.force_W_N += rho * volume_m3[k] * u_dot + R * added_mass_B[k].cwiseProduct(u_dot_B);
      const Vec3& om = b.w_B_radps;
      b.torque_B_Nm.x() -= rocking_drag_coeff * om.x() * std::abs(om.x());
      b.torque_B_Nm.y() -= rocking_drag_coeff * om.y() * std::abs(om.y());
      if (w.linear_drag_enabled) {
        // On the motion relative to the water's oscillating part only: the mean current's steady
        // boundary layer is thicker than the Stokes layer (Blasius: ~5x less skin friction at 3 cm/s
        // over a disk) and its drag is in the Morison term's Cd already.
        const Vec3 v_osc = b.v_W_mps - (u - w.current.mean_mps);
        const double v_osc_ax = z.dot(v_osc);
        b.force_W_N -= linear_drag.disk_axial * v_osc_ax * z +
                       (linear_drag.disk_lateral + linear_drag.rod_per_m * rod_length_share_m[k]) *
                           (v_osc - v_osc_ax * z);
        b.torque_B_Nm -= Vec3(linear_drag.disk_rock * om.x(), linear_drag.disk_rock * om.y(),
                              linear_drag.disk_spin * om.z());
      }
    }
  }
}

void Plant::Impl::substep(double dt) noexcept {
  compute_forces();
  if (slack_now) ++counters.slack_cable_steps;
  for (int k = 0; k < n; ++k) {
    Body& b = bodies[k];
    const Mat3 R = b.q_WB.toRotationMatrix();
    // (m I + R D R^T)^-1 = R (m I + D)^-1 R^T: the per-disk 3x3 solve in closed form.
    const Vec3 f_B = R.transpose() * b.force_W_N;
    b.a_W_mps2 = R * f_B.cwiseQuotient(Vec3::Constant(mass_kg[k]) + added_mass_B[k]);
    b.v_W_mps += dt * b.a_W_mps2;
    b.p_W_m += dt * b.v_W_mps;
    const Vec3& I = inertia_B[k];
    const Vec3 w_dot = (b.torque_B_Nm - b.w_B_radps.cross(I.cwiseProduct(b.w_B_radps))).cwiseQuotient(I);
    b.w_B_radps += dt * w_dot;
    b.q_WB = (b.q_WB * so3_exp(dt * b.w_B_radps)).normalized();
  }
  const auto& m = params.motors;
  const double alpha = 1.0 - std::exp(-dt / m.torque_time_constant_s);
  for (int i = 0; i < kNumCables; ++i) {
    const double w = motor_speed_radps[i];
    // The drive's torque-speed line: back-EMF leaves no torque in the direction of motion at the
    // no-load speed (braking torque stays available).
    const double target = torque_cmd_Nm[i];
    const double headroom = target * w > 0.0 ? std::max(0.0, 1.0 - std::abs(w) / m.no_load_speed_radps) : 1.0;
    motor_torque_Nm[i] += alpha * (target * headroom - motor_torque_Nm[i]);
    const double friction = m.coulomb_friction_Nm * std::tanh(w / m.friction_smoothing_radps) +
                            m.viscous_friction_Nms_per_rad * w;
    const double acc = (motor_torque_Nm[i] - friction - m.spool_radius_m * tension_N[i]) / m.output_inertia_kg_m2;
    motor_speed_radps[i] += dt * acc;
    motor_angle_rad[i] += dt * motor_speed_radps[i];
  }
  if (params.water.enabled) {
    // Exact Ornstein-Uhlenbeck update over dt.
    const auto& c = params.water.current;
    const double decay = std::exp(-dt / c.noise_time_constant_s);
    const double kick = c.noise_sigma_mps * std::sqrt(1.0 - decay * decay);
    for (int a = 0; a < 3; ++a) current_noise_mps[a] = decay * current_noise_mps[a] + kick * normal(rng);
  }
  t_s += dt;
}

double Plant::Impl::energy() const noexcept {
  const double g = params.gravity_mps2;
  const double rho = params.water.enabled ? params.water.density_kg_per_m3 : 0.0;
  double E = 0.0;
  for (int k = 0; k < n; ++k) {
    const Body& b = bodies[k];
    const Vec3 v_B = b.q_WB.conjugate() * b.v_W_mps;
    E += 0.5 * v_B.dot((Vec3::Constant(mass_kg[k]) + added_mass_B[k]).cwiseProduct(v_B));
    E += 0.5 * b.w_B_radps.dot(inertia_B[k].cwiseProduct(b.w_B_radps));
    E += (mass_kg[k] - rho * volume_m3[k]) * g * b.p_W_m.z();
  }
  E += 0.5 * params.motors.output_inertia_kg_m2 * motor_speed_radps.squaredNorm();
  for (int k = 0; k < n; ++k) {
    const Quat q_a = (k == 0) ? Quat::Identity() : bodies[k - 1].q_WB;
    const Vec3 p_a = (k == 0) ? Vec3::Zero() : bodies[k - 1].p_W_m;
    const Vec3 psi = so3_log(q_a.conjugate() * bodies[k].q_WB);
    Vec3 chord;
    Mat3 d_chord;
    arc_chord(psi, gap_m, chord, d_chord);
    const Vec3 e = q_a.conjugate() * (bodies[k].p_W_m - p_a) - chord;
    E += 0.5 * psi.dot(k_rot.cwiseProduct(psi)) + 0.5 * e.dot(k_trans.cwiseProduct(e));
    const double solid_m = params.springs.solid_length_fraction * gap_m;
    if (params.springs.clamped) {
      const Vec3 d = q_a.conjugate() * (bodies[k].p_W_m - p_a);
      const Mat3 R_rel = (q_a.conjugate() * bodies[k].q_WB).toRotationMatrix();
      Vec3 f_s, m_s;
      for (const Vec3& s : spring_attach_B) E += clamped_spring_energy(spring_rates, d + R_rel * s - s, psi, f_s, m_s);
    }
    for (const Vec3& s : spring_attach_B) {
      const double len = ((bodies[k].p_W_m + bodies[k].q_WB * s) - (p_a + q_a * s)).norm();
      E += 0.5 * params.springs.stiffness_N_per_m * (len - gap_m) * (len - gap_m);
      if (len < solid_m) E += 0.5 * params.springs.contact_stiffness_N_per_m * (len - solid_m) * (len - solid_m);
    }
  }
  for (int i = 0; i < kNumCables; ++i) {
    Vec3 prev = hole_B[i];
    double l = 0.0;
    for (int k = 0; k < n; ++k) {
      const Vec3 cur = bodies[k].p_W_m + bodies[k].q_WB * hole_B[i];
      l += (cur - prev).norm();
      prev = cur;
    }
    const double l_free = l_free0_m[i] - params.motors.spool_radius_m * motor_angle_rad[i];
    const double stretch = std::max(0.0, l - l_free);
    E += 0.5 * params.cables.axial_stiffness_N / l_free0_m[i] * stretch * stretch;
  }
  return E;
}

void Plant::Impl::accelerations(Eigen::VectorXd& out) const {
  for (int k = 0; k < n; ++k) {
    const Body& b = bodies[k];
    const Mat3 R = b.q_WB.toRotationMatrix();
    const Vec3 f_B = R.transpose() * b.force_W_N;
    out.segment<3>(6 * k) = R * f_B.cwiseQuotient(Vec3::Constant(mass_kg[k]) + added_mass_B[k]);
    const Vec3& I = inertia_B[k];
    out.segment<3>(6 * k + 3) = (b.torque_B_Nm - b.w_B_radps.cross(I.cwiseProduct(b.w_B_radps))).cwiseQuotient(I);
  }
  const auto& m = params.motors;
  for (int i = 0; i < kNumCables; ++i) {
    const double w = motor_speed_radps[i];
    const double friction = m.coulomb_friction_Nm * std::tanh(w / m.friction_smoothing_radps) +
                            m.viscous_friction_Nms_per_rad * w;
    out[6 * n + i] = (torque_cmd_Nm[i] - friction - m.spool_radius_m * tension_N[i]) / m.output_inertia_kg_m2;
  }
}

}  // namespace cdcr::plant
