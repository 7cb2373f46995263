# Controller preset: every gain at its default. Generated: the section below is
# `cdcr-controller --print-config`'s controllers: section (controller/controller_params.hpp declares each
# key, its default and its comment once; a test compares this file with the code).
# Units: the paper's gains are for centimetres and seconds, so lengths here are in cm where the paper
# uses cm; forces in N. "paper" = Chen, Ming, Qin, Robotica 2024, section 4; "ours" = our choice.
controllers:
  allocation:               # shared by every algorithm
    # tension floor, N (ours: cables pull, never go slack); the bridge's failsafe holds it too
    pretension_N: 2.0
    max_tension_N: 360.0    # tension ceiling, N (ours: 6 N m motor torque * 0.9 margin / 0.015 m spool)
  tsmc:                     # eq. 10, reaching law s_dot = -k_m s - k_n sgn(s)
    # weight of sig(e)^(m/n), cm^(1-m/n)/s (ours: the paper gives none; best of tools/sim/sweep.sh)
    beta1: 3.0
    beta2: 0.1              # weight of sig(e_dot)^(p/q), (cm/s)^(1-p/q) (ours)
    p: 5                    # p/q = 5/3 in (1, 2) (ours, within the paper's constraint)
    q: 3
    m: 7                    # m/n = 7/3 > p/q (ours, within the paper's constraint)
    n: 3
    k_m: 20.0               # linear reaching gain, 1/s (paper's k_m, shared for a fair comparison)
    k_n: 5.0                # switching gain, cm/s^2 (paper's k_n)
    handover_decay_s: 0.1   # time constant of the bumpless-handover offset, s (ours; TSMC has no integrator)
  fnitsmc:                  # eqs. 11-16 as design/controllers.md reads them
    phi1: 15.0              # diagonal gain on lambda1(e), 1/s^2 per cm^gamma1 (paper's "eta1 = 15")
    phi2: 15.0              # diagonal gain on lambda2(e_dot) (paper's "eta2 = 15")
    # fractional power of lambda2, in (0, 1) (paper's "lambda2 = 1/5"); gamma1 = 1/9 derived
    gamma2: 0.2
    rho1: 5.0               # smooth power of lambda1 near zero, >= 1 (paper)
    rho2: 5.0               # smooth power of lambda2 near zero (paper)
    eps1_cm: 0.1            # switch point of lambda1, cm (paper's eps1)
    eps2_cmps: 0.1          # switch point of lambda2, cm/s (paper's eps2)
    k_m: 20.0               # linear reaching gain, 1/s (paper)
    k_n: 5.0                # sigmoid reaching gain, cm/s^2 (paper)
    # width of sigmoid(s) = s/(|s|+delta), cm/s (ours: dt (k_m + k_n/delta) = 1.5 < 2 at 0.05 s)
    sigmoid_delta_cmps: 0.5
  ann-fnitsmc:              # eqs. 17-26: FNITSMC (same keys) + RBF compensation
    phi1: 15.0              # diagonal gain on lambda1(e), 1/s^2 per cm^gamma1 (paper's "eta1 = 15")
    phi2: 15.0              # diagonal gain on lambda2(e_dot) (paper's "eta2 = 15")
    # fractional power of lambda2, in (0, 1) (paper's "lambda2 = 1/5"); gamma1 = 1/9 derived
    gamma2: 0.2
    rho1: 5.0               # smooth power of lambda1 near zero, >= 1 (paper)
    rho2: 5.0               # smooth power of lambda2 near zero (paper)
    eps1_cm: 0.1            # switch point of lambda1, cm (paper's eps1)
    eps2_cmps: 0.1          # switch point of lambda2, cm/s (paper's eps2)
    k_m: 20.0               # linear reaching gain, 1/s (paper)
    k_n: 5.0                # sigmoid reaching gain, cm/s^2 (paper)
    # width of sigmoid(s) = s/(|s|+delta), cm/s (ours: dt (k_m + k_n/delta) = 1.5 < 2 at 0.05 s)
    sigmoid_delta_cmps: 0.5
    # adaptation gain of W_dot = eta_f h s^T, N/(cm/s)/s (ours: best measured on the plant; with I_hat ~ 0.3
    # .. 0.7 kg light, ~18 .. 32 kg axial the s-loop is overdamped, adaptation pole ~-0.6 .. -0.24 rad/s
    # light, ~-0.01 rad/s axial)
    eta_f: 0.005
    w_max: 2.0              # projection bound ||W||_F <= w_max, so |F_hat| <= 5.3 N (ours)
    rbf_width: 10.0         # Gaussian width delta_j, in the input's units (paper)
    rbf_centres: [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]  # every input coordinate of node j's centre (paper)
    # what the network sees: [e; e_dot] (paper) or the nominal configuration and its rate (error | state)
    rbf_input: error
    # each input coordinate is divided by this (its half-range; ones: raw)
    rbf_input_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  pid:                      # baseline: triple real pole at -4 rad/s on the nominal double integrator (ours)
    kp_per_s2: 48.0         # 3 omega^2, 1/s^2
    kd_per_s: 12.0          # 3 omega, 1/s
    ki_per_s3: 64.0         # omega^3, 1/s^3
    integral_limit_cm_s: 10.0  # anti-windup clamp of |int(e)| per axis, cm s (Ki * limit = 6.4 m/s^2)
