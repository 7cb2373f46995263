// The estimator service's DDS side: readers, the cycle join, writers and the loop around
// ImuEstimatorCore (imu_estimator_core.cpp).
#include "estimator/service/imu_estimator.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include <spdlog/spdlog.h>

#include "services/record_batch.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::estimation {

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
  RateLimit late_log, stale_log, filter_log, settle_log, uninit_log, absolute_log, guard_log;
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
      if (uninit_log.should_log(monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: no usable rig/motor_raw since the start: the tip is unknown, tip_state not "
                     "valid ({} such cycles)", cycle, uninitialised_seen);
    } else if (core.settling()) {
      std::uint64_t suppressed = 0;
      // The first cycles of a settling are expected; only one that goes on is worth a line.
      if (cycle - join_cycle > 2ull * (set.settle_window_corrections + set.settle_nis_count) &&
          settle_log.should_log(monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: the EKF has not settled {} cycles after the start (last NIS {:.1f} > {}?): "
                     "tip_state not valid ({} more such cycles not logged)",
                     cycle, cycle - join_cycle, core.ekf().last_nis(), config.ekf.gate_chi2, suppressed);
    }
    if (!(has_primary && has_motor)) {
      std::uint64_t suppressed = 0;
      if (stale_log.should_log(monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: gave up waiting for {} ({} more such cycles not logged)", cycle,
                     has_primary ? "rig/motor_raw" : (truth_source ? "sim/ground_truth" : "rig/imu_raw"),
                     suppressed);
    }
    if (core.ekf().skipped_count() != skipped_before || core.counters().corrections_rejected_total != rejected_before) {
      std::uint64_t suppressed = 0;
      if (filter_log.should_log(monotonic_ns(), suppressed))
        spdlog::warn("cycle {}: EKF input skipped or correction rejected ({} samples skipped: non-finite or "
                     "dt <= 0; {} corrections gated, unreachable or invalid; last NIS {:.1f}; {} more not logged)",
                     cycle, core.ekf().skipped_count(), core.counters().corrections_rejected_total,
                     core.ekf().last_nis(), suppressed);
    }
    if (core.counters().absolute_refused_total != refused_before) {
      std::uint64_t suppressed = 0;
      if (absolute_log.should_log(monotonic_ns(), suppressed))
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
                           monotonic_ns()))
      return;
    switch (join.offer(cycle)) {
      case dds::CycleJoin<2>::Offer::kLate: {
        ++core.counters().late_samples_total;
        published[4] = core.counters().late_samples_total;
        std::uint64_t suppressed = 0;
        if (late_log.should_log(monotonic_ns(), suppressed))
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
    join.store(index, cycle, monotonic_ns());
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
      const std::uint64_t now = monotonic_ns();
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
    return end == dds::Wake::kError ? cdcr::exit_code::kRuntimeError : cdcr::exit_code::kOk;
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
