#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "config/archive.hpp"
#include "model/nominal_model.hpp"

namespace cdcr::model {
namespace {

const NominalModel& model() {
  static const NominalModel m{NominalParams{}};
  return m;
}

TEST(NominalModel, StraightPoseIsAlongZ) {
  const Vec3 p = model().tip_position(Vec3(0, 0, 0.3));
  EXPECT_NEAR((p - Vec3(0, 0, 0.3)).norm(), 0.0, 1e-15);
}

TEST(NominalModel, QuarterCircleMatchesGeometry) {
  // A quarter circle of length L has radius 2L/pi: the tip is at (2L/pi, 0, 2L/pi) in the bending plane.
  const double length = 0.28, theta = std::numbers::pi / 2;
  for (double phi : {0.0, 0.7, 2.5}) {
    const Vec3 p = model().tip_position(Vec3(theta * std::cos(phi), theta * std::sin(phi), length));
    const double rho = 2 * length / std::numbers::pi;
    EXPECT_NEAR(p.x(), rho * std::cos(phi), 1e-12);
    EXPECT_NEAR(p.y(), rho * std::sin(phi), 1e-12);
    EXPECT_NEAR(p.z(), rho, 1e-12);
  }
}

TEST(NominalModel, JacobianMatchesFiniteDifferences) {
  const Vec3 qs[] = {{0, 0, 0.3}, {1e-5, -2e-5, 0.29}, {0.4, -0.2, 0.25}, {2.0, 0.6, 0.277}, {-1.1, 1.7, 0.3}};
  for (const Vec3& q : qs) {
    for (double f : {0.3, 1.0}) {
      const Mat3 analytic = model().point_jacobian(q, f);
      Mat3 numeric;
      for (int k = 0; k < 3; ++k) {
        Vec3 dq = Vec3::Zero();
        dq(k) = 1e-6;
        numeric.col(k) = (model().point_position(q + dq, f) - model().point_position(q - dq, f)) / 2e-6;
      }
      EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff(), 1e-8) << "q = " << q.transpose() << " f = " << f;
    }
  }
}

TEST(NominalModel, InverseKinematicsRoundTrips) {
  const Vec3 qs[] = {{0, 0, 0.3}, {1e-7, 0, 0.3}, {0.4, -0.2, 0.25}, {2.0, 0.6, 0.27}, {-2.5, 1.0, 0.3}};
  for (const Vec3& q : qs) {
    Vec3 back;
    ASSERT_TRUE(model().configuration_from_tip(model().tip_position(q), back));
    EXPECT_LT((back - q).norm(), 1e-9) << q.transpose();
  }
  // The paper's circle (r = 20 cm, z = 10 cm) needs a 127 degree bend and L about 27.7 cm.
  Vec3 q;
  ASSERT_TRUE(model().configuration_from_tip(Vec3(0.20, 0, 0.10), q));
  EXPECT_NEAR(std::hypot(q.x(), q.y()), 2 * std::atan(2.0), 1e-12);
  EXPECT_NEAR(q.z(), 0.2772, 1e-3);
  EXPECT_FALSE(model().configuration_from_tip(Vec3(0.1, 0, -0.2), q));  // would need a bend beyond pi
  EXPECT_FALSE(model().configuration_from_tip(Vec3::Zero(), q));
  EXPECT_FALSE(model().configuration_from_tip(Vec3(NAN, 0, 0.2), q));
}

TEST(NominalModel, CableLengthsAntagonisticAndInvertible) {
  const Vec3 q(0.5, -0.3, 0.27);
  const Vec4 l = model().cable_lengths(q);
  const double r = model().params().cable_radius_m;
  EXPECT_NEAR(l(0), 0.27 - r * 0.5, 1e-12);  // cable 0 on +x shortens when bending toward +x
  EXPECT_NEAR(l(2), 0.27 + r * 0.5, 1e-12);
  EXPECT_NEAR(l(1), 0.27 + r * 0.3, 1e-12);
  EXPECT_LT((model().configuration_from_cable_lengths(l) - q).norm(), 1e-12);
  // Virtual work: generalized force = -dl/dq^T T, so pulling cable 0 alone bends toward +x and compresses.
  const Vec3 tau = model().generalized_force(Vec4(10, 0, 0, 0));
  EXPECT_GT(tau.x(), 0);
  EXPECT_NEAR(tau.x(), 10 * r, 1e-12);
  EXPECT_NEAR(tau.z(), -10, 1e-12);
}

TEST(NominalModel, TaskInertiaMatchesKineticEnergy) {
  const Vec3 q(1.2, 0.4, 0.28), q_dot(0.3, -0.5, -0.02);
  const TaskDynamics dyn = model().task_dynamics(q, q_dot);
  const Vec3 a_dot = model().tip_jacobian(q) * q_dot;
  const double kinetic_task = 0.5 * a_dot.dot(dyn.I_hat * a_dot);
  const double kinetic_q = 0.5 * q_dot.dot(model().mass_matrix(q) * q_dot);
  EXPECT_NEAR(kinetic_task, kinetic_q, 1e-12 * std::max(1.0, kinetic_q));
  // Independently: kinetic energy of the lumped points from their own finite-difference velocities.
  const auto& p = model().params();
  double kinetic_points = 0;
  for (int k = 1; k <= p.mass_points; ++k) {
    const double f = static_cast<double>(k) / p.mass_points;
    const Vec3 v = (model().point_position(q + 1e-7 * q_dot, f) - model().point_position(q - 1e-7 * q_dot, f)) / 2e-7;
    kinetic_points += 0.5 * p.moving_mass_kg / p.mass_points * v.squaredNorm();
  }
  // ... plus the motors, each turning at -l_i_dot / r_spool.
  const Vec4 l_dot = model().cable_jacobian() * q_dot;
  const double kinetic_motors =
      0.5 * p.motor_inertia_kg_m2 * (l_dot / p.spool_radius_m).squaredNorm();
  EXPECT_NEAR(kinetic_points + kinetic_motors, kinetic_q, 1e-6 * kinetic_q);
  EXPECT_GT(kinetic_motors, 10 * kinetic_points);  // the motors dominate, as on the rig
}

TEST(NominalModel, PotentialForceIsGradientOfEnergy) {
  const auto& p = model().params();
  auto energy = [&](const Vec3& q) {
    double v = 0.5 * p.bending_stiffness_Nm_per_rad * (q.x() * q.x() + q.y() * q.y()) +
               0.5 * p.axial_stiffness_N_per_m * (p.rest_length_m - q.z()) * (p.rest_length_m - q.z());
    for (int k = 1; k <= p.mass_points; ++k)
      v += p.net_weight_N / p.mass_points * model().point_position(q, static_cast<double>(k) / p.mass_points).z();
    return v;
  };
  const Vec3 q(0.9, -1.3, 0.26);
  Vec3 numeric;
  for (int k = 0; k < 3; ++k) {
    Vec3 dq = Vec3::Zero();
    dq(k) = 1e-6;
    numeric(k) = (energy(q + dq) - energy(q - dq)) / 2e-6;
  }
  EXPECT_LT((model().potential_force(q) - numeric).norm(), 1e-7);
}

TEST(NominalModel, CoriolisSatisfiesSkewSymmetryInTaskSpace) {
  // Property (8) of the paper: a_dot^T (I_dot - 2 K) a_dot = 0, checked without damping.
  NominalParams params;
  params.bending_damping_Nms_per_rad = 0;
  params.axial_damping_Ns_per_m = 0;
  params.motor_viscous_friction_Nms_per_rad = 0;
  const NominalModel m(params);
  const Vec3 q(1.0, 0.5, 0.27), q_dot(0.8, -0.4, 0.05);
  const TaskDynamics dyn = m.task_dynamics(q, q_dot);
  const Vec3 a_dot = m.tip_jacobian(q) * q_dot;
  const double h = 1e-6;
  const Mat3 i_dot = (m.task_dynamics(q + h * q_dot, q_dot).I_hat - m.task_dynamics(q - h * q_dot, q_dot).I_hat) / (2 * h);
  const double lhs = a_dot.dot(dyn.K_hat_a_dot_N), rhs = 0.5 * a_dot.dot(i_dot * a_dot);
  EXPECT_NEAR(lhs, rhs, 1e-6 * std::max(std::abs(rhs), 1e-6));
}

/// `text` as the `model:` section (of no file).
NominalParams from_text(const std::string& text) { return config::params_from_text<NominalParams>(text, "model"); }

TEST(NominalParams, ValidationNamesTheValue) {
  NominalParams p;
  p.rest_length_m = -1;
  try {
    p.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rest_length_m = -1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(from_text("rest_lenght_m: 0.3"), std::invalid_argument);
  EXPECT_THROW(from_text("mass_points: 0"), std::invalid_argument);
  EXPECT_THROW(from_text("moving_mass_kg: heavy"), std::invalid_argument);
  EXPECT_DOUBLE_EQ(from_text("moving_mass_kg: 0.2").moving_mass_kg, 0.2);
  // Upper bounds (issue 14: rest_length_m 1e6 was accepted).
  for (const char* yaml : {"rest_length_m: 1e6", "spool_radius_m: 1", "moving_mass_kg: 1e3", "cable_radius_m: 0.2",
                           "net_weight_N: -1e4"}) {
    try {
      from_text(yaml);
      ADD_FAILURE() << "accepted " << yaml;
    } catch (const std::invalid_argument& e) {
      const std::string key = std::string(yaml).substr(0, std::string(yaml).find(':'));
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("maximum"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace cdcr::model
