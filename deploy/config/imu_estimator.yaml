# cdcr-imu-estimator (estimator/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `estimator:` (EKF, see estimator.yaml) and `model:` (the
# nominal model, see model.yaml) from the same file when present: put them in one system file to
# change them (missing sections keep the code defaults).
imu_estimator:              # cdcr-imu-estimator's own settings (estimator/service/imu_estimator.hpp)
  # ekf: rig/imu_raw + cdcr/motor_state through the tip EKF (the robot's way); ground_truth: sim/ground_truth
  # + white noise, to compare with the offline study's truth feedback (ekf | ground_truth)
  source: ekf
  # std of the noise on the true position (ground_truth only), m (ours) [0.0, 0.1]
  truth_position_noise_m: 2.0e-4
  # std of the noise on the true velocity (ground_truth only), m/s (ours) [0.0, 1.0]
  truth_velocity_noise_mps: 0.002
  seed: 1                   # of that noise (ours) [0, 9223372036854775807]
  # lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish it marked
  # TIP_IMU_STALE / TIP_ENCODER_STALE (docs/services.md, "the input rule"), s (ours) [1.0e-4, 10.0]
  input_timeout_s: 0.05
  # a start inside a running system (a restarted estimator, docs/services.md): when the first cable lengths
  # put the tip farther than this from the rest tip, the EKF starts at the cable lengths' tip with a wide
  # prior, applies its corrections ungated and publishes tip_state without TIP_VALID until it has settled
  # (settle_*), m (ours) [1.0e-4, 1.0]
  join_offset_m: 0.005
  # prior sigma of the cable lengths' tip (the model's error), m (ours) [1.0e-4, 1.0]
  join_position_sigma_m: 0.02
  join_velocity_sigma_mps: 0.5  # prior sigma of the velocity (starts at 0), m/s (ours) [0.001, 10.0]
  # corrections applied ungated after a join; window + settle_nis_count must stay well below the bridge's
  # failsafe hold (0.5 s = 500 cycles), or the supervisor faults meanwhile (ours) [1, 100000]
  settle_window_corrections: 100
  # then consecutive NIS <= estimator.gate_chi2 before TIP_VALID (the gate is back from then on) (ours) [1,
  # 100000]
  settle_nis_count: 20
  # velocity from the cable lengths' change over this many cycles, at most the window (ours) [2, 100]
  join_velocity_cycles: 20
  # after settling, a gated NIS above this starts over as at a join (ours) [1.0, 1.0e+12]
  rejoin_nis: 1000.0
