// Parameter validation, YAML loading and the preset file (deploy/config/plant_rig.yaml).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>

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

std::string error_of(const std::string& yaml) {
  try {
    PlantParams::from_yaml(YAML::Load(yaml)["plant"]);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(PlantParams, PresetFileEqualsCodeDefaults) {
  // ctest runs from the project source directory (cdcr_add_tests sets WORKING_DIRECTORY).
  const YAML::Node file = YAML::LoadFile("deploy/config/plant_rig.yaml");
  const PlantParams loaded = PlantParams::from_yaml(file["plant"]);
  expect_equal(loaded, PlantParams{});
  // Every key of the file was read (from_yaml rejects unknown keys), and the file sets every field:
  // flipping each default in a copy and reloading would be circular, so count the leaves instead.
  int leaves = 0;
  std::function<void(const YAML::Node&)> count = [&](const YAML::Node& n) {
    if (n.IsMap()) for (const auto& kv : n) count(kv.second);
    else ++leaves;
  };
  count(file["plant"]);
  // 69 fields; motors.spool_radius_m is a rig constant, declared in rig.yaml (config/config.hpp).
  EXPECT_EQ(leaves, 68) << "the preset must list every field of PlantParams but the rig's constants";
  EXPECT_FALSE(file["plant"]["motors"]["spool_radius_m"]);
}

TEST(PlantParams, LegacyPresetIsTheRigWithTheNewFeaturesOff) {
  const PlantParams legacy =
      PlantParams::from_yaml(YAML::LoadFile("deploy/config/plant_legacy.yaml")["plant"]);
  PlantParams expected;
  expected.springs.clamped = false;
  expected.water.linear_drag_enabled = false;
  ASSERT_FALSE(expected.cables.friction_enabled);  // off by default too (plant_params.hpp says why)
  expect_equal(legacy, expected);
}

TEST(PlantParams, NewFeaturesValidateNamingValueAndLimit) {
  const std::string e1 = error_of("plant:\n  springs:\n    active_coils: 12\n");
  std::cout << "  message: " << e1 << "\n";
  EXPECT_NE(e1.find("not within 1 % of plant.springs.stiffness_N_per_m = 600"), std::string::npos) << e1;
  EXPECT_EQ(error_of("plant:\n  springs:\n    active_coils: 12\n    clamped: false\n"), "");
  const std::string e2 = error_of("plant:\n  cables:\n    friction_coefficient: 1.5\n");
  EXPECT_NE(e2.find("plant.cables.friction_coefficient = 1.5 is above the maximum 1"), std::string::npos) << e2;
  const std::string e3 = error_of("plant:\n  cables:\n    friction_smoothing_speed_mps: 0\n");
  EXPECT_NE(e3.find("plant.cables.friction_smoothing_speed_mps = 0 is below the minimum 0.0001"), std::string::npos) << e3;
  const std::string e4 = error_of("plant:\n  water:\n    kinematic_viscosity_m2_per_s: -1\n");
  EXPECT_NE(e4.find("plant.water.kinematic_viscosity_m2_per_s = -1 is below the minimum"), std::string::npos) << e4;
  const std::string e5 = error_of("plant:\n  water:\n    linear_drag_reference_frequency_radps: 0\n");
  EXPECT_NE(e5.find("plant.water.linear_drag_reference_frequency_radps = 0"), std::string::npos) << e5;
  const std::string e6 = error_of("plant:\n  springs:\n    wire_diameter_m: 0.02\n    clamped: false\n");
  EXPECT_NE(e6.find("plant.springs.wire_diameter_m = 0.02 is above the maximum 0.01"), std::string::npos) << e6;
  // The preset's helix has the modelled axial rate (G d^4 / (8 D^3 n), recomputed here).
  const PlantParams p;
  const double k = p.springs.wire_shear_modulus_Pa * std::pow(p.springs.wire_diameter_m, 4) /
                   (8.0 * std::pow(p.springs.mean_coil_diameter_m, 3) * p.springs.active_coils);
  std::cout << "  helix axial rate " << k << " N/m, modelled " << p.springs.stiffness_N_per_m << " N/m\n";
  EXPECT_NEAR(k, p.springs.stiffness_N_per_m, 0.001 * p.springs.stiffness_N_per_m);
}

TEST(PlantParams, MissingKeysKeepDefaults) {
  const PlantParams p = PlantParams::from_yaml(YAML::Load("plant:\n  disks:\n    count: 12\n")["plant"]);
  EXPECT_EQ(p.disks.count, 12);
  PlantParams expected;
  expected.disks.count = 12;
  expect_equal(p, expected);
  expect_equal(PlantParams::from_yaml(YAML::Node()), PlantParams{});
}

TEST(PlantParams, UnknownKeysThrowNamingTheKey) {
  EXPECT_NE(error_of("plant:\n  rod:\n    lenght_m: 0.3\n").find("plant.rod.lenght_m"), std::string::npos);
  EXPECT_NE(error_of("plant:\n  substeps: 1\n").find("plant.substeps"), std::string::npos);
  EXPECT_NE(error_of("plant:\n  water:\n    current:\n      sigma: 1\n").find("plant.water.current.sigma"),
            std::string::npos);
}

TEST(PlantParams, BadValuesThrowNamingKeyValueAndLimit) {
  const std::string e1 = error_of("plant:\n  disks:\n    count: 0\n");
  std::cout << "  message: " << e1 << "\n";
  EXPECT_NE(e1.find("plant.disks.count = 0 is below the minimum 2"), std::string::npos) << e1;
  const std::string e2 = error_of("plant:\n  rod:\n    youngs_modulus_Pa: -1\n");
  EXPECT_NE(e2.find("plant.rod.youngs_modulus_Pa = -1"), std::string::npos) << e2;
  const std::string e3 = error_of("plant:\n  substep_s: 0.01\n");
  EXPECT_NE(e3.find("plant.substep_s = 0.01 is above the maximum 0.001"), std::string::npos) << e3;
  const std::string e4 = error_of("plant:\n  motors:\n    encoder_location: shaft\n");
  EXPECT_NE(e4.find("plant.motors.encoder_location"), std::string::npos) << e4;
  const std::string e5 = error_of("plant:\n  water:\n    current:\n      mean_mps: [1, 2]\n");
  EXPECT_NE(e5.find("plant.water.current.mean_mps"), std::string::npos) << e5;
  const std::string e6 = error_of("plant:\n  cables:\n    damping_Ns_per_m: abc\n");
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
