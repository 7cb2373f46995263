#pragma once
/// @file
/// cdcr-imu-estimator (docs/services.md): cycle k's rig/imu_raw + rig/motor_raw -> cdcr/tip_state(k)
/// through the tip EKF, or (source ground_truth) sim/ground_truth(k) + white noise, for comparisons
/// with the offline study's `truth` feedback.

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>

#include "services/cycle_guard.hpp"
#include "services/cycle_join.hpp"
#include "config/rate_limit.hpp"
#include "estimator/collocated_feedback.hpp"
#include "estimator/tip_ekf.hpp"
#include "idl/cdcr_msgs.h"
#include "model/nominal_model.hpp"
#include "services/node.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::config { class ConfigFile; }

namespace cdcr::estimation {

/// The `imu_estimator:` section.
struct ImuEstimatorSettings {
  enum class Source : std::uint8_t { kEkf = 0, kGroundTruth };
  Source source = Source::kEkf;
  double truth_position_noise_m = 2e-4;    ///< std of the white noise added to the true position
  double truth_velocity_noise_mps = 2e-3;  ///< ... and velocity (source ground_truth)
  std::uint64_t seed = 1;                  ///< of that noise
  double input_timeout_s = 0.05;           ///< lockstep give-up, wall time since the cycle's first input
  // A start inside a running system (the first cable lengths put the tip more than join_offset_m
  // from the rest tip): the filter restarts at the cable lengths' tip with a wide prior, applies
  // its corrections ungated and withholds TIP_VALID until it has settled.
  double join_offset_m = 0.005;            ///< tip offset from the rest tip that counts as "running"
  double join_position_sigma_m = 0.02;     ///< prior sigma of that position (the nominal model's error)
  double join_velocity_sigma_mps = 0.5;    ///< prior sigma of the velocity (starts at zero; the tip may move)
  /// After this many cycles the velocity is re-initialised from the change of the cable lengths' tip
  /// over them (IMU accelerations accounted for), with sigma estimator.initial_velocity_sigma_mps.
  std::uint32_t join_velocity_cycles = 20;
  std::uint32_t settle_window_corrections = 100;  ///< corrections applied ungated after the join
  /// Then this many consecutive corrections with NIS <= estimator.gate_chi2 before TIP_VALID and the
  /// gate return (until then corrections stay ungated).
  std::uint32_t settle_nis_count = 20;
  /// A gated correction with a NIS above this after settling: the estimate has run away from the
  /// cable lengths (centimetres at this NIS), so the filter starts over as at a join (re-settles,
  /// no TIP_VALID meanwhile) instead of feeding the controllers a diverging tip.
  double rejoin_nis = 1000.0;

  /// Its keys and their bounds (config/archive.hpp): config::read_params<ImuEstimatorSettings>(section)
  /// reads them (a value outside its bounds names "file: imu_estimator.key = value is outside [min,
  /// max]"), print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.choice("source", source, {{"ekf", Source::kEkf}, {"ground_truth", Source::kGroundTruth}},
             "ekf: rig/imu_raw + cdcr/motor_state through the tip EKF (the robot's way); ground_truth: "
             "sim/ground_truth + white noise, to compare with the offline study's truth feedback");
    a.visit("truth_position_noise_m", truth_position_noise_m,
            "std of the noise on the true position (ground_truth only), m (ours)", 0.0, 0.1);
    a.visit("truth_velocity_noise_mps", truth_velocity_noise_mps,
            "std of the noise on the true velocity (ground_truth only), m/s (ours)", 0.0, 1.0);
    a.visit("seed", seed, "of that noise (ours)", std::uint64_t{0},
            static_cast<std::uint64_t>(std::numeric_limits<long long>::max()));
    a.visit("input_timeout_s", input_timeout_s,
            "lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish it "
            "marked TIP_IMU_STALE / TIP_ENCODER_STALE (docs/services.md, \"the input rule\"), s (ours)",
            1e-4, 10.0);
    a.visit("join_offset_m", join_offset_m,
            "a start inside a running system (a restarted estimator, docs/services.md): when the first cable "
            "lengths put the tip farther than this from the rest tip, the EKF starts at the cable lengths' tip "
            "with a wide prior, applies its corrections ungated and publishes tip_state without TIP_VALID until "
            "it has settled (settle_*), m (ours)",
            1e-4, 1.0);
    a.visit("join_position_sigma_m", join_position_sigma_m,
            "prior sigma of the cable lengths' tip (the model's error), m (ours)", 1e-4, 1.0);
    a.visit("join_velocity_sigma_mps", join_velocity_sigma_mps, "prior sigma of the velocity (starts at 0), m/s (ours)",
            1e-3, 10.0);
    // The bridge's failsafe hold (0.5 s) and the supervisor's fault (0.5 s) bound how long a running
    // robot may go without a valid tip: keep window + count well below 500 cycles (1 kHz).
    a.visit("settle_window_corrections", settle_window_corrections,
            "corrections applied ungated after a join; window + settle_nis_count must stay well below the "
            "bridge's failsafe hold (0.5 s = 500 cycles), or the supervisor faults meanwhile (ours)",
            1u, 100000u);
    a.visit("settle_nis_count", settle_nis_count,
            "then consecutive NIS <= estimator.gate_chi2 before TIP_VALID (the gate is back from then on) (ours)", 1u,
            100000u);
    // At least 2 cycles for a difference, and within the window (read above): TIP_VALID only after the
    // velocity is.
    a.visit("join_velocity_cycles", join_velocity_cycles,
            "velocity from the cable lengths' change over this many cycles, at most the window (ours)", 2u,
            settle_window_corrections);
    a.visit("rejoin_nis", rejoin_nis, "after settling, a gated NIS above this starts over as at a join (ours)", 1.0,
            1e12);
  }
};

/// Everything the service reads from a configuration file: `imu_estimator:`, `estimator:`,
/// `feedback:`, `model:`.
struct ImuEstimatorConfig {
  ImuEstimatorSettings settings;
  EkfParams ekf;
  CollocatedParams feedback;   ///< what tip_state's p_WT_m / v_WT_mps carry: the control feedback
  model::NominalParams model;
  /// Missing sections keep the defaults; throws std::invalid_argument naming "file: section.key",
  /// the value and its limit.
  static ImuEstimatorConfig from_config(const config::ConfigFile& file);
  /// The four sections as YAML, each key with its documentation (`--print-config`).
  std::string print() const;
};

/// Counters of the estimator (never silently dropped or degraded).
struct ImuEstimatorCounters {
  std::uint64_t cycles_total = 0;            ///< tip_state samples produced
  std::uint64_t imu_stale_total = 0;         ///< cycles given up without their IMU (or ground truth) sample
  std::uint64_t encoder_stale_total = 0;     ///< cycles given up without their rig/motor_raw (the encoders)
  std::uint64_t corrections_rejected_total = 0;  ///< corrections gated, unreachable or invalid
  std::uint64_t late_samples_total = 0;      ///< inputs of a cycle already published (dropped)
  /// Started inside a running system: the first cable lengths put the tip more than 3 initial
  /// sigmas from the rest tip, so the filter was reset there (at most once per start).
  std::uint64_t joined_running_total = 0;
  std::uint64_t settling_cycles_total = 0;   ///< cycles published without TIP_VALID while settling
  /// Cycles published without TIP_VALID because no motor state (cable lengths) had arrived since the
  /// start: the filter does not know where the tip is (a restarted estimator may be anywhere).
  std::uint64_t uninitialised_cycles_total = 0;
  std::uint64_t settling_ungated_total = 0;  ///< corrections applied ungated while settling
  std::uint64_t settled_total = 0;           ///< settlings completed (TIP_VALID from then on)
  /// Velocity re-initialisations from the cable lengths after a join (0 or 1 per join; a missing
  /// input during join_velocity_cycles starts that window again).
  std::uint64_t join_velocity_inits_total = 0;
  /// Such velocities beyond 3 join_velocity_sigma_mps, not used (the EKF keeps its own).
  std::uint64_t join_velocity_rejected_total = 0;
  std::uint64_t rejoins_total = 0;   ///< restarts from the cable lengths on a NIS above rejoin_nis
  /// Absolute tips farther than feedback.max_mismatch_m from the encoders' kinematic tip: refused,
  /// the feedback's correction held (TIP_ABSOLUTE_REFUSED).
  std::uint64_t absolute_refused_total = 0;
};

/// The cycle computation without DDS (unit-testable, real-time safe after construction).
class ImuEstimatorCore {
 public:
  /// Not real-time safe: validates (throws std::invalid_argument). The EKF starts at the nominal
  /// model's straight rest pose, at rest: the plant starts there, and ground truth is not read.
  explicit ImuEstimatorCore(const ImuEstimatorConfig& config);
  ImuEstimatorCore(const ImuEstimatorCore&) = delete;
  ImuEstimatorCore& operator=(const ImuEstimatorCore&) = delete;

  /// Both sources: tip_state's p_WT_m / v_WT_mps are the collocated control feedback (the motor
  /// state's encoders through the nominal kinematics, corrected slowly by the absolute tip: the IMU's
  /// orientation, the EKF or the noisy truth, as feedback.absolute_source and the source say), and
  /// p_tip_estimate_WT_m / v_tip_estimate_WT_mps the estimate of the physical tip (EKF or truth).
  /// Before a first motor state, or with feedback.collocated false, the two are the same.
  ///
  /// Source ekf: cycle k from its IMU sample and motor state; either may be null (given up on):
  /// no IMU -> no prediction, TIP_IMU_STALE; no motor state -> prediction only, TIP_ENCODER_STALE.
  /// The first motor state re-initialises the filter from the cable lengths when they put the tip
  /// far from the rest pose (a restarted estimator in a running system; counted): then the filter
  /// settles (settle_window_corrections ungated, then settle_nis_count NIS under the gate in a row)
  /// before TIP_VALID is set. Until a first motor state with finite cable lengths the tip is not
  /// known (a restarted estimator may be anywhere): no TIP_VALID (counted).
  void compute_ekf(std::uint64_t cycle, const msg::ImuRaw* imu, const msg::MotorState* motor,
                   msg::TipState& out) noexcept;
  /// Source ground_truth: truth + white noise; no truth -> the last published state, TIP_IMU_STALE.
  void compute_truth(std::uint64_t cycle, const msg::GroundTruth* truth, const msg::MotorState* motor,
                     msg::TipState& out) noexcept;

  /// The plant restarted (cycle numbers began again at 1): back to the rest pose, as at construction.
  void restart() noexcept;

  const ImuEstimatorCounters& counters() const noexcept { return counters_; }
  ImuEstimatorCounters& counters() noexcept { return counters_; }
  const TipEkf& ekf() const noexcept { return ekf_; }
  const model::NominalModel& model() const noexcept { return model_; }
  /// Started inside a running system and not settled yet (TIP_VALID withheld).
  bool settling() const noexcept { return settling_; }
  /// Tip of the nominal model at the straight rest pose: the EKF's initial position.
  Vec3 rest_tip_m() const noexcept;

 private:
  void initialise_from(const msg::MotorState& motor) noexcept;
  void begin_settling(const Vec3& p_WT_m, double t_s) noexcept;
  /// Cable lengths' tip through the nominal model (NaN when the lengths are not finite).
  Vec3 cable_tip_m(const msg::MotorState& motor) const noexcept;
  void track_join_velocity(const msg::MotorState* motor, bool have_a, const Vec3& a_W) noexcept;
  /// Moves out's estimate into p/v_tip_estimate and writes the control feedback into p/v_WT.
  void publish_feedback(const msg::ImuRaw* imu, const msg::MotorState* motor, msg::TipState& out) noexcept;

  ImuEstimatorConfig config_;
  model::NominalModel model_;   // before ekf_: the filter keeps a reference to it
  TipEkf ekf_;
  std::optional<CollocatedFeedback> feedback_;   // empty: feedback.collocated is false
  bool have_last_motor_t_ = false;
  double last_motor_t_s_ = 0.0;
  bool initialised_ = false;   // the first motor state was looked at
  bool settling_ = false;
  std::uint32_t settle_applied_ = 0;     // corrections applied since the join
  std::uint32_t settle_under_gate_ = 0;  // consecutive ones of those with NIS <= gate_chi2
  // The velocity from the cable lengths after a join: p(t) = p0 + v0 t + double integral of a_W.
  bool velocity_pending_ = false;
  std::uint32_t velocity_cycles_ = 0;
  Vec3 velocity_p0_m_ = Vec3::Zero();
  Vec3 velocity_dv_mps_ = Vec3::Zero();   // integral of a_W since the join
  Vec3 velocity_dp_m_ = Vec3::Zero();     // double integral of a_W since the join
  double velocity_t0_s_ = 0.0, velocity_t_s_ = 0.0;
  bool have_last_imu_t_ = false;
  double last_imu_t_s_ = 0.0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_;
  msg::TipState last_{};
  ImuEstimatorCounters counters_;
};

/// The motor_state fields the estimator reads (cycle, stamps, t_s, angles, speeds, torques, drive
/// faults and the cable lengths) from rig/motor_raw, with the motor bridge's conversion: cable length
/// = rest_length_m - spool_radius_m * angle. Real-time safe. The estimator reads the encoders from the
/// plant (on the rig, from the bridge's drive tick) rather than through the bridge's motor_state, a
/// hop earlier in the cycle.
void encoder_state_from_raw(const msg::MotorRaw& raw, double rest_length_m, double spool_radius_m,
                            msg::MotorState& out) noexcept;

/// The DDS service: readers, the cycle join, the writer and the lockstep acknowledgement.
class ImuEstimatorService {
 public:
  /// Not real-time safe: creates the participant and the endpoints (throws as Participant).
  ImuEstimatorService(const dds::NodeOptions& options, const ImuEstimatorConfig& config);
  ~ImuEstimatorService();
  ImuEstimatorService(const ImuEstimatorService&) = delete;
  ImuEstimatorService& operator=(const ImuEstimatorService&) = delete;

  /// Runs until request_stop() (or SIGINT/SIGTERM through StopOnSignals on loop()); returns an
  /// exit code of services/node.hpp.
  int run();
  void request_stop() noexcept;
  dds::WaitLoop& loop() noexcept;
  /// Snapshot, safe from another thread while run() runs.
  ImuEstimatorCounters counters() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdcr::estimation
