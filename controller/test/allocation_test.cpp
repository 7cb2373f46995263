// Tension allocation against an independent check: the model's generalized_force(T) must equal
// J^T T0 whenever nothing was clamped; every tension stays within [floor, ceiling].

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "controller/tension_allocator.hpp"

namespace cdcr::control {
namespace {

TEST(TensionAllocator, NullDirectionIsTheAlternatingPattern) {
  const model::NominalModel model{model::NominalParams{}};
  TensionAllocator alloc;
  alloc.configure(model, AllocationParams{});
  EXPECT_LT((alloc.null_direction() - Vec4(0.5, -0.5, 0.5, -0.5)).norm(), 1e-12);
}

TEST(TensionAllocator, ReproducesTheForceOrReportsTheClamp) {
  const model::NominalModel model{model::NominalParams{}};
  TensionAllocator alloc;
  const AllocationParams params;
  alloc.configure(model, params);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> tip_xy(-0.15, 0.15), tip_z(0.12, 0.29), force(-3.0, 3.0);
  int exact = 0, floor = 0, ceiling = 0;
  for (int k = 0; k < 20000; ++k) {
    Vec3 q;
    ASSERT_TRUE(model.configuration_from_tip(Vec3(tip_xy(rng), tip_xy(rng), tip_z(rng)), q));
    const Mat3 jac = model.tip_jacobian(q);
    // What a controller asks for: the static force G_hat plus a few N of dynamics, sometimes enough
    // upward to need the floor.
    const Vec3 t0 = model.task_dynamics(q, Vec3::Zero()).G_hat_N + Vec3(force(rng), force(rng), 4.0 * force(rng));
    const AllocationResult r = alloc.allocate(jac, t0);
    ASSERT_TRUE((r.tension_N.array() >= params.pretension_N - 1e-12).all());
    ASSERT_TRUE((r.tension_N.array() <= params.max_tension_N + 1e-12).all());
    if (!r.saturated()) {
      ++exact;
      ASSERT_LT((model.generalized_force(r.tension_N) - jac.transpose() * t0).norm(), 1e-9 * (1 + t0.norm()));
      // Max-min over the null space: another null-space shift cannot raise the smallest tension.
      for (double a : {-1e-3, 1e-3})
        ASSERT_LE((r.tension_N + a * alloc.null_direction()).minCoeff(), r.tension_N.minCoeff() + 1e-12);
    } else if (r.raised_to_floor && !r.clamped_at_max) {
      ++floor;
      // Raising along the axial direction keeps the bending torques.
      const Vec3 tau = model.generalized_force(r.tension_N), want = jac.transpose() * t0;
      ASSERT_NEAR(tau.x(), want.x(), 1e-9 * (1 + want.norm()));
      ASSERT_NEAR(tau.y(), want.y(), 1e-9 * (1 + want.norm()));
      ASSERT_LT(tau.z(), want.z());  // more compression than asked for
      ASSERT_NEAR(r.tension_N.minCoeff(), params.pretension_N, 1e-9);
    } else {
      ++ceiling;
    }
  }
  std::printf("[allocation] 20000 random demands: %d exact, %d raised to the floor, %d clamped\n", exact, floor, ceiling);
  EXPECT_GT(exact, 1000);
  EXPECT_GT(floor, 100);
  EXPECT_EQ(alloc.floor_count() + alloc.ceiling_count() >= static_cast<std::uint64_t>(floor + ceiling), true);
  // A demand far beyond the motors saturates at the ceiling.
  Vec3 q;
  ASSERT_TRUE(model.configuration_from_tip(Vec3(0.05, 0.0, 0.27), q));
  const AllocationResult big = alloc.allocate(model.tip_jacobian(q), Vec3(0, 0, -5000.0));
  EXPECT_TRUE(big.clamped_at_max);
  EXPECT_DOUBLE_EQ(big.tension_N.maxCoeff(), params.max_tension_N);
}

}  // namespace
}  // namespace cdcr::control
