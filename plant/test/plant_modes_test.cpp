// Linearised modes (plant/modes.hpp) against independent hand-written chain models.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include "plant/modes.hpp"
#include "plant/plant_params.hpp"

namespace cdcr::plant {
namespace {

constexpr double kPi = std::numbers::pi;

/// Air, no gravity, no rod damping, cables slack: the backbone (and springs, if enabled) alone.
PlantParams backbone(bool springs) {
  PlantParams p;
  p.gravity_mps2 = 0.0;
  p.rod.damping_ratio = 0.0;
  p.springs.enabled = springs;
  p.springs.damping_Ns_per_m = 0.0;
  p.cables.rest_length_offset_m = 0.05;
  return p;
}

bool is_bending(const Mode& m) { return m.shape.rfind("bend", 0) == 0; }

std::vector<double> frequencies_of(const ModesResult& r, const std::string& shape) {
  std::vector<double> f;
  for (const Mode& m : r.modes)
    if (shape == "bend" ? is_bending(m) : m.shape == shape) f.push_back(m.natural_frequency_radps);
  return f;
}

const Mode* first_bending(const ModesResult& r) {
  for (const Mode& m : r.modes)
    if (is_bending(m)) return &m;
  return nullptr;
}

/// Clamped spring rates, re-derived here from Timoshenko & Gere (Theory of Elastic Stability, sec. 2.19):
/// bending alpha0 = 2 E G I L / (pi n R (E + 2G)), shear beta0 = E I L / (pi n R^3); two-node Timoshenko
/// beam; own-axis torsion E d^4 / (64 D n).
struct SpringRates {
  double kvv, kvt, ktt, ktw;
};
SpringRates spring_rates(const SpringParams& s, double L) {
  const double E = s.wire_youngs_modulus_Pa, G = s.wire_shear_modulus_Pa, d = s.wire_diameter_m;
  const double D = s.mean_coil_diameter_m, R = D / 2, n = s.active_coils, I = kPi * std::pow(d, 4) / 64;
  const double alpha = 2 * E * G * I * L / (kPi * n * R * (E + 2 * G)), beta = E * I * L / (kPi * n * R * R * R);
  const double Phi = 12 * alpha / (beta * L * L);
  const double c = alpha / (std::pow(L, 3) * (1 + Phi));
  return {12 * c, -6 * L * c, (4 + Phi) * L * L * c, E * std::pow(d, 4) / (64 * D * n)};
}

struct Lumped {
  double h, m_disk, I_lat, I_ax;
  std::vector<double> m;  // translational mass of disk k (disk + its rod share)
};
Lumped lumped(const PlantParams& p) {
  Lumped L;
  const int n = p.disks.count;
  L.h = p.rod.length_m / n;
  const double R = p.disks.diameter_m / 2, t = p.disks.thickness_m;
  L.m_disk = p.disks.density_kg_per_m3 * kPi * R * R * t;
  L.I_lat = L.m_disk * (3 * R * R + t * t) / 12;
  L.I_ax = L.m_disk * R * R / 2;
  const double m_rod = p.rod.density_kg_per_m3 * kPi * p.rod.diameter_m * p.rod.diameter_m / 4 * L.h;
  for (int k = 0; k < n; ++k) L.m.push_back(L.m_disk + (k == n - 1 ? 0.5 : 1.0) * m_rod);
  return L;
}

/// Torsion of a fixed-free chain of n equal inertias I on n equal springs k: the eigenvalues of the
/// tridiagonal (2, -1; last diagonal 1) matrix, omega_j = 2 sqrt(k / I) sin((2j - 1) pi / (2 (2n + 1))).
double chain_twist_frequency(int n, double k, double I, int j) {
  return 2.0 * std::sqrt(k / I) * std::sin((2.0 * j - 1.0) * kPi / (2.0 * (2.0 * n + 1.0)));
}

/// Bending in one plane of the lumped chain, written out from the rod's discretisation
/// (plant/plant.hpp): coordinates x_k, theta_k of each disk; per gap the rotation energy
/// (EI/h + k_s r^2 n_s / 2) (theta_k - theta_{k-1})^2 / 2 and the shear kappa G A / h on
/// x_k - x_{k-1} - h (theta_{k-1} + theta_k) / 2 (the arc's chord points along the mid-tangent), plus,
/// if clamped, each spring's beam energy on (x_k - x_{k-1} - h theta_{k-1}, theta_k - theta_{k-1}).
std::vector<double> chain_bending_frequencies(const PlantParams& p) {
  const int n = p.disks.count;
  const Lumped L = lumped(p);
  const double h = L.h, d = p.rod.diameter_m;
  const double I = kPi * std::pow(d, 4) / 64, A = kPi * d * d / 4;
  const double k_rot = p.rod.youngs_modulus_Pa * I / h +
                       (p.springs.enabled ? p.springs.stiffness_N_per_m * std::pow(p.springs.radius_m, 2) *
                                                p.springs.per_gap / 2.0
                                          : 0.0);
  const double k_sh = p.rod.shear_coefficient * p.rod.shear_modulus_Pa * A / h;
  const bool clamped = p.springs.enabled && p.springs.clamped;
  const SpringRates s = spring_rates(p.springs, h);
  const int N = 2 * n;
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(N, N), M = Eigen::MatrixXd::Zero(N, N);
  auto add = [&](const Eigen::VectorXd& g, double k) { K += k * g * g.transpose(); };
  for (int k = 0; k < n; ++k) {  // gap k: from disk k-1 (k = 0: the base) to disk k
    Eigen::VectorXd rot = Eigen::VectorXd::Zero(N), shear = Eigen::VectorXd::Zero(N), v = Eigen::VectorXd::Zero(N);
    rot[2 * k + 1] = 1;
    shear[2 * k] = 1;
    shear[2 * k + 1] = -h / 2;
    v[2 * k] = 1;
    if (k > 0) {
      rot[2 * k - 1] = -1;
      shear[2 * k - 2] = -1;
      shear[2 * k - 1] = -h / 2;
      v[2 * k - 2] = -1;
      v[2 * k - 1] = -h;
    }
    add(rot, k_rot);
    add(shear, k_sh);
    if (clamped) {
      const double ns = p.springs.per_gap;
      K += ns * (s.kvv * v * v.transpose() + s.kvt * (v * rot.transpose() + rot * v.transpose()) +
                 s.ktt * rot * rot.transpose());
    }
    M(2 * k, 2 * k) = L.m[k];
    M(2 * k + 1, 2 * k + 1) = L.I_lat;
  }
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(K, M);
  std::vector<double> f;
  for (int i = 0; i < N; ++i) f.push_back(std::sqrt(es.eigenvalues()[i]));
  return f;
}

void print(const std::string& what, const ModesResult& r, int count) {
  std::cout << "  " << what << ":";
  for (int i = 0; i < std::min<int>(count, r.modes.size()); ++i)
    std::cout << " [" << r.modes[i].shape << " " << r.modes[i].natural_frequency_radps << " rad/s, zeta "
              << r.modes[i].damping_ratio * 100 << " %]";
  std::cout << "\n";
}

TEST(PlantModes, BareBackboneMatchesTheTorsionChainAndTheBendingChain) {
  ModesOptions o;
  o.torque_Nm.setZero();  // cables slack
  o.max_frequency_radps = 2000.0;
  const PlantParams p = backbone(false);
  const ModesResult r = linear_modes(p, o);
  print("bare backbone, air", r, 6);
  const Lumped L = lumped(p);
  const double h = L.h, d = p.rod.diameter_m;
  const double GJ = p.rod.shear_modulus_Pa * kPi * std::pow(d, 4) / 32;
  const std::vector<double> twist = frequencies_of(r, "twist");
  ASSERT_GE(twist.size(), 2u);
  for (int j = 1; j <= 2; ++j) {
    const double expected = chain_twist_frequency(p.disks.count, GJ / h, L.I_ax, j);
    std::cout << "  twist " << j << ": " << twist[j - 1] << " rad/s, chain formula " << expected << "\n";
    EXPECT_NEAR(twist[j - 1] / expected, 1.0, 1e-4);  // the same linear system: finite differences only
  }
  // Bending: the straight backbone's modes come in pairs (x and y), each pair at one chain frequency.
  const std::vector<double> bend = frequencies_of(r, "bend");
  const std::vector<double> chain = chain_bending_frequencies(p);
  ASSERT_GE(bend.size(), 4u);
  for (int j = 0; j < 2; ++j) {
    std::cout << "  bending " << j + 1 << ": " << bend[2 * j] << ", " << bend[2 * j + 1] << " rad/s, chain "
              << chain[j] << "\n";
    EXPECT_NEAR(bend[2 * j] / chain[j], 1.0, 1e-4);
    EXPECT_NEAR(bend[2 * j + 1] / chain[j], 1.0, 1e-4);
  }
  for (const Mode& m : r.modes) EXPECT_NEAR(m.damping_ratio, 0.0, 1e-6) << m.natural_frequency_radps;
}

TEST(PlantModes, ClampedSpringsStiffenTwistAndBendingAsTheChainPredicts) {
  ModesOptions o;
  o.torque_Nm.setZero();
  o.max_frequency_radps = 3000.0;
  for (const bool clamped : {false, true}) {
    PlantParams p = backbone(true);
    p.springs.clamped = clamped;
    const ModesResult r = linear_modes(p, o);
    print(clamped ? "backbone + clamped springs, air" : "backbone + point-to-point springs, air", r, 6);
    const Lumped L = lumped(p);
    const double h = L.h;
    const double GJ = p.rod.shear_modulus_Pa * kPi * std::pow(p.rod.diameter_m, 4) / 32;
    const SpringRates s = spring_rates(p.springs, h);
    // Twisting the gap by phi moves each spring's end sideways by r phi and twists it by phi.
    const double k_twist = GJ / h + (clamped ? p.springs.per_gap * (s.kvv * std::pow(p.springs.radius_m, 2) + s.ktw) : 0.0);
    const std::vector<double> twist = frequencies_of(r, "twist");
    ASSERT_FALSE(twist.empty());
    const double expected = chain_twist_frequency(p.disks.count, k_twist, L.I_ax, 1);
    std::cout << "  first twist " << twist[0] << " rad/s, chain formula " << expected << " (gap torsion "
              << k_twist << " N m/rad)\n";
    EXPECT_NEAR(twist[0] / expected, 1.0, 1e-4);
    const std::vector<double> bend = frequencies_of(r, "bend");
    const std::vector<double> chain = chain_bending_frequencies(p);
    ASSERT_GE(bend.size(), 4u);
    for (int j = 0; j < 2; ++j) {
      std::cout << "  bending " << j + 1 << ": " << bend[2 * j] << " rad/s, chain " << chain[j] << "\n";
      EXPECT_NEAR(bend[2 * j] / chain[j], 1.0, 1e-4);
      EXPECT_NEAR(bend[2 * j + 1] / chain[j], 1.0, 1e-4);
    }
  }
}

TEST(PlantModes, LinearDragRaisesTheDampingUnderWater) {
  ModesOptions o;  // default: 0.03 N m each, straight, cables taut
  PlantParams p;
  p.water.enabled = true;
  p.springs.clamped = false;
  p.cables.friction_enabled = false;
  p.water.linear_drag_enabled = false;
  const ModesResult without = linear_modes(p, o);
  p.water.linear_drag_enabled = true;
  const ModesResult with = linear_modes(p, o);
  print("water, quadratic drag only", without, 4);
  print("water, with linear drag", with, 4);
  const Mode* a = first_bending(without);
  const Mode* b = first_bending(with);
  ASSERT_TRUE(a && b);
  // Estimate: a disk-and-rod-share's linear drag over twice its mass (with added mass) times omega:
  // c / (2 m omega), with c = (2 pi R^2 + 2 pi D h) rho sqrt(nu omega_ref / 2).
  const Lumped L = lumped(p);
  const double R = p.disks.diameter_m / 2, rho = p.water.density_kg_per_m3;
  const double cA = rho * std::sqrt(p.water.kinematic_viscosity_m2_per_s * p.water.linear_drag_reference_frequency_radps / 2);
  const double c = (2 * kPi * R * R + 2 * kPi * p.rod.diameter_m * L.h) * cA;
  const double vol = kPi * R * R * p.disks.thickness_m + kPi * p.rod.diameter_m * p.rod.diameter_m / 4 * L.h;
  const double m = L.m[0] + rho * vol * p.water.lateral_added_mass_coefficient;
  const double estimate = c / (2 * m * b->natural_frequency_radps);
  const double rise = b->damping_ratio - a->damping_ratio;
  std::cout << "  first bending: zeta " << a->damping_ratio * 100 << " % -> " << b->damping_ratio * 100
            << " %, rise " << rise * 100 << " % (estimate c / (2 m omega) = " << estimate * 100 << " %)\n";
  // The estimate puts all the kinetic energy in translation; rotation carries some: 0.5-1.1 of it.
  EXPECT_GT(rise, 0.5 * estimate);
  EXPECT_LT(rise, 1.1 * estimate);
  EXPECT_NEAR(b->natural_frequency_radps / a->natural_frequency_radps, 1.0, 0.01);
}

TEST(PlantModes, CableFrictionDampsABentPose) {
  ModesOptions o;
  o.torque_Nm = Vec4(0.3, 0.1, 0.05, 0.1);  // bends towards cable 0
  PlantParams p;
  p.water.enabled = true;
  p.cables.friction_enabled = false;
  const ModesResult without = linear_modes(p, o);
  p.cables.friction_enabled = true;
  const ModesResult with = linear_modes(p, o);
  print("bent, water, frictionless cables", without, 4);
  print("bent, water, cable friction", with, 4);
  // The first mode bending across the bend's plane (the pose bends in x-z), in both.
  auto first_across = [](const ModesResult& r) -> const Mode* {
    for (const Mode& m : r.modes)
      if (m.shape == "bend-y") return &m;
    return nullptr;
  };
  const Mode* a = first_across(without);
  const Mode* b = first_across(with);
  ASSERT_TRUE(a && b);
  std::cout << "  first bend-y: " << a->natural_frequency_radps << " rad/s, zeta " << a->damping_ratio * 100
            << " % -> " << b->natural_frequency_radps << " rad/s, zeta " << b->damping_ratio * 100 << " %\n";
  EXPECT_GT(b->damping_ratio, a->damping_ratio + 0.003);
  EXPECT_GT(without.tip_W_m.x(), 0.02);
}

TEST(PlantModes, BadTorqueThrowsNamingValueAndLimit) {
  ModesOptions o;
  o.torque_Nm = Vec4(0.1, 7.0, 0.1, 0.1);
  try {
    linear_modes(PlantParams{}, o);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("torque[1] = 7 N m is beyond the motors' torque limit 6 N m"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cdcr::plant
