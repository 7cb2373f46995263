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
  # A start inside a running system (a restarted estimator; docs/services.md): when the first cable
  # lengths put the tip farther than join_offset_m from the rest tip, the EKF starts at the cable
  # lengths' tip with a wide prior, applies its corrections ungated, and publishes tip_state without
  # TIP_VALID until it has settled: settle_window_corrections corrections, then settle_nis_count in
  # a row with NIS <= estimator.gate_chi2 (the gate is back from then on). Window + count must stay
  # well below the bridge's failsafe hold (0.5 s = 500 cycles), or the supervisor faults meanwhile.
  join_offset_m: 0.005               # tip offset from the rest tip that counts as running, m (1e-4 .. 1)
  join_position_sigma_m: 0.02        # prior sigma of the cable lengths' tip (model error), m (1e-4 .. 1)
  join_velocity_sigma_mps: 0.5       # prior sigma of the velocity (starts at 0), m/s (1e-3 .. 10)
  join_velocity_cycles: 20           # then velocity from the cable lengths' change over this many cycles
                                     # (+ IMU), sigma estimator.initial_velocity_sigma_mps (2 .. window)
  settle_window_corrections: 100     # corrections applied ungated after the start (1 .. 100000)
  settle_nis_count: 20               # then consecutive NIS under the gate before TIP_VALID (1 .. 100000)
  rejoin_nis: 1000.0                 # after settling, a gated correction above this NIS (the estimate ran
                                     # away, centimetres): start over as at a join, counted (1 .. 1e12)
