#pragma once
/// @file
/// cdcr-imu-estimator (docs/services.md): cycle k's rig/imu_raw + cdcr/motor_state -> cdcr/tip_state(k)
/// through the tip EKF, or (source ground_truth) sim/ground_truth(k) + white noise, for comparisons
/// with the offline study's `truth` feedback.

#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <string>

#include "services/cycle_join.hpp"
#include "services/rate_limit.hpp"
#include "estimator/tip_ekf.hpp"
#include "idl/cdcr_msgs.h"
#include "model/nominal_model.hpp"
#include "services/node.hpp"
#include "services/wait_loop.hpp"

namespace YAML { class Node; }

namespace cdcr::estimation {

/// The `imu_estimator:` section.
struct ImuEstimatorSettings {
  enum class Source : std::uint8_t { kEkf = 0, kGroundTruth };
  Source source = Source::kEkf;
  double truth_position_noise_m = 2e-4;    ///< std of the white noise added to the true position
  double truth_velocity_noise_mps = 2e-3;  ///< ... and velocity (source ground_truth)
  std::uint64_t seed = 1;                  ///< of that noise
  double input_timeout_s = 0.05;           ///< lockstep give-up, wall time since the cycle's first input
};

/// Everything the service reads from a configuration file: `imu_estimator:`, `estimator:`, `model:`.
struct ImuEstimatorConfig {
  ImuEstimatorSettings settings;
  EkfParams ekf;
  model::NominalParams model;
  /// Missing sections keep the defaults; throws std::invalid_argument naming "file: section.key",
  /// the value and its limit.
  static ImuEstimatorConfig from_yaml(const YAML::Node& root, const std::string& origin);
};

/// Counters of the estimator (never silently dropped or degraded).
struct ImuEstimatorCounters {
  std::uint64_t cycles_total = 0;            ///< tip_state samples produced
  std::uint64_t imu_stale_total = 0;         ///< cycles given up without their IMU (or ground truth) sample
  std::uint64_t encoder_stale_total = 0;     ///< cycles given up without their motor_state
  std::uint64_t corrections_rejected_total = 0;  ///< corrections gated, unreachable or invalid
  std::uint64_t late_samples_total = 0;      ///< inputs of a cycle already published (dropped)
  /// Started inside a running system: the first cable lengths put the tip more than 3 initial
  /// sigmas from the rest tip, so the filter was reset there (at most once per start).
  std::uint64_t joined_running_total = 0;
};

/// The cycle computation without DDS (unit-testable, real-time safe after construction).
class ImuEstimatorCore {
 public:
  /// Not real-time safe: validates (throws std::invalid_argument). The EKF starts at the nominal
  /// model's straight rest pose, at rest: the plant starts there, and ground truth is not read.
  explicit ImuEstimatorCore(const ImuEstimatorConfig& config);
  ImuEstimatorCore(const ImuEstimatorCore&) = delete;
  ImuEstimatorCore& operator=(const ImuEstimatorCore&) = delete;

  /// Source ekf: cycle k from its IMU sample and motor state; either may be null (given up on):
  /// no IMU -> no prediction, TIP_IMU_STALE; no motor state -> prediction only, TIP_ENCODER_STALE.
  /// The first motor state re-initialises the filter from the cable lengths when they put the tip
  /// far from the rest pose (a restarted estimator in a running system; counted).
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
  /// Tip of the nominal model at the straight rest pose: the EKF's initial position.
  Vec3 rest_tip_m() const noexcept;

 private:
  void initialise_from(const msg::MotorState& motor) noexcept;

  ImuEstimatorConfig config_;
  model::NominalModel model_;   // before ekf_: the filter keeps a reference to it
  TipEkf ekf_;
  bool initialised_ = false;   // the first motor state was looked at
  bool have_last_imu_t_ = false;
  double last_imu_t_s_ = 0.0;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_;
  msg::TipState last_{};
  ImuEstimatorCounters counters_;
};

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
