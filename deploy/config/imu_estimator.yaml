# cdcr-imu-estimator (estimator/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `estimator:` (EKF, see estimator.yaml) and `model:` (the
# nominal model, see model.yaml) from the same file when present: put them in one system file to
# change them (missing sections keep the code defaults).
imu_estimator:
  # ekf: rig/imu_raw + cdcr/motor_state through the tip EKF (the robot's way).
  # ground_truth: sim/ground_truth + white noise, to compare with the offline study's `truth` feedback.
  source: ekf
  truth_position_noise_m: 2.0e-4     # std of the noise on the true position (ground_truth only), m
  truth_velocity_noise_mps: 2.0e-3   # std of the noise on the true velocity (ground_truth only), m/s
  seed: 1                            # of that noise
  # Lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish it
  # marked TIP_IMU_STALE / TIP_ENCODER_STALE (docs/services.md, "the input rule"), s.
  input_timeout_s: 0.05
