#include "supervisor/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

namespace cdcr::supervisor {
namespace {

namespace fs = std::filesystem;

/// Central differences of the position: the velocity with step h (truncation ~ h^2 p'''/6) and the
/// acceleration from the second difference (truncation ~ h^2 p''''/12, round-off ~ eps |p| / h^2).
void expect_matches_finite_differences(const Trajectory& traj, double t_s, double v_tol_mps, double a_tol_mps2) {
  constexpr double h = 1e-4;
  const ReferenceSample s = traj.sample(t_s);
  const Vec3 p_plus = traj.sample(t_s + h).p_m;
  const Vec3 p_minus = traj.sample(t_s - h).p_m;
  const Vec3 v_fd = (p_plus - p_minus) / (2.0 * h);
  constexpr double h2 = 1e-3;
  const Vec3 a_fd = (traj.sample(t_s + h2).p_m - 2.0 * s.p_m + traj.sample(t_s - h2).p_m) / (h2 * h2);
  EXPECT_LT((s.v_mps - v_fd).norm(), v_tol_mps) << traj.name() << " at t = " << t_s;
  EXPECT_LT((s.a_mps2 - a_fd).norm(), a_tol_mps2) << traj.name() << " at t = " << t_s;
}

TEST(TrajectoryCircle, Eq35InMetres) {
  const auto c = make_circle(5.0);
  EXPECT_EQ(c->name(), "circle");
  EXPECT_DOUBLE_EQ(c->duration_s(), 5.0);
  const ReferenceSample s0 = c->sample(0.0);
  EXPECT_NEAR((s0.p_m - Vec3(0.20, 0.0, 0.10)).norm(), 0.0, 1e-15);
  // v(0) = 20 cm * pi/50 rad/s along +y.
  EXPECT_NEAR((s0.v_mps - Vec3(0.0, 0.20 * std::numbers::pi / 50.0, 0.0)).norm(), 0.0, 1e-15);
  // Quarter turn at t = 25 s: (0, 20, 10) cm; centripetal acceleration 20 (pi/50)^2 cm/s^2 toward -y.
  const auto long_circle = make_circle(100.0);
  const ReferenceSample s25 = long_circle->sample(25.0);
  EXPECT_NEAR((s25.p_m - Vec3(0.0, 0.20, 0.10)).norm(), 0.0, 1e-14);
  const double w = std::numbers::pi / 50.0;
  EXPECT_NEAR((s25.a_mps2 - Vec3(0.0, -0.20 * w * w, 0.0)).norm(), 0.0, 1e-15);
}

TEST(TrajectorySpiral, Eq36InMetres) {
  const auto s = make_spiral(5.0);
  EXPECT_EQ(s->name(), "spiral");
  const ReferenceSample s0 = s->sample(0.0);
  EXPECT_NEAR((s0.p_m - Vec3(2.0 / 11.0 * 20.0, 5.0, 23.0) / 100.0).norm(), 0.0, 1e-15);
  // Independent evaluation of eq. 36 at t = 2 s.
  const double t = 2.0;
  const Vec3 p_cm(2.0 / 11.0 * (t + 20.0) * std::cos(0.8 * t), 5.0 + 2.0 / 11.0 * (t + 15.0) * std::sin(0.8 * t),
                  25.0 - 0.1 * (t + 20.0));
  EXPECT_NEAR((s->sample(t).p_m - p_cm / 100.0).norm(), 0.0, 1e-15);
  EXPECT_NEAR(s->sample(t).v_mps.z(), -0.001, 1e-15);
}

TEST(TrajectoryAnalytic, DerivativesMatchCentralDifferences) {
  // Tolerances: circle |p'''| ~ 2e-4 m/s^3, spiral |p'''| < 0.1 m/s^3: truncation below 1e-9 m/s for
  // the velocity; the acceleration's second difference has round-off ~ 1e-16 * 0.4 m / 1e-6 s^2.
  for (const auto& traj : {make_circle(5.0), make_spiral(5.0)}) {
    for (double t = 0.1; t < 4.95; t += 0.35) expect_matches_finite_differences(*traj, t, 1e-8, 1e-6);
  }
}

TEST(TrajectoryAnalytic, HoldTheEndsOutsideTheirDuration) {
  const auto c = make_circle(5.0);
  const ReferenceSample end = c->sample(5.0);
  const ReferenceSample after = c->sample(7.0);
  EXPECT_EQ(after.p_m, end.p_m);
  EXPECT_EQ(after.v_mps, Vec3::Zero());
  EXPECT_EQ(after.a_mps2, Vec3::Zero());
  const ReferenceSample before = c->sample(-1.0);
  EXPECT_EQ(before.p_m, c->sample(0.0).p_m);
  EXPECT_EQ(before.v_mps, Vec3::Zero());
  const ReferenceSample nan = c->sample(std::nan(""));
  EXPECT_TRUE(nan.p_m.allFinite());
}

TEST(TrajectoryHold, IsConstantAndValidates) {
  const Vec3 p(0.01, -0.02, 0.28);
  const auto h = make_hold(p, 2.0);
  EXPECT_EQ(h->name(), "hold");
  EXPECT_DOUBLE_EQ(h->duration_s(), 2.0);
  for (double t : {-1.0, 0.0, 1.0, 3.0}) {
    const ReferenceSample s = h->sample(t);
    EXPECT_EQ(s.p_m, p);
    EXPECT_EQ(s.v_mps, Vec3::Zero());
    EXPECT_EQ(s.a_mps2, Vec3::Zero());
  }
  EXPECT_THROW(make_hold(p, 0.0), std::invalid_argument);
  EXPECT_THROW(make_hold(Vec3(std::nan(""), 0, 0), 1.0), std::invalid_argument);
  EXPECT_THROW(make_circle(-1.0), std::invalid_argument);
  EXPECT_THROW(make_spiral(std::nan("")), std::invalid_argument);
}

/// Writes a file into a per-test temporary folder and returns its path.
class TrajectoryWaypoints : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cdcr_traj_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  /// Expects load_waypoints_csv to throw std::runtime_error naming the file and "file:line".
  void expect_error_at_line(const std::string& text, int line, const std::string& fragment) const {
    const fs::path p = write("bad.csv", text);
    try {
      load_waypoints_csv(p);
      ADD_FAILURE() << "no exception for:\n" << text;
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(p.string() + ":" + std::to_string(line) + ":"), std::string::npos) << msg;
      EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
    }
  }
  fs::path dir_;
};

TEST_F(TrajectoryWaypoints, SplinePassesThroughEveryWaypointAndStopsAtTheEnds) {
  const fs::path p = write("w.csv",
                           "# comment\n\n"
                           "t_s,x_m,y_m,z_m\n"
                           "0, 0.00, 0.00, 0.30\n"
                           "0.5, 0.01, 0.00, 0.29   # inline comment\n"
                           "1.5, 0.01, 0.02, 0.28\n"
                           "\n"
                           "2.0, -0.01, 0.01, 0.27\r\n"
                           "3.5, 0.00, 0.00, 0.30\n");
  const auto traj = load_waypoints_csv(p);
  EXPECT_EQ(traj->name(), "w");
  EXPECT_DOUBLE_EQ(traj->duration_s(), 3.5);
  const double t[] = {0.0, 0.5, 1.5, 2.0, 3.5};
  const Vec3 w[] = {{0.0, 0.0, 0.30}, {0.01, 0.0, 0.29}, {0.01, 0.02, 0.28}, {-0.01, 0.01, 0.27}, {0.0, 0.0, 0.30}};
  for (int k = 0; k < 5; ++k) EXPECT_LT((traj->sample(t[k]).p_m - w[k]).norm(), 1e-15) << "waypoint " << k;
  EXPECT_LT(traj->sample(0.0).v_mps.norm(), 1e-15);
  EXPECT_LT(traj->sample(3.5).v_mps.norm(), 1e-15);

  // C2 at the inner knots: one-sided values 1e-9 s apart differ by at most |p'''| * 1e-9 (plus round-off).
  constexpr double dt = 1e-9;
  for (int k = 1; k < 4; ++k) {
    const ReferenceSample l = traj->sample(t[k] - dt);
    const ReferenceSample r = traj->sample(t[k] + dt);
    EXPECT_LT((l.p_m - r.p_m).norm(), 1e-10) << "knot " << k;
    EXPECT_LT((l.v_mps - r.v_mps).norm(), 1e-7) << "knot " << k;
    EXPECT_LT((l.a_mps2 - r.a_mps2).norm(), 1e-6) << "knot " << k;
  }
  // The third derivative does jump at the knots: the test above would catch a C1-only spline.
  for (double tt = 0.05; tt < 3.45; tt += 0.1) expect_matches_finite_differences(*traj, tt, 1e-8, 1e-5);
}

TEST_F(TrajectoryWaypoints, ReproducesACubicWithZeroEndVelocitiesExactly) {
  // p(t) = p0 + d (3 u^2 - 2 u^3), u = t / T, is itself a clamped C2 cubic spline with zero end
  // velocities, so the unique interpolating spline through its samples must be p everywhere.
  const double T = 2.0;
  const Vec3 p0(0.0, 0.01, 0.30);
  const Vec3 d(0.02, -0.01, -0.03);
  const auto exact = [&](double t) { const double u = t / T; return Vec3(p0 + d * (3 * u * u - 2 * u * u * u)); };
  std::string text = "t_s,x_m,y_m,z_m\n";
  for (double t : {0.0, 0.3, 0.9, 1.0, 1.7, 2.0}) {
    const Vec3 p = exact(t);
    char line[160];
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g\n", t, p.x(), p.y(), p.z());
    text += line;
  }
  const auto traj = load_waypoints_csv(write("cubic.csv", text));
  for (double t = 0.0; t <= T; t += 0.01) {
    const double u = t / T;
    const ReferenceSample s = traj->sample(t);
    EXPECT_LT((s.p_m - exact(t)).norm(), 1e-14) << t;
    EXPECT_LT((s.v_mps - d * (6 * u - 6 * u * u) / T).norm(), 1e-13) << t;
    EXPECT_LT((s.a_mps2 - d * (6 - 12 * u) / (T * T)).norm(), 1e-12) << t;
  }
}

TEST_F(TrajectoryWaypoints, TwoPointsGiveASmoothStep) {
  const auto traj = load_waypoints_csv(write("two.csv", "t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,0.01,0,0.3\n"));
  EXPECT_NEAR(traj->sample(0.5).p_m.x(), 0.005, 1e-15);
  EXPECT_NEAR(traj->sample(0.5).v_mps.x(), 0.015, 1e-15);  // smoothstep: peak speed 1.5 d / T
  const ReferenceSample after = traj->sample(2.0);
  EXPECT_EQ(after.p_m, Vec3(0.01, 0, 0.3));
  EXPECT_EQ(after.v_mps, Vec3::Zero());
}

TEST_F(TrajectoryWaypoints, MissingFileNamesTheFile) {
  const fs::path p = dir_ / "does_not_exist.csv";
  try {
    load_waypoints_csv(p);
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
  }
}

TEST_F(TrajectoryWaypoints, BadHeader) {
  expect_error_at_line("# only a comment\nt,x,y,z\n0,0,0,0.3\n1,0,0,0.3\n", 2, "header");
  expect_error_at_line("0,0,0,0.3\n1,0,0,0.3\n", 1, "header");
  expect_error_at_line("", 1, "header");
}

TEST_F(TrajectoryWaypoints, WrongColumnCount) {
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,0,0\n", 3, "4 columns");
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3,7\n", 2, "4 columns");
}

TEST_F(TrajectoryWaypoints, NonNumeric) {
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,abc,0,0.3\n", 3, "x_m");
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,0,,0.3\n", 3, "y_m");
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,0,0,0.3m\n", 3, "z_m");
}

TEST_F(TrajectoryWaypoints, NonFinite) {
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,0,nan,0.3\n", 3, "not finite");
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n\n1,inf,0,0.3\n", 4, "not finite");
}

TEST_F(TrajectoryWaypoints, TimesMustIncreaseFromZero) {
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n1,0,0,0.3\n1,0,0,0.3\n", 4, "does not increase");
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n2,0,0,0.3\n1,0,0,0.3\n", 4, "does not increase");
  expect_error_at_line("t_s,x_m,y_m,z_m\n0.5,0,0,0.3\n1,0,0,0.3\n", 2, "must be 0");
}

TEST_F(TrajectoryWaypoints, FewerThanTwoPoints) {
  expect_error_at_line("t_s,x_m,y_m,z_m\n0,0,0,0.3\n", 2, "at least 2");
  expect_error_at_line("t_s,x_m,y_m,z_m\n# nothing\n", 2, "at least 2");
}

TEST(TrajectoryFactory, DispatchesByNameOrFile) {
  EXPECT_EQ(make_trajectory("circle", 3.0)->name(), "circle");
  EXPECT_DOUBLE_EQ(make_trajectory("circle", 3.0)->duration_s(), 3.0);
  EXPECT_EQ(make_trajectory("spiral")->name(), "spiral");
  EXPECT_THROW(make_trajectory("cirle"), std::invalid_argument);
  EXPECT_THROW(make_trajectory("/nonexistent/x.csv"), std::runtime_error);
}

TEST(TrajectoryFactory, ExampleSquareLoads) {
  const fs::path p = fs::path(CDCR_SOURCE_DIR) / "deploy/trajectories/square.csv";
  const auto sq = make_trajectory(p.string());
  EXPECT_EQ(sq->name(), "square");
  EXPECT_DOUBLE_EQ(sq->duration_s(), 4.0);
  const Vec3 corners[] = {{0.01, 0.01, 0.25}, {-0.01, 0.01, 0.25}, {-0.01, -0.01, 0.25}, {0.01, -0.01, 0.25}};
  for (int k = 0; k <= 4; ++k) EXPECT_LT((sq->sample(k).p_m - corners[k % 4]).norm(), 1e-15);
  double max_abs_m = 0.0;
  for (double t = 0.0; t <= 4.0; t += 0.01) {
    const ReferenceSample s = sq->sample(t);
    EXPECT_NEAR(s.p_m.z(), 0.25, 1e-15);
    max_abs_m = std::max(max_abs_m, s.p_m.head<2>().lpNorm<Eigen::Infinity>());
  }
  // The spline rounds the corners: it overshoots the 1 cm half-side by a little, not by a lot.
  EXPECT_GT(max_abs_m, 0.0100);
  EXPECT_LT(max_abs_m, 0.0110);
  std::printf("square.csv: largest |x| or |y| on the spline = %.5f m (half side 0.01 m)\n", max_abs_m);
}

TEST(TrajectoryFactory, FirstMotionOfTheRigIsSmallAndSlow) {
  // docs/hardware.md, step 6: the first closed-loop move on the rig must be stoppable by hand.
  const auto fm = make_trajectory((fs::path(CDCR_SOURCE_DIR) / "deploy/trajectories/first_motion.csv").string());
  const Vec3 start = fm->sample(0.0).p_m;
  double max_offset_m = 0.0, max_speed_mps = 0.0;
  for (double t = 0.0; t <= fm->duration_s(); t += 0.01) {
    const ReferenceSample s = fm->sample(t);
    max_offset_m = std::max(max_offset_m, (s.p_m - start).norm());
    max_speed_mps = std::max(max_speed_mps, s.v_mps.norm());
  }
  EXPECT_LT((fm->sample(fm->duration_s()).p_m - start).norm(), 1e-12);   // ends where it started
  EXPECT_LT(max_offset_m, 0.011);      // 1 cm, a little spline overshoot at most
  EXPECT_LT(max_speed_mps, 0.002);     // 2 mm/s: 10 s for the centimetre
  std::printf("first_motion.csv: largest offset %.4f m, top speed %.5f m/s\n", max_offset_m, max_speed_mps);
}

}  // namespace
}  // namespace cdcr::supervisor
