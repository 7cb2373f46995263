// Sensor models: the tip IMU and the motor encoders.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>

#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "plant/test/plant_test_util.hpp"

namespace cdcr::plant {
namespace {

struct Stats {
  Vec3 mean = Vec3::Zero();
  Vec3 stddev = Vec3::Zero();
};

/// Reads the IMU every period_s from a plant at rest and returns mean and standard deviation.
Stats imu_stats(Plant& plant, double period_s, int n, bool gyro) {
  Vec3 sum = Vec3::Zero(), sum2 = Vec3::Zero();
  (void)plant.read_imu();  // starts the sample period
  for (int i = 0; i < n; ++i) {
    plant.step(period_s);
    const ImuSample s = plant.read_imu();
    const Vec3 x = gyro ? s.rate_of_turn_B_radps : s.specific_force_B_mps2;
    sum += x;
    sum2 += x.cwiseProduct(x);
  }
  Stats st;
  st.mean = sum / n;
  st.stddev = (sum2 / n - st.mean.cwiseProduct(st.mean)).cwiseMax(0.0).cwiseSqrt() * std::sqrt(n / (n - 1.0));
  return st;
}

TEST(PlantImu, AtRestReadsGravityPlusBiasWithTheNoiseOfItsDensity) {
  PlantParams p;
  p.cables.rest_length_offset_m = 0.01;
  p.rod.damping_ratio = 0.5;  // reach rest quickly (the robot only sags axially)
  Plant plant(p, 21);
  for (int i = 0; i < 1000; ++i) plant.step(1e-3);
  const Vec3 g_B = plant.tip_truth().q_WT.conjugate() * Vec3(0, 0, p.gravity_mps2);
  const Vec3 bias = plant.imu_accel_bias_B_mps2();
  for (const double period : {1.0e-3, 4.0e-3}) {
    const int n = 2000;
    const Stats st = imu_stats(plant, period, n, false);
    const double sigma = p.imu.accel_noise_density_mps2_per_rtHz / std::sqrt(period);
    const Vec3 err = st.mean - (g_B + bias);
    std::cout << "  period " << period * 1e3 << " ms: mean specific force " << st.mean.transpose() << " m/s^2, bias "
              << bias.transpose() << ", mean - (R^T g + bias) " << err.transpose() << "; std " << st.stddev.transpose()
              << " (expected " << sigma << ")\n";
    for (int a = 0; a < 3; ++a) {
      EXPECT_LT(std::abs(err[a]), 4.0 * sigma / std::sqrt(n)) << "axis " << a;
      EXPECT_NEAR(st.stddev[a] / sigma, 1.0, 0.08) << "axis " << a;  // 2000 samples: std of the ratio ~1.6 %
    }
  }
  const Stats gy = imu_stats(plant, 1e-3, 2000, true);
  const double sg = p.imu.gyro_noise_density_radps_per_rtHz / std::sqrt(1e-3);
  std::cout << "  gyro mean " << gy.mean.transpose() << " rad/s (bias " << plant.imu_gyro_bias_B_radps().transpose()
            << "), std " << gy.stddev.transpose() << " (expected " << sg << ")\n";
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(gy.mean[a], plant.imu_gyro_bias_B_radps()[a], 4.0 * sg / std::sqrt(2000.0));
    EXPECT_NEAR(gy.stddev[a] / sg, 1.0, 0.08);
  }
  // Biases are of the configured size (3 sigma) and the counter increments per call.
  EXPECT_LT(bias.cwiseAbs().maxCoeff(), 3.0 * 4 * p.imu.accel_bias_sigma_mps2);
  const ImuSample a = plant.read_imu(), b = plant.read_imu();
  EXPECT_EQ(b.counter, a.counter + 1);
  const double q_err = a.q_WB.angularDistance(plant.tip_truth().q_WT);
  EXPECT_LT(q_err, 6.0 * p.imu.orientation_noise_rad);
  EXPECT_GT(q_err, 0.0);
}

TEST(PlantImu, DeterministicForAGivenSeed) {
  Plant a(PlantParams{}, 42), b(PlantParams{}, 42), c(PlantParams{}, 43);
  for (int i = 0; i < 50; ++i) {
    a.step(1e-3);
    b.step(1e-3);
    c.step(1e-3);
  }
  EXPECT_EQ(a.read_imu().specific_force_B_mps2, b.read_imu().specific_force_B_mps2);
  EXPECT_NE(a.imu_accel_bias_B_mps2(), c.imu_accel_bias_B_mps2());
  Plant copy(a);  // a snapshot continues identically
  a.step(0.01);
  copy.step(0.01);
  EXPECT_EQ(a.tip_truth().p_WT_m, copy.tip_truth().p_WT_m);
  a.reset();
  EXPECT_EQ(a.time_s(), 0.0);
  EXPECT_EQ(a.imu_accel_bias_B_mps2(), b.imu_accel_bias_B_mps2());
}

TEST(PlantMotors, EncodersAreQuantisedTo16BitsPerOutputRevolution) {
  Plant plant(PlantParams{}, 3);
  plant.set_torque_command(Vec4(0.3, -0.1, 0.1, 0.2));
  plant.step(0.3);
  const MotorReading m = plant.read_motors();
  const double lsb = 2.0 * std::numbers::pi / 65536.0;
  for (int i = 0; i < kNumCables; ++i) {
    const double counts = m.angle_rad[i] / lsb;
    EXPECT_NEAR(counts, std::round(counts), 1e-6);
  }
  // The cable path must follow the spool: wound-in cable 0 is under tension, the robot bends to +x.
  std::cout << "  angles " << m.angle_rad.transpose() << " rad, torque " << m.torque_Nm.transpose() << " N m, tension "
            << plant.cable_tension_N().transpose() << " N\n";
  EXPECT_GT(m.angle_rad[0], 0.0);
  // The reported torque is the applied one: the command along the drive's torque-speed line.
  EXPECT_NEAR(m.torque_Nm[0], 0.3 * (1.0 - std::abs(m.speed_radps[0]) / plant.params().motors.no_load_speed_radps), 0.03);
  EXPECT_GT(plant.tip_truth().p_WT_m.x(), 0.0);
  plant.reset();
  EXPECT_EQ(plant.read_motors().angle_rad, Vec4::Zero());
}

}  // namespace
}  // namespace cdcr::plant
