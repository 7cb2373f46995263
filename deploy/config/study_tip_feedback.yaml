# The loop as it was before docs/feedback.md, to measure the change: the controllers close their loop
# on the absolute tip itself (truth + noise, or the EKF), the study's old PID warm-up and its start
# 5 mm off the trajectory. Use with --config deploy/config/plant_legacy.yaml for the old plant too.
feedback:
  collocated: false
study:
  start_offset_m: [0.003, 0.004, 0.0]
  warmup_controller: pid
  warmup_hold_s: 2.0
