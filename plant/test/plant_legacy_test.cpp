// The legacy preset (deploy/config/plant_legacy.yaml) with the new code is the plant before issue 13.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "config/archive.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::plant {
namespace {

struct Golden {
  Vec3 tip, v;
  Quat q;
  Vec4 tension, angle;
  double energy;
};

// Printed by the OLD code, commit 7e180c1 (git archive 7e180c1 plant model into build-old/src, compiled
// with -O3 -DNDEBUG with build-old/golden.cpp, whose run is the one below): 1.2 s of three torque
// patterns, air and water (with its current), seed 42.
const Golden kOld[2] = {
    {Vec3(0.1184594657848974, 0.1026799047366385, 0.21490551052969045),
     Vec3(-0.083148651838391818, 0.20688335043765269, -0.046801599423967409),
     Quat(0.85712310908846878, -0.36744636061912161, 0.35967652623685092, -0.030918350675145503),
     Vec4(6.2986749678487559, 7.2178921602837054, 4.9279832127332206, 5.0299942990135751),
     Vec4(2.6053704944245188, 2.6946290015196146, 0.15828764254994959, 0.07027549484501093), 0.46845104692926809},
    {Vec3(0.086296330556554335, 0.078959062377699785, 0.24173593359162837),
     Vec3(-0.014948224272034651, -0.14578925978353557, 0.054379089602372165),
     Quat(0.8812567956280194, -0.34073417671097139, 0.32668408168518542, -0.023752720981798519),
     Vec4(7.2829576954923354, 7.707410135281255, 4.4412679377359803, 4.0683987063062759),
     Vec4(2.4673122235148108, 2.5649117511440349, 0.25224396580794511, 0.15493205957644976), 0.32682553405222781}};

struct Outcome {
  TipState tip;
  Vec4 tension, angle;
  double energy;
};

Outcome run(PlantParams p, bool water) {
  p.water.enabled = water;
  Plant plant(p, 42);
  const Vec4 pattern[3] = {Vec4(0.30, 0.05, 0.02, 0.05), Vec4(0.05, 0.25, 0.05, 0.02), Vec4(0.1, 0.1, 0.1, 0.1)};
  for (const Vec4& tau : pattern) {
    plant.set_torque_command(tau);
    for (int k = 0; k < 400; ++k) plant.step(1e-3);
  }
  return {plant.tip_truth(), plant.cable_tension_N(), plant.read_motors().angle_rad, plant.mechanical_energy_J()};
}

PlantParams legacy() {
  return config::read_params<PlantParams>(config::ConfigFile::load("deploy/config/plant_legacy.yaml").section("plant"));
}

// The run swings the tip by more than 10 cm and is chaotic enough that any change of a force term
// moves these digits; the same operations in the same order reproduce them to rounding (1e-12).
TEST(PlantLegacy, LegacyPresetReproducesTheOldPlant) {
  const PlantParams p = legacy();
  for (int w = 0; w < 2; ++w) {
    const Outcome r = run(p, w == 1);
    const Golden& g = kOld[w];
    const double tol = 1e-12;
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(r.tip.p_WT_m[a], g.tip[a], tol) << "water " << w << " axis " << a;
      EXPECT_NEAR(r.tip.v_WT_mps[a], g.v[a], tol) << "water " << w << " axis " << a;
    }
    EXPECT_NEAR(r.tip.q_WT.angularDistance(g.q), 0.0, tol) << "water " << w;
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(r.tension[i], g.tension[i], 1e-10) << "water " << w << " cable " << i;
      EXPECT_NEAR(r.angle[i], g.angle[i], tol) << "water " << w << " motor " << i;
    }
    EXPECT_NEAR(r.energy, g.energy, tol) << "water " << w;
  }
}

// The new plant is a different one: the same run ends elsewhere (this test fails if the three
// features did nothing).
TEST(PlantLegacy, NewDefaultsChangeTheRun) {
  for (int w = 0; w < 2; ++w) {
    const Outcome r = run(PlantParams{}, w == 1);
    const double moved = (r.tip.p_WT_m - kOld[w].tip).norm();
    std::cout << "  " << (w ? "water" : "air") << ": new plant's tip ends " << moved * 1e3
              << " mm from the old one's\n";
    EXPECT_GT(moved, 1e-3);
  }
}

// Each feature alone changes the run: none of the three switches is dead.
TEST(PlantLegacy, EachFeatureAloneChangesTheRun) {
  for (int f = 0; f < 3; ++f) {
    PlantParams p = legacy();
    if (f == 0) p.springs.clamped = true;
    if (f == 1) p.cables.friction_enabled = true;
    if (f == 2) p.water.linear_drag_enabled = true;
    const Outcome r = run(p, true);
    const double moved = (r.tip.p_WT_m - kOld[1].tip).norm();
    std::cout << "  feature " << f << " (0 springs clamped, 1 cable friction, 2 linear drag) alone: tip ends "
              << moved * 1e3 << " mm from the old plant's\n";
    EXPECT_GT(moved, 1e-5) << f;
  }
}

}  // namespace
}  // namespace cdcr::plant
