#pragma once
// Plant::Impl, the simulated rig's state and parameters, shared by plant.cpp (construction, the API) and
// plant_dynamics.cpp (forces, integration, energy). Internal: not an API.

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "plant/plant.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::plant {

/// The rotation of rotation vector `phi` (SO(3)'s exponential map).
inline Quat so3_exp(const Vec3& phi) {
  const double a = phi.norm();
  if (a < 1.0e-8) {
    Quat q(1.0, 0.5 * phi.x(), 0.5 * phi.y(), 0.5 * phi.z());
    return q.normalized();
  }
  const double s = std::sin(0.5 * a) / a;
  return Quat(std::cos(0.5 * a), s * phi.x(), s * phi.y(), s * phi.z());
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
    const double disk_volume = std::numbers::pi * disk_radius * disk_radius * params.disks.thickness_m;
    const double disk_mass = params.disks.density_kg_per_m3 * disk_volume;
    const double rod_area = std::numbers::pi * 0.25 * params.rod.diameter_m * params.rod.diameter_m;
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
    disk_axial_area_m2 = std::numbers::pi * disk_radius * disk_radius;
    disk_lateral_area_m2 = 2.0 * disk_radius * params.disks.thickness_m;
    rocking_drag_coeff = (4.0 / 15.0) * params.water.density_kg_per_m3 * params.water.rocking_drag_coefficient *
                         std::pow(disk_radius, 5);

    const double E = params.rod.youngs_modulus_Pa, G = params.rod.shear_modulus_Pa;
    const double I_area = std::numbers::pi * std::pow(params.rod.diameter_m, 4) / 64.0;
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
      const double ang = params.springs.first_angle_rad + 2.0 * std::numbers::pi * j / n_springs;
      spring_attach_B[j] = Vec3(params.springs.radius_m * std::cos(ang), params.springs.radius_m * std::sin(ang), 0.0);
    }
    for (int i = 0; i < kNumCables; ++i) {
      const double ang = 0.5 * std::numbers::pi * i;
      hole_B[i] = Vec3(params.cables.hole_radius_m * std::cos(ang), params.cables.hole_radius_m * std::sin(ang), 0.0);
    }
    hole_W.resize(n + 1);
    hole_v_W.resize(n + 1);
    seg_u.resize(n + 2);
    seg_T.resize(n + 2);
    encoder_resolution_rad = 2.0 * std::numbers::pi / std::ldexp(1.0, params.motors.encoder_bits);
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
    return c.mean_mps + c.amplitude_mps * std::sin(2.0 * std::numbers::pi * t / c.period_s) + current_noise_mps;
  }
  /// The current's acceleration for the Froude-Krylov force: the sine's derivative plus the OU drift
  /// (the OU increment itself is white and has no derivative).
  Vec3 current_rate_W(double t) const {
    const auto& c = params.water.current;
    const double w = 2.0 * std::numbers::pi / c.period_s;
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

  void compute_forces() noexcept;

  void substep(double dt) noexcept;

  double energy() const noexcept;

  /// Generalised accelerations from the forces of the last compute_forces(), as substep() applies them,
  /// except that the motors apply the commanded torque: the 1 ms current loop settled, and the
  /// torque-speed line's slope (command / no-load speed, ~1e-3 N m s/rad) left out.
  void accelerations(Eigen::VectorXd& out) const;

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

}  // namespace cdcr::plant
