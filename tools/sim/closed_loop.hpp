#pragma once
/// @file
/// The offline study's closed loop in one process: plant, sensors, estimator, controller, motor
/// conversion, at a control period (zero-order hold) over a 1 kHz sensor and scoring loop. The
/// motor-bridge role (tension -> torque, limits) is played here as the services will play it.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "motor_bridge/bridge_logic.hpp"
#include "tools/sim/metrics.hpp"
#include "tools/sim/sim_plant.hpp"
#include "tools/sim/study_config.hpp"

namespace cdcr::study {

struct RunSpec {
  std::string controller;   ///< tsmc, fnitsmc, ann-fnitsmc, pid
  std::string trajectory;   ///< circle, spiral, or a CSV path
  bool water = true;
  Feedback feedback = Feedback::kTruth;
  double period_s = 1e-3;
  PlantKind plant = PlantKind::kPhysical;
  /// >= 0: the motor bridge's logic (BridgeLogic with `bridge`'s parameters; spool, efficiency and
  /// torque limit the plant's) stands between the controller and the motors, and the controller's
  /// commands stop reaching it at this time (s), as when the controllers die: what the failsafe does
  /// to the robot. The label, and so the sensor noise, stays the run's.
  double commands_stop_s = -1.0;
  bridge::BridgeParams bridge = {};
  std::string label() const;                 ///< "ann-fnitsmc circle water truth 1000Hz" (+ " nominal")
  std::string_view condition_name() const noexcept { return water ? "water" : "air"; }
  std::string_view feedback_name() const noexcept { return feedback == Feedback::kTruth ? "truth" : "estimate"; }
  std::string rate_name() const;             ///< "0.05s" at the paper's period, "1000Hz" at 1 kHz
  std::string_view plant_name() const noexcept { return plant == PlantKind::kNominal ? "nominal" : "physical"; }
};

/// Throws std::invalid_argument naming the value when the run asks its plant for what it does not
/// have: the nominal plant has no water model and no IMU (truth feedback in air only).
void check_run(const RunSpec& spec);

/// Per-sample record at the sensor rate (1 kHz), for CSV and figures.
struct Sample {
  double t_s;
  Vec3 p_des_m, p_true_m, p_feedback_m;
  Vec4 tension_cmd_N, tension_true_N;
  Vec3 task_force_N, nn_estimate_N;
};

struct RunResult {
  RunSpec spec;
  TrackingMetrics metrics;
  double ekf_mean_error_cm = 0;        ///< estimate feedback only: mean |p_ekf - p_true|
  double ekf_peak_error_cm = 0;
  double feedback_mean_error_cm = 0;   ///< mean |p_feedback - p_true|: what the controller was told
  double feedback_peak_error_cm = 0;
  std::uint64_t saturated_updates = 0;  ///< controller updates whose allocation clamped
  std::uint64_t torque_clamps = 0;      ///< motor-bridge torque clamps at the 6 N m limit
  std::uint64_t bad_updates = 0;        ///< updates returning kInvalidInput / kUnreachable
  double max_torque_Nm = 0;
  /// The plant's state went non-finite or the tip beyond twice the backbone's length (e.g. TSMC's
  /// chattering full-torque commands tie the soft backbone into a knot the plant cannot represent):
  /// the run stopped there; the metrics cover the run up to then.
  bool diverged = false;
  double max_weight_norm = 0;           ///< ANN-FNITSMC: largest ||W_hat||_F over the run (0 otherwise)
  double diverged_at_s = 0;
  std::vector<Sample> samples;          ///< empty unless requested
};

class ClosedLoopStudy {
 public:
  /// Not real-time: builds the nominal model and validates the configuration.
  explicit ClosedLoopStudy(StudyConfig config);

  /// Runs one scenario from the warmed-up state of (trajectory, condition, feedback), computed once
  /// and cached. Throws std::invalid_argument for unknown names.
  RunResult run(const RunSpec& spec, bool keep_samples);

  const StudyConfig& config() const noexcept { return config_; }

 private:
  struct Start;
  const Start& start_for(const RunSpec& spec);
  std::unique_ptr<SimPlant> make_plant(const RunSpec& spec) const;

  StudyConfig config_;
  model::NominalModel model_;
  std::map<std::string, std::shared_ptr<Start>> starts_;
};

}  // namespace cdcr::study
