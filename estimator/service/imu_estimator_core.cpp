// The estimator service's logic without DDS: its configuration and ImuEstimatorCore (the EKF, the
// truth source, the collocated feedback on each cycle's samples). The DDS side is imu_estimator.cpp.
#include "estimator/service/imu_estimator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <spdlog/spdlog.h>

#include "config/archive.hpp"

namespace cdcr::estimation {
namespace {

constexpr double kGravity_mps2 = 9.81;   // as the EKF's prediction (estimator/tip_ekf.cpp)

ImuSample to_sample(const msg::ImuRaw& raw) noexcept {
  ImuSample s;
  s.t_s = raw.t_s();
  s.counter = raw.counter();
  s.specific_force_B_mps2 = vec3(raw.specific_force_B_mps2());
  s.rate_of_turn_B_radps = vec3(raw.rate_of_turn_B_radps());
  s.q_WB = Quat(raw.q_WB()[0], raw.q_WB()[1], raw.q_WB()[2], raw.q_WB()[3]);
  return s;
}

}  // namespace

ImuEstimatorConfig ImuEstimatorConfig::from_config(const config::ConfigFile& file) {
  ImuEstimatorConfig c;
  c.settings = config::read_params<ImuEstimatorSettings>(file.section("imu_estimator"));
  c.ekf = config::read_params<EkfParams>(file.section("estimator"));
  c.feedback = config::read_params<CollocatedParams>(file.section("feedback"));
  c.model = config::read_params<model::NominalParams>(file.section("model"));
  return c;
}

std::string ImuEstimatorConfig::print() const {
  return config::ConfigPrinter()
      .add("imu_estimator", settings, "cdcr-imu-estimator's own settings (estimator/service/imu_estimator.hpp)")
      .add("estimator", ekf, "the tip EKF (estimator/tip_ekf.hpp)")
      .add("feedback", feedback, "what the controllers close their loop on (estimator/collocated_feedback.hpp)")
      .add("model", model, "the controllers' nominal model (model/nominal_model.hpp)")
      .text();
}

ImuEstimatorCore::ImuEstimatorCore(const ImuEstimatorConfig& config)
    : config_(config), model_(config.model), ekf_(config.ekf, model_), rng_(config.settings.seed) {
  ekf_.reset(rest_tip_m(), Vec3::Zero());
  if (config_.feedback.collocated) feedback_.emplace(config_.feedback, model_);
}

void ImuEstimatorCore::restart() noexcept {
  ekf_.reset(rest_tip_m(), Vec3::Zero());
  if (feedback_) feedback_->reset();
  have_last_motor_t_ = false;
  initialised_ = false;
  settling_ = false;
  velocity_pending_ = false;
  settle_applied_ = 0;
  settle_under_gate_ = 0;
  have_last_imu_t_ = false;
}

void ImuEstimatorCore::initialise_from(const msg::MotorState& motor) noexcept {
  // A plant that starts straight at rest is where reset() put the filter. A (re)started estimator
  // joining a running system is not: the tip is bent away and may move at tens of cm/s. From the
  // rest pose (or from the cable lengths' tip at rest, with the at-rest prior) the innovations are
  // far beyond the gate, corrections get gated (forced only every max_consecutive_gated) while the
  // covariance shrinks, and the filter locks itself out (NIS in the thousands). So: the position
  // from the cable lengths through the nominal model (no ground truth involved), zero velocity with
  // a prior wide enough for the robot's speed, corrections ungated until the filter agrees with
  // them again, and no TIP_VALID meanwhile (the controllers hold, the bridge holds the tensions).
  const Vec3 p = cable_tip_m(motor);
  if (!p.allFinite()) return;   // not a usable first motor state: wait for the next
  initialised_ = true;
  if ((p - rest_tip_m()).norm() <= config_.settings.join_offset_m) return;
  begin_settling(p, motor.t_s());
  ++counters_.joined_running_total;
}

void ImuEstimatorCore::begin_settling(const Vec3& p_WT_m, double t_s) noexcept {
  ekf_.reset(p_WT_m, Vec3::Zero(), config_.settings.join_position_sigma_m, config_.settings.join_velocity_sigma_mps);
  settling_ = true;
  settle_applied_ = 0;
  settle_under_gate_ = 0;
  velocity_pending_ = true;
  velocity_cycles_ = 0;
  velocity_p0_m_ = p_WT_m;
  velocity_dv_mps_.setZero();
  velocity_dp_m_.setZero();
  velocity_t0_s_ = velocity_t_s_ = t_s;
}

Vec3 ImuEstimatorCore::cable_tip_m(const msg::MotorState& motor) const noexcept {
  const Vec4 lengths = vec4(motor.cable_length_m());
  if (!lengths.allFinite()) return Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  return model_.tip_position(model_.configuration_from_cable_lengths(lengths));
}

void ImuEstimatorCore::track_join_velocity(const msg::MotorState* motor, bool have_a, const Vec3& a_W) noexcept {
  // The EKF alone learns the velocity only slowly after a join: its cable-length noise covers the
  // nominal model's error (millimetres), so differences of successive positions weigh little. But
  // that error is a bias that changes slowly with the bend; over a few cycles the change of the
  // cable lengths' tip is precise. With the IMU's accelerations integrated alongside,
  //   p(t) - p0 = v0 (t - t0) + dp(t),   v(t) = v0 + dv(t),
  // so the velocity at the window's end follows without assuming it constant.
  const Vec3 p = motor != nullptr ? cable_tip_m(*motor) : Vec3::Zero();
  if (motor == nullptr || !have_a || !p.allFinite() || !(motor->t_s() > velocity_t_s_)) {
    // A gap (or a time that does not advance): start the window again from here.
    if (motor != nullptr && p.allFinite()) {
      velocity_cycles_ = 0;
      velocity_p0_m_ = p;
      velocity_dv_mps_.setZero();
      velocity_dp_m_.setZero();
      velocity_t0_s_ = velocity_t_s_ = motor->t_s();
    }
    return;
  }
  const double dt_s = motor->t_s() - velocity_t_s_;
  velocity_dp_m_ += velocity_dv_mps_ * dt_s + 0.5 * dt_s * dt_s * a_W;
  velocity_dv_mps_ += dt_s * a_W;
  velocity_t_s_ = motor->t_s();
  if (++velocity_cycles_ < config_.settings.join_velocity_cycles) return;
  const double span_s = velocity_t_s_ - velocity_t0_s_;
  const Vec3 v0 = (p - velocity_p0_m_ - velocity_dp_m_) / span_s;
  const Vec3 v = v0 + velocity_dv_mps_;
  velocity_pending_ = false;
  // A velocity far beyond the prior is not a tip speed but a bad window (the nominal model's inverse
  // is ill-conditioned in an extreme bend, stale motor states): keep the EKF's own velocity then.
  if (!v.allFinite() || v.norm() > 3.0 * config_.settings.join_velocity_sigma_mps) {
    ++counters_.join_velocity_rejected_total;
    return;
  }
  // The position from the same lengths (what the correction would pull to); the velocity as known as
  // at a start at rest.
  ekf_.reset(p, v, config_.settings.join_position_sigma_m, config_.ekf.initial_velocity_sigma_mps);
  ++counters_.join_velocity_inits_total;
}

Vec3 ImuEstimatorCore::rest_tip_m() const noexcept {
  return model_.tip_position(Vec3(0.0, 0.0, model_.params().rest_length_m));
}

void ImuEstimatorCore::compute_ekf(std::uint64_t cycle, const msg::ImuRaw* imu, const msg::MotorState* motor,
                                   msg::TipState& out) noexcept {
  std::uint32_t flags = 0;
  Vec3 a_W = Vec3::Zero();   // no IMU sample: no measured acceleration to publish
  if (imu != nullptr) {
    const ImuSample sample = to_sample(*imu);
    // dt from consecutive IMU times; the first sample has no interval behind it (tools/sim's sense()).
    if (have_last_imu_t_) ekf_.predict(sample, sample.t_s - last_imu_t_s_);
    have_last_imu_t_ = true;
    last_imu_t_s_ = sample.t_s;
    // What the IMU says the tip accelerates at: a_W = R_WB (f_B - b_a) + g_W, with the filter's bias.
    const Quat q = sample.q_WB.norm() > 0.5 ? sample.q_WB.normalized() : Quat::Identity();
    a_W = q * (sample.specific_force_B_mps2 - ekf_.accel_bias_mps2()) + Vec3(0.0, 0.0, -kGravity_mps2);
    if (!a_W.allFinite()) a_W.setZero();
  } else {
    flags |= msg::TIP_IMU_STALE;
    ++counters_.imu_stale_total;
  }
  const bool joined_now = motor != nullptr && !initialised_;
  if (joined_now) initialise_from(*motor);
  if (velocity_pending_ && !joined_now) track_join_velocity(motor, imu != nullptr, a_W);
  if (motor != nullptr) {
    const CorrectionStatus c =
        ekf_.correct_cable_lengths(vec4(motor->cable_length_m()), settling_ ? Gate::kOff : Gate::kOn);
    if (c != CorrectionStatus::kApplied) {
      flags |= msg::TIP_REJECTED_UPDATE;
      ++counters_.corrections_rejected_total;
      if (c == CorrectionStatus::kGated && ekf_.last_nis() > config_.settings.rejoin_nis) {
        // Run away (the gate's forced corrections, with an over-confident covariance, only nudge
        // it): start over from the cable lengths, as at a join.
        const Vec3 p = cable_tip_m(*motor);
        if (p.allFinite()) {
          begin_settling(p, motor->t_s());
          ++counters_.rejoins_total;
        }
      }
    } else if (settling_) {
      ++counters_.settling_ungated_total;
      // The NIS is of the innovation before this correction: under the gate means the filter
      // predicted the measurement as well as a settled one would.
      settle_under_gate_ = ekf_.last_nis() <= config_.ekf.gate_chi2 ? settle_under_gate_ + 1 : 0;
      if (settle_applied_ < config_.settings.settle_window_corrections) ++settle_applied_;
      if (!velocity_pending_ && settle_applied_ >= config_.settings.settle_window_corrections &&
          settle_under_gate_ >= config_.settings.settle_nis_count) {
        settling_ = false;
        ++counters_.settled_total;
      }
    }
  } else {
    flags |= msg::TIP_ENCODER_STALE;
    ++counters_.encoder_stale_total;
  }
  const Vec3 p = ekf_.position_m(), v = ekf_.velocity_mps();
  if (!initialised_)
    ++counters_.uninitialised_cycles_total;
  else if (settling_)
    ++counters_.settling_cycles_total;
  else if (p.allFinite() && v.allFinite())
    flags |= msg::TIP_VALID;
  out.header().cycle(cycle);
  out.header().origin_stamp_ns(imu != nullptr ? imu->header().stamp_ns()
                                              : (motor != nullptr ? motor->header().origin_stamp_ns() : 0));
  out.t_s(imu != nullptr ? imu->t_s() : (motor != nullptr ? motor->t_s() : last_.t_s()));
  put(out.p_WT_m(), p);
  put(out.v_WT_mps(), v);
  put(out.a_WT_mps2(), a_W);
  const StateCov& P = ekf_.covariance();
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) out.cov_pv()[r][c] = P(r, c);
  out.status_flags(flags);
  publish_feedback(imu, motor, out);
  ++counters_.cycles_total;
  last_ = out;
}

void ImuEstimatorCore::publish_feedback(const msg::ImuRaw* imu, const msg::MotorState* motor,
                                        msg::TipState& out) noexcept {
  out.p_tip_estimate_WT_m() = out.p_WT_m();
  out.v_tip_estimate_WT_mps() = out.v_WT_mps();
  if (!feedback_ || motor == nullptr) {
    // No new encoders: the last feedback again (the estimate until there was one).
    if (feedback_ && feedback_->has_fast_path()) {
      put(out.p_WT_m(), feedback_->position_m());
      put(out.v_WT_mps(), feedback_->velocity_mps());
    }
    return;
  }
  // The bridge's cable lengths (what the EKF corrects with too) and the rates its motor speeds give.
  const Vec4 lengths = vec4(motor->cable_length_m());
  const Vec4 rates = feedback_->cable_rates_mps(vec4(motor->speed_radps()));
  // The absolute tip: a valid estimate only (a settling or uninitialised EKF is the cable lengths'
  // tip, which would correct the kinematics with themselves).
  const bool estimate_valid = (out.status_flags() & msg::TIP_VALID) != 0;
  Vec3 absolute = vec3(out.p_WT_m());
  bool have_absolute = estimate_valid;
  if (imu != nullptr && config_.settings.source == ImuEstimatorSettings::Source::kEkf) {
    const ImuSample sample = to_sample(*imu);
    have_absolute = absolute_tip(config_.feedback, model_, vec3(out.p_WT_m()), estimate_valid, &sample.q_WB, lengths,
                                 absolute);
  }
  // dt between encoder samples; the first has none behind it (the correction is set outright then).
  const double dt_s = have_last_motor_t_ ? motor->t_s() - last_motor_t_s_ : 1e-3;
  have_last_motor_t_ = true;
  last_motor_t_s_ = motor->t_s();
  const FeedbackStatus status = feedback_->update(lengths, rates, have_absolute ? &absolute : nullptr,
                                                  dt_s > 0.0 ? dt_s : 1e-3);
  if (status == FeedbackStatus::kMismatchRefused) {
    out.status_flags(out.status_flags() | msg::TIP_ABSOLUTE_REFUSED);
    ++counters_.absolute_refused_total;
  }
  if (!feedback_->has_fast_path()) return;
  put(out.p_WT_m(), feedback_->position_m());
  put(out.v_WT_mps(), feedback_->velocity_mps());
}

void ImuEstimatorCore::compute_truth(std::uint64_t cycle, const msg::GroundTruth* truth, const msg::MotorState* motor,
                                     msg::TipState& out) noexcept {
  const ImuEstimatorSettings& s = config_.settings;
  std::uint32_t flags = 0;
  if (truth != nullptr) {
    for (int i = 0; i < 3; ++i) {
      out.p_WT_m()[i] = truth->p_WT_m()[i] + s.truth_position_noise_m * unit_(rng_);
      out.v_WT_mps()[i] = truth->v_WT_mps()[i] + s.truth_velocity_noise_mps * unit_(rng_);
      out.a_WT_mps2()[i] = truth->a_WT_mps2()[i];
    }
    out.t_s(truth->t_s());
    out.header().origin_stamp_ns(truth->header().stamp_ns());
    for (auto& row : out.cov_pv()) row.fill(0.0);
    for (int i = 0; i < 3; ++i) {
      out.cov_pv()[i][i] = s.truth_position_noise_m * s.truth_position_noise_m;
      out.cov_pv()[i + 3][i + 3] = s.truth_velocity_noise_mps * s.truth_velocity_noise_mps;
    }
  } else {
    // Nothing to measure with: the last state again, marked.
    const msg::TipState previous = last_;
    out = previous;
    if (motor != nullptr) out.t_s(motor->t_s());
    out.header().origin_stamp_ns(motor != nullptr ? motor->header().origin_stamp_ns() : 0);
    flags |= msg::TIP_IMU_STALE;
    ++counters_.imu_stale_total;
  }
  if (motor == nullptr) {
    flags |= msg::TIP_ENCODER_STALE;
    ++counters_.encoder_stale_total;
  }
  if (truth != nullptr || (last_.status_flags() & msg::TIP_VALID) != 0) flags |= msg::TIP_VALID;
  out.header().cycle(cycle);
  out.status_flags(flags);
  if (truth == nullptr) {
    // The held sample's estimate, not its feedback.
    out.p_WT_m() = last_.p_tip_estimate_WT_m();
    out.v_WT_mps() = last_.v_tip_estimate_WT_mps();
  }
  publish_feedback(nullptr, motor, out);
  ++counters_.cycles_total;
  last_ = out;
}

void encoder_state_from_raw(const msg::MotorRaw& raw, double rest_length_m, double spool_radius_m,
                            msg::MotorState& out) noexcept {
  out.header() = raw.header();
  out.header().origin_stamp_ns(raw.header().stamp_ns());   // as the bridge: the encoders' sample
  out.t_s(raw.t_s());
  for (std::uint32_t i = 0; i < msg::NUM_CABLES; ++i) {
    out.angle_rad()[i] = raw.angle_rad()[i];
    out.speed_radps()[i] = raw.speed_radps()[i];
    out.torque_Nm()[i] = raw.torque_Nm()[i];
    out.cable_length_m()[i] = rest_length_m - spool_radius_m * raw.angle_rad()[i];
  }
  out.fault_flags(raw.drive_fault_flags());
}

}  // namespace cdcr::estimation
