#pragma once
/// @file
/// Everything one offline study needs, from one YAML file (or the documented defaults): the plant, the
/// controller's nominal model, the controllers' gains, the EKF, and the study's own settings.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "controller/controller_params.hpp"
#include "estimator/collocated_feedback.hpp"
#include "estimator/tip_ekf.hpp"
#include "model/nominal_model.hpp"
#include "plant/plant_params.hpp"
#include "tools/sim/nominal_plant.hpp"

namespace cdcr::study {

/// How the controllers see the tip.
enum class Feedback { kTruth, kEstimate };

/// How many sensor periods make one control period: n >= 1 when period_s is a whole multiple of
/// sensor_period_s (to 1e-9), else 0.
int sensor_periods_per_control(double period_s, double sensor_period_s) noexcept;

/// Longest run: its series (1 kHz) are kept in memory, and an hour is six times the longest study.
inline constexpr double kMaxDurationS = 3600.0;

struct StudySettings {
  double duration_s = 5.0;                       ///< the paper's 5 s runs, at most kMaxDurationS
  std::vector<double> periods_s{0.05, 0.001};    ///< the paper's sampling and the services' 1 kHz
  double sensor_period_s = 1e-3;                 ///< IMU, encoders and scoring rate (1 kHz)
  /// Offset of the warm-up's end point from the trajectory's first point (the paper's literal start
  /// [0, 0, l] is 28 cm away from the circle; see docs/study.md). Zero: the controller under test
  /// takes over on the trajectory, as the paper's errors, which converge, suggest.
  Vec3 start_offset_m{0.0, 0.0, 0.0};
  bool literal_start = false;                    ///< start straight at [0, 0, L0] instead
  /// Brings the robot from straight to the start, at its default gains, on the run's feedback.
  std::string warmup_controller = "fnitsmc";
  double warmup_ramp_s = 4.0;                    ///< from straight to the start ...
  double warmup_hold_s = 4.0;                    ///< ... then held there
  double truth_position_noise_m = 2e-4;          ///< `truth` feedback: true tip + this white noise
  double truth_velocity_noise_mps = 2e-3;
  double convergence_band_cm = 0.2;              ///< converged once |e| stays below this
  double motor_efficiency = 0.9;                 ///< tension = efficiency * torque / spool radius
  std::uint64_t seed = 1;

  /// The `study:` section (config/archive.hpp).
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("duration_s", duration_s, "length of each run, s");
    a.visit("periods_s", periods_s, "control periods to compare, s (the paper's 0.05 and the services' 0.001)");
    a.visit("sensor_period_s", sensor_period_s, "IMU, encoders and scoring period, s");
    a.visit("start_offset_m", start_offset_m, "warm-up end point minus the trajectory's first point, m");
    a.visit("literal_start", literal_start, "start straight at [0, 0, L0] (the paper's literal start)");
    a.visit("warmup_controller", warmup_controller, "brings the robot from straight to the start");
    a.visit("warmup_ramp_s", warmup_ramp_s, "from straight to the start, s");
    a.visit("warmup_hold_s", warmup_hold_s, "then held there, s");
    a.visit("truth_position_noise_m", truth_position_noise_m, "truth feedback: white noise on the tip position, m");
    a.visit("truth_velocity_noise_mps", truth_velocity_noise_mps, "and on its velocity, m/s");
    a.visit("convergence_band_cm", convergence_band_cm, "converged once |e| stays below this, cm");
    a.visit("motor_efficiency", motor_efficiency, "tension = efficiency * torque / spool radius");
    a.visit("seed", seed, "random seed of the noises", std::uint64_t{0},
            static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()));
  }
  void validate() const;                         ///< throws std::invalid_argument
};

struct StudyConfig {
  plant::PlantParams plant;
  model::NominalParams model;
  control::ControllersParams controllers;        ///< the `controllers:` section (every algorithm's gains)
  estimation::EkfParams estimator;
  estimation::CollocatedParams feedback;         ///< what the controllers close the loop on
  NominalPlantParams nominal_plant;              ///< `--plant nominal`: disturbance and integration
  StudySettings study;
};

/// Loads the files in order (each with any of the sections plant, model, controllers, estimator,
/// feedback, nominal_plant, study; a section in a later file replaces the earlier one). No files: the defaults. Throws
/// std::runtime_error naming the file for a missing or unparsable file, and std::invalid_argument
/// (naming the file when it came from one) for bad values or unknown keys.
StudyConfig load_study_config(const std::vector<std::filesystem::path>& files = {});

}  // namespace cdcr::study
