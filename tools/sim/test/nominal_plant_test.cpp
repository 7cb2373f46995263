// The nominal plant (tools/sim/nominal_plant.hpp) as physics: energy conservation without damping
// and disturbance, a static equilibrium against the closed form, the disturbance as a task-space
// acceleration, and the motors' sensors against the estimator's own cable kinematics.
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "config/archive.hpp"
#include "estimator/collocated_feedback.hpp"
#include "tools/sim/nominal_plant.hpp"

namespace cdcr::study {
namespace {

constexpr double kEfficiency = 0.9;

model::NominalParams undamped() {
  model::NominalParams p;
  p.bending_damping_Nms_per_rad = 0.0;
  p.axial_damping_Ns_per_m = 0.0;
  p.motor_viscous_friction_Nms_per_rad = 0.0;
  return p;
}

plant::MotorParams quiet_motors() {
  plant::MotorParams m;
  m.speed_noise_radps = 0.0;
  return m;
}

// A bent, moving state, far from the straight pose (where M and C are the least trivial).
const Vec3 kBentQ(0.6, -0.35, 0.27), kBentQDot(0.8, 0.5, -0.05);

// With damping, friction and the disturbance off, the only non-conservative force is the drives'
// constant generalized force tau_q (C = dl/dq is constant), whose potential is -tau_q . q: so
// E - tau_q . q must stay constant. RK4 at 1 ms on modes of <= 10 rad/s: a drift of ~1e-12 J over
// 10 s is what it gives; the tolerance is 1e-9 of the motion's energy scale (a missing or wrong
// Coriolis force drifts by percent, see the second half of the test).
TEST(NominalPlant, EnergyIsConservedWithoutDampingOrDisturbance) {
  const model::NominalModel model(undamped());
  for (const Vec4& torque_Nm : {Vec4(0, 0, 0, 0), Vec4(0.02, 0.005, 0.01, 0.03)}) {
    NominalPlant plant(model, NominalPlantParams{}, quiet_motors(), kEfficiency, 1);
    plant.enable_disturbance(false);
    plant.set_state(kBentQ, kBentQDot);
    plant.set_torque_command(torque_Nm);
    const Vec3 tau_q = model.generalized_force(kEfficiency * torque_Nm / model.params().spool_radius_m);
    auto energy = [&] { return plant.mechanical_energy_J() - tau_q.dot(plant.configuration()); };
    const double e0 = energy();
    const double kinetic0 = 0.5 * kBentQDot.dot(model.mass_matrix(kBentQ) * kBentQDot);
    double worst = 0.0;
    for (int k = 0; k < 10000; ++k) {
      plant.step(1e-3);
      worst = std::max(worst, std::abs(energy() - e0));
    }
    std::printf("torque (%.3f %.3f %.3f %.3f) N m: kinetic energy at start %.6f J, worst |E - E0| over 10 s %.3e J\n",
                torque_Nm(0), torque_Nm(1), torque_Nm(2), torque_Nm(3), kinetic0, worst);
    EXPECT_GT(kinetic0, 1e-3);  // the state moves: the test is not trivially at rest
    EXPECT_LT(worst, 1e-9 * std::max(1.0, kinetic0));
    // It did move: the bending angle changed by far more than round-off.
    EXPECT_GT((plant.configuration() - kBentQ).norm(), 1e-2);
  }
}

// The energy check sees a missing Coriolis force: the same RK4 (1 ms, 10 s) on the plant's full
// acceleration and on M q_ddot = -P(q) alone. The first drifts by RK4's error (~1e-11 J, as above);
// leaving C q_dot out drifts by orders of magnitude more.
TEST(NominalPlant, EnergyCheckSeesAMissingCoriolisForce) {
  const model::NominalModel model(undamped());
  NominalPlant plant(model, NominalPlantParams{}, quiet_motors(), kEfficiency, 1);
  plant.enable_disturbance(false);
  auto worst_drift = [&](bool with_coriolis) {
    auto acc = [&](const Vec3& q, const Vec3& v) -> Vec3 {
      if (with_coriolis) return plant.acceleration(q, v, 0.0);
      return model.mass_matrix(q).llt().solve(-model.potential_force(q));
    };
    Vec3 q = kBentQ, v = kBentQDot;
    plant.set_state(q, v);
    const double e0 = plant.mechanical_energy_J(), h = 1e-3;
    double worst = 0.0;
    for (int k = 0; k < 10000; ++k) {
      const Vec3 a1 = acc(q, v), v2 = v + 0.5 * h * a1;
      const Vec3 a2 = acc(q + 0.5 * h * v, v2), v3 = v + 0.5 * h * a2;
      const Vec3 a3 = acc(q + 0.5 * h * v2, v3), v4 = v + h * a3;
      const Vec3 a4 = acc(q + h * v3, v4);
      q += h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4);
      v += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
      plant.set_state(q, v);
      worst = std::max(worst, std::abs(plant.mechanical_energy_J() - e0));
    }
    return worst;
  };
  const double full = worst_drift(true), missing = worst_drift(false);
  std::printf("RK4 1 ms, 10 s: worst |E - E0| %.3e J with C q_dot, %.3e J without\n", full, missing);
  EXPECT_LT(full, 1e-9);
  EXPECT_GT(missing, 1e3 * full);
  EXPECT_GT(missing, 1e-5);
}

// Held torques, damping on, disturbance off: the plant comes to rest where the potential force equals
// the drives' generalized force; with gravity off that is the closed form
// theta_x = r_c (T0 - T2) / k_b, theta_y = r_c (T1 - T3) / k_b, L = L0 - sum T / k_a, T = eta tau / r_s.
TEST(NominalPlant, StaticEquilibriumMatchesPotentialForceAndTheClosedForm) {
  for (const bool gravity : {false, true}) {
    model::NominalParams mp;
    if (!gravity) mp.net_weight_N = 0.0;
    const model::NominalModel model(mp);
    NominalPlant plant(model, NominalPlantParams{}, quiet_motors(), kEfficiency, 1);
    plant.enable_disturbance(false);
    const Vec4 torque_Nm(0.060, 0.030, 0.015, 0.045);  // 3.6 / 1.8 / 0.9 / 2.7 N
    plant.set_torque_command(torque_Nm);
    // 60 s: with gravity the bending mode is overdamped, its slow pole at ~0.65 /s (e^-39 after 60 s).
    for (int k = 0; k < 60000; ++k) plant.step(1e-3);
    const Vec4 tension_N = kEfficiency * torque_Nm / mp.spool_radius_m;
    const Vec3 tau_q = model.generalized_force(tension_N);
    const Vec3& q = plant.configuration();
    const double residual_N = (model.potential_force(q) - tau_q).norm();
    std::printf("gravity %d: q = (%.6f, %.6f, %.6f), |P(q) - tau| = %.3e, |q_dot| = %.3e, tensions %.4f %.4f %.4f %.4f N\n",
                gravity, q.x(), q.y(), q.z(), residual_N, plant.configuration_rate().norm(), plant.cable_tension_N()(0),
                plant.cable_tension_N()(1), plant.cable_tension_N()(2), plant.cable_tension_N()(3));
    EXPECT_LT(residual_N, 1e-9 * tau_q.norm());
    EXPECT_LT(plant.configuration_rate().norm(), 1e-9);
    // At rest the cables carry exactly what the drives deliver (the motors neither accelerate nor slip).
    EXPECT_LT((plant.cable_tension_N() - tension_N).cwiseAbs().maxCoeff(), 1e-9);
    if (!gravity) {
      const double rc = mp.cable_radius_m, kb = mp.bending_stiffness_Nm_per_rad;
      const Vec3 expected(rc * (tension_N(0) - tension_N(2)) / kb, rc * (tension_N(1) - tension_N(3)) / kb,
                          mp.rest_length_m - tension_N.sum() / mp.axial_stiffness_N_per_m);
      EXPECT_LT((q - expected).cwiseAbs().maxCoeff(), 1e-9) << q.transpose() << " vs " << expected.transpose();
    }
  }
}

// The disturbance adds exactly d(t) to the tip's acceleration, in every direction (F = I_hat d).
TEST(NominalPlant, DisturbanceIsATaskSpaceAcceleration) {
  const model::NominalModel model{model::NominalParams{}};
  NominalPlant on(model, NominalPlantParams{}, quiet_motors(), kEfficiency, 1);
  const double t_s = 1.3;
  on.set_state(kBentQ, kBentQDot, t_s);
  on.set_torque_command(Vec4(0.03, 0.02, 0.01, 0.04));
  NominalPlant off = on;
  off.enable_disturbance(false);
  const Vec3 d = on.tip_truth().a_WT_mps2 - off.tip_truth().a_WT_mps2;
  // The prototype's (5 + 5 sin 2t, -3 + 4 cos 1.5t, 4 sin t) cm/s^2, written out independently.
  const Vec3 expected = 0.01 * Vec3(5 + 5 * std::sin(2 * t_s), -3 + 4 * std::cos(1.5 * t_s), 4 * std::sin(t_s));
  EXPECT_LT((d - expected).norm(), 1e-9) << d.transpose() << " vs " << expected.transpose();
}

// Encoders and speeds: motor angle = (L0 - l_i) / r_s to the 16-bit resolution, speed = -l_dot / r_s;
// the estimator's own cable kinematics (a different code path) recovers q from them.
TEST(NominalPlant, MotorSensorsGiveTheConfigurationBack) {
  const model::NominalModel model{model::NominalParams{}};
  NominalPlant plant(model, NominalPlantParams{}, quiet_motors(), kEfficiency, 1);
  plant.set_state(kBentQ, kBentQDot);
  const MotorReading m = plant.read_motors();
  const double r = model.params().spool_radius_m, step_rad = 2 * std::numbers::pi / 65536.0;
  const Vec4 l = model.cable_lengths(kBentQ);
  for (int i = 0; i < kNumCables; ++i) {
    EXPECT_LE(std::abs(m.angle_rad(i) - (model.params().rest_length_m - l(i)) / r), 0.5 * step_rad + 1e-12);
    EXPECT_NEAR(m.speed_radps(i), -(model.cable_jacobian().row(i).dot(kBentQDot)) / r, 1e-12);
  }
  const estimation::CollocatedFeedback feedback(estimation::CollocatedParams{}, model);
  const Vec3 q = model.configuration_from_cable_lengths(feedback.cable_lengths_m(m.angle_rad));
  // Half a count on each cable: r_s * step / 2 = 0.7 um of cable, ~3e-5 rad of bend at r_c = 25 mm.
  EXPECT_LT((q - kBentQ).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(NominalPlant, StartsStraightInEquilibriumAndRejectsBadParameters) {
  const model::NominalModel model{model::NominalParams{}};
  NominalPlant plant(model, NominalPlantParams{}, quiet_motors(), kEfficiency, 1);
  plant.enable_disturbance(false);
  const Vec3 q0 = plant.configuration();
  for (int k = 0; k < 1000; ++k) plant.step(1e-3);
  EXPECT_LT((plant.configuration() - q0).norm(), 1e-12);  // nothing moves without disturbance
  EXPECT_LT(q0.z(), model.params().rest_length_m);        // gravity compressed it
  NominalPlantParams bad;
  bad.max_substep_s = 0.01;
  EXPECT_THROW(NominalPlant(model, bad, quiet_motors(), kEfficiency, 1), std::invalid_argument);
  EXPECT_THROW(NominalPlant(model, NominalPlantParams{}, quiet_motors(), 1.5, 1), std::invalid_argument);
  try {
    config::params_from_text<NominalPlantParams>("max_substep_s: 0.5", "nominal_plant");
    ADD_FAILURE() << "max_substep_s = 0.5 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_substep_s = 0.5"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cdcr::study
