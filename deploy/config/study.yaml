# cdcr-sim's own settings (tools/sim/study_config.hpp), at the code defaults.
study:
  duration_s: 5.0                     # the paper's 5 s runs
  periods_s: [0.05, 0.001]            # the paper's sampling period, and the services' 1 kHz
  sensor_period_s: 0.001              # IMU, encoders and error scoring at 1 kHz
  start_offset_m: [0.0, 0.0, 0.0]     # the warm-up ends on the trajectory's first point (+ this offset)
  literal_start: false                # true: start straight at [0, 0, L0] as the paper states
  warmup_controller: fnitsmc          # at its default gains, on the run's feedback, brings the robot ...
  warmup_ramp_s: 4.0                  # ... from straight to the start ...
  warmup_hold_s: 4.0                  # ... and holds it there before each run
  truth_position_noise_m: 0.0002      # `truth` feedback = true tip + white noise (0.2 mm) ...
  truth_velocity_noise_mps: 0.002     # ... and 2 mm/s on the velocity
  convergence_band_cm: 0.2            # converged once the error stays below this
  motor_efficiency: 0.9               # tension = efficiency * torque / spool radius (hardware.md)
  seed: 1                             # plant noise, current, sensor noise: runs are reproducible

