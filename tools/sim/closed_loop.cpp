#include "tools/sim/closed_loop.hpp"

#include <cmath>
#include <functional>
#include <optional>
#include <random>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "controller/controller.hpp"
#include "supervisor/trajectory.hpp"

namespace cdcr::study {
namespace {

/// The motor bridge's job: cable tension -> output torque, within the motor's limit (clamps counted).
struct MotorConversion {
  double torque_per_newton;
  double limit_Nm;
  Vec4 operator()(const Vec4& tension_N, std::uint64_t& clamps, double& max_torque) const {
    Vec4 torque = tension_N * torque_per_newton;
    for (int i = 0; i < kNumCables; ++i) {
      max_torque = std::max(max_torque, std::abs(torque(i)));
      if (std::abs(torque(i)) > limit_Nm) {
        torque(i) = std::copysign(limit_Nm, torque(i));
        ++clamps;
      }
    }
    return torque;
  }
};

/// One sensor period of the EKF: the IMU sample propagates it (except on the very first sample, which
/// has no interval behind it), the encoders correct it.
void sense(plant::Plant& plant, estimation::TipEkf& ekf, double dt_s, bool predict) noexcept {
  if (predict) ekf.predict(plant.read_imu(), dt_s);
  ekf.correct_encoders(plant.read_motors().angle_rad);
}

bool is_bad(control::UpdateStatus s) {
  return s == control::UpdateStatus::kInvalidInput || s == control::UpdateStatus::kUnreachable ||
         s == control::UpdateStatus::kNotActive;
}

}  // namespace

std::string RunSpec::rate_name() const {
  return period_s >= 0.01 ? fmt::format("{:g}s", period_s) : fmt::format("{:g}Hz", 1.0 / period_s);
}

std::string RunSpec::label() const {
  return fmt::format("{} {} {} {} {}", controller, trajectory, condition_name(), feedback_name(), rate_name());
}

struct ClosedLoopStudy::Start {
  plant::Plant plant;
  std::optional<estimation::TipEkf> ekf;
};

ClosedLoopStudy::ClosedLoopStudy(StudyConfig config) : config_(std::move(config)), model_(config_.model) {
  config_.plant.validate();
  config_.estimator.validate();
  config_.study.validate();
}

const ClosedLoopStudy::Start& ClosedLoopStudy::start_for(const RunSpec& spec) {
  const std::string key = fmt::format("{}|{}|{}", spec.trajectory, spec.water, spec.feedback == Feedback::kEstimate);
  if (auto it = starts_.find(key); it != starts_.end()) return *it->second;

  plant::PlantParams params = config_.plant;
  params.water.enabled = spec.water;
  auto start = std::make_shared<Start>(Start{plant::Plant(params, config_.study.seed), std::nullopt});
  start->plant.reset();
  if (spec.feedback == Feedback::kEstimate) {
    start->ekf.emplace(config_.estimator, model_);
    start->ekf->reset(start->plant.tip_truth().p_WT_m, Vec3::Zero());
  }
  const StudySettings& st = config_.study;
  if (!st.literal_start) {
    const auto trajectory = supervisor::make_trajectory(spec.trajectory, st.duration_s);
    Vec3 q_from, q_to;
    const Vec3 target = trajectory->sample(0.0).p_m + st.start_offset_m;
    if (!model_.configuration_from_tip(start->plant.tip_truth().p_WT_m, q_from) ||
        !model_.configuration_from_tip(target, q_to))
      throw std::invalid_argument(fmt::format("trajectory {}: start point ({:.2f}, {:.2f}, {:.2f}) cm is outside the robot's workspace",
                                              spec.trajectory, target.x() * kCmPerM, target.y() * kCmPerM,
                                              target.z() * kCmPerM));
    const auto warmup_ptr = supervisor::make_configuration_blend(model_, q_from, q_to, st.warmup_ramp_s, st.warmup_hold_s);
    const supervisor::Trajectory& warmup = *warmup_ptr;
    // The warm-up is set-up, not part of any comparison: always the default PID, whatever the
    // configuration sweeps, so every run of a group starts from the same state.
    auto pid = control::make_controller("pid");
    pid->configure(model_, YAML::Node(YAML::NodeType::Map));
    const MotorConversion motors{params.motors.spool_radius_m / st.motor_efficiency, params.motors.torque_limit_Nm};
    std::uint64_t clamps = 0;
    double max_torque = 0;
    const int steps = static_cast<int>(std::round(warmup.duration_s() / st.sensor_period_s));
    control::ControlOutput out;
    for (int k = 0; k < steps; ++k) {
      const double t = k * st.sensor_period_s;
      const TipState truth = start->plant.tip_truth();
      if (start->ekf) sense(start->plant, *start->ekf, st.sensor_period_s, true);
      const control::ControlInput in{t, truth.p_WT_m, truth.v_WT_mps, warmup.sample(t)};
      if (k == 0) pid->activate(in, nullptr);
      pid->update(in, st.sensor_period_s, out);
      start->plant.set_torque_command(motors(out.tension_N, clamps, max_torque));
      start->plant.step(st.sensor_period_s);
    }
    const double miss_cm = (start->plant.tip_truth().p_WT_m - target).norm() * kCmPerM;
    spdlog::debug("warm-up {}: tip {:.3f} cm from the start point after {:.1f} s, max torque {:.2f} N m", key,
                  miss_cm, warmup.duration_s(), max_torque);
    if (miss_cm > 1.0)
      spdlog::warn("warm-up {}: the tip is {:.2f} cm from the start point (expected < 1 cm)", key, miss_cm);
  }
  return *starts_.emplace(key, std::move(start)).first->second;
}

RunResult ClosedLoopStudy::run(const RunSpec& spec, bool keep_samples) {
  const StudySettings& st = config_.study;
  const auto trajectory = supervisor::make_trajectory(spec.trajectory, st.duration_s);
  auto controller = control::make_controller(spec.controller);
  controller->configure(model_, config_.controllers);

  const Start& start = start_for(spec);
  plant::Plant plant = start.plant;
  std::optional<estimation::TipEkf> ekf;
  if (start.ekf) ekf.emplace(*start.ekf);

  const int sensor_per_control = sensor_periods_per_control(spec.period_s, st.sensor_period_s);
  if (sensor_per_control == 0)
    throw std::invalid_argument(fmt::format("period {} s is not a whole multiple of the sensor period {} s",
                                            spec.period_s, st.sensor_period_s));
  const int steps = static_cast<int>(std::round(st.duration_s / st.sensor_period_s)) + 1;

  // Common random numbers: every controller of a group sees the same sensor noise (the plant's own
  // noise comes from the shared warm-up snapshot), so differences between controllers are theirs.
  RunSpec group = spec;
  group.controller.clear();
  std::mt19937_64 rng(st.seed ^ std::hash<std::string>{}(group.label()));
  std::normal_distribution<double> unit;
  auto noise3 = [&](double sigma) { return Vec3(sigma * unit(rng), sigma * unit(rng), sigma * unit(rng)); };

  const MotorConversion motors{plant.params().motors.spool_radius_m / st.motor_efficiency,
                               plant.params().motors.torque_limit_Nm};
  RunResult result;
  result.spec = spec;
  std::vector<double> times, errors_cm;
  std::vector<Vec4> commands;
  times.reserve(steps);
  errors_cm.reserve(steps);
  commands.reserve(steps / sensor_per_control + 1);
  if (keep_samples) result.samples.reserve(steps);
  double ekf_error_sum = 0;
  control::ControlOutput out;

  for (int k = 0; k < steps; ++k) {
    const double t = k * st.sensor_period_s;
    const TipState truth = plant.tip_truth();
    if (plant.diverged()) {
      result.diverged = true;
      result.diverged_at_s = t;
      spdlog::warn("{}: the plant diverged at t = {:.3f} s; the run stops there", spec.label(), t);
      break;
    }
    Vec3 p_fb, v_fb;
    if (ekf) {
      sense(plant, *ekf, st.sensor_period_s, k > 0);
      p_fb = ekf->position_m();
      v_fb = ekf->velocity_mps();
      const double e = (p_fb - truth.p_WT_m).norm() * kCmPerM;
      ekf_error_sum += e;
      result.ekf_peak_error_cm = std::max(result.ekf_peak_error_cm, e);
    } else {
      p_fb = truth.p_WT_m + noise3(st.truth_position_noise_m);
      v_fb = truth.v_WT_mps + noise3(st.truth_velocity_noise_mps);
    }
    const ReferenceSample ref = trajectory->sample(t);
    if (k % sensor_per_control == 0) {
      const control::ControlInput in{t, p_fb, v_fb, ref};
      if (k == 0) controller->activate(in, nullptr);
      const control::UpdateStatus status = controller->update(in, spec.period_s, out);
      if (status == control::UpdateStatus::kTensionSaturated) ++result.saturated_updates;
      if (is_bad(status)) ++result.bad_updates;
      plant.set_torque_command(motors(out.tension_N, result.torque_clamps, result.max_torque_Nm));
      commands.push_back(out.tension_N);
      const control::ControllerState state = controller->export_state();
      if (state.has_weights) result.max_weight_norm = std::max(result.max_weight_norm, state.weights.norm());
    }
    times.push_back(t);
    errors_cm.push_back((ref.p_m - truth.p_WT_m).norm() * kCmPerM);
    if (keep_samples)
      result.samples.push_back({t, ref.p_m, truth.p_WT_m, p_fb, out.tension_N, plant.cable_tension_N(),
                                out.task_force_N, out.nn_estimate_N});
    plant.step(st.sensor_period_s);
  }
  result.metrics = compute_metrics(times, errors_cm, commands, st.convergence_band_cm);
  if (ekf && !times.empty()) result.ekf_mean_error_cm = ekf_error_sum / static_cast<double>(times.size());
  if (result.bad_updates > 0)
    spdlog::warn("{}: {} controller updates rejected their input", spec.label(), result.bad_updates);
  if (result.torque_clamps > 0)
    spdlog::warn("{}: {} torque commands clamped at {} N m", spec.label(), result.torque_clamps,
                 motors.limit_Nm);
  return result;
}

}  // namespace cdcr::study
