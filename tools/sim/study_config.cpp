#include "tools/sim/study_config.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "config/config.hpp"
#include "controller/controller.hpp"

namespace cdcr::study {
namespace {

void check_keys(const YAML::Node& node, const std::set<std::string>& known, const std::string& where) {
  if (!node || node.IsNull()) return;
  if (!node.IsMap()) throw std::invalid_argument(where + ": expected a map");
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    if (!known.contains(key)) throw std::invalid_argument(fmt::format("{}.{}: unknown key", where, key));
  }
}

template <typename T>
void read(const YAML::Node& node, const char* key, T& value) {
  if (!node[key]) return;
  try {
    value = node[key].as<T>();
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("study.{}: {}", key, e.what()));
  }
}

Vec3 read_vec3(const YAML::Node& node, const char* key, const Vec3& fallback) {
  if (!node[key]) return fallback;
  const auto v = node[key].as<std::vector<double>>();
  if (v.size() != 3) throw std::invalid_argument(fmt::format("study.{}: expected 3 values, got {}", key, v.size()));
  return {v[0], v[1], v[2]};
}

}  // namespace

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
      check_keys(file, {"rig", "plant", "model", "controllers", "estimator", "feedback", "nominal_plant", "study"}, "config");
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
    section = "plant";
    config.plant = plant::PlantParams::from_yaml(root["plant"]);
    section = "model";
    config.model = model::NominalParams::from_yaml(root["model"]);
    section = "controllers";
    config.controllers = root["controllers"] ? root["controllers"] : YAML::Node(YAML::NodeType::Map);
    section = "estimator";
    config.estimator = estimation::EkfParams::from_yaml(root["estimator"]);
    section = "feedback";
    config.feedback = estimation::CollocatedParams::from_yaml(root["feedback"]);
    section = "nominal_plant";
    config.nominal_plant = NominalPlantParams::from_yaml(root["nominal_plant"]);
    section = "study";
    const YAML::Node s = root["study"];
    check_keys(s,
               {"duration_s", "periods_s", "sensor_period_s", "start_offset_m", "literal_start", "warmup_controller", "warmup_ramp_s",
                "warmup_hold_s", "truth_position_noise_m", "truth_velocity_noise_mps", "convergence_band_cm",
                "motor_efficiency", "seed"},
               "study");
    StudySettings& st = config.study;
    if (s) {
      read(s, "duration_s", st.duration_s);
      read(s, "periods_s", st.periods_s);
      read(s, "sensor_period_s", st.sensor_period_s);
      st.start_offset_m = read_vec3(s, "start_offset_m", st.start_offset_m);
      read(s, "literal_start", st.literal_start);
      read(s, "warmup_controller", st.warmup_controller);
      read(s, "warmup_ramp_s", st.warmup_ramp_s);
      read(s, "warmup_hold_s", st.warmup_hold_s);
      read(s, "truth_position_noise_m", st.truth_position_noise_m);
      read(s, "truth_velocity_noise_mps", st.truth_velocity_noise_mps);
      read(s, "convergence_band_cm", st.convergence_band_cm);
      read(s, "motor_efficiency", st.motor_efficiency);
      read(s, "seed", st.seed);
    }
    st.validate();
  } catch (const std::invalid_argument& e) {
    const auto it = origin.find(section);
    if (it == origin.end()) throw;
    throw std::invalid_argument(fmt::format("config {}: {}", it->second, e.what()));
  }
  return config;
}

}  // namespace cdcr::study
