// Parameter validation, reading the `plant:` section and the preset file (deploy/config/plant_rig.yaml).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "config/archive.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::plant {
namespace {

// Every field, compared one by one, so a new field cannot be forgotten silently in one place only.
void expect_equal(const PlantParams& a, const PlantParams& b) {
#define CDCR_EQ(field) EXPECT_EQ(a.field, b.field) << #field
  CDCR_EQ(substep_s); CDCR_EQ(gravity_mps2);
  CDCR_EQ(rod.length_m); CDCR_EQ(rod.diameter_m); CDCR_EQ(rod.youngs_modulus_Pa); CDCR_EQ(rod.shear_modulus_Pa);
  CDCR_EQ(rod.density_kg_per_m3); CDCR_EQ(rod.shear_coefficient); CDCR_EQ(rod.damping_ratio);
  CDCR_EQ(disks.count); CDCR_EQ(disks.diameter_m); CDCR_EQ(disks.thickness_m); CDCR_EQ(disks.density_kg_per_m3);
  CDCR_EQ(springs.enabled); CDCR_EQ(springs.per_gap); CDCR_EQ(springs.radius_m); CDCR_EQ(springs.first_angle_rad);
  CDCR_EQ(springs.stiffness_N_per_m); CDCR_EQ(springs.damping_Ns_per_m); CDCR_EQ(springs.solid_length_fraction); CDCR_EQ(springs.contact_stiffness_N_per_m);
  CDCR_EQ(springs.clamped); CDCR_EQ(springs.wire_diameter_m); CDCR_EQ(springs.mean_coil_diameter_m);
  CDCR_EQ(springs.active_coils); CDCR_EQ(springs.wire_youngs_modulus_Pa); CDCR_EQ(springs.wire_shear_modulus_Pa);
  CDCR_EQ(cables.hole_radius_m); CDCR_EQ(cables.axial_stiffness_N); CDCR_EQ(cables.damping_Ns_per_m);
  CDCR_EQ(cables.rest_length_offset_m); CDCR_EQ(cables.friction_enabled); CDCR_EQ(cables.friction_coefficient);
  CDCR_EQ(cables.friction_smoothing_speed_mps);
  CDCR_EQ(motors.torque_limit_Nm); CDCR_EQ(motors.no_load_speed_radps); CDCR_EQ(motors.gear_ratio); CDCR_EQ(motors.spool_radius_m);
  CDCR_EQ(motors.output_inertia_kg_m2); CDCR_EQ(motors.torque_time_constant_s); CDCR_EQ(motors.coulomb_friction_Nm);
  CDCR_EQ(motors.friction_smoothing_radps); CDCR_EQ(motors.viscous_friction_Nms_per_rad); CDCR_EQ(motors.encoder_bits);
  CDCR_EQ(motors.encoder_location); CDCR_EQ(motors.torque_noise_Nm); CDCR_EQ(motors.speed_noise_radps);
  CDCR_EQ(water.enabled); CDCR_EQ(water.density_kg_per_m3); CDCR_EQ(water.disk_axial_drag_coefficient);
  CDCR_EQ(water.disk_lateral_drag_coefficient); CDCR_EQ(water.rod_drag_coefficient);
  CDCR_EQ(water.lateral_added_mass_coefficient); CDCR_EQ(water.axial_added_mass_coefficient);
  CDCR_EQ(water.rocking_added_inertia_coefficient); CDCR_EQ(water.rocking_drag_coefficient);
  CDCR_EQ(water.linear_drag_enabled); CDCR_EQ(water.kinematic_viscosity_m2_per_s);
  CDCR_EQ(water.linear_drag_reference_frequency_radps);
  CDCR_EQ(water.current.mean_mps); CDCR_EQ(water.current.amplitude_mps); CDCR_EQ(water.current.period_s);
  CDCR_EQ(water.current.noise_sigma_mps); CDCR_EQ(water.current.noise_time_constant_s);
  CDCR_EQ(imu.accel_noise_density_mps2_per_rtHz); CDCR_EQ(imu.accel_bias_sigma_mps2);
  CDCR_EQ(imu.gyro_noise_density_radps_per_rtHz); CDCR_EQ(imu.gyro_bias_sigma_radps); CDCR_EQ(imu.orientation_noise_rad);
#undef CDCR_EQ
}

// `text`: the keys of the `plant:` section.
std::string error_of(const std::string& text) {
  try {
    config::params_from_text<PlantParams>(text, "plant");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

PlantParams from_file(const char* path) {
  return config::read_params<PlantParams>(config::ConfigFile::load(path).section("plant"));
}

// The dotted key of every line with a value in a block-style YAML text ("plant.rod.length_m"), sorted.
std::vector<std::string> value_keys(const std::string& text) {
  std::vector<std::string> keys;
  std::vector<std::pair<std::size_t, std::string>> sections;   // indent and name of the maps around the line
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const std::size_t indent = line.find_first_not_of(' ');
    if (indent == std::string::npos || line[indent] == '#') continue;
    const std::size_t colon = line.find(':', indent);
    if (colon == std::string::npos) continue;
    while (!sections.empty() && sections.back().first >= indent) sections.pop_back();
    std::string path;
    for (const auto& section : sections) path += section.second + ".";
    const std::string key = line.substr(indent, colon - indent);
    const std::size_t value = line.find_first_not_of(' ', colon + 1);
    if (value == std::string::npos || line[value] == '#') sections.emplace_back(indent, key);
    else keys.push_back(path + key);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

TEST(PlantParams, PresetFileEqualsCodeDefaults) {
  // ctest runs from the project source directory (cdcr_add_tests sets WORKING_DIRECTORY).
  const char* path = "deploy/config/plant_rig.yaml";
  expect_equal(from_file(path), PlantParams{});
  // Every key of the file was read (read_params rejects unknown keys), and the file sets every field:
  // flipping each default in a copy and reloading would be circular, so compare the keys instead with
  // those the code declares (serialize(), as printed).
  std::ifstream in(path);
  const std::vector<std::string> in_file =
      value_keys(std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()));
  std::vector<std::string> declared = value_keys(config::print_params("plant", PlantParams{}));
  // motors.spool_radius_m is a rig constant: printed as rig.spool_radius_m, declared in rig.yaml
  // (config/config.hpp), never in the plant's own section.
  std::erase_if(declared, [](const std::string& key) { return !key.starts_with("plant."); });
  EXPECT_EQ(in_file, declared) << "the preset must list every field of PlantParams but the rig's constants";
  // 69 fields, less the one rig constant.
  EXPECT_EQ(in_file.size(), 68u);
  EXPECT_EQ(std::count(in_file.begin(), in_file.end(), "plant.motors.spool_radius_m"), 0);
}

TEST(PlantParams, LegacyPresetIsTheRigWithTheNewFeaturesOff) {
  const PlantParams legacy = from_file("deploy/config/plant_legacy.yaml");
  PlantParams expected;
  expected.springs.clamped = false;
  expected.water.linear_drag_enabled = false;
  ASSERT_FALSE(expected.cables.friction_enabled);  // off by default too (plant_params.hpp says why)
  expect_equal(legacy, expected);
}

TEST(PlantParams, NewFeaturesValidateNamingValueAndLimit) {
  const std::string e1 = error_of("springs:\n  active_coils: 12\n");
  std::cout << "  message: " << e1 << "\n";
  EXPECT_NE(e1.find("not within 1 % of plant.springs.stiffness_N_per_m = 600"), std::string::npos) << e1;
  EXPECT_EQ(error_of("springs:\n  active_coils: 12\n  clamped: false\n"), "");
  const std::string e2 = error_of("cables:\n  friction_coefficient: 1.5\n");
  EXPECT_NE(e2.find("plant.cables.friction_coefficient = 1.5 is above the maximum 1"), std::string::npos) << e2;
  const std::string e3 = error_of("cables:\n  friction_smoothing_speed_mps: 0\n");
  EXPECT_NE(e3.find("plant.cables.friction_smoothing_speed_mps = 0 is below the minimum 0.0001"), std::string::npos) << e3;
  const std::string e4 = error_of("water:\n  kinematic_viscosity_m2_per_s: -1\n");
  EXPECT_NE(e4.find("plant.water.kinematic_viscosity_m2_per_s = -1 is below the minimum"), std::string::npos) << e4;
  const std::string e5 = error_of("water:\n  linear_drag_reference_frequency_radps: 0\n");
  EXPECT_NE(e5.find("plant.water.linear_drag_reference_frequency_radps = 0"), std::string::npos) << e5;
  const std::string e6 = error_of("springs:\n  wire_diameter_m: 0.02\n  clamped: false\n");
  EXPECT_NE(e6.find("plant.springs.wire_diameter_m = 0.02 is above the maximum 0.01"), std::string::npos) << e6;
  // The preset's helix has the modelled axial rate (G d^4 / (8 D^3 n), recomputed here).
  const PlantParams p;
  const double k = p.springs.wire_shear_modulus_Pa * std::pow(p.springs.wire_diameter_m, 4) /
                   (8.0 * std::pow(p.springs.mean_coil_diameter_m, 3) * p.springs.active_coils);
  std::cout << "  helix axial rate " << k << " N/m, modelled " << p.springs.stiffness_N_per_m << " N/m\n";
  EXPECT_NEAR(k, p.springs.stiffness_N_per_m, 0.001 * p.springs.stiffness_N_per_m);
}

TEST(PlantParams, MissingKeysKeepDefaults) {
  const PlantParams p = config::params_from_text<PlantParams>("disks:\n  count: 12\n", "plant");
  EXPECT_EQ(p.disks.count, 12);
  PlantParams expected;
  expected.disks.count = 12;
  expect_equal(p, expected);
  expect_equal(config::params_from_text<PlantParams>("", "plant"), PlantParams{});
}

TEST(PlantParams, UnknownKeysThrowNamingTheKey) {
  EXPECT_NE(error_of("rod:\n  lenght_m: 0.3\n").find("plant.rod.lenght_m"), std::string::npos);
  EXPECT_NE(error_of("substeps: 1\n").find("plant.substeps"), std::string::npos);
  EXPECT_NE(error_of("water:\n  current:\n    sigma: 1\n").find("plant.water.current.sigma"),
            std::string::npos);
}

TEST(PlantParams, BadValuesThrowNamingKeyValueAndLimit) {
  const std::string e1 = error_of("disks:\n  count: 0\n");
  std::cout << "  message: " << e1 << "\n";
  EXPECT_NE(e1.find("plant.disks.count = 0 is below the minimum 2"), std::string::npos) << e1;
  const std::string e2 = error_of("rod:\n  youngs_modulus_Pa: -1\n");
  EXPECT_NE(e2.find("plant.rod.youngs_modulus_Pa = -1"), std::string::npos) << e2;
  const std::string e3 = error_of("substep_s: 0.01\n");
  EXPECT_NE(e3.find("plant.substep_s = 0.01 is above the maximum 0.001"), std::string::npos) << e3;
  const std::string e4 = error_of("motors:\n  encoder_location: shaft\n");
  EXPECT_NE(e4.find("plant.motors.encoder_location"), std::string::npos) << e4;
  const std::string e5 = error_of("water:\n  current:\n    mean_mps: [1, 2]\n");
  EXPECT_NE(e5.find("plant.water.current.mean_mps"), std::string::npos) << e5;
  const std::string e6 = error_of("cables:\n  damping_Ns_per_m: abc\n");
  EXPECT_NE(e6.find("plant.cables.damping_Ns_per_m"), std::string::npos) << e6;

  PlantParams p;
  p.springs.radius_m = 0.05;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = PlantParams{};
  p.motors.torque_limit_Nm = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Plant(p, 1), std::invalid_argument);
}

}  // namespace
}  // namespace cdcr::plant
