#pragma once
/// @file
/// Gains of every controller and of the shared tension allocation, with their documented defaults.
/// Lengths in the paper's centimetres (its gains are for cm), forces in N, time in s.
/// Each struct lists its keys once, in serialize() (config/archive.hpp): read_params reads them,
/// print_params prints them; the preset deploy/config/controllers.yaml is that print of the defaults
/// (`cdcr-controller --print-config`), compared with the code by a test.

#include <array>
#include <cstdint>
#include <string_view>

#include "controller/controller.hpp"

namespace cdcr::control {

/// Cable-tension allocation shared by every algorithm (`controllers.allocation`).
struct AllocationParams {
  double pretension_N = kPretension_N;   ///< floor: cables pull, never push, and must never go slack
  double max_tension_N = 360.0;  ///< ceiling: 6 N m motor torque * 0.9 margin / 0.015 m spool radius

  template <class Archive>
  void serialize(Archive& a) {
    a.visit("pretension_N", pretension_N, "tension floor, N (ours: cables pull, never go slack); the bridge's failsafe holds it too");
    a.visit("max_tension_N", max_tension_N, "tension ceiling, N (ours: 6 N m motor torque * 0.9 margin / 0.015 m spool)");
  }
  /// Throws std::invalid_argument naming the key, the value and the limit.
  void validate() const;
};

/// Conventional terminal sliding mode (eq. 10): s = e_dot + beta1 sig(e)^(m/n) + beta2 sig(e_dot)^(p/q),
/// reaching law s_dot = -k_m s - k_n sgn(s).
struct TsmcParams {
  double beta1 = 3.0;    ///< our choice (paper gives none), the best of tools/sim/sweep.sh: cm^(1 - m/n) / s
  double beta2 = 0.1;    ///< our choice: (cm/s)^(1 - p/q)
  int p = 5, q = 3;      ///< 1 < p/q < 2 (paper's constraint); 5/3 as the brief suggests
  int m = 7, n = 3;      ///< m/n > p/q (paper's constraint); 7/3
  double k_m = 20.0;     ///< 1/s, the paper's k_m (same value as FNITSMC for a fair comparison)
  double k_n = 5.0;      ///< cm/s^2, the paper's k_n
  /// TSMC has no integrator, so a handover is made bumpless by a command offset that decays with
  /// this time constant (our choice).
  double handover_decay_s = 0.1;

  template <class Archive>
  void serialize(Archive& a) {
    a.visit("beta1", beta1, "weight of sig(e)^(m/n), cm^(1-m/n)/s (ours: the paper gives none; best of tools/sim/sweep.sh)");
    a.visit("beta2", beta2, "weight of sig(e_dot)^(p/q), (cm/s)^(1-p/q) (ours)");
    a.visit("p", p, "p/q = 5/3 in (1, 2) (ours, within the paper's constraint)");
    a.visit("q", q);
    a.visit("m", m, "m/n = 7/3 > p/q (ours, within the paper's constraint)");
    a.visit("n", n);
    a.visit("k_m", k_m, "linear reaching gain, 1/s (paper's k_m, shared for a fair comparison)");
    a.visit("k_n", k_n, "switching gain, cm/s^2 (paper's k_n)");
    a.visit("handover_decay_s", handover_decay_s, "time constant of the bumpless-handover offset, s (ours; TSMC has no integrator)");
  }
  void validate() const;
};

/// Fast nonsingular integral terminal sliding mode (eqs. 11-16), as design/controllers.md reads it.
struct FnitsmcParams {
  double phi1 = 15.0;      ///< diagonal gain phi1 = 15 I (the paper's "eta1 = 15"), applied on every axis
  double phi2 = 15.0;      ///< diagonal gain phi2 = 15 I (the paper's "eta2 = 15")
  double gamma2 = 0.2;     ///< 0 < gamma2 < 1; gamma1 = gamma2 / (2 - gamma2) = 1/9 is derived
  double rho1 = 5.0;       ///< smooth power near zero, >= 1
  double rho2 = 5.0;
  double eps1_cm = 0.1;    ///< where lambda1 switches from the smooth to the fractional power
  double eps2_cmps = 0.1;  ///< same for lambda2 (e_dot), cm/s
  double k_m = 20.0;       ///< 1/s
  double k_n = 5.0;        ///< cm/s^2
  /// Boundary width of sigmoid(s) = s / (|s| + delta), cm/s (our choice): keeps the discrete reaching
  /// map contractive at the paper's 0.05 s sampling, dt (k_m + k_n / delta) = 1.5 < 2.
  double sigmoid_delta_cmps = 0.5;

  double gamma1() const noexcept { return gamma2 / (2.0 - gamma2); }

  template <class Archive>
  void serialize(Archive& a) {
    a.visit("phi1", phi1, "diagonal gain on lambda1(e), 1/s^2 per cm^gamma1 (paper's \"eta1 = 15\")");
    a.visit("phi2", phi2, "diagonal gain on lambda2(e_dot) (paper's \"eta2 = 15\")");
    a.visit("gamma2", gamma2, "fractional power of lambda2, in (0, 1) (paper's \"lambda2 = 1/5\"); gamma1 = 1/9 derived");
    a.visit("rho1", rho1, "smooth power of lambda1 near zero, >= 1 (paper)");
    a.visit("rho2", rho2, "smooth power of lambda2 near zero (paper)");
    a.visit("eps1_cm", eps1_cm, "switch point of lambda1, cm (paper's eps1)");
    a.visit("eps2_cmps", eps2_cmps, "switch point of lambda2, cm/s (paper's eps2)");
    a.visit("k_m", k_m, "linear reaching gain, 1/s (paper)");
    a.visit("k_n", k_n, "sigmoid reaching gain, cm/s^2 (paper)");
    a.visit("sigmoid_delta_cmps", sigmoid_delta_cmps, "width of sigmoid(s) = s/(|s|+delta), cm/s (ours: dt (k_m + k_n/delta) = 1.5 < 2 at 0.05 s)");
  }
  /// `section` only names the keys in error messages.
  void validate(std::string_view section = "controllers.fnitsmc") const;
};

/// The RBF network of ANN-FNITSMC (eqs. 17-24).
struct RbfParams {
  /// Value of every input coordinate of node j's centre (the paper's centre matrix rows).
  std::array<double, kRbfNodes> centres{-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5};
  double width = 10.0;   ///< Gaussian width delta_j (paper), in the input's cm and cm/s
  /// Adaptation gain of W_dot = eta_f h s^T, N / (cm/s) / s. 0.005 is the value measured best on the
  /// real plant (larger values were worse). With ||h||^2 ~ 6.8 near x = 0, the loop s_dot = -k_m s +
  /// (100 / I_hat) F_tilde, F_tilde_dot = -eta_f ||h||^2 s has omega_n^2 = 3.4 / I_hat and damping
  /// ratio 10 sqrt(I_hat / 3.4). With the motors' reflected inertia I_hat's eigenvalues span ~0.30 ..
  /// 0.72 kg in the two light directions and ~18 .. 32 kg along the backbone over the workspace (it was
  /// ~0.034 kg, where 0.005 gave a critical double pole at -10 rad/s): the loop is overdamped
  /// (zeta ~ 3 .. 4.6 light, ~23 .. 31 heavy) and its slow, adaptation pole sits at ~-0.6 .. -0.24 rad/s
  /// in the light directions and ~-0.01 rad/s along the heavy one. The network therefore learns
  /// slowly, over seconds; the FNITSMC integral does the fast rejection.
  double eta_f = 0.005;
  /// Norm projection bound: ||W||_F <= w_max, so ||F_hat|| <= w_max sqrt(m) = 5.3 N for w_max = 2 (our
  /// choice: about five times the model's net weight; the paper's Assumption 2 bounds the ideal weights).
  double w_max = 2.0;
  /// What the network sees. kError: the paper's x = [e; e_dot] (cm, cm/s). kState: the nominal
  /// configuration and its rate, x = [theta_x, theta_y, L - L0; their rates] (rad, rad, cm; rad/s,
  /// rad/s, cm/s), where a pose-dependent model mismatch lives (docs/study.md, "the network's input").
  enum class Input : std::uint8_t { kError, kState };
  Input input = Input::kError;
  /// Every input coordinate is divided by its entry before the Gaussians (the coordinate's expected
  /// half-range, in its units), so that the centres and the width are in units of that range. All
  /// ones: the raw input, as the paper (with raw cm and width 10 every Gaussian sits at 0.93-1).
  std::array<double, 6> input_scale{1.0, 1.0, 1.0, 1.0, 1.0, 1.0};

  void validate(std::string_view section = "controllers.ann-fnitsmc") const;
};

struct AnnFnitsmcParams {
  FnitsmcParams smc;  ///< same keys and defaults as `controllers.fnitsmc`
  RbfParams rbf;      ///< keys eta_f, w_max, rbf_width, rbf_centres, rbf_input, rbf_input_scale

  /// One flat section: the FNITSMC keys, then the network's.
  template <class Archive>
  void serialize(Archive& a) {
    smc.serialize(a);
    a.visit("eta_f", rbf.eta_f,
            "adaptation gain of W_dot = eta_f h s^T, N/(cm/s)/s (ours: best measured on the plant; with I_hat ~ "
            "0.3 .. 0.7 kg light, ~18 .. 32 kg axial the s-loop is overdamped, adaptation pole ~-0.6 .. -0.24 "
            "rad/s light, ~-0.01 rad/s axial)");
    a.visit("w_max", rbf.w_max, "projection bound ||W||_F <= w_max, so |F_hat| <= 5.3 N (ours)");
    a.visit("rbf_width", rbf.width, "Gaussian width delta_j, in the input's units (paper)");
    a.visit("rbf_centres", rbf.centres, "every input coordinate of node j's centre (paper)");
    a.choice("rbf_input", rbf.input, {{"error", RbfParams::Input::kError}, {"state", RbfParams::Input::kState}},
             "what the network sees: [e; e_dot] (paper) or the nominal configuration and its rate");
    a.visit("rbf_input_scale", rbf.input_scale, "each input coordinate is divided by this (its half-range; ones: raw)");
  }
  void validate() const;
};

/// PID baseline a_ddot_cmd = a_d_ddot + Kp e + Kd e_dot + Ki int(e). Defaults: a triple real pole at
/// -omega with omega = 4 rad/s on the nominal double integrator (s^3 + Kd s^2 + Kp s + Ki = (s + omega)^3):
/// the best compromise over both trajectories on the plant, whose second bending mode (the disks moving
/// against each other, which the cables cannot see) limits the bandwidth: omega = 6 oscillates on the
/// circle, omega = 10 on both (tools/sim/sweep.sh, docs/study.md).
struct PidParams {
  double kp_per_s2 = 48.0;     ///< 3 omega^2
  double kd_per_s = 12.0;      ///< 3 omega
  double ki_per_s3 = 64.0;     ///< omega^3
  /// Anti-windup clamp of |int(e)| per axis, cm s: Ki * limit = 640 cm/s^2 of integral authority.
  double integral_limit_cm_s = 10.0;

  template <class Archive>
  void serialize(Archive& a) {
    a.visit("kp_per_s2", kp_per_s2, "3 omega^2, 1/s^2");
    a.visit("kd_per_s", kd_per_s, "3 omega, 1/s");
    a.visit("ki_per_s3", ki_per_s3, "omega^3, 1/s^3");
    a.visit("integral_limit_cm_s", integral_limit_cm_s, "anti-windup clamp of |int(e)| per axis, cm s (Ki * limit = 6.4 m/s^2)");
  }
  void validate() const;
};

/// Every algorithm's gains and the shared allocation: the `controllers:` section, parsed once, at the
/// edge (a service's or the study's configuration), into what Controller::configure takes.
struct ControllersParams {
  AllocationParams allocation;
  TsmcParams tsmc;
  FnitsmcParams fnitsmc;
  AnnFnitsmcParams ann_fnitsmc;
  PidParams pid;

  /// The `controllers:` section: missing sub-sections and keys keep the defaults, an unknown one is an
  /// error (config::read_params).
  template <class Archive>
  void serialize(Archive& a) {
    a.section("allocation", allocation, "shared by every algorithm");
    a.section("tsmc", tsmc, "eq. 10, reaching law s_dot = -k_m s - k_n sgn(s)");
    a.section("fnitsmc", fnitsmc, "eqs. 11-16 as design/controllers.md reads them");
    a.section("ann-fnitsmc", ann_fnitsmc, "eqs. 17-26: FNITSMC (same keys) + RBF compensation");
    a.section("pid", pid, "baseline: triple real pole at -4 rad/s on the nominal double integrator (ours)");
  }
  /// Throws std::invalid_argument naming the key, the value and the limit of the first bad value.
  void validate() const;
};

}  // namespace cdcr::control
