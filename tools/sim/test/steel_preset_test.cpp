// deploy/config/plant_paper_steel.yaml: the paper's simulation materials as a plant. Its model section
// is derived from its plant section (recomputed here from the plant's parameters), and the plant stays
// a robot at its substep: at rest, under one cable's pull and under full pull.
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "plant/plant.hpp"
#include "tools/sim/study_config.hpp"

namespace cdcr::study {
namespace {

const std::filesystem::path kSteel = std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/config/plant_paper_steel.yaml";

TEST(SteelPreset, HoldsThePapersMaterialsAndItsModelIsDerivedFromThem) {
  const StudyConfig c = load_study_config({kSteel});
  const plant::PlantParams& p = c.plant;
  EXPECT_EQ(p.rod.youngs_modulus_Pa, 210e9);   // paper, section 4
  EXPECT_EQ(p.rod.shear_modulus_Pa, 80e9);
  EXPECT_EQ(p.rod.density_kg_per_m3, 8000.0);
  EXPECT_EQ(p.disks.diameter_m, 0.06);
  EXPECT_EQ(p.rod.length_m, 0.30);
  // Six gaps in series; per gap the rod (E I / h, E A / h) and the springs (bending k r^2 sum cos^2 =
  // k r^2 n / 2 for n springs evenly around the axis; axially n k).
  const double pi = std::numbers::pi, d = p.rod.diameter_m, h = p.rod.length_m / p.disks.count;
  const double n = p.springs.per_gap, k = p.springs.stiffness_N_per_m, r = p.springs.radius_m;
  const double ei = p.rod.youngs_modulus_Pa * pi * std::pow(d, 4) / 64.0;
  const double ea = p.rod.youngs_modulus_Pa * pi * d * d / 4.0;
  const double k_b = (ei / h + k * r * r * n / 2.0) / p.disks.count;
  const double k_a = (ea / h + n * k) / p.disks.count;
  const double disk_kg = pi * std::pow(p.disks.diameter_m / 2, 2) * p.disks.thickness_m * p.disks.density_kg_per_m3;
  const double mass_kg = p.disks.count * disk_kg + p.rod.density_kg_per_m3 * pi * d * d / 4.0 * p.rod.length_m;
  std::printf("derived: k_b %.4f N m/rad, k_a %.5g N/m, mass %.5f kg, weight %.4f N\n", k_b, k_a, mass_kg,
              mass_kg * p.gravity_mps2);
  // The preset rounds to 3-4 digits: 0.5 %.
  EXPECT_NEAR(c.model.bending_stiffness_Nm_per_rad, k_b, 5e-3 * k_b);
  EXPECT_NEAR(c.model.axial_stiffness_N_per_m, k_a, 5e-3 * k_a);
  EXPECT_NEAR(c.model.moving_mass_kg, mass_kg, 5e-3 * mass_kg);
  EXPECT_NEAR(c.model.net_weight_N, mass_kg * p.gravity_mps2, 5e-3 * mass_kg * p.gravity_mps2);
}

// At the preset's substep the plant stays finite and where physics puts it; at 3x the substep it does
// not, so the substep is what keeps it stable; with the rig's damping ratio (1.0) not even at half of it.
TEST(SteelPreset, PlantIsStableAtItsSubstepAndNotAtThreeTimesIt) {
  const StudyConfig c = load_study_config({kSteel});
  struct Case {
    const char* name;
    Vec4 torque_Nm;
  };
  for (const Case& load : {Case{"rest", Vec4::Zero()}, Case{"one cable 0.5 N m", Vec4(0.5, 0, 0, 0)},
                           Case{"four cables 3 N m", Vec4::Constant(3.0)}, Case{"full pull", Vec4::Constant(6.0)}}) {
    plant::Plant plant(c.plant, 1);
    plant.reset();
    plant.set_torque_command(load.torque_Nm);
    for (int k = 0; k < 1000 && !plant.diverged(); ++k) plant.step(1e-3);
    const Vec3 tip = plant.tip_truth().p_WT_m;
    std::printf("%s, substep %g s: diverged %d, tip (%.3f, %.3f, %.3f) cm after 1 s\n", load.name,
                c.plant.substep_s, plant.diverged(), 100 * tip.x(), 100 * tip.y(), 100 * tip.z());
    EXPECT_FALSE(plant.diverged()) << load.name;
    if (load.torque_Nm.isZero()) EXPECT_NEAR(tip.z(), c.plant.rod.length_m, 1e-4);  // steel: 0.1 mm at most
    if (load.torque_Nm(0) == 0.5) EXPECT_GT(tip.x(), 0.1);  // 33 N on cable 0 bends it over (~70 deg)
    if (load.torque_Nm(0) == 3.0) {  // 4 x 200 N: straight, a fraction of a millimetre shorter (cables stretch)
      EXPECT_LT(std::hypot(tip.x(), tip.y()), 1e-4);
      EXPECT_GT(tip.z(), c.plant.rod.length_m - 1e-3);
    }
    if (load.torque_Nm(0) == 6.0) EXPECT_GT(std::hypot(tip.x(), tip.y()), 0.1);  // full pull buckles it sideways
  }
  plant::PlantParams coarse = c.plant;
  coarse.substep_s = 3.0 * c.plant.substep_s;
  plant::Plant plant(coarse, 1);
  plant.reset();
  for (int k = 0; k < 1000 && !plant.diverged(); ++k) plant.step(1e-3);
  EXPECT_TRUE(plant.diverged()) << "substep " << coarse.substep_s << " s held: the preset's comment is stale";
  // The rig's damping ratio 1.0 is not stable with steel even at half the preset's substep.
  plant::PlantParams rig_damping = c.plant;
  rig_damping.rod.damping_ratio = 1.0;
  rig_damping.substep_s = 0.5 * c.plant.substep_s;
  plant::Plant damped(rig_damping, 1);
  damped.reset();
  for (int k = 0; k < 100 && !damped.diverged(); ++k) damped.step(1e-3);
  EXPECT_TRUE(damped.diverged()) << "damping ratio 1.0 held at " << rig_damping.substep_s << " s";
}

}  // namespace
}  // namespace cdcr::study
