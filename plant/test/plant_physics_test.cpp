// Mechanics of the simulated rig, each against an independent closed-form calculation.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <vector>

#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "plant/test/plant_test_util.hpp"
#include "tests/support/malloc_counter.hpp"


namespace cdcr::plant {
namespace {

using test::bare_rod;
using test::settle;
constexpr double kPi = std::numbers::pi;

struct RodConstants {
  double EI, GJ, kGA, EA, h;
};
RodConstants rod_constants(const PlantParams& p) {
  const double d = p.rod.diameter_m;
  const double I = kPi * std::pow(d, 4) / 64.0;
  const double A = kPi * d * d / 4.0;
  return {p.rod.youngs_modulus_Pa * I, p.rod.shear_modulus_Pa * 2.0 * I, p.rod.shear_coefficient * p.rod.shear_modulus_Pa * A,
          p.rod.youngs_modulus_Pa * A, p.rod.length_m / p.disks.count};
}

/// Exact static tip deflection of the discrete chain under a small lateral tip force: a segment's rest
/// chord is its arc's (it points along the segment's mid-tangent), so segment i (0-based from the base)
/// turns about its midpoint and carries the moment P (N - 1/2 - i) h: x = P h^3 sum (m - 1/2)^2 / EI.
double discrete_chain_deflection(const PlantParams& p, double P, double k_rot) {
  const RodConstants c = rod_constants(p);
  const int N = p.disks.count;
  double x = 0.0;
  for (int i = 0; i < N; ++i) {
    const double lever = (N - 0.5 - i) * c.h;
    x += P * lever * lever / k_rot;
  }
  return x + N * P * c.h / c.kGA;  // shear compliance
}

TEST(PlantStatics, SmallLoadCantileverMatchesEulerBernoulliAndDiscreteChain) {
  const double P = 2.0e-4;  // N, deflection ~1 mm: linear regime
  // (a) 24 disks against Euler-Bernoulli.
  {
    PlantParams p = bare_rod(24);
    Plant plant(p, 1);
    settle(plant, Vec3(P, 0, 0), 0.25, 6.0);
    const RodConstants c = rod_constants(p);
    const double eb = P * std::pow(p.rod.length_m, 3) / (3.0 * c.EI);
    const double x = plant.tip_truth().p_WT_m.x();
    const double discrete = discrete_chain_deflection(p, P, c.EI / c.h);
    const int N = p.disks.count;
    const double expected_discretisation = -1.0 / (4.0 * N * N);  // sum (m - 1/2)^2 / (N^3/3) - 1
    std::cout << "  24 disks: tip deflection " << x * 1e3 << " mm, Euler-Bernoulli " << eb * 1e3
              << " mm, ratio-1 = " << (x / eb - 1.0) * 100 << " % (discretisation of the chain: "
              << expected_discretisation * 100 << " %), discrete formula " << discrete * 1e3 << " mm\n";
    EXPECT_NEAR(x / eb, 1.0, 0.01);  // the chain's discretisation error is -0.04 % at N = 24, shear +0.07 %
    EXPECT_NEAR(x / discrete, 1.0, 0.005);
    EXPECT_NEAR(plant.tip_truth().p_WT_m.y(), 0.0, 1e-9);
  }
  // (b) 6 disks against the exact discrete chain formula.
  {
    PlantParams p = bare_rod(6);
    Plant plant(p, 1);
    settle(plant, Vec3(P, 0, 0), 0.15, 5.0);
    const RodConstants c = rod_constants(p);
    const double discrete = discrete_chain_deflection(p, P, c.EI / c.h);
    const double x = plant.tip_truth().p_WT_m.x();
    std::cout << "  6 disks: tip deflection " << x * 1e3 << " mm, discrete chain formula " << discrete * 1e3
              << " mm, error " << (x / discrete - 1.0) * 100 << " %\n";
    EXPECT_NEAR(x / discrete, 1.0, 0.003);
  }
  // (c) 6 disks with the support springs: n springs at radius r_s add k_s r_s^2 n / 2 per joint
  // (point-to-point springs; the clamped ones' shear couples with the rod's, see PlantModes).
  {
    PlantParams p = bare_rod(6);
    p.springs.enabled = true;
    p.springs.clamped = false;
    Plant plant(p, 1);
    const double P2 = 3.0e-3;
    settle(plant, Vec3(P2, 0, 0), 0.3, 4.0);
    const RodConstants c = rod_constants(p);
    const double k_springs = p.springs.stiffness_N_per_m * p.springs.radius_m * p.springs.radius_m * p.springs.per_gap / 2.0;
    const double discrete = discrete_chain_deflection(p, P2, c.EI / c.h + k_springs);
    const double x = plant.tip_truth().p_WT_m.x();
    std::cout << "  6 disks + springs: joint stiffness rod " << c.EI / c.h << " + springs " << k_springs
              << " N m/rad; tip deflection " << x * 1e3 << " mm, formula " << discrete * 1e3 << " mm, error "
              << (x / discrete - 1.0) * 100 << " %\n";
    EXPECT_NEAR(x / discrete, 1.0, 0.005);
  }
}

PlantParams conservative_params() {
  PlantParams p;
  p.rod.damping_ratio = 0.0;
  p.springs.damping_Ns_per_m = 0.0;
  p.cables.damping_Ns_per_m = 0.0;
  p.cables.rest_length_offset_m = -3.0e-5;  // ~1 N pretension per cable
  p.motors.coulomb_friction_Nm = 0.0;
  p.motors.viscous_friction_Nms_per_rad = 0.0;
  p.cables.friction_enabled = false;   // dissipative; the clamped springs (elastic) stay on
  p.water.linear_drag_enabled = false;
  return p;
}

TEST(PlantDynamics, EnergyIsConservedWithoutDamping) {
  Plant plant(conservative_params(), 3);
  plant.set_torque_command(Vec4::Zero());
  const double e_reset = plant.mechanical_energy_J();
  // Perturb with a known push; the work it does must show up in the energy (independent bookkeeping).
  const Vec3 push(0.05, 0.03, 0.0);
  const Vec3 p_start = plant.tip_truth().p_WT_m;
  double work = 0.0;
  Vec3 p_prev = p_start;
  plant.set_external_tip_force_W(push);
  for (int i = 0; i < 200; ++i) {
    plant.step(1e-3);
    const Vec3 p_now = plant.tip_truth().p_WT_m;
    work += push.dot(p_now - p_prev);
    p_prev = p_now;
  }
  plant.set_external_tip_force_W(Vec3::Zero());
  const double e0 = plant.mechanical_energy_J();
  std::cout << "  push work " << work * 1e3 << " mJ, energy gain " << (e0 - e_reset) * 1e3 << " mJ\n";
  EXPECT_NEAR(e0 - e_reset, work, 0.02 * std::abs(work));

  double max_dev = 0.0;
  for (int i = 0; i < 2000; ++i) {
    plant.step(1e-3);
    max_dev = std::max(max_dev, std::abs(plant.mechanical_energy_J() - e0));
  }
  const Vec4 T = plant.cable_tension_N();
  std::cout << "  over 2 s: max |E - E0| = " << max_dev * 1e6 << " uJ, relative to E0 (" << e0 * 1e3
            << " mJ): " << max_dev / std::abs(e0) * 100 << " %, relative to the push work: "
            << max_dev / work * 100 << " %; tensions at the end " << T.transpose() << " N\n";
  EXPECT_LT(max_dev / std::abs(e0), 0.01);
  EXPECT_LT(max_dev / work, 0.05);
}

TEST(PlantStatics, AntagonisticCablePairBendsTowardTheTighterCable) {
  PlantParams p;
  p.gravity_mps2 = 0.0;
  p.motors.coulomb_friction_Nm = 0.0;  // static tension = torque / spool radius, without stiction
  p.motors.output_inertia_kg_m2 = 4.0e-4;
  p.motors.viscous_friction_Nms_per_rad = 0.004;
  Plant plant(p, 5);
  const double r_s = p.motors.spool_radius_m;
  const Vec4 T_cmd(3.0, 2.0, 1.0, 2.0);
  plant.set_torque_command(r_s * T_cmd);
  settle(plant, Vec3::Zero(), 0.5, 4.0);
  const TipState tip = plant.tip_truth();
  const Vec4 T = plant.cable_tension_N();
  const int N = p.disks.count;
  const RodConstants c = rod_constants(p);
  // Clamped springs bend with the gap as beams: a constant moment leaves them unsheared, each adds
  // alpha0 / h with alpha0 = 2 E G I h / (pi n R (E + 2 G)) (Timoshenko & Gere sec. 2.19, I of the wire).
  const auto& sp = p.springs;
  const double I_wire = kPi * std::pow(sp.wire_diameter_m, 4) / 64.0;
  const double alpha0 = 2.0 * sp.wire_youngs_modulus_Pa * sp.wire_shear_modulus_Pa * I_wire * c.h /
                        (kPi * sp.active_coils * 0.5 * sp.mean_coil_diameter_m *
                         (sp.wire_youngs_modulus_Pa + 2.0 * sp.wire_shear_modulus_Pa));
  const double k_joint = c.EI / c.h + sp.stiffness_N_per_m * sp.radius_m * sp.radius_m * sp.per_gap / 2.0 +
                         (sp.clamped ? sp.per_gap * alpha0 / c.h : 0.0);
  std::cout << "  joint stiffness: rod " << c.EI / c.h << ", springs' axial rates "
            << sp.stiffness_N_per_m * sp.radius_m * sp.radius_m * sp.per_gap / 2.0 << ", clamped springs' bending "
            << sp.per_gap * alpha0 / c.h << " N m/rad\n";
  const double moment = p.cables.hole_radius_m * (T[0] - T[2]);
  // Every segment carries the same moment r (T0 - T2): tip tilt N M / k; segment j's chord points along
  // its mid-tangent ((j + 1/2) M / k), with the gap shortened by the axial load (measured from the disk
  // positions).
  const std::vector<Vec3> disks = plant.disk_positions_W_m();
  double h_loaded = disks[0].norm();
  for (int k = 1; k < N; ++k) h_loaded += (disks[k] - disks[k - 1]).norm();
  h_loaded /= N;
  const double joint_angle = moment / k_joint;
  const double tilt_pred = N * joint_angle;
  double x_pred = 0.0;  // segment j's chord (the measured disk-to-disk distance), tilted by (j + 1/2) joint_angle
  for (int j = 0; j < N; ++j) x_pred += h_loaded * std::sin((j + 0.5) * joint_angle);
  const double tilt = test::tilt_about_y(tip.q_WT);
  std::cout << "  tensions " << T.transpose() << " N (commanded " << T_cmd.transpose() << "), moment "
            << moment * 1e3 << " mN m; tip tilt " << tilt << " rad (predicted " << tilt_pred << "), tip x "
            << tip.p_WT_m.x() * 1e3 << " mm (predicted " << x_pred * 1e3 << "), tip speed "
            << tip.v_WT_mps.norm() * 1e3 << " mm/s\n";
  EXPECT_GT(tip.p_WT_m.x(), 0.0);
  EXPECT_NEAR(tip.p_WT_m.y(), 0.0, 1e-4);
  EXPECT_NEAR(T[0], T_cmd[0], 0.05);
  EXPECT_NEAR(T[2], T_cmd[2], 0.05);
  // 5 %: the rod carries most of the 8 N of cable compression, which softens its bending (P-delta of
  // the arc chord, measured +3.7 % tilt) and which this first-order prediction leaves out.
  EXPECT_NEAR(tilt / tilt_pred, 1.0, 0.05);
  EXPECT_NEAR(tip.p_WT_m.x() / x_pred, 1.0, 0.05);
  EXPECT_LT(tip.v_WT_mps.norm(), 1e-4);
}

TEST(PlantCables, TensionsNeverNegativeInAHardManoeuvre) {
  Plant plant(PlantParams{}, 7);
  double min_tension = 1e9;
  double max_tension = 0.0;
  bool slack_seen = false;
  auto run = [&](const Vec4& tau, double seconds) {
    plant.set_torque_command(tau);
    for (int i = 0; i < static_cast<int>(seconds / 1e-3); ++i) {
      plant.step(1e-3);
      const Vec4 T = plant.cable_tension_N();
      min_tension = std::min(min_tension, T.minCoeff());
      max_tension = std::max(max_tension, T.maxCoeff());
      slack_seen = slack_seen || T[2] == 0.0;
      ASSERT_TRUE(plant.tip_truth().p_WT_m.allFinite());
    }
  };
  run(Vec4(1.0, 0.3, -1.0, 0.3), 0.6);   // hard pull on 0 while motor 2 unwinds fast
  run(Vec4(-1.0, 0.3, 1.0, 0.3), 0.6);   // and reverse
  run(Vec4(0.0, 0.0, 0.0, 0.0), 0.3);
  const MotorReading m = plant.read_motors();
  std::cout << "  min tension " << min_tension << " N, max " << max_tension << " N, slack substeps "
            << plant.counters().slack_cable_steps << ", motor angles " << m.angle_rad.transpose() << " rad\n";
  EXPECT_GE(min_tension, 0.0);
  EXPECT_TRUE(slack_seen);
  EXPECT_GT(plant.counters().slack_cable_steps, 0u);
  EXPECT_GT(max_tension, 20.0);
}

TEST(PlantCommands, ClampsAndCountsBadCommands) {
  Plant plant(PlantParams{}, 7);
  plant.set_torque_command(Vec4(10.0, -7.0, std::numeric_limits<double>::quiet_NaN(), 1.0));
  EXPECT_EQ(plant.counters().torque_commands_clamped, 2u);
  EXPECT_EQ(plant.counters().non_finite_commands, 1u);
  // The applied torque follows the clamped command and, once the motor runs, the drive's torque-speed
  // line: never beyond the limit, and along the line tau = command (1 - |omega| / no-load speed).
  const double no_load = plant.params().motors.no_load_speed_radps;
  double max_abs = 0.0;
  for (int k = 0; k < 20; ++k) {
    plant.step(1e-3);
    const MotorReading m = plant.read_motors();
    max_abs = std::max(max_abs, m.torque_Nm.cwiseAbs().maxCoeff());
    EXPECT_NEAR(m.torque_Nm[2], 0.0, 0.03);
  }
  EXPECT_LE(max_abs, 6.0 + 0.03);
  plant.step(0.03);  // well past the torque time constant
  const MotorReading m = plant.read_motors();
  const Vec4 commanded(6.0, -6.0, 0.0, 1.0);
  for (int i : {0, 1, 3})
    EXPECT_NEAR(m.torque_Nm[i], commanded[i] * std::max(0.0, 1.0 - std::abs(m.speed_radps[i]) / no_load), 0.05) << i;
}

/// Perturbed pose: a lateral push, then released.
void perturb(Plant& plant) {
  plant.set_external_tip_force_W(Vec3(0.1, -0.05, 0.0));
  for (int i = 0; i < 300; ++i) plant.step(1e-3);
  plant.set_external_tip_force_W(Vec3::Zero());
}

TEST(PlantDynamics, StableAtControlRatesAndConvergentInTheSubstep) {
  for (const double dt : {1.0e-3, 0.05}) {
    Plant plant(PlantParams{}, 11);
    perturb(plant);
    const double e_release = plant.mechanical_energy_J();
    double e_max = -1e9, x_max = 0.0;
    const int steps = static_cast<int>(std::lround(5.0 / dt));
    for (int i = 0; i < steps; ++i) {
      plant.step(dt);
      const double e = plant.mechanical_energy_J();
      ASSERT_TRUE(std::isfinite(e));
      e_max = std::max(e_max, e);
      x_max = std::max(x_max, plant.tip_truth().p_WT_m.head<2>().norm());
    }
    std::cout << "  dt " << dt << " s: E at release " << e_release * 1e3 << " mJ, max E after " << e_max * 1e3
              << " mJ, final " << plant.mechanical_energy_J() * 1e3 << " mJ, max lateral tip " << x_max * 1e3
              << " mm, t = " << plant.time_s() << " s\n";
    EXPECT_LE(e_max, e_release + 1e-6);
    EXPECT_LT(x_max, 0.1);
    EXPECT_NEAR(plant.time_s(), 5.3, 1e-9);
  }
  // Convergence of the first-order integrator: halving the substep halves the error.
  auto trajectory_after = [](double substep_s) {
    PlantParams p;
    p.substep_s = substep_s;
    Plant plant(p, 11);
    perturb(plant);
    plant.step(0.2);
    return plant.tip_truth().p_WT_m;
  };
  // (200 us is past the explicit stability limit of the stiff cable acting on a disk's rotation.)
  const Vec3 ref = trajectory_after(1.25e-5);
  const double err_100 = (trajectory_after(1.0e-4) - ref).norm();
  const double err_50 = (trajectory_after(5.0e-5) - ref).norm();
  const double err_25 = (trajectory_after(2.5e-5) - ref).norm();
  std::cout << "  tip position error vs 12.5 us substep: 100 us " << err_100 * 1e6 << " um, 50 us " << err_50 * 1e6
            << " um, 25 us " << err_25 * 1e6 << " um\n";
  EXPECT_LT(err_100, 1e-4);
  EXPECT_GT(err_100 / err_50, 1.5);
  EXPECT_GT(err_50 / err_25, 1.5);
}

TEST(PlantDynamics, WorksWithTwelveAndTwentyFourDisks) {
  for (const int n : {12, 24}) {
    PlantParams p;
    p.disks.count = n;
    Plant plant(p, 2);
    plant.set_torque_command(Vec4(0.06, 0.045, 0.045, 0.045));  // T ~ 4, 3, 3, 3 N
    for (int i = 0; i < 1000; ++i) plant.step(1e-3);
    const Vec3 tip = plant.tip_truth().p_WT_m;
    std::cout << "  " << n << " disks: tip after 1 s " << tip.transpose() * 1e3 << " mm\n";
    ASSERT_EQ(plant.disk_positions_W_m().size(), static_cast<std::size_t>(n));
    EXPECT_TRUE(tip.allFinite());
    EXPECT_GT(tip.x(), 0.005);
    EXPECT_GT(tip.z(), 0.2);
    EXPECT_NEAR(plant.disk_positions_W_m().back().z(), tip.z(), 1e-12);
  }
}

TEST(PlantWater, BuoyancyReducesTheSagByRhoVg) {
  auto sag = [](bool water) {
    PlantParams p;
    p.cables.rest_length_offset_m = 0.05;  // slack: only the rod and springs carry the weight
    p.rod.damping_ratio = 0.5;             // settle the axial modes (heavy axial added mass in water)
    p.water.enabled = water;
    p.water.current.mean_mps.setZero();
    p.water.current.amplitude_mps.setZero();
    p.water.current.noise_sigma_mps = 0.0;
    Plant plant(p, 4);
    for (int i = 0; i < 2000; ++i) plant.step(1e-3);
    return std::pair{p.rod.length_m - plant.tip_truth().p_WT_m.z(), p};
  };
  const auto [sag_air, p_air] = sag(false);
  const auto [sag_water, p] = sag(true);
  // Independent: gap j carries the net weight of every disk above it; k = EA/h + n k_s.
  const int N = p.disks.count;
  const RodConstants c = rod_constants(p);
  const double R = p.disks.diameter_m / 2;
  const double v_disk = kPi * R * R * p.disks.thickness_m, v_rod = kPi * std::pow(p.rod.diameter_m / 2, 2) * c.h;
  const double k_gap = c.EA / c.h + p.springs.per_gap * p.springs.stiffness_N_per_m;
  double pred_air = 0.0, pred_water = 0.0;
  for (int j = 0; j < N; ++j) {
    double w_air = 0.0, w_water = 0.0;
    for (int k = j; k < N; ++k) {
      const double share = (k == N - 1) ? 0.5 : 1.0;
      const double vol = v_disk + share * v_rod;
      const double mass = p.disks.density_kg_per_m3 * v_disk + share * p.rod.density_kg_per_m3 * v_rod;
      w_air += mass * p.gravity_mps2;
      w_water += (mass - p.water.density_kg_per_m3 * vol) * p.gravity_mps2;
    }
    pred_air += w_air / k_gap;
    pred_water += w_water / k_gap;
  }
  std::cout << "  sag in air " << sag_air * 1e6 << " um (predicted " << pred_air * 1e6 << "), in water "
            << sag_water * 1e6 << " um (predicted " << pred_water * 1e6 << "); buoyancy removes "
            << (1 - pred_water / pred_air) * 100 << " % of the weight\n";
  EXPECT_NEAR(sag_air / pred_air, 1.0, 0.01);
  EXPECT_NEAR(sag_water / pred_water, 1.0, 0.01);
  EXPECT_NEAR((sag_air - sag_water) / (pred_air - pred_water), 1.0, 0.01);
}

TEST(PlantWater, CurrentPushesTheTipDownstream) {
  // Steady current only (no sine, no noise): the static offset has a closed form.
  PlantParams p;
  p.gravity_mps2 = 0.0;
  p.cables.rest_length_offset_m = 0.05;
  p.springs.clamped = false;  // the chain formula below has point-to-point springs
  p.water.enabled = true;
  p.water.current.amplitude_mps.setZero();
  p.water.current.noise_sigma_mps = 0.0;
  Plant plant(p, 9);
  settle(plant, Vec3::Zero(), 0.3, 4.0);
  const Vec3 tip = plant.tip_truth().p_WT_m;
  // Independent: lateral drag force per disk F_k = 1/2 rho (Cd_disk 2 R t + Cd_rod D h_k) |u| u; the
  // tip deflection of the discrete chain from a force at disk m: segment i (< m) turns about its
  // midpoint by F (m - 1/2 - i) h / k, which moves the tip by that times (N - 1/2 - i) h; plus shear
  // m h F / kGA.
  const int N = p.disks.count;
  const RodConstants c = rod_constants(p);
  const double k_joint = c.EI / c.h + p.springs.stiffness_N_per_m * p.springs.radius_m * p.springs.radius_m * p.springs.per_gap / 2.0;
  const Vec3 u = p.water.current.mean_mps;
  Vec3 pred = Vec3::Zero();
  for (int m = 1; m <= N; ++m) {
    const double share = (m == N) ? 0.5 : 1.0;
    const double cd_area = p.water.disk_lateral_drag_coefficient * p.disks.diameter_m * p.disks.thickness_m +
                           p.water.rod_drag_coefficient * p.rod.diameter_m * share * c.h;
    const Vec3 F = 0.5 * p.water.density_kg_per_m3 * cd_area * u.norm() * u;
    double compliance = m * c.h / c.kGA;
    for (int i = 0; i < m; ++i) compliance += (m - 0.5 - i) * (N - 0.5 - i) * c.h * c.h / k_joint;
    pred += compliance * F;
  }
  std::cout << "  steady current " << u.transpose() << " m/s: tip offset " << tip.head<2>().transpose() * 1e6
            << " um, predicted " << pred.head<2>().transpose() * 1e6 << " um\n";
  EXPECT_NEAR(tip.x() / pred.x(), 1.0, 0.01);
  EXPECT_NEAR(tip.y() / pred.y(), 1.0, 0.01);

  // The full current (sine and noise): on average still downstream.
  PlantParams q;
  q.cables.rest_length_offset_m = 0.05;
  q.water.enabled = true;
  Plant wet(q, 9);
  settle(wet, Vec3::Zero(), 0.3, 1.0);
  Vec3 mean_tip = Vec3::Zero();
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    wet.set_external_tip_force_W(-0.3 * wet.tip_truth().v_WT_mps);
    wet.step(1e-3);
    mean_tip += wet.tip_truth().p_WT_m / n;
  }
  const double downstream = mean_tip.head<2>().dot(q.water.current.mean_mps.head<2>().normalized());
  std::cout << "  full current: mean tip offset over 4 s (one sine period) " << mean_tip.head<2>().transpose() * 1e6
            << " um, downstream component " << downstream * 1e6 << " um\n";
  EXPECT_GT(downstream, 0.3 * pred.norm());
  Plant air(PlantParams{}, 9);
  EXPECT_EQ(air.water_velocity_W_mps(), Vec3::Zero());
}

TEST(PlantRealTime, StepDoesNotAllocateAndIsFast) {
  Plant plant(PlantParams{}, 1);
  PlantParams pw;
  pw.water.enabled = true;
  Plant wet(pw, 1);
  plant.set_torque_command(Vec4(0.1, 0.05, 0.05, 0.05));
  wet.set_torque_command(Vec4(0.1, 0.05, 0.05, 0.05));
  ASSERT_TRUE(cdcr::test::malloc_counting_supported());
  std::uint64_t allocations = 0;
  {
    cdcr::test::MallocCounter counter;  // every malloc of this thread, Eigen's and operator new's
    for (int i = 0; i < 100; ++i) {
      plant.step(1e-3);
      wet.step(1e-3);
      (void)plant.read_imu();
      (void)plant.read_motors();
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);

  const int substeps = 50000;
  const auto t0 = std::chrono::steady_clock::now();
  plant.step(substeps * plant.params().substep_s);
  const auto t1 = std::chrono::steady_clock::now();
  wet.step(substeps * wet.params().substep_s);
  const auto t2 = std::chrono::steady_clock::now();
  const double us_air = std::chrono::duration<double, std::micro>(t1 - t0).count() / substeps;
  const double us_water = std::chrono::duration<double, std::micro>(t2 - t1).count() / substeps;
  std::cout << "  time per substep (6 disks): air " << us_air << " us, water " << us_water << " us\n";
#ifdef NDEBUG
  EXPECT_LT(us_air, 20.0);
  EXPECT_LT(us_water, 20.0);
#endif
}

}  // namespace
}  // namespace cdcr::plant

namespace cdcr::plant {
namespace {

// Full symmetric pull at the torque limit compresses the rod until the springs go solid (it neither
// folds through itself nor blows up: with the springs at 24 mm a stiffer solid contact did, in air),
// and abrupt switches between commands of the workspace's size (differential tensions of 10 N, common
// mode up to 67 N per cable: more than either trajectory needs) keep the state finite. NOT covered:
// asymmetric full pull, which ties the backbone into a knot through the base plate; the plant has no
// disk-rim or disk-base contact, so the motor bridge must keep tensions within the workspace's needs.
TEST(PlantRobustness, AbruptCommandsKeepTheStateFinite) {
  for (bool water : {false, true}) {
    PlantParams params;
    params.water.enabled = water;
    Plant plant(params, 7);
    plant.reset();
    const double limit = params.motors.torque_limit_Nm;
    // Differential torques of 0.15 N m (10 N) already bend the robot past 180 degrees.
    const Vec4 patterns[] = {Vec4::Constant(limit), Vec4(0.15, -0.15, 0, 0.15), Vec4(0.15, 0, 0, 0),
                             Vec4::Constant(-limit), Vec4(0, 0.15, 0.15, 0), Vec4(1, 0.9, 1, 0.9)};
    double min_z = 1e9;
    for (const Vec4& torque : patterns) {
      for (int k = 0; k < 800; ++k) {
        plant.set_torque_command(torque);
        plant.step(1e-3);
        min_z = std::min(min_z, plant.tip_truth().p_WT_m.z());
        ASSERT_TRUE(plant.tip_truth().p_WT_m.allFinite()) << "water " << water << " pattern " << torque.transpose();
      }
    }
    std::cout << (water ? "water" : "air") << ": lowest tip z " << min_z * 100 << " cm\n";
    EXPECT_GT(min_z, 0.0);  // never through the base plate
    EXPECT_TRUE(std::isfinite(plant.mechanical_energy_J()));
  }
}

/// Steps `plant` (1 ms) until it has diverged or `max_ms` have passed; the number of steps taken.
int steps_until_diverged(Plant& plant, int max_ms) {
  int steps = 0;
  for (; !plant.diverged() && steps < max_ms; ++steps) plant.step(1e-3);
  return steps;
}

// diverged(): false for every pose a robot can take, true once the state is none (here a 10 kN tip
// force flings the tip out of any workspace, and a solid contact too stiff for the integrator, the
// 4e5 N/m of before 99cbe7f, blows a full pull in air up).
TEST(PlantRobustness, DivergedTellsAStateNoRobotCanBe) {
  {
    Plant plant(PlantParams{}, 3);
    plant.reset();
    EXPECT_FALSE(plant.diverged());
    plant.set_torque_command(Vec4::Constant(PlantParams{}.motors.torque_limit_Nm));   // full pull: solid, finite
    for (int k = 0; k < 1500; ++k) plant.step(1e-3);
    EXPECT_FALSE(plant.diverged()) << plant.tip_truth().p_WT_m.transpose();
    plant.set_external_tip_force_W(Vec3(1e4, 0.0, 0.0));
    steps_until_diverged(plant, 2000);
    EXPECT_TRUE(plant.diverged()) << plant.tip_truth().p_WT_m.transpose();
  }
  PlantParams unstable;
  unstable.water.enabled = false;
  unstable.springs.contact_stiffness_N_per_m = 4.0e5;
  Plant plant(unstable, 3);
  plant.reset();
  plant.set_torque_command(Vec4::Constant(unstable.motors.torque_limit_Nm));
  const int steps = steps_until_diverged(plant, 3000);
  std::cout << "  contact 4e5 N/m, full pull in air: diverged after " << steps << " ms\n";
  EXPECT_TRUE(plant.diverged());   // caught past twice the backbone's length, before it is NaN
}

}  // namespace
}  // namespace cdcr::plant
