#include "plant/plant.hpp"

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

Quat so3_exp(const Vec3& phi) {
  const double a = phi.norm();
  if (a < 1.0e-8) {
    Quat q(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
    return q.normalized();
  }
  const double s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * phi.x(), s * phi.y(), s * phi.z());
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

struct Plant::Impl {
  struct Body {
    Vec3 p_W_m = Vec3::Zero();
    Vec3 v_W_mps = Vec3::Zero();
    Quat q_WB = Quat::Identity();
    Vec3 w_B_radps = Vec3::Zero();
    Vec3 force_W_N = Vec3::Zero();
    Vec3 torque_B_Nm = Vec3::Zero();
    Vec3 a_W_mps2 = Vec3::Zero();
  };

  explicit Impl(const PlantParams& p, std::uint64_t s) : params(p), seed(s) {
    params.validate();
    n = params.disks.count;
    gap_m = params.rod.length_m / n;
    const double disk_radius = 0.5 * params.disks.diameter_m;
    const double disk_volume = kPi * disk_radius * disk_radius * params.disks.thickness_m;
    const double disk_mass = params.disks.density_kg_per_m3 * disk_volume;
    const double rod_area = kPi * 0.25 * params.rod.diameter_m * params.rod.diameter_m;
    const double rod_segment_volume = rod_area * gap_m;

    bodies.resize(n);
    mass_kg.resize(n);
    volume_m3.resize(n);
    inertia_B.resize(n);
    added_mass_B.resize(n);
    rod_drag_area_m2.resize(n);
    rod_length_share_m.resize(n);
    for (int k = 0; k < n; ++k) {
      // Each segment's rod mass is split half to either end; the base plate takes the first half.
      const double rod_share = (k == n - 1) ? 0.5 : 1.0;
      volume_m3[k] = disk_volume + rod_share * rod_segment_volume;
      mass_kg[k] = disk_mass + rod_share * params.rod.density_kg_per_m3 * rod_segment_volume;
      const double i_lat = disk_mass * (3.0 * disk_radius * disk_radius +
                                        params.disks.thickness_m * params.disks.thickness_m) / 12.0;
      const double i_ax = 0.5 * disk_mass * disk_radius * disk_radius;
      inertia_B[k] = Vec3(i_lat, i_lat, i_ax);
      rod_drag_area_m2[k] = params.rod.diameter_m * rod_share * gap_m;
      rod_length_share_m[k] = rod_share * gap_m;
      added_mass_B[k].setZero();
      if (params.water.enabled) {
        const double rho = params.water.density_kg_per_m3;
        const double lat = params.water.lateral_added_mass_coefficient * rho * volume_m3[k];
        const double ax = params.water.axial_added_mass_coefficient * (8.0 / 3.0) * rho * std::pow(disk_radius, 3);
        added_mass_B[k] = Vec3(lat, lat, ax);
        const double rock = params.water.rocking_added_inertia_coefficient * (16.0 / 45.0) * rho *
                            std::pow(disk_radius, 5);
        inertia_B[k] += Vec3(rock, rock, 0.0);
      }
    }
    disk_axial_area_m2 = kPi * disk_radius * disk_radius;
    disk_lateral_area_m2 = 2.0 * disk_radius * params.disks.thickness_m;
    rocking_drag_coeff = (4.0 / 15.0) * params.water.density_kg_per_m3 * params.water.rocking_drag_coefficient *
                         std::pow(disk_radius, 5);

    const double E = params.rod.youngs_modulus_Pa, G = params.rod.shear_modulus_Pa;
    const double I_area = kPi * std::pow(params.rod.diameter_m, 4) / 64.0;
    const double J_area = 2.0 * I_area;
    k_rot = Vec3(E * I_area, E * I_area, G * J_area) / gap_m;
    k_trans = Vec3(params.rod.shear_coefficient * G * rod_area, params.rod.shear_coefficient * G * rod_area,
                   E * rod_area) / gap_m;
    // Damping ratio referred to one (air) disk on the segment's stiffness (see RodParams).
    const double zeta = params.rod.damping_ratio;
    const double m_ref = mass_kg[0];
    const Vec3 i_ref = Vec3(disk_mass * (3.0 * disk_radius * disk_radius +
                                         params.disks.thickness_m * params.disks.thickness_m) / 12.0,
                            0.0, 0.5 * disk_mass * disk_radius * disk_radius);
    for (int a = 0; a < 3; ++a) {
      const double i_axis = (a < 2) ? i_ref.x() : i_ref.z();
      c_rot[a] = 2.0 * zeta * std::sqrt(k_rot[a] * i_axis);
      c_trans[a] = 2.0 * zeta * std::sqrt(k_trans[a] * m_ref);
    }

    if (params.springs.enabled && params.springs.clamped) spring_rates = clamped_spring_rates(params.springs, gap_m);
    if (params.water.enabled && params.water.linear_drag_enabled)
      linear_drag = linear_drag_coefficients(params.water, disk_radius, params.disks.thickness_m, params.rod.diameter_m);
    const int n_springs = params.springs.enabled ? params.springs.per_gap : 0;
    spring_attach_B.resize(n_springs);
    for (int j = 0; j < n_springs; ++j) {
      const double ang = params.springs.first_angle_rad + 2.0 * kPi * j / n_springs;
      spring_attach_B[j] = Vec3(params.springs.radius_m * std::cos(ang), params.springs.radius_m * std::sin(ang), 0.0);
    }
    for (int i = 0; i < kNumCables; ++i) {
      const double ang = 0.5 * kPi * i;
      hole_B[i] = Vec3(params.cables.hole_radius_m * std::cos(ang), params.cables.hole_radius_m * std::sin(ang), 0.0);
    }
    hole_W.resize(n + 1);
    hole_v_W.resize(n + 1);
    seg_u.resize(n + 2);
    seg_T.resize(n + 2);
    encoder_resolution_rad = 2.0 * kPi / std::ldexp(1.0, params.motors.encoder_bits);
    if (params.motors.encoder_location == EncoderLocation::kMotor) encoder_resolution_rad /= params.motors.gear_ratio;
    reset();
  }

  void reset() {
    rng.seed(seed);
    normal.reset();
    t_s = 0.0;
    for (int k = 0; k < n; ++k) {
      Body& b = bodies[k];
      b = Body{};
      b.p_W_m = Vec3(0.0, 0.0, gap_m * (k + 1));
    }
    for (int i = 0; i < kNumCables; ++i) l_free0_m[i] = params.rod.length_m + params.cables.rest_length_offset_m;
    motor_angle_rad.setZero();
    motor_speed_radps.setZero();
    motor_torque_Nm.setZero();
    torque_cmd_Nm.setZero();
    tension_N.setZero();
    path_length_m.setConstant(params.rod.length_m);
    external_tip_force_W.setZero();
    counters = PlantCounters{};
    const auto& c = params.water.current;
    current_noise_mps = Vec3::Zero();
    if (params.water.enabled)
      for (int a = 0; a < 3; ++a) current_noise_mps[a] = c.noise_sigma_mps * normal(rng);
    for (int a = 0; a < 3; ++a) accel_bias[a] = params.imu.accel_bias_sigma_mps2 * normal(rng);
    for (int a = 0; a < 3; ++a) gyro_bias[a] = params.imu.gyro_bias_sigma_radps * normal(rng);
    imu_counter = 0;
    imu_last_read_s = -1.0;
    compute_forces();  // tensions and path lengths consistent with the state
  }

  Vec3 current_W(double t) const {
    if (!params.water.enabled) return Vec3::Zero();
    const auto& c = params.water.current;
    return c.mean_mps + c.amplitude_mps * std::sin(2.0 * kPi * t / c.period_s) + current_noise_mps;
  }
  /// The current's acceleration for the Froude-Krylov force: the sine's derivative plus the OU drift
  /// (the OU increment itself is white and has no derivative).
  Vec3 current_rate_W(double t) const {
    const auto& c = params.water.current;
    const double w = 2.0 * kPi / c.period_s;
    return c.amplitude_mps * (w * std::cos(w * t)) - current_noise_mps / c.noise_time_constant_s;
  }

  // Frame a of segment k (k = 0: the fixed base plate).
  void frame(int k, Mat3& R, Vec3& p, Vec3& v, Vec3& w) const {
    if (k < 0) {
      R.setIdentity();
      p.setZero();
      v.setZero();
      w.setZero();
      return;
    }
    const Body& b = bodies[k];
    R = b.q_WB.toRotationMatrix();
    p = b.p_W_m;
    v = b.v_W_mps;
    w = b.w_B_radps;
  }

  void compute_forces() noexcept {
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

  void substep(double dt) noexcept {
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

  double energy() const noexcept {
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

  /// Generalised accelerations from the forces of the last compute_forces(), as substep() applies them,
  /// except that the motors apply the commanded torque: the 1 ms current loop settled, and the
  /// torque-speed line's slope (command / no-load speed, ~1e-3 N m s/rad) left out.
  void accelerations(Eigen::VectorXd& out) const {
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

  PlantParams params;
  std::uint64_t seed;
  int n = 0;
  double gap_m = 0.0;
  std::vector<Body> bodies;
  std::vector<double> mass_kg, volume_m3, rod_drag_area_m2;
  std::vector<Vec3> inertia_B, added_mass_B;
  double disk_axial_area_m2 = 0.0, disk_lateral_area_m2 = 0.0, rocking_drag_coeff = 0.0;
  Vec3 k_rot = Vec3::Zero(), k_trans = Vec3::Zero(), c_rot = Vec3::Zero(), c_trans = Vec3::Zero();
  std::vector<Vec3> spring_attach_B;
  ClampedSpringRates spring_rates;   // zero unless springs.clamped
  LinearDrag linear_drag;            // zero unless water.linear_drag_enabled
  std::vector<double> rod_length_share_m, seg_T;
  std::array<Vec3, kNumCables> hole_B;
  std::vector<Vec3> hole_W, hole_v_W, seg_u;  // per-cable scratch, preallocated
  Vec4 l_free0_m = Vec4::Zero();
  Vec4 motor_angle_rad = Vec4::Zero(), motor_speed_radps = Vec4::Zero(), motor_torque_Nm = Vec4::Zero();
  Vec4 torque_cmd_Nm = Vec4::Zero(), tension_N = Vec4::Zero(), path_length_m = Vec4::Zero();
  Vec3 external_tip_force_W = Vec3::Zero();
  Vec3 current_noise_mps = Vec3::Zero();
  Vec3 accel_bias = Vec3::Zero(), gyro_bias = Vec3::Zero();
  double encoder_resolution_rad = 0.0;
  std::uint32_t imu_counter = 0;
  double imu_last_read_s = -1.0;
  double t_s = 0.0;
  bool slack_now = false;
  PlantCounters counters;
  std::mt19937_64 rng;
  std::normal_distribution<double> normal{0.0, 1.0};
};

Plant::Plant(const PlantParams& params, std::uint64_t seed) : impl_(std::make_unique<Impl>(params, seed)) {}
Plant::~Plant() = default;
Plant::Plant(const Plant& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
Plant& Plant::operator=(const Plant& other) {
  if (this != &other) *impl_ = *other.impl_;
  return *this;
}

void Plant::reset() { impl_->reset(); }

void Plant::set_torque_command(const Vec4& torque_Nm) noexcept {
  const double limit = impl_->params.motors.torque_limit_Nm;
  for (int i = 0; i < kNumCables; ++i) {
    double t = torque_Nm[i];
    if (!std::isfinite(t)) {
      ++impl_->counters.non_finite_commands;
      t = 0.0;
    } else if (std::abs(t) > limit) {
      ++impl_->counters.torque_commands_clamped;
      t = std::clamp(t, -limit, limit);
    }
    impl_->torque_cmd_Nm[i] = t;
  }
}

void Plant::step(double dt_s) noexcept {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return;
  const long steps = std::max(1L, std::lround(dt_s / impl_->params.substep_s));
  const double h = dt_s / static_cast<double>(steps);
  for (long s = 0; s < steps; ++s) impl_->substep(h);
}

double Plant::time_s() const noexcept { return impl_->t_s; }

bool Plant::diverged() const noexcept {
  const Vec3& p = impl_->bodies.back().p_W_m;
  return !p.allFinite() || p.norm() > 2.0 * impl_->params.rod.length_m;
}

TipState Plant::tip_truth() const noexcept {
  const auto& b = impl_->bodies.back();
  TipState s;
  s.t_s = impl_->t_s;
  s.p_WT_m = b.p_W_m;
  s.v_WT_mps = b.v_W_mps;
  s.a_WT_mps2 = b.a_W_mps2;
  s.q_WT = b.q_WB;
  return s;
}

Vec4 Plant::cable_tension_N() const noexcept { return impl_->tension_N; }
Vec4 Plant::cable_path_length_m() const noexcept { return impl_->path_length_m; }

MotorReading Plant::read_motors() noexcept {
  Impl& m = *impl_;
  MotorReading r;
  r.t_s = m.t_s;
  for (int i = 0; i < kNumCables; ++i) {
    r.angle_rad[i] = std::round(m.motor_angle_rad[i] / m.encoder_resolution_rad) * m.encoder_resolution_rad;
    r.speed_radps[i] = m.motor_speed_radps[i] + m.params.motors.speed_noise_radps * m.normal(m.rng);
    r.torque_Nm[i] = m.motor_torque_Nm[i] + m.params.motors.torque_noise_Nm * m.normal(m.rng);
  }
  return r;
}

ImuSample Plant::read_imu() noexcept {
  Impl& m = *impl_;
  const auto& ip = m.params.imu;
  const auto& b = m.bodies.back();
  double period = m.t_s - m.imu_last_read_s;
  if (m.imu_last_read_s < 0.0 || !(period > 0.0)) period = m.params.substep_s;
  m.imu_last_read_s = m.t_s;
  const double sa = ip.accel_noise_density_mps2_per_rtHz / std::sqrt(period);
  const double sg = ip.gyro_noise_density_radps_per_rtHz / std::sqrt(period);
  ImuSample s;
  s.t_s = m.t_s;
  s.counter = ++m.imu_counter;
  const Vec3 g_W(0.0, 0.0, -m.params.gravity_mps2);
  s.specific_force_B_mps2 = b.q_WB.conjugate() * (b.a_W_mps2 - g_W) + m.accel_bias;
  s.rate_of_turn_B_radps = b.w_B_radps + m.gyro_bias;
  Vec3 dq;
  for (int a = 0; a < 3; ++a) {
    s.specific_force_B_mps2[a] += sa * m.normal(m.rng);
    s.rate_of_turn_B_radps[a] += sg * m.normal(m.rng);
    dq[a] = ip.orientation_noise_rad * m.normal(m.rng);
  }
  s.q_WB = (b.q_WB * so3_exp(dq)).normalized();
  return s;
}

Vec3 Plant::water_velocity_W_mps() const noexcept { return impl_->current_W(impl_->t_s); }
double Plant::mechanical_energy_J() const noexcept { return impl_->energy(); }

std::vector<Vec3> Plant::disk_positions_W_m() const {
  std::vector<Vec3> out;
  out.reserve(impl_->bodies.size());
  for (const auto& b : impl_->bodies) out.push_back(b.p_W_m);
  return out;
}

void Plant::set_external_tip_force_W(const Vec3& force_N) noexcept {
  impl_->external_tip_force_W = force_N.allFinite() ? force_N : Vec3::Zero();
}
Vec3 Plant::imu_accel_bias_B_mps2() const noexcept { return impl_->accel_bias; }
Vec3 Plant::imu_gyro_bias_B_radps() const noexcept { return impl_->gyro_bias; }

std::vector<Quat> Plant::disk_orientations_WB() const {
  std::vector<Quat> out;
  out.reserve(impl_->bodies.size());
  for (const auto& b : impl_->bodies) out.push_back(b.q_WB);
  return out;
}

int Plant::generalized_dof() const noexcept { return 6 * impl_->n + kNumCables; }
Vec4 Plant::motor_angles_rad() const noexcept { return impl_->motor_angle_rad; }

void Plant::displace(const Eigen::VectorXd& dq) {
  Impl& m = *impl_;
  if (dq.size() != generalized_dof()) throw std::invalid_argument("Plant::displace: wrong size");
  for (int k = 0; k < m.n; ++k) {
    m.bodies[k].p_W_m += dq.segment<3>(6 * k);
    m.bodies[k].q_WB = (m.bodies[k].q_WB * so3_exp(dq.segment<3>(6 * k + 3))).normalized();
  }
  m.motor_angle_rad += dq.tail<kNumCables>();
  m.compute_forces();  // tensions and path lengths consistent with the new state
}

Eigen::VectorXd Plant::generalized_velocities() const {
  const Impl& m = *impl_;
  Eigen::VectorXd v(generalized_dof());
  for (int k = 0; k < m.n; ++k) {
    v.segment<3>(6 * k) = m.bodies[k].v_W_mps;
    v.segment<3>(6 * k + 3) = m.bodies[k].w_B_radps;
  }
  v.tail<kNumCables>() = m.motor_speed_radps;
  return v;
}

void Plant::set_generalized_velocities(const Eigen::VectorXd& v) {
  Impl& m = *impl_;
  if (v.size() != generalized_dof()) throw std::invalid_argument("Plant::set_generalized_velocities: wrong size");
  for (int k = 0; k < m.n; ++k) {
    m.bodies[k].v_W_mps = v.segment<3>(6 * k);
    m.bodies[k].w_B_radps = v.segment<3>(6 * k + 3);
  }
  m.motor_speed_radps = v.tail<kNumCables>();
  m.compute_forces();
}

Eigen::VectorXd Plant::generalized_accelerations() const {
  Impl copy = *impl_;  // compute_forces() writes the bodies' force accumulators
  copy.compute_forces();
  Eigen::VectorXd a(generalized_dof());
  copy.accelerations(a);
  return a;
}

const PlantParams& Plant::params() const noexcept { return impl_->params; }
const PlantCounters& Plant::counters() const noexcept { return impl_->counters; }

}  // namespace cdcr::plant
