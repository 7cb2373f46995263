# cdcr-imu-estimator (estimator/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `estimator:` (EKF, see estimator.yaml) and `model:` (the
# nominal model, see model.yaml) from the same file when present: put them in one system file to
# change them (missing sections keep the code defaults).
imu_estimator:              # cdcr-imu-estimator's own settings (estimator/service/imu_estimator.hpp)
  source: ekf               # ekf: the tip EKF; ground_truth: the true tip + white noise (ekf | ground_truth)
  truth_position_noise_m: 2.0e-4  # std of the noise on the true position (ground_truth only), m (ours) [0.0, 0.1]
  truth_velocity_noise_mps: 0.002  # std of the noise on the true velocity (ground_truth only), m/s (ours) [0.0, 1.0]
  seed: 1                   # of that noise (ours) [0, 9223372036854775807]
  input_timeout_s: 0.05     # lockstep: give up on a cycle this long after its first input (wall time), s (ours) [1.0e-4, 10.0]
  join_offset_m: 0.005      # tip offset from the rest tip that counts as running, m (ours) [1.0e-4, 1.0]
  join_position_sigma_m: 0.02  # prior sigma of the cable lengths' tip (the model's error), m (ours) [1.0e-4, 1.0]
  join_velocity_sigma_mps: 0.5  # prior sigma of the velocity (starts at 0), m/s (ours) [0.001, 10.0]
  settle_window_corrections: 100  # corrections applied ungated after a join (ours) [1, 100000]
  settle_nis_count: 20      # then consecutive NIS under the gate before TIP_VALID (ours) [1, 100000]
  join_velocity_cycles: 20  # velocity from the cable lengths' change over this many cycles, at most the window (ours) [2, 100]
  rejoin_nis: 1000.0        # after settling, a gated NIS above this starts over as at a join (ours) [1.0, 1.0e+12]
