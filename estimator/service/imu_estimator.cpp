#include "estimator/service/imu_estimator.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include "services/config.hpp"
#include "services/record_batch.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::estimation {
namespace {

constexpr double kGravity_mps2 = 9.81;   // as the EKF's prediction (estimator/tip_ekf.cpp)

template <std::size_t N>
Vec3 vec3(const std::array<double, N>& a) noexcept {
  return Vec3(a[0], a[1], a[2]);
}
Vec4 vec4(const std::array<double, 4>& a) noexcept { return Vec4(a[0], a[1], a[2], a[3]); }
void put(std::array<double, 3>& a, const Vec3& v) noexcept {
  for (int i = 0; i < 3; ++i) a[i] = v(i);
}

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

ImuEstimatorConfig ImuEstimatorConfig::from_yaml(const YAML::Node& root, const std::string& origin) {
  ImuEstimatorConfig c;
  const dds::ConfigSection own(root, "imu_estimator", origin);
  own.allow_only({"source", "truth_position_noise_m", "truth_velocity_noise_mps", "seed", "input_timeout_s",
                  "join_offset_m", "join_position_sigma_m", "join_velocity_sigma_mps", "settle_window_corrections",
                  "settle_nis_count", "join_velocity_cycles", "rejoin_nis"});
  ImuEstimatorSettings& s = c.settings;
  s.source = own.choice("source", "ekf", {"ekf", "ground_truth"}) == "ekf" ? ImuEstimatorSettings::Source::kEkf
                                                                         : ImuEstimatorSettings::Source::kGroundTruth;
  s.truth_position_noise_m = own.number("truth_position_noise_m", s.truth_position_noise_m, 0.0, 0.1);
  s.truth_velocity_noise_mps = own.number("truth_velocity_noise_mps", s.truth_velocity_noise_mps, 0.0, 1.0);
  s.seed = static_cast<std::uint64_t>(own.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
  s.input_timeout_s = own.number("input_timeout_s", s.input_timeout_s, 1e-4, 10.0);
  s.join_offset_m = own.number("join_offset_m", s.join_offset_m, 1e-4, 1.0);
  s.join_position_sigma_m = own.number("join_position_sigma_m", s.join_position_sigma_m, 1e-4, 1.0);
  s.join_velocity_sigma_mps = own.number("join_velocity_sigma_mps", s.join_velocity_sigma_mps, 1e-3, 10.0);
  // The bridge's failsafe hold (0.5 s) and the supervisor's fault (0.5 s) bound how long a running
  // robot may go without a valid tip: keep window + count well below 500 cycles (1 kHz).
  s.settle_window_corrections =
      static_cast<std::uint32_t>(own.integer("settle_window_corrections", s.settle_window_corrections, 1, 100000));
  s.settle_nis_count = static_cast<std::uint32_t>(own.integer("settle_nis_count", s.settle_nis_count, 1, 100000));
  s.rejoin_nis = own.number("rejoin_nis", s.rejoin_nis, 1.0, 1e12);
  // At least 2 cycles for a difference, and within the window: TIP_VALID only after the velocity is.
  s.join_velocity_cycles = static_cast<std::uint32_t>(
      own.integer("join_velocity_cycles", s.join_velocity_cycles, 2, static_cast<long long>(s.settle_window_corrections)));
  const auto section = [&](const char* name) { return root && root.IsMap() ? root[name] : YAML::Node(); };
  try {
    c.ekf = EkfParams::from_yaml(section("estimator"));
    c.ekf.validate();
    c.feedback = CollocatedParams::from_yaml(section("feedback"));
    c.model = model::NominalParams::from_yaml(section("model"));
    c.model.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(origin + ": " + e.what());
  }
  return c;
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

// ---- DDS service -------------------------------------------------------------------------------------

struct ImuEstimatorService::Impl {
  static constexpr int kPrimary = 0;   // imu_raw (ekf) or ground_truth
  static constexpr int kMotor = 1;

  ImuEstimatorConfig config;
  dds::NodeOptions options;
  bool truth_source;
  ImuEstimatorCore core;
  dds::Participant participant;
  std::unique_ptr<dds::Reader<msg::ImuRaw>> imu_reader;
  std::unique_ptr<dds::Reader<msg::GroundTruth>> truth_reader;
  // The encoders straight from the plant (on the rig: from the bridge's drive tick), one hop before
  // the bridge's cdcr/motor_state would bring them (docs/services.md, "Cycles").
  dds::Reader<msg::MotorRaw> motor_reader;
  dds::RecordBatcher batcher;   // before the writer recorded into it
  dds::Writer<msg::TipState> tip_writer;
  dds::StepAcker acker;
  dds::WaitLoop loop;   // after the readers it waits on

  dds::CycleJoin<2> join;
  msg::ImuRaw imu_slot{}, imu_in{};
  msg::GroundTruth truth_slot{}, truth_in{};
  msg::MotorState motor_slot{};
  msg::MotorRaw motor_in{};
  msg::TipState out{};
  dds::RateLimit late_log, stale_log, filter_log, settle_log, uninit_log, absolute_log, guard_log;
  std::array<dds::CycleGuard, 2> guards{};
  std::uint64_t inputs_ahead_total = 0;
  std::uint64_t uninitialised_seen = 0;
  std::uint64_t joined_logged = 0, settled_logged = 0, velocity_logged = 0, velocity_rejected_logged = 0, rejoins_logged = 0, join_cycle = 0;
  bool published_any = false;
  std::uint64_t last_cycle = 0;
  std::array<std::atomic<std::uint64_t>, 14> published{};

  Impl(const dds::NodeOptions& o, const ImuEstimatorConfig& c)
      : config(c),
        options(o),
        truth_source(c.settings.source == ImuEstimatorSettings::Source::kGroundTruth),
        core(c),
        participant(dds::make_participant(o)),
        motor_reader(participant, dds::topics::kMotorRaw),
        batcher(participant, msg::SERVICE_ID_IMU_ESTIMATOR),
        tip_writer(participant, dds::topics::kTipState),
        acker(participant, msg::SERVICE_ID_IMU_ESTIMATOR, o.clock) {
    // The plant sends imu_raw(k) (or ground_truth(k)) just before motor_raw(k): the primary input
    // is taken when motor_raw wakes the loop, not waited on (dds::kUnwatchedInputPoll).
    if (truth_source)
      truth_reader = std::make_unique<dds::Reader<msg::GroundTruth>>(participant, dds::topics::kGroundTruth);
    else
      imu_reader = std::make_unique<dds::Reader<msg::ImuRaw>>(participant, dds::topics::kImuRaw);
    loop.attach(motor_reader);
    dds::record_into(tip_writer, batcher);
  }

  bool inputs_matched() const noexcept {
    const bool primary = truth_source ? truth_reader->matched_writers() > 0 : imu_reader->matched_writers() > 0;
    return primary && motor_reader.matched_writers() > 0;
  }

  void emit() noexcept {
    const std::uint64_t cycle = join.cycle();
    if (published_any && cycle < last_cycle) {
      spdlog::warn("cycle {} after cycle {}: the plant restarted; the filter starts over at the rest pose", cycle,
                   last_cycle);
      core.restart();
    }
    published_any = true;
    last_cycle = cycle;
    const bool has_primary = join.has(kPrimary), has_motor = join.has(kMotor);
    const std::uint64_t skipped_before = core.ekf().skipped_count();
    const std::uint64_t rejected_before = core.counters().corrections_rejected_total;
    const std::uint64_t refused_before = core.counters().absolute_refused_total;
    if (truth_source)
      core.compute_truth(cycle, has_primary ? &truth_slot : nullptr, has_motor ? &motor_slot : nullptr, out);
    else
      core.compute_ekf(cycle, has_primary ? &imu_slot : nullptr, has_motor ? &motor_slot : nullptr, out);
    join.clear();
    const ImuEstimatorSettings& set = config.settings;
    if (core.counters().joined_running_total != joined_logged) {
      joined_logged = core.counters().joined_running_total;
      join_cycle = cycle;
      const Vec3 p = core.ekf().position_m();
      spdlog::warn("cycle {}: started inside a running system: EKF initialised at the cable lengths' tip "
                   "({:.2f}, {:.2f}, {:.2f}) cm, not the rest pose, velocity 0 +- {} m/s; settling (at least {} "
                   "corrections ungated, then {} in a row with NIS <= {}) before TIP_VALID",
                   cycle, 100 * p.x(), 100 * p.y(), 100 * p.z(), set.join_velocity_sigma_mps,
                   set.settle_window_corrections, set.settle_nis_count, config.ekf.gate_chi2);
    }
    if (core.counters().rejoins_total != rejoins_logged) {
      rejoins_logged = core.counters().rejoins_total;
      join_cycle = cycle;
      spdlog::error("cycle {}: the EKF ran away from the cable lengths (NIS above {}): started over from them, "
                    "settling again, tip_state not valid meanwhile ({} such restarts)", cycle, set.rejoin_nis,
                    rejoins_logged);
    }
    if (core.counters().join_velocity_rejected_total != velocity_rejected_logged) {
      velocity_rejected_logged = core.counters().join_velocity_rejected_total;
      spdlog::warn("cycle {}: velocity from the cable lengths over {} cycles beyond {} m/s: not used, the EKF's own "
                   "kept ({} such)", cycle, set.join_velocity_cycles, 3.0 * set.join_velocity_sigma_mps,
                   velocity_rejected_logged);
    }
    if (core.counters().join_velocity_inits_total != velocity_logged) {
      velocity_logged = core.counters().join_velocity_inits_total;
      const Vec3 v = core.ekf().velocity_mps();
      spdlog::info("cycle {}: velocity from the cable lengths over {} cycles: ({:.1f}, {:.1f}, {:.1f}) cm/s", cycle,
                   set.join_velocity_cycles, 100 * v.x(), 100 * v.y(), 100 * v.z());
    }
    if (core.counters().settled_total != settled_logged) {
      settled_logged = core.counters().settled_total;
      const Vec3 v = core.ekf().velocity_mps();
      spdlog::info("cycle {}: the EKF settled {} cycles after the start (last NIS {:.1f}, velocity ({:.1f}, {:.1f}, "
                   "{:.1f}) cm/s): TIP_VALID from now on, gate {} again", cycle, cycle - join_cycle,
                   core.ekf().last_nis(), 100 * v.x(), 100 * v.y(), 100 * v.z(), config.ekf.gate_chi2);
    } else if (core.counters().uninitialised_cycles_total != uninitialised_seen) {
      uninitialised_seen = core.counters().uninitialised_cycles_total;
      std::uint64_t suppressed = 0;
      if (uninit_log.should_log(dds::monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: no usable rig/motor_raw since the start: the tip is unknown, tip_state not "
                     "valid ({} such cycles)", cycle, uninitialised_seen);
    } else if (core.settling()) {
      std::uint64_t suppressed = 0;
      // The first cycles of a settling are expected; only one that goes on is worth a line.
      if (cycle - join_cycle > 2ull * (set.settle_window_corrections + set.settle_nis_count) &&
          settle_log.should_log(dds::monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: the EKF has not settled {} cycles after the start (last NIS {:.1f} > {}?): "
                     "tip_state not valid ({} more such cycles not logged)",
                     cycle, cycle - join_cycle, core.ekf().last_nis(), config.ekf.gate_chi2, suppressed);
    }
    if (!(has_primary && has_motor)) {
      std::uint64_t suppressed = 0;
      if (stale_log.should_log(dds::monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: gave up waiting for {} ({} more such cycles not logged)", cycle,
                     has_primary ? "rig/motor_raw" : (truth_source ? "sim/ground_truth" : "rig/imu_raw"),
                     suppressed);
    }
    if (core.ekf().skipped_count() != skipped_before || core.counters().corrections_rejected_total != rejected_before) {
      std::uint64_t suppressed = 0;
      if (filter_log.should_log(dds::monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: EKF input skipped or correction rejected ({} samples skipped: non-finite or "
                     "dt <= 0; {} corrections gated, unreachable or invalid; last NIS {:.1f}; {} more not logged)",
                     cycle, core.ekf().skipped_count(), core.counters().corrections_rejected_total,
                     core.ekf().last_nis(), suppressed);
    }
    if (core.counters().absolute_refused_total != refused_before) {
      std::uint64_t suppressed = 0;
      if (absolute_log.should_log(dds::monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: the absolute tip is more than {} m from the encoders' kinematic tip: refused, the "
                     "feedback's correction held ({} such cycles; {} more not logged)", cycle,
                     config.feedback.max_mismatch_m, core.counters().absolute_refused_total, suppressed);
    }
    const dds::Result r = tip_writer.write_stamped(out);
    if (r != dds::Result::kOk) spdlog::warn("cycle {}: tip_state write failed: {}", cycle, dds::to_string(r));
    acker.ack(cycle);
    const ImuEstimatorCounters& c = core.counters();
    published[0] = c.cycles_total;
    published[1] = c.imu_stale_total;
    published[2] = c.encoder_stale_total;
    published[3] = c.corrections_rejected_total;
    published[4] = c.late_samples_total;
    published[5] = c.joined_running_total;
    published[6] = c.settling_cycles_total;
    published[7] = c.settling_ungated_total;
    published[8] = c.settled_total;
    published[9] = c.join_velocity_inits_total;
    published[10] = c.uninitialised_cycles_total;
    published[11] = c.join_velocity_rejected_total;
    published[12] = c.rejoins_total;
    published[13] = c.absolute_refused_total;
  }

  /// One input sample of `cycle` (already in its *_in buffer): the cycle rule, then the input rule.
  void offer(int index, std::uint64_t cycle) noexcept {
    const std::string_view input =
        index == kMotor ? "rig/motor_raw" : (truth_source ? "sim/ground_truth" : "rig/imu_raw");
    if (!dds::admit_logged(guards[static_cast<std::size_t>(index)], join, cycle, input, inputs_ahead_total, guard_log,
                           dds::monotonic_ns()))
      return;
    switch (join.offer(cycle)) {
      case dds::CycleJoin<2>::Offer::kLate: {
        ++core.counters().late_samples_total;
        published[4] = core.counters().late_samples_total;
        std::uint64_t suppressed = 0;
        if (late_log.should_log(dds::monotonic_ns(), suppressed))
          spdlog::warn("dropped a late input of cycle {} ({} more not logged)", cycle, suppressed);
        return;
      }
      case dds::CycleJoin<2>::Offer::kGiveUpFirst:
        emit();
        break;
      case dds::CycleJoin<2>::Offer::kStore:
        break;
    }
    if (index == kMotor)
      encoder_state_from_raw(motor_in, config.model.rest_length_m, config.ekf.spool_radius_m, motor_slot);
    else if (truth_source)
      truth_slot = truth_in;
    else
      imu_slot = imu_in;
    join.store(index, cycle, dds::monotonic_ns());
    if (join.complete()) emit();
  }

  void drain() noexcept {
    for (;;) {
      bool got_primary = false;
      std::uint64_t primary_cycle = 0;
      if (truth_source) {
        got_primary = truth_reader->take(truth_in) == dds::Result::kOk;
        primary_cycle = truth_in.header().cycle();
      } else {
        got_primary = imu_reader->take(imu_in) == dds::Result::kOk;
        primary_cycle = imu_in.header().cycle();
      }
      const bool got_motor = motor_reader.take(motor_in) == dds::Result::kOk;
      if (!got_primary && !got_motor) return;
      // Older cycle first, so a sample taken together with its successor does not count as a give-up.
      if (got_primary && got_motor && motor_in.header().cycle() < primary_cycle) {
        offer(kMotor, motor_in.header().cycle());
        offer(kPrimary, primary_cycle);
      } else {
        if (got_primary) offer(kPrimary, primary_cycle);
        if (got_motor) offer(kMotor, motor_in.header().cycle());
      }
    }
  }

  int run() {
    const std::uint64_t timeout_ns = static_cast<std::uint64_t>(config.settings.input_timeout_s * 1e9);
    spdlog::info("running: source {}, control feedback {}, domain {}, clock {}", truth_source ? "ground_truth" : "ekf",
                 !config.feedback.collocated ? "the estimate itself"
                 : truth_source || config.feedback.absolute_source == CollocatedParams::AbsoluteSource::kEkf
                     ? "collocated, corrected by the estimate"
                 : config.feedback.absolute_source == CollocatedParams::AbsoluteSource::kOrientation
                     ? "collocated, corrected by the IMU's orientation"
                     : "collocated, corrected by the estimate and the IMU's orientation",
                 options.domain_id, dds::to_string(options.clock));
    const auto next_timeout = [&]() noexcept -> std::chrono::nanoseconds {
      if (join.lacks_only(1u << kPrimary)) return dds::kUnwatchedInputPoll;
      return std::chrono::milliseconds(10);
    };
    const dds::Wake end = loop.run_timed(next_timeout, [&](dds::Wake) {
      if (acker.lockstep()) acker.poll_hello(inputs_matched());   // status calls: lockstep only
      drain();
      const std::uint64_t now = dds::monotonic_ns();
      if (acker.lockstep() && join.timed_out(now, timeout_ns)) emit();
      batcher.poll(now);
      return true;
    });
    const ImuEstimatorCounters& c = core.counters();
    spdlog::info("stopped: {} cycles, {} IMU-stale, {} encoder-stale, {} corrections rejected, {} late samples, "
                 "{} starts inside a running system ({} settled; {} cycles not valid while settling, {} corrections "
                 "ungated, {} restarts on a run-away), {} cycles not valid before the first motor state, {} absolute "
                 "tips refused by the collocated feedback, {} inputs too far ahead (dropped)",
                 c.cycles_total, c.imu_stale_total, c.encoder_stale_total, c.corrections_rejected_total,
                 c.late_samples_total, c.joined_running_total, c.settled_total, c.settling_cycles_total,
                 c.settling_ungated_total, c.rejoins_total, c.uninitialised_cycles_total, c.absolute_refused_total,
                 inputs_ahead_total);
    return end == dds::Wake::kError ? dds::exit_code::kRuntimeError : dds::exit_code::kOk;
  }
};

ImuEstimatorService::ImuEstimatorService(const dds::NodeOptions& options, const ImuEstimatorConfig& config)
    : impl_(std::make_unique<Impl>(options, config)) {}
ImuEstimatorService::~ImuEstimatorService() = default;
int ImuEstimatorService::run() { return impl_->run(); }
void ImuEstimatorService::request_stop() noexcept { impl_->loop.request_stop(); }
dds::WaitLoop& ImuEstimatorService::loop() noexcept { return impl_->loop; }
ImuEstimatorCounters ImuEstimatorService::counters() const noexcept {
  ImuEstimatorCounters c;
  c.cycles_total = impl_->published[0];
  c.imu_stale_total = impl_->published[1];
  c.encoder_stale_total = impl_->published[2];
  c.corrections_rejected_total = impl_->published[3];
  c.late_samples_total = impl_->published[4];
  c.joined_running_total = impl_->published[5];
  c.settling_cycles_total = impl_->published[6];
  c.settling_ungated_total = impl_->published[7];
  c.settled_total = impl_->published[8];
  c.join_velocity_inits_total = impl_->published[9];
  c.uninitialised_cycles_total = impl_->published[10];
  c.join_velocity_rejected_total = impl_->published[11];
  c.rejoins_total = impl_->published[12];
  c.absolute_refused_total = impl_->published[13];
  return c;
}

}  // namespace cdcr::estimation
