// TipEkf's real-time claim: predict, correct and reset allocate nothing (Eigen's malloc check and a
// malloc counter).
#include "estimator/tip_ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

#include "tests/support/malloc_counter.hpp"

namespace cdcr::estimation {
namespace {

TEST(TipEkfRealTime, PredictAndCorrectDoNotAllocate) {
  const model::NominalModel model{model::NominalParams{}};
  const EkfParams params;
  if (!test::malloc_counting_supported()) GTEST_SKIP() << "malloc interposition needs glibc";
  TipEkf ekf(params, model);
  ImuSample imu;
  imu.specific_force_B_mps2 = Vec3(0.1, -0.2, 9.81);
  imu.q_WB = Quat(Eigen::AngleAxisd(0.2, Vec3(1, 2, 3).normalized()));
  const Vec4 lengths(0.2995, 0.3002, 0.3004, 0.2998);
  std::uint64_t allocations = 0;
  {
    test::MallocCounter counter;
    Eigen::internal::set_is_malloc_allowed(false);  // effective in builds without NDEBUG
    for (int i = 0; i < 100; ++i) {
      ekf.predict(imu, 1e-3);
      if (i % 10 == 9) {
        (void)ekf.correct_cable_lengths(lengths);
        (void)ekf.correct_encoders(Vec4(0.01, -0.01, 0.02, 0.0));
      }
    }
    ekf.reset(Vec3(0, 0, 0.3), Vec3::Zero());
    Eigen::internal::set_is_malloc_allowed(true);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0u);
  // The counter does see allocations (so the zero above means something).
  std::uint64_t seen = 0;
  {
    test::MallocCounter counter;
    std::vector<double> v(1000);
    v[0] = 1.0;
    seen = counter.count();
  }
  EXPECT_GE(seen, 1u);
}

}  // namespace
}  // namespace cdcr::estimation
