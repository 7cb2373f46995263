#include "tools/sim/study_config.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "config/archive.hpp"
#include "controller/controller.hpp"

namespace cdcr::study {

int sensor_periods_per_control(double period_s, double sensor_period_s) noexcept {
  const double ratio = period_s / sensor_period_s;
  if (!std::isfinite(ratio) || ratio < 1.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-9) return 0;
  return static_cast<int>(std::round(ratio));
}

void StudySettings::validate() const {
  auto positive = [](double v, const char* key) {
    if (!(v > 0.0) || !std::isfinite(v)) throw std::invalid_argument(fmt::format("study.{} = {} must be > 0", key, v));
  };
  positive(duration_s, "duration_s");
  if (duration_s > kMaxDurationS)
    throw std::invalid_argument(fmt::format("study.duration_s = {} s is above the limit {} s (a run's series are "
                                            "kept in memory)", duration_s, kMaxDurationS));
  positive(sensor_period_s, "sensor_period_s");
  positive(convergence_band_cm, "convergence_band_cm");
  if (periods_s.empty()) throw std::invalid_argument("study.periods_s: needs at least one period");
  for (double p : periods_s) {
    positive(p, "periods_s[]");
    if (p > duration_s)
      throw std::invalid_argument(fmt::format("study.periods_s: {} s is longer than the run, duration_s = {} s", p,
                                              duration_s));
    if (sensor_periods_per_control(p, sensor_period_s) == 0)
      throw std::invalid_argument(fmt::format(
          "study.periods_s: {} s is not a whole multiple of sensor_period_s = {} s", p, sensor_period_s));
  }
  if (!(motor_efficiency > 0.0 && motor_efficiency <= 1.0))
    throw std::invalid_argument(fmt::format("study.motor_efficiency = {} must be in (0, 1]", motor_efficiency));
  if (warmup_ramp_s < 0.0 || warmup_hold_s < 0.0) throw std::invalid_argument("study.warmup_*_s must be >= 0");
  if (truth_position_noise_m < 0.0 || truth_velocity_noise_mps < 0.0)
    throw std::invalid_argument("study.truth_*_noise must be >= 0");
  if (!start_offset_m.allFinite()) throw std::invalid_argument("study.start_offset_m must be finite");
  if (std::find(std::begin(control::kAlgorithms), std::end(control::kAlgorithms), warmup_controller) ==
      std::end(control::kAlgorithms))
    throw std::invalid_argument(fmt::format("study.warmup_controller = '{}' is not one of tsmc, fnitsmc, ann-fnitsmc, pid",
                                            warmup_controller));
}

StudyConfig load_study_config(const std::vector<std::filesystem::path>& files) {
  YAML::Node root(YAML::NodeType::Map);
  std::map<std::string, std::string> origin;  // section -> the file it came from, for messages
  for (const auto& path : files) {
    if (!std::filesystem::exists(path)) throw std::runtime_error(fmt::format("config {}: no such file", path.string()));
    YAML::Node file;
    try {
      file = YAML::LoadFile(path.string());
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(fmt::format("config {}: {}", path.string(), e.what()));
    }
    if (file.IsNull()) continue;
    try {
      config::ConfigSection::of(file, "config").allow_only(
          {"rig", "plant", "model", "controllers", "estimator", "feedback", "nominal_plant", "study"});
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("config {}: {}", path.string(), e.what()));
    }
    for (const auto& kv : file) {
      root[kv.first.as<std::string>()] = kv.second;
      origin[kv.first.as<std::string>()] = path.string();
    }
  }
  // The rig's constants (rig.spool_radius_m) into every section that uses them, across the files.
  std::string files_text;
  for (const auto& path : files) files_text += (files_text.empty() ? "" : ", ") + path.string();
  config::apply_rig_constants(root, files_text.empty() ? "defaults" : files_text);
  StudyConfig config;
  std::string section;  // the one being read, to name its file in an error
  try {
    // Sections named without a file: the catch below names the file the section came from.
    const auto read = [&](const char* name, auto& into) {
      section = name;
      into = config::read_params<std::decay_t<decltype(into)>>(config::ConfigSection::of(root[name], name));
    };
    read("plant", config.plant);
    read("model", config.model);
    read("controllers", config.controllers);
    read("estimator", config.estimator);
    read("feedback", config.feedback);
    read("nominal_plant", config.nominal_plant);
    read("study", config.study);
  } catch (const std::invalid_argument& e) {
    const auto it = origin.find(section);
    if (it == origin.end()) throw;
    throw std::invalid_argument(fmt::format("config {}: {}", it->second, e.what()));
  }
  return config;
}

}  // namespace cdcr::study
