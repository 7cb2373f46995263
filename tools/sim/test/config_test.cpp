#include <fstream>

#include <gtest/gtest.h>

#include "tools/sim/study_config.hpp"

namespace cdcr::study {
namespace {

const std::filesystem::path kPresets = std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/config";

TEST(StudyConfig, PresetsEqualTheCodeDefaults) {
  const StudyConfig presets = load_study_config({kPresets / "plant_rig.yaml", kPresets / "model.yaml",
                                                 kPresets / "controllers.yaml", kPresets / "estimator.yaml",
                                                 kPresets / "study.yaml"});
  const StudyConfig defaults = load_study_config();
  const model::NominalParams &m = presets.model, &d = defaults.model;
  EXPECT_EQ(m.rest_length_m, d.rest_length_m);
  EXPECT_EQ(m.cable_radius_m, d.cable_radius_m);
  for (int i = 0; i < kNumCables; ++i) EXPECT_NEAR(m.cable_angle_rad[i], d.cable_angle_rad[i], 1e-15);
  EXPECT_EQ(m.bending_stiffness_Nm_per_rad, d.bending_stiffness_Nm_per_rad);
  EXPECT_EQ(m.axial_stiffness_N_per_m, d.axial_stiffness_N_per_m);
  EXPECT_EQ(m.bending_damping_Nms_per_rad, d.bending_damping_Nms_per_rad);
  EXPECT_EQ(m.axial_damping_Ns_per_m, d.axial_damping_Ns_per_m);
  EXPECT_EQ(m.moving_mass_kg, d.moving_mass_kg);
  EXPECT_EQ(m.mass_points, d.mass_points);
  EXPECT_EQ(m.net_weight_N, d.net_weight_N);
  EXPECT_EQ(m.motor_inertia_kg_m2, d.motor_inertia_kg_m2);
  EXPECT_EQ(m.motor_viscous_friction_Nms_per_rad, d.motor_viscous_friction_Nms_per_rad);
  EXPECT_EQ(m.spool_radius_m, d.spool_radius_m);
  const StudySettings &s = presets.study, &t = defaults.study;
  EXPECT_EQ(s.duration_s, t.duration_s);
  EXPECT_EQ(s.periods_s, t.periods_s);
  EXPECT_EQ(s.sensor_period_s, t.sensor_period_s);
  EXPECT_EQ(s.start_offset_m, t.start_offset_m);
  EXPECT_EQ(s.literal_start, t.literal_start);
  EXPECT_EQ(s.warmup_ramp_s, t.warmup_ramp_s);
  EXPECT_EQ(s.warmup_hold_s, t.warmup_hold_s);
  EXPECT_EQ(s.truth_position_noise_m, t.truth_position_noise_m);
  EXPECT_EQ(s.truth_velocity_noise_mps, t.truth_velocity_noise_mps);
  EXPECT_EQ(s.convergence_band_cm, t.convergence_band_cm);
  EXPECT_EQ(s.motor_efficiency, t.motor_efficiency);
  EXPECT_EQ(s.seed, t.seed);
}

TEST(StudyConfig, ErrorsNameTheFileAndTheKey) {
  const auto dir = std::filesystem::temp_directory_path();
  const auto file = dir / "cdcr_study_config_test.yaml";
  std::ofstream(file) << "study:\n  periods_s: [0.0015]\n";
  try {
    load_study_config({file});
    FAIL() << "a period that is not a multiple of the sensor period must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0.0015"), std::string::npos) << e.what();
  }
  std::ofstream(file) << "studdy: {}\n";
  EXPECT_THROW(load_study_config({file}), std::invalid_argument);
  std::ofstream(file) << "study: [unclosed\n";
  EXPECT_THROW(load_study_config({file}), std::runtime_error);
  EXPECT_THROW(load_study_config({dir / "does_not_exist.yaml"}), std::runtime_error);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace cdcr::study
