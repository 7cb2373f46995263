#include "plant/plant_impl.hpp"

#include <memory>
#include <vector>

namespace cdcr::plant {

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
