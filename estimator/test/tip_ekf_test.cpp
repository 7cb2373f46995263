#include "estimator/tip_ekf.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <vector>


namespace cdcr::estimation {
namespace {

const Vec3 kGravity_W_mps2(0.0, 0.0, -9.81);

/// A smooth tip motion with analytic derivatives: each axis c + A sin(w t + phase), and an orientation
/// R_WB = Rz(yaw) Ry(pitch) Rx(roll) whose angles are base + amplitude sin(w t).
struct Motion {
  Vec3 centre_m = Vec3(0.01, -0.005, 0.29);
  Vec3 amplitude_m = Vec3::Zero();
  Vec3 omega_radps = Vec3::Ones();
  Vec3 phase_rad = Vec3::Zero();
  Vec3 angle_base_rad = Vec3::Zero();  ///< roll, pitch, yaw
  Vec3 angle_amplitude_rad = Vec3::Zero();
  Vec3 angle_omega_radps = Vec3::Ones();

  static Motion moving() {
    Motion m;
    m.amplitude_m = Vec3(0.015, 0.010, 0.005);
    m.omega_radps = 2.0 * std::numbers::pi * Vec3(0.30, 0.23, 0.40);
    m.phase_rad = Vec3(0.3, 1.1, -0.4);
    m.angle_base_rad = Vec3(0.05, -0.10, 0.3);
    m.angle_amplitude_rad = Vec3(0.25, 0.20, 0.4);
    m.angle_omega_radps = 2.0 * std::numbers::pi * Vec3(0.17, 0.21, 0.11);
    return m;
  }
  /// At rest at a bent pose, tilted.
  static Motion still() {
    Motion m;
    m.centre_m = Vec3(0.02, 0.01, 0.28);
    m.angle_base_rad = Vec3(0.1, 0.15, 0.5);
    return m;
  }

  Vec3 p(double t) const { return centre_m + amplitude_m.cwiseProduct(arg(t).array().sin().matrix()); }
  Vec3 v(double t) const {
    return amplitude_m.cwiseProduct(omega_radps).cwiseProduct(arg(t).array().cos().matrix());
  }
  Vec3 a(double t) const {
    return -amplitude_m.cwiseProduct(omega_radps.cwiseAbs2()).cwiseProduct(arg(t).array().sin().matrix());
  }
  Quat q_WB(double t) const {
    const Vec3 ang = angle_base_rad + angle_amplitude_rad.cwiseProduct((angle_omega_radps * t).array().sin().matrix());
    return Quat(Eigen::AngleAxisd(ang.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(ang.y(), Vec3::UnitY()) *
                Eigen::AngleAxisd(ang.x(), Vec3::UnitX()));
  }

 private:
  Vec3 arg(double t) const { return omega_radps * t + phase_rad; }
};

struct RunConfig {
  Motion motion = Motion::moving();
  double duration_s = 10.0;
  double imu_period_s = 1e-3;
  int imu_per_correction = 10;  ///< 100 Hz corrections at 1 kHz IMU
  double corrections_until_s = std::numeric_limits<double>::infinity();
  Vec3 initial_position_error_m = Vec3::Zero();
  Vec3 initial_velocity_error_mps = Vec3::Zero();
  Vec3 true_bias_mps2 = Vec3(0.02, -0.03, 0.01);
  bool draw_initial_errors = false;  ///< draw the start errors and the bias from the filter's P0 instead
  Vec4 length_offset_m = Vec4::Zero();  ///< systematic error added to every cable-length measurement
  const model::NominalModel* truth_model = nullptr;  ///< kinematics that make the lengths; null = the filter's
  std::optional<EkfParams> truth_noise;  ///< noise the simulation draws; unset = the filter's own model
  std::uint64_t seed = 1;
};

struct RunCounts {
  int applied = 0;
  int gated = 0;
  int other = 0;
};

/// Simulates the IMU and the cable lengths with the filter's own noise model and runs the filter.
/// Every sample's specific force is exact at the middle of its interval (the filter holds it over dt),
/// then white noise (variance density^2 / dt) and the random-walk bias are added; its quaternion is
/// the true one rotated by a white per-sample error (orientation_noise_rad per axis). Cable lengths
/// are the nominal model's at the true tip plus white noise. observe(t, truth, ekf) runs after every
/// correction period.
template <class Observer>
RunCounts run(const RunConfig& cfg, const EkfParams& params, const model::NominalModel& model, Observer&& observe) {
  const EkfParams& sim = cfg.truth_noise ? *cfg.truth_noise : params;
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const auto randn3 = [&] { return Vec3(n01(rng), n01(rng), n01(rng)); };
  const double dt = cfg.imu_period_s;
  const double accel_sigma = sim.accel_noise_density_mps2_rthz / std::sqrt(dt);
  const double bias_step_sigma = sim.accel_bias_random_walk_mps3_rthz * std::sqrt(dt);

  Vec3 bias = cfg.true_bias_mps2;
  Vec3 dp = cfg.initial_position_error_m;
  Vec3 dv = cfg.initial_velocity_error_mps;
  if (cfg.draw_initial_errors) {
    dp = sim.initial_position_sigma_m * randn3();
    dv = sim.initial_velocity_sigma_mps * randn3();
    bias = sim.initial_bias_sigma_mps2 * randn3();  // the filter starts at zero bias
  }
  TipEkf ekf(params, model);
  ekf.reset(cfg.motion.p(0.0) + dp, cfg.motion.v(0.0) + dv);

  RunCounts counts;
  const auto steps = static_cast<long>(std::llround(cfg.duration_s / dt));
  for (long k = 0; k < steps; ++k) {
    const double t_mid = (static_cast<double>(k) + 0.5) * dt;
    const Quat q_true = cfg.motion.q_WB(t_mid);
    ImuSample imu;
    imu.t_s = t_mid;
    imu.specific_force_B_mps2 =
        q_true.conjugate() * (cfg.motion.a(t_mid) - kGravity_W_mps2) + bias + accel_sigma * randn3();
    const Vec3 dtheta = sim.orientation_noise_rad * randn3();
    imu.q_WB = q_true * Quat(Eigen::AngleAxisd(dtheta.norm(), dtheta.normalized()));
    ekf.predict(imu, dt);
    bias += bias_step_sigma * randn3();

    if ((k + 1) % cfg.imu_per_correction != 0) continue;
    const double t = static_cast<double>(k + 1) * dt;
    if (t <= cfg.corrections_until_s) {
      const model::NominalModel& truth_model = cfg.truth_model ? *cfg.truth_model : model;
      Vec3 q;
      if (!truth_model.configuration_from_tip(cfg.motion.p(t), q)) ADD_FAILURE() << "truth unreachable at " << t;
      const Vec4 noise(n01(rng), n01(rng), n01(rng), n01(rng));
      const Vec4 lengths = truth_model.cable_lengths(q) + cfg.length_offset_m + sim.cable_length_noise_m * noise;
      const CorrectionStatus st = ekf.correct_cable_lengths(lengths);
      if (st == CorrectionStatus::kApplied) ++counts.applied;
      else if (st == CorrectionStatus::kGated) ++counts.gated;
      else ++counts.other;
    }
    StateVec truth;
    truth << cfg.motion.p(t), cfg.motion.v(t), bias;
    observe(t, truth, ekf);
  }
  return counts;
}

double nees(const StateVec& error, const StateCov& P) { return error.dot(P.llt().solve(error)); }
double nees_pv(const StateVec& error, const StateCov& P) {
  const Vec6 e = error.head<6>();
  const Eigen::Matrix<double, 6, 6> P6 = P.topLeftCorner<6, 6>();
  return e.dot(P6.llt().solve(e));
}

/// Chi-square quantile by the Wilson-Hilferty cube approximation (about 1 % off at k = 9 in the lower
/// tail, below 1e-4 relative at the k = 240 and 360 the NEES test uses).
double chi2_quantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - c + z * std::sqrt(c), 3);
}
constexpr double kZ975 = 1.959963984540054;

class TipEkfTest : public ::testing::Test {
 protected:
  model::NominalModel model_{model::NominalParams{}};
  EkfParams params_;
};

TEST(TipEkfChi2, WilsonHilfertyMatchesTables) {
  // Reference quantiles from inverting the regularized incomplete gamma function (bisection).
  EXPECT_NEAR(chi2_quantile(9, -kZ975), 2.70039, 0.03);
  EXPECT_NEAR(chi2_quantile(9, kZ975), 19.02277, 0.02);
  EXPECT_NEAR(chi2_quantile(240, -kZ975), 198.98385, 0.02);
  EXPECT_NEAR(chi2_quantile(240, kZ975), 284.80248, 0.02);
  EXPECT_NEAR(chi2_quantile(360, -kZ975), 309.32780, 0.02);
  EXPECT_NEAR(chi2_quantile(360, kZ975), 414.45929, 0.02);
}

TEST_F(TipEkfTest, ConvergesFromAWrongStart) {
  RunConfig cfg;
  cfg.duration_s = 10.0;
  cfg.initial_position_error_m = 0.02 * Vec3(1.0, -1.0, 0.5).normalized();
  cfg.initial_velocity_error_mps = 0.05 * Vec3(-1.0, 0.5, 1.0).normalized();
  double max_p_after_5s = 0.0, max_v_after_5s = 0.0, sum_sq_p = 0.0;
  int n = 0;
  double first_p_err = -1.0;
  const RunCounts counts = run(cfg, params_, model_, [&](double t, const StateVec& truth, const TipEkf& ekf) {
    const double ep = (ekf.position_m() - truth.head<3>()).norm();
    const double ev = (ekf.velocity_mps() - truth.segment<3>(3)).norm();
    if (first_p_err < 0.0) first_p_err = ep;
    if (t >= 5.0) {
      max_p_after_5s = std::max(max_p_after_5s, ep);
      max_v_after_5s = std::max(max_v_after_5s, ev);
      sum_sq_p += ep * ep;
      ++n;
    }
  });
  const double rms_p = std::sqrt(sum_sq_p / n);
  std::printf("converge: error after first correction %.2f mm; t in [5, 10] s: position rms %.2f mm, max %.2f mm, "
              "velocity max %.2f mm/s; corrections applied %d, gated %d\n",
              first_p_err * 1e3, rms_p * 1e3, max_p_after_5s * 1e3, max_v_after_5s * 1e3, counts.applied,
              counts.gated);
  EXPECT_LT(max_p_after_5s, 0.004);
  EXPECT_LT(rms_p, 0.002);
  EXPECT_LT(max_v_after_5s, 0.01);
  EXPECT_EQ(counts.gated, 0);
  EXPECT_EQ(counts.other, 0);
}

/// Position error statistics of a still run, per minute.
struct StillRun {
  std::vector<double> rms_per_minute_m;
  double max_after_10s_m = 0.0;
  double max_sigma_ratio = 0.0;  ///< largest |error| / (3-D position sigma) seen, after 10 s
};

StillRun still_run(const EkfParams& params, const model::NominalModel& model, double duration_s,
                   double corrections_until_s, std::uint64_t seed) {
  RunConfig cfg;
  cfg.motion = Motion::still();
  cfg.duration_s = duration_s;
  cfg.corrections_until_s = corrections_until_s;
  cfg.seed = seed;
  StillRun out;
  double sum_sq = 0.0;
  int n = 0;
  run(cfg, params, model, [&](double t, const StateVec& truth, const TipEkf& ekf) {
    const double e = (ekf.position_m() - truth.head<3>()).norm();
    sum_sq += e * e;
    ++n;
    if (t > 10.0) {
      out.max_after_10s_m = std::max(out.max_after_10s_m, e);
      const double sigma = std::sqrt(ekf.covariance().topLeftCorner<3, 3>().trace());
      out.max_sigma_ratio = std::max(out.max_sigma_ratio, e / sigma);
    }
    if (std::fmod(t + 1e-9, 60.0) < 1e-6 || (n > 0 && t >= duration_s - 1e-9)) {
      out.rms_per_minute_m.push_back(std::sqrt(sum_sq / n));
      sum_sq = 0.0;
      n = 0;
    }
  });
  return out;
}

/// "Bounded": after convergence the error stays within 8 mm (about 5 sigma of the filter's steady
/// state here), and no later minute is worse than 1.5x the mean of the first two (a drift would grow
/// minute by minute).
bool is_bounded(const StillRun& r) {
  if (r.rms_per_minute_m.size() < 3 || r.max_after_10s_m > 0.008) return false;
  const double early = 0.5 * (r.rms_per_minute_m[0] + r.rms_per_minute_m[1]);
  for (std::size_t i = 2; i < r.rms_per_minute_m.size(); ++i) {
    if (r.rms_per_minute_m[i] > 1.5 * early) return false;
  }
  return true;
}

TEST_F(TipEkfTest, BoundedDriftOverTenStillMinutes) {
  const StillRun r = still_run(params_, model_, 600.0, std::numeric_limits<double>::infinity(), 7);
  std::printf("still 10 min: position rms per minute [mm]:");
  for (double e : r.rms_per_minute_m) std::printf(" %.2f", e * 1e3);
  std::printf("; max after 10 s %.2f mm; max |e| / sigma %.2f\n", r.max_after_10s_m * 1e3, r.max_sigma_ratio);
  ASSERT_EQ(r.rms_per_minute_m.size(), 10u);
  EXPECT_TRUE(is_bounded(r));
  EXPECT_LT(r.max_sigma_ratio, 5.0);
}

TEST_F(TipEkfTest, WithoutCorrectionsTheErrorGrows) {
  // Same still scenario and seed, corrections stop after 20 s: the criterion of the test above must fail.
  const StillRun r = still_run(params_, model_, 180.0, 20.0, 7);
  std::printf("IMU only after 20 s: position rms per minute [mm]:");
  for (double e : r.rms_per_minute_m) std::printf(" %.2f", e * 1e3);
  std::printf("; max after 10 s %.1f mm; max |e| / sigma %.2f\n", r.max_after_10s_m * 1e3, r.max_sigma_ratio);
  EXPECT_FALSE(is_bounded(r));
  ASSERT_EQ(r.rms_per_minute_m.size(), 3u);
  EXPECT_GT(r.rms_per_minute_m[2], 10.0 * r.rms_per_minute_m[0]);
  // The filter knows it is drifting: its covariance grows with the error (the error stays within 5 sigma).
  EXPECT_LT(r.max_sigma_ratio, 5.0);

  const StillRun with = still_run(params_, model_, 180.0, std::numeric_limits<double>::infinity(), 7);
  EXPECT_TRUE(is_bounded(with));
}

/// Monte Carlo NEES: per correction time, the average over runs of e^T P^-1 e (9 dof and the 6 position
/// and velocity dof); run-average times the run count is chi-square with runs * dof dof.
struct NeesStats {
  double mean9 = 0.0, lo9 = 0.0, hi9 = 0.0, inside9 = 0.0;  ///< time-mean, 95 % interval, fraction of steps inside
  double mean6 = 0.0, lo6 = 0.0, hi6 = 0.0, inside6 = 0.0;
  int gated = 0;
  void print(const char* label) const {
    std::printf("%s: 9 dof: time-mean %.2f, 95%% interval [%.2f, %.2f], %.1f%% of steps inside; "
                "6 dof (p, v): time-mean %.2f, interval [%.2f, %.2f], %.1f%% inside; gated corrections %d\n",
                label, mean9, lo9, hi9, 100.0 * inside9, mean6, lo6, hi6, 100.0 * inside6, gated);
  }
};

NeesStats monte_carlo_nees(const EkfParams& filter, const std::optional<EkfParams>& truth_noise,
                           const model::NominalModel& model, int runs, double duration_s) {
  const auto samples = static_cast<std::size_t>(std::lround(duration_s * 100.0));
  std::vector<double> sum9(samples, 0.0), sum6(samples, 0.0);
  NeesStats out;
  for (int i = 0; i < runs; ++i) {
    RunConfig cfg;
    cfg.duration_s = duration_s;
    cfg.draw_initial_errors = true;
    cfg.truth_noise = truth_noise;
    cfg.seed = 1000 + static_cast<std::uint64_t>(i);
    std::size_t k = 0;
    out.gated += run(cfg, filter, model, [&](double, const StateVec& truth, const TipEkf& ekf) {
                   const StateVec e = ekf.state() - truth;
                   sum9[k] += nees(e, ekf.covariance());
                   sum6[k] += nees_pv(e, ekf.covariance());
                   ++k;
                 }).gated;
  }
  out.lo9 = chi2_quantile(9.0 * runs, -kZ975) / runs;
  out.hi9 = chi2_quantile(9.0 * runs, kZ975) / runs;
  out.lo6 = chi2_quantile(6.0 * runs, -kZ975) / runs;
  out.hi6 = chi2_quantile(6.0 * runs, kZ975) / runs;
  const double n = static_cast<double>(samples);
  for (std::size_t k = 0; k < samples; ++k) {
    const double a9 = sum9[k] / runs, a6 = sum6[k] / runs;
    out.mean9 += a9 / n;
    out.mean6 += a6 / n;
    out.inside9 += (a9 >= out.lo9 && a9 <= out.hi9) / n;
    out.inside6 += (a6 >= out.lo6 && a6 <= out.hi6) / n;
  }
  return out;
}

TEST_F(TipEkfTest, NeesIsConsistentOverMonteCarloRuns) {
  const NeesStats s = monte_carlo_nees(params_, std::nullopt, model_, 40, 15.0);
  s.print("NEES over 40 runs x 15 s");
  EXPECT_GT(s.mean9, s.lo9);
  EXPECT_LT(s.mean9, s.hi9);
  EXPECT_GT(s.mean6, s.lo6);
  EXPECT_LT(s.mean6, s.hi6);
  // Steps are correlated, so the fraction is only loosely 95 %; the mis-tuned filter below is far off.
  EXPECT_GT(s.inside9, 0.80);
  EXPECT_GT(s.inside6, 0.80);
}

TEST_F(TipEkfTest, NeesDetectsAnOverconfidentFilter) {
  // The same check fails when the filter is told the cable lengths and the orientation are 3x better
  // than they are (as with a cable_length_noise_m that ignores the nominal model's error).
  EkfParams overconfident = params_;
  overconfident.cable_length_noise_m /= 3.0;
  overconfident.orientation_noise_rad /= 3.0;
  const NeesStats s = monte_carlo_nees(overconfident, params_, model_, 20, 10.0);
  s.print("NEES, filter 3x overconfident, 20 runs x 10 s");
  EXPECT_GT(s.mean9, 2.0 * s.hi9);
  EXPECT_GT(s.mean6, 2.0 * s.hi6);
  EXPECT_LT(s.inside6, 0.2);
}

/// Runs the moving scenario for 3 s to get a converged filter (and its truth at the end).
struct Converged {
  TipEkf ekf;
  StateVec truth;
};
Converged converge(const EkfParams& params, const model::NominalModel& model) {
  RunConfig cfg;
  cfg.duration_s = 3.0;
  std::optional<TipEkf> last;  // TipEkf holds a model reference: copyable, not assignable
  StateVec truth_end = StateVec::Zero();
  run(cfg, params, model, [&](double, const StateVec& truth, const TipEkf& ekf) {
    last.emplace(ekf);
    truth_end = truth;
  });
  return Converged{*last, truth_end};
}

TEST_F(TipEkfTest, GrossOutlierIsGatedAndCounted) {
  Converged c = converge(params_, model_);
  Vec3 q;
  ASSERT_TRUE(model_.configuration_from_tip(c.truth.head<3>(), q));
  const Vec4 good = model_.cable_lengths(q);
  Vec4 outlier = good;
  outlier[2] += 0.03;  // a slipped cable or a bad encoder read: 3 cm on one cable
  const StateVec before = c.ekf.state();
  const StateCov P_before = c.ekf.covariance();
  EXPECT_EQ(c.ekf.gated_count(), 0u);
  EXPECT_EQ(c.ekf.correct_cable_lengths(outlier), CorrectionStatus::kGated);
  EXPECT_GT(c.ekf.last_nis(), params_.gate_chi2);
  EXPECT_EQ(c.ekf.gated_count(), 1u);
  EXPECT_EQ(c.ekf.state(), before);
  EXPECT_EQ(c.ekf.covariance(), P_before);
  // The consistent measurement right after is applied, with a small NIS.
  EXPECT_EQ(c.ekf.correct_cable_lengths(good), CorrectionStatus::kApplied);
  EXPECT_LT(c.ekf.last_nis(), 20.0);
  EXPECT_EQ(c.ekf.gated_count(), 1u);
}

TEST_F(TipEkfTest, PersistentGatingDoesNotLockTheFilterOut) {
  // A systematic length error the position cannot explain (it lies in the null space of dl/dq:
  // l0 + l2 - l1 - l3 = 0 for every configuration) keeps every NIS near (0.024 / 0.002)^2 = 144, far
  // above the gate. With the override the filter still takes one correction in 11 and stays bounded;
  // with the override off it rejects everything and drifts like the IMU-only run.
  RunConfig cfg;
  cfg.motion = Motion::still();
  cfg.duration_s = 60.0;
  cfg.length_offset_m = 0.012 * Vec4(1.0, -1.0, 1.0, -1.0);
  const auto max_error = [&](const EkfParams& params, RunCounts& counts, std::uint64_t& forced) {
    double max_e = 0.0;
    counts = run(cfg, params, model_, [&](double t, const StateVec& truth, const TipEkf& ekf) {
      if (t > 10.0) max_e = std::max(max_e, (ekf.position_m() - truth.head<3>()).norm());
      forced = ekf.forced_count();
    });
    return max_e;
  };
  RunCounts with_counts, without_counts;
  std::uint64_t with_forced = 0, without_forced = 0;
  const double with_override = max_error(params_, with_counts, with_forced);
  EkfParams no_override = params_;
  no_override.max_consecutive_gated = 0;
  const double without_override = max_error(no_override, without_counts, without_forced);
  std::printf("persistent NIS ~144: max error after 10 s with the override %.2f mm (applied %d, gated %d, forced %llu); "
              "without %.0f mm (applied %d, gated %d)\n",
              with_override * 1e3, with_counts.applied, with_counts.gated,
              static_cast<unsigned long long>(with_forced), without_override * 1e3, without_counts.applied,
              without_counts.gated);
  // Degraded (a tenth of the corrections) but bounded: about 9 mm against tens of metres.
  EXPECT_LT(with_override, 0.02);
  EXPECT_EQ(static_cast<std::uint64_t>(with_counts.applied), with_forced);
  EXPECT_EQ(with_counts.applied, 6000 / (params_.max_consecutive_gated + 1));
  EXPECT_GT(without_override, 0.1);
  EXPECT_EQ(without_counts.applied, 0);
  EXPECT_EQ(without_forced, 0u);
}

TEST_F(TipEkfTest, KinematicModelErrorBiasesTheEstimateWithoutBreakingIt) {
  // The lengths come from kinematics whose cable radius is 10 % larger than the filter's (a length error
  // of 0.25 mm per 0.1 rad of bend, about 0.4 mm here). Lengths are ~6x less sensitive to lateral than
  // to axial motion, so the lateral estimate takes a bias of a few mm; the position can explain the
  // error, so the NIS stays near 4 and nothing is gated: this kind of model error is invisible to the
  // gate and a larger cable_length_noise_m does not remove it.
  model::NominalParams off;
  off.cable_radius_m *= 1.10;
  const model::NominalModel truth_model(off);
  RunConfig cfg;
  cfg.duration_s = 20.0;
  cfg.truth_model = &truth_model;
  double max_e = 0.0, max_length_error = 0.0, sum_nis = 0.0;
  int n = 0;
  const RunCounts counts = run(cfg, params_, model_, [&](double t, const StateVec& truth, const TipEkf& ekf) {
    if (t < 5.0) return;
    Vec3 q_true, q_nominal;
    ASSERT_TRUE(truth_model.configuration_from_tip(truth.head<3>(), q_true));
    ASSERT_TRUE(model_.configuration_from_tip(truth.head<3>(), q_nominal));
    max_length_error = std::max(
        max_length_error, (truth_model.cable_lengths(q_true) - model_.cable_lengths(q_nominal)).lpNorm<Eigen::Infinity>());
    max_e = std::max(max_e, (ekf.position_m() - truth.head<3>()).norm());
    sum_nis += ekf.last_nis();
    ++n;
  });
  std::printf("10 %% cable-radius error: model length error up to %.2f mm; position error max %.2f mm after 5 s; "
              "mean NIS %.2f (4 if consistent); gated %d of %d\n",
              max_length_error * 1e3, max_e * 1e3, sum_nis / n, counts.gated, counts.applied + counts.gated);
  EXPECT_GT(max_length_error, 0.0003);  // the mismatch is real
  EXPECT_LT(max_e, 0.01);
  EXPECT_LT(counts.gated, (counts.applied + counts.gated) / 100);
}

TEST_F(TipEkfTest, NonFiniteSamplesAreSkippedAndCounted) {
  Converged c = converge(params_, model_);
  const StateVec before = c.ekf.state();
  const StateCov P_before = c.ekf.covariance();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ImuSample good;
  good.specific_force_B_mps2 = Vec3(0.0, 0.0, 9.81);
  ImuSample bad_force = good;
  bad_force.specific_force_B_mps2.y() = nan;
  ImuSample bad_quat = good;
  bad_quat.q_WB.coeffs() << nan, 0.0, 0.0, 1.0;
  ImuSample zero_quat = good;
  zero_quat.q_WB.coeffs().setZero();
  ImuSample inf_force = good;
  inf_force.specific_force_B_mps2.x() = std::numeric_limits<double>::infinity();

  c.ekf.predict(bad_force, 1e-3);
  c.ekf.predict(bad_quat, 1e-3);
  c.ekf.predict(zero_quat, 1e-3);
  c.ekf.predict(inf_force, 1e-3);
  c.ekf.predict(good, nan);
  c.ekf.predict(good, 0.0);
  c.ekf.predict(good, -1e-3);
  EXPECT_EQ(c.ekf.skipped_count(), 7u);
  Vec4 lengths = Vec4::Constant(0.3);
  lengths[1] = nan;
  EXPECT_EQ(c.ekf.correct_cable_lengths(lengths), CorrectionStatus::kInvalidInput);
  EXPECT_EQ(c.ekf.correct_encoders(Vec4(0.0, nan, 0.0, 0.0)), CorrectionStatus::kInvalidInput);
  EXPECT_EQ(c.ekf.skipped_count(), 9u);
  EXPECT_EQ(c.ekf.gated_count(), 0u);
  EXPECT_EQ(c.ekf.state(), before);
  EXPECT_EQ(c.ekf.covariance(), P_before);
  // A valid sample afterwards propagates normally.
  c.ekf.predict(good, 1e-3);
  EXPECT_NE(c.ekf.state(), before);
  EXPECT_TRUE(c.ekf.state().allFinite());
  EXPECT_EQ(c.ekf.skipped_count(), 9u);
}

TEST_F(TipEkfTest, UnreachableEstimateIsReported) {
  TipEkf ekf(params_, model_);
  ekf.reset(Vec3::Zero(), Vec3::Zero());  // the tip at the base: no arc reaches it
  EXPECT_EQ(ekf.correct_cable_lengths(Vec4::Constant(0.3)), CorrectionStatus::kUnreachable);
  EXPECT_EQ(ekf.position_m(), Vec3::Zero());
}

TEST_F(TipEkfTest, EncoderAnglesMapToCableLengths) {
  // l = l_rest - spool_radius * angle: the same correction either way.
  Converged a = converge(params_, model_);
  TipEkf b = a.ekf;
  const Vec4 angles(0.4, -0.2, -0.5, 0.25);
  const Vec4 lengths = Vec4::Constant(model_.params().rest_length_m) - params_.spool_radius_m * angles;
  const CorrectionStatus sa = a.ekf.correct_encoders(angles);
  const CorrectionStatus sb = b.correct_cable_lengths(lengths);
  EXPECT_EQ(sa, sb);
  EXPECT_LT((a.ekf.state() - b.state()).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(a.ekf.last_nis(), b.last_nis());
}

TEST_F(TipEkfTest, CorrectionJacobianMatchesFiniteDifferences) {
  // The filter's H_p = dl/dq (dp/dq)^-1 against central differences of h(p) = l(q(p)), checked through
  // the update itself: right after reset() P is diagonal, so a measurement z = h(p) + dz must move the
  // position by exactly sp^2 H^T (sp^2 H H^T + r I)^-1 dz and leave v and b alone.
  TipEkf ekf(params_, model_);
  const Vec3 p(0.03, -0.02, 0.27);
  ekf.reset(p, Vec3::Zero());
  Mat43 H_fd;
  constexpr double h = 1e-6;
  for (int j = 0; j < 3; ++j) {
    Vec3 qp, qm;
    ASSERT_TRUE(model_.configuration_from_tip(p + h * Vec3::Unit(j), qp));
    ASSERT_TRUE(model_.configuration_from_tip(p - h * Vec3::Unit(j), qm));
    H_fd.col(j) = (model_.cable_lengths(qp) - model_.cable_lengths(qm)) / (2 * h);
  }
  Vec3 q;
  ASSERT_TRUE(model_.configuration_from_tip(p, q));
  const Vec4 z0 = model_.cable_lengths(q);
  const Vec4 dz(1e-4, -2e-4, 0.5e-4, 1.5e-4);
  ASSERT_EQ(ekf.correct_cable_lengths(z0 + dz), CorrectionStatus::kApplied);
  // Exact update with P = diag(sp^2 I, ...) and zero cross-covariance: dp = sp^2 H^T (sp^2 H H^T + r I)^-1 dz.
  const double sp2 = params_.initial_position_sigma_m * params_.initial_position_sigma_m;
  const double r = params_.cable_length_noise_m * params_.cable_length_noise_m;
  const Eigen::Matrix4d S = sp2 * H_fd * H_fd.transpose() + r * Eigen::Matrix4d::Identity();
  const Vec3 dp_expected = sp2 * H_fd.transpose() * S.llt().solve(dz);
  const Vec3 dp = ekf.position_m() - p;
  std::printf("H check: position step %.3e %.3e %.3e m, from FD Jacobian %.3e %.3e %.3e m\n", dp.x(), dp.y(), dp.z(),
              dp_expected.x(), dp_expected.y(), dp_expected.z());
  EXPECT_LT((dp - dp_expected).norm(), 1e-6 * dp_expected.norm() + 1e-12);
  EXPECT_LT((ekf.velocity_mps()).norm(), 1e-15);  // no cross-covariance yet: v and b do not move
}

TEST_F(TipEkfTest, CovarianceStaysSymmetricPositiveDefinite) {
  RunConfig cfg;
  cfg.duration_s = 5.0;
  double max_asym = 0.0, min_eig = std::numeric_limits<double>::infinity();
  run(cfg, params_, model_, [&](double, const StateVec&, const TipEkf& ekf) {
    const StateCov& P = ekf.covariance();
    max_asym = std::max(max_asym, (P - P.transpose()).cwiseAbs().maxCoeff());
    min_eig = std::min(min_eig, Eigen::SelfAdjointEigenSolver<StateCov>(P).eigenvalues().minCoeff());
  });
  EXPECT_EQ(max_asym, 0.0);
  EXPECT_GT(min_eig, 0.0);
}

}  // namespace
}  // namespace cdcr::estimation
