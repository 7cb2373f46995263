# Tip EKF (estimator/tip_ekf.hpp, EkfParams). Every field is at its default; unknown keys are an error.
estimator:
  # White accelerometer noise density, m/s^2/sqrt(Hz) (MTi-630 datasheet: 60 ug/sqrt(Hz)).
  accel_noise_density_mps2_rthz: 6.0e-4
  # Accelerometer bias random walk, m/s^3/sqrt(Hz): how fast the filter lets the bias move.
  accel_bias_random_walk_mps3_rthz: 1.0e-4
  # Per-sample orientation error of the IMU's quaternion, rad per axis; a tilt error moves gravity
  # sideways in a_W, so it enters as extra velocity noise of about this times 9.81 m/s^2.
  orientation_noise_rad: 0.005
  # Cable-length measurement noise, m, per cable. Covers encoder quantization AND the nominal model's
  # error against the real robot (millimetres, up to a centimetre at large bends): raise it if the
  # normalized innovation (NIS) is persistently above 4 on the rig.
  cable_length_noise_m: 0.002
  # Reject a correction whose NIS (4 dof) exceeds this; 30 is far in the chi-square tail (p ~ 5e-6).
  gate_chi2: 30.0
  # After this many gated corrections in a row (0.1 s at 100 Hz) the next one is applied anyway: a
  # filter that rejects everything drifts and never recovers. 0 = never override the gate.
  max_consecutive_gated: 10
  # One-sigma uncertainty of the state after reset().
  initial_position_sigma_m: 0.02
  initial_velocity_sigma_mps: 0.05
  initial_bias_sigma_mps2: 0.05

# What the controllers close their loop on (estimator/collocated_feedback.hpp, docs/feedback.md): read
# by cdcr-imu-estimator and cdcr-sim. Every field at its default.
feedback:
  collocated: true                    # false: on the absolute tip alone (the loop before docs/feedback.md)
  correction_time_constant_s: 0.5     # the slow correction (absolute tip - encoders' kinematic tip)
  correction_order: 1                 # 2: with a ramp state (no lag behind a steadily changing mismatch)
  max_mismatch_m: 0.03                # an absolute tip farther than this from the kinematic one is refused
  absolute_source: fused              # estimate feedback: the EKF's position and the IMU orientation's tip (or ekf, orientation)
  orientation_weight: 0.5             # fused: the orientation's share, in [0, 1]
