# The README's main job (issue 3, "Launch"): the whole system in simulation tracks the circle with
# FNITSMC active (fnitsmc-a) and ANN-FNITSMC in shadow (ann-b), switches to ANN-FNITSMC when the
# trajectory reaches 2.5 s, holds the end point, and prints the tracking table per segment (before
# and after the switch), the switch's command jump and the missed deadlines from the recording.
#
#   build/bin/cdcr-launch deploy/launch/sim_demo.yaml                # lockstep: deterministic
#   build/bin/cdcr-launch deploy/launch/sim_demo.yaml --clock wall   # real time, 1 kHz
#   build/bin/cdcr-launch deploy/launch/sim_demo.yaml --dry-run      # what it would start
#
# Logs (one per process) and the recording land in cdcr-logs/sim_demo-<time>-<pid>/ (--log-dir).
# Every service runs with its built-in defaults; add `--config deploy/config/<file>.yaml` to its args
# to change them (paths are relative to where cdcr-launch is started).

environment:
  CDCR_CLOCK: lockstep        # --clock wall on the command line wins

recording: "{log_dir}/recording.csv"
stop_grace_s: 5

processes:
  # First, so that it records from the plant's first cycle on (it does not take part in lockstep).
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}"]
  - name: plant
    command: cdcr-plant
  - name: motor_bridge
    command: cdcr-motor-bridge
  - name: imu_estimator
    command: cdcr-imu-estimator
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc]
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc]
  - name: supervisor
    command: cdcr-supervisor
    # Named, not "the first controller seen" (which depends on start-up timing).
    args: [serve, --active, fnitsmc-a, --standby, ann-b]

# The client commands wait on the supervisor's replies. Their own --timeout-s is wall time: a
# lockstep run on a loaded machine can be slower than real time, hence the generous values.
script:
  - run: [cdcr-supervisor, wait, --state, idle, --timeout-s, "20"]
    timeout_s: 30
  # Approach (about 6 s of simulated time), then the 5 s circle, then hold. The supervisor refuses
  # (exit 4) until the estimator's first valid tip_state reached it, which can follow "idle" by a
  # few hundred cycles: try again meanwhile.
  - run: [cdcr-supervisor, run, circle, --timeout-s, "10"]
    timeout_s: 20
    attempts: 40
    retry_delay_s: 0.25
  # Effective at the cycle where the trajectory reaches 2.5 s; the reply comes once the bridge applies ann-b.
  - run: [cdcr-supervisor, switch, ann-b, --at-s, "2.5", --timeout-s, "60", --switch-wait-s, "300"]
    timeout_s: 310
  - run: [cdcr-supervisor, wait, --state, hold, --timeout-s, "300"]
    timeout_s: 310
  - run: [cdcr-supervisor, status]
  # SIGTERM: the recorder flushes and closes the file.
  - stop: recorder
  - run: [cdcr-sim, --recording, "{recording}"]
    timeout_s: 120
