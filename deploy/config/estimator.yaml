# Tip EKF (estimator/tip_ekf.hpp, EkfParams). Every field is at its default; unknown keys are an error.
estimator:                  # the tip EKF (estimator/tip_ekf.hpp)
  # white accelerometer noise, m/s^2/sqrt(Hz) (MTi-630 datasheet: 60 ug/sqrt(Hz)) (ours)
  accel_noise_density_mps2_rthz: 6.0e-4
  # accelerometer bias random walk, m/s^3/sqrt(Hz): how fast the bias may move (ours)
  accel_bias_random_walk_mps3_rthz: 1.0e-4
  # per-sample orientation error of the IMU's quaternion, rad per axis; a tilt error moves gravity sideways in
  # a_W, so it enters as extra velocity noise of about this times 9.81 m/s^2 (ours)
  orientation_noise_rad: 0.005
  # cable-length measurement noise, m, per cable: covers encoder quantization AND the nominal model's error
  # against the real robot (millimetres, up to a centimetre at large bends): raise it if the normalized
  # innovation (NIS) is persistently above 4 on the rig (ours)
  cable_length_noise_m: 0.002
  gate_chi2: 30.0           # reject a correction whose NIS (4 dof) exceeds this (p ~ 5e-6 at 30) (ours)
  initial_position_sigma_m: 0.02  # one-sigma position uncertainty after reset(), m (ours)
  initial_velocity_sigma_mps: 0.05  # one-sigma velocity uncertainty after reset(), m/s (ours)
  initial_bias_sigma_mps2: 0.05  # one-sigma accelerometer bias uncertainty after reset(), m/s^2 (ours)
  # after this many gated corrections in a row (0.1 s at 100 Hz) the next one is applied anyway: a filter that
  # rejects everything drifts and never recovers; 0: never override the gate (ours)
  max_consecutive_gated: 10
feedback:                   # what the controllers close their loop on (estimator/collocated_feedback.hpp)
  collocated: true          # false: on the absolute tip alone (the loop before docs/feedback.md) (ours)
  # tau of the slow correction (absolute tip - encoders' kinematic tip), s (ours)
  correction_time_constant_s: 0.5
  # 1: first-order low-pass; 2: with a ramp state (no lag behind a ramping mismatch) (ours)
  correction_order: 1
  max_mismatch_m: 0.03      # an absolute tip farther than this from the kinematic one is refused, m (ours)
  orientation_weight: 0.5   # fused: the orientation's share, in [0, 1] (ours)
  # the absolute tip of estimate feedback; fused: the mean of both (ours) (orientation | ekf | fused)
  absolute_source: fused
