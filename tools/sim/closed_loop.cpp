#include "tools/sim/closed_loop.hpp"

#include <bit>
#include <cmath>
#include <functional>
#include <optional>
#include <random>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "controller/controller.hpp"
#include "estimator/collocated_feedback.hpp"
#include "supervisor/trajectory.hpp"
#include "tools/sim/nominal_plant.hpp"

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

/// One sensor period of everything between the plant's sensors and the controller: the sensors are
/// read once, the EKF (estimate feedback) propagates on the IMU (except on the very first sample, which
/// has no interval behind it) and corrects on the encoders, and the collocated feedback takes the
/// encoders and the absolute tip (truth + noise, the EKF's, or the IMU orientation's).
struct FeedbackChain {
  FeedbackChain(const StudyConfig& config, const model::NominalModel& nominal, bool estimate, const Vec3& p0_WT_m)
      : model(&nominal) {
    if (estimate) {
      ekf.emplace(config.estimator, nominal);
      ekf->reset(p0_WT_m, Vec3::Zero());
    }
    if (config.feedback.collocated) collocated.emplace(config.feedback, nominal);
  }

  const model::NominalModel* model;
  std::optional<estimation::TipEkf> ekf;
  std::optional<estimation::CollocatedFeedback> collocated;  ///< empty: the loop is closed on p_abs
  Vec3 p_abs_m = Vec3::Zero(), v_abs_mps = Vec3::Zero();     ///< the absolute tip of the last period
  MotorReading motors;                                       ///< the encoders of the last period

  /// `truth_p`/`truth_v`: the true tip with the study's noise (used when there is no EKF).
  void sense(SimPlant& plant, double dt_s, bool predict, const Vec3& truth_p, const Vec3& truth_v) noexcept {
    motors = plant.read_motors();
    const std::optional<ImuSample> imu = plant.read_imu();  // check_run(): an EKF only on a plant with an IMU
    if (ekf && imu) {
      if (predict) ekf->predict(*imu, dt_s);
      ekf->correct_encoders(motors.angle_rad);
      p_abs_m = ekf->position_m();
      v_abs_mps = ekf->velocity_mps();
    } else {
      p_abs_m = truth_p;
      v_abs_mps = truth_v;
    }
    if (!collocated) return;
    const Vec4 lengths_m = collocated->cable_lengths_m(motors.angle_rad);
    const Vec3* absolute = &p_abs_m;
    Vec3 p_chosen;
    if (ekf && imu)
      absolute = estimation::absolute_tip(collocated->params(), *model, p_abs_m, true, &imu->q_WB, lengths_m, p_chosen)
                     ? &p_chosen
                     : nullptr;
    collocated->update(lengths_m, collocated->cable_rates_mps(motors.speed_radps), absolute, dt_s);
  }
  Vec3 position_m() const noexcept { return collocated ? collocated->position_m() : p_abs_m; }
  Vec3 velocity_mps() const noexcept { return collocated ? collocated->velocity_mps() : v_abs_mps; }
};

bool is_bad(control::UpdateStatus s) {
  return s == control::UpdateStatus::kInvalidInput || s == control::UpdateStatus::kUnreachable ||
         s == control::UpdateStatus::kNotActive;
}

}  // namespace

std::string RunSpec::rate_name() const {
  return period_s >= 0.01 ? fmt::format("{:g}s", period_s) : fmt::format("{:g}Hz", 1.0 / period_s);
}

std::string RunSpec::label() const {
  // The physical plant's label is unchanged: it seeds the run's sensor noise.
  return fmt::format("{} {} {} {} {}{}", controller, trajectory, condition_name(), feedback_name(), rate_name(),
                     plant == PlantKind::kNominal ? " nominal" : "");
}

void check_run(const RunSpec& spec) {
  if (spec.plant != PlantKind::kNominal) return;
  if (spec.water)
    throw std::invalid_argument("--plant nominal: condition 'water' is not available (the nominal plant has no water "
                                "model; its lumped disturbance stands for the environment): use air");
  if (spec.feedback == Feedback::kEstimate)
    throw std::invalid_argument("--plant nominal: feedback 'estimate' is not available (the nominal plant has no IMU "
                                "for the EKF): use truth");
}

struct ClosedLoopStudy::Start {
  std::unique_ptr<SimPlant> plant;
  FeedbackChain feedback;
};

ClosedLoopStudy::ClosedLoopStudy(StudyConfig config) : config_(std::move(config)), model_(config_.model) {
  config_.plant.validate();
  config_.estimator.validate();
  config_.feedback.validate();
  config_.nominal_plant.validate();
  config_.study.validate();
}

std::unique_ptr<SimPlant> ClosedLoopStudy::make_plant(const RunSpec& spec) const {
  check_run(spec);
  if (spec.plant == PlantKind::kNominal)
    return std::make_unique<NominalPlant>(model_, config_.nominal_plant, config_.plant.motors,
                                          config_.study.motor_efficiency, config_.study.seed);
  plant::PlantParams params = config_.plant;
  params.water.enabled = spec.water;
  return std::make_unique<PhysicalPlant>(params, config_.study.seed);
}

const ClosedLoopStudy::Start& ClosedLoopStudy::start_for(const RunSpec& spec) {
  const std::string key = fmt::format("{}|{}|{}|{}", spec.trajectory, spec.water, spec.feedback == Feedback::kEstimate,
                                      spec.plant_name());
  if (auto it = starts_.find(key); it != starts_.end()) return *it->second;

  std::unique_ptr<SimPlant> plant = make_plant(spec);
  const Vec3 p0_WT_m = plant->tip_truth().p_WT_m;
  auto start = std::make_shared<Start>(
      Start{std::move(plant), FeedbackChain(config_, model_, spec.feedback == Feedback::kEstimate, p0_WT_m)});
  const StudySettings& st = config_.study;
  if (!st.literal_start) {
    const auto trajectory = supervisor::make_trajectory(spec.trajectory, st.duration_s);
    Vec3 q_from, q_to;
    const Vec3 offset_m = spec.plant == PlantKind::kNominal ? config_.nominal_plant.start_offset_m : st.start_offset_m;
    const Vec3 target = trajectory->sample(0.0).p_m + offset_m;
    if (!model_.configuration_from_tip(start->plant->tip_truth().p_WT_m, q_from) ||
        !model_.configuration_from_tip(target, q_to))
      throw std::invalid_argument(fmt::format("trajectory {}: start point ({:.2f}, {:.2f}, {:.2f}) cm is outside the robot's workspace",
                                              spec.trajectory, target.x() * kCmPerM, target.y() * kCmPerM,
                                              target.z() * kCmPerM));
    const auto warmup_ptr = supervisor::make_configuration_blend(model_, q_from, q_to, st.warmup_ramp_s, st.warmup_hold_s);
    const supervisor::Trajectory& warmup = *warmup_ptr;
    // The warm-up is set-up, not part of any comparison: always one controller at its default gains,
    // whatever the configuration sweeps, so every run of a group starts from the same state.
    auto warmup_controller = control::make_controller(st.warmup_controller);
    warmup_controller->configure(model_, control::ControllersParams{});
    const MotorConversion motors{start->plant->spool_radius_m() / st.motor_efficiency, start->plant->torque_limit_Nm()};
    std::uint64_t clamps = 0;
    double max_torque = 0;
    const int steps = static_cast<int>(std::round(warmup.duration_s() / st.sensor_period_s));
    control::ControlOutput out;
    for (int k = 0; k < steps; ++k) {
      const double t = k * st.sensor_period_s;
      // The warm-up closes the loop on the same feedback as the run, so the run starts with its
      // correction settled (noise-free truth: the warm-up draws none of the run's noise).
      SimPlant& warm = *start->plant;
      const TipState truth = warm.tip_truth();
      FeedbackChain& fb = start->feedback;
      fb.sense(warm, st.sensor_period_s, true, truth.p_WT_m, truth.v_WT_mps);
      const control::ControlInput in{t, fb.position_m(), fb.velocity_mps(), warmup.sample(t)};
      if (k == 0) warmup_controller->activate(in, nullptr);
      warmup_controller->update(in, st.sensor_period_s, out);
      warm.set_torque_command(motors(out.tension_N, clamps, max_torque));
      warm.step(st.sensor_period_s);
    }
    const double miss_cm = (start->plant->tip_truth().p_WT_m - target).norm() * kCmPerM;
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
  const std::unique_ptr<SimPlant> plant_copy = start.plant->clone();
  SimPlant& plant = *plant_copy;
  FeedbackChain feedback = start.feedback;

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

  const MotorConversion motors{plant.spool_radius_m() / st.motor_efficiency, plant.torque_limit_Nm()};
  RunResult result;
  result.spec = spec;
  std::vector<double> times, errors_cm;
  std::vector<Vec4> commands;
  times.reserve(steps);
  errors_cm.reserve(steps);
  commands.reserve(steps / sensor_per_control + 1);
  if (keep_samples) result.samples.reserve(steps);
  double ekf_error_sum = 0, feedback_error_sum = 0;
  control::ControlOutput out;
  // RunSpec::commands_stop_s: the bridge's logic applies the controller's commands, then its failsafe.
  constexpr std::uint32_t kControllerId = 0x80000001u;
  std::optional<bridge::BridgeLogic> bridge_logic;
  if (spec.commands_stop_s >= 0.0) {
    bridge::BridgeParams bp = spec.bridge;
    bp.spool_radius_m = plant.spool_radius_m();
    bp.motor_efficiency = st.motor_efficiency;
    bp.torque_limit_Nm = plant.torque_limit_Nm();
    bridge_logic.emplace(bp);
    bridge_logic->set_decision({kControllerId, 0, 1, false});
  }
  std::uint64_t cycle = 0;
  Vec4 applied_N = Vec4::Zero();

  for (int k = 0; k < steps; ++k) {
    const double t = k * st.sensor_period_s;
    const TipState truth = plant.tip_truth();
    if (plant.diverged()) {
      result.diverged = true;
      result.diverged_at_s = t;
      spdlog::warn("{}: the plant diverged at t = {:.3f} s; the run stops there", spec.label(), t);
      break;
    }
    const Vec3 p_noisy = truth.p_WT_m + noise3(st.truth_position_noise_m);
    const Vec3 v_noisy = truth.v_WT_mps + noise3(st.truth_velocity_noise_mps);
    feedback.sense(plant, st.sensor_period_s, k > 0, p_noisy, v_noisy);
    const Vec3 p_fb = feedback.position_m(), v_fb = feedback.velocity_mps();
    if (feedback.ekf) {
      const double e = (feedback.p_abs_m - truth.p_WT_m).norm() * kCmPerM;
      ekf_error_sum += e;
      result.ekf_peak_error_cm = std::max(result.ekf_peak_error_cm, e);
    }
    const double fb_error_cm = (p_fb - truth.p_WT_m).norm() * kCmPerM;
    feedback_error_sum += fb_error_cm;
    result.feedback_peak_error_cm = std::max(result.feedback_peak_error_cm, fb_error_cm);
    const ReferenceSample ref = trajectory->sample(t);
    if (k % sensor_per_control == 0) {
      const control::ControlInput in{t, p_fb, v_fb, ref};
      if (k == 0) controller->activate(in, nullptr);
      const control::UpdateStatus status = controller->update(in, spec.period_s, out);
      if (status == control::UpdateStatus::kTensionSaturated) ++result.saturated_updates;
      if (is_bad(status)) ++result.bad_updates;
      if (bridge_logic) {
        ++cycle;
        bridge::Cable4 angle{}, speed{};
        for (int i = 0; i < kNumCables; ++i) {
          angle[i] = feedback.motors.angle_rad(i);
          speed[i] = feedback.motors.speed_radps(i);
        }
        bridge_logic->set_motor_feedback(angle, speed);
        if (t < spec.commands_stop_s) {
          bridge::CableCommand cmd;
          cmd.controller_id = kControllerId;
          cmd.cycle = cycle;
          cmd.role = bridge::kRoleActive;
          for (int i = 0; i < kNumCables; ++i) cmd.tension_N[i] = out.tension_N(i);
          for (int i = 0; i < 3; ++i) cmd.task_force_N[i] = out.task_force_N(i);
          bridge_logic->offer(cmd);
        }
        const bridge::CycleOutput& o = bridge_logic->complete(cycle, t);
        Vec4 torque;
        for (int i = 0; i < kNumCables; ++i) {
          torque(i) = o.torque_Nm[i];
          applied_N(i) = o.tension_N[i];
          result.max_torque_Nm = std::max(result.max_torque_Nm, std::abs(torque(i)));
        }
        result.torque_clamps += static_cast<std::uint64_t>(std::popcount(o.clamped_mask));
        plant.set_torque_command(torque);
      } else {
        plant.set_torque_command(motors(out.tension_N, result.torque_clamps, result.max_torque_Nm));
        applied_N = out.tension_N;
      }
      commands.push_back(applied_N);
      const control::ControllerState state = controller->export_state();
      if (state.has_weights) result.max_weight_norm = std::max(result.max_weight_norm, state.weights.norm());
    }
    times.push_back(t);
    errors_cm.push_back((ref.p_m - truth.p_WT_m).norm() * kCmPerM);
    if (keep_samples)
      result.samples.push_back({t, ref.p_m, truth.p_WT_m, p_fb, applied_N, plant.cable_tension_N(),
                                out.task_force_N, out.nn_estimate_N});
    plant.step(st.sensor_period_s);
  }
  result.metrics = compute_metrics(times, errors_cm, commands, st.convergence_band_cm);
  if (!times.empty()) {
    if (feedback.ekf) result.ekf_mean_error_cm = ekf_error_sum / static_cast<double>(times.size());
    result.feedback_mean_error_cm = feedback_error_sum / static_cast<double>(times.size());
  }
  if (result.bad_updates > 0)
    spdlog::warn("{}: {} controller updates rejected their input", spec.label(), result.bad_updates);
  if (result.torque_clamps > 0)
    spdlog::warn("{}: {} torque commands clamped at {} N m", spec.label(), result.torque_clamps,
                 motors.limit_Nm);
  return result;
}

}  // namespace cdcr::study
