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
# It runs from any folder: its config paths are relative to this file's folder ({launch_dir}). The
# services run with their built-in defaults except for lockstep_deterministic.yaml (every controller
# a lockstep member from cycle 1, give-up timeouts long enough for a loaded machine); add sections
# to a copy of it to change more. Lockstep runs are deterministic (two runs print the same table):
# with that file, the run starting at a named cycle and the switch at a named trajectory time.

environment:
  CDCR_CLOCK: lockstep        # --clock wall on the command line wins

recording: "{log_dir}/recording.mcap"
stop_grace_s: 5
# While a script step runs (the switch step waits ~10 s of plant time for its cycle), every 10 s: the
# plant's newest status line (cycle, plant time, real-time factor).
progress: {process: plant, match: "real-time factor", period_s: 10}

processes:
  # First, so that it records from the plant's first cycle on (it does not take part in lockstep).
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}"]
  - name: plant
    command: cdcr-plant
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml"]   # lockstep only: members, timeouts
  - name: motor_bridge
    command: cdcr-motor-bridge
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml"]
  - name: imu_estimator
    command: cdcr-imu-estimator
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml"]
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc, --config, "{launch_dir}/lockstep_deterministic.yaml"]
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc, --config, "{launch_dir}/lockstep_deterministic.yaml"]
  - name: supervisor
    command: cdcr-supervisor
    # Named, not "the first controller seen" (which depends on start-up timing).
    args: [serve, --active, fnitsmc-a, --standby, ann-b]

# The client commands wait on the supervisor's replies. Their own --timeout-s is wall time: a
# lockstep run on a loaded machine can be slower than real time, hence the generous values.
script:
  - run: [cdcr-supervisor, wait, --state, idle, --timeout-s, "20"]
    timeout_s: 30
  # From cycle 3000 (3 s of simulated time after start-up, whenever this request came before it:
  # the reply says it was accepted, not that it started): approach (6 s), the 5 s circle, then hold.
  # The supervisor refuses (exit 4) until the estimator's first valid tip_state reached it, which
  # can follow "idle" by a few hundred cycles: try again meanwhile. In wall mode 3000 cycles are 3 s.
  - run: [cdcr-supervisor, run, circle, --at-cycle, "3000", --timeout-s, "10"]
    timeout_s: 20
    attempts: 40
    retry_delay_s: 0.25
  # Effective at the cycle where the trajectory reaches 2.5 s (planned against the pending run, from
  # its start cycle); the reply comes once the bridge applies ann-b.
  - run: [cdcr-supervisor, switch, ann-b, --at-s, "2.5", --timeout-s, "60", --switch-wait-s, "300"]
    timeout_s: 310
    # Refused (exit 4) while the supervisor has seen fewer than two cycles (no period yet): again.
    attempts: 20
    retry_delay_s: 0.25
  - run: [cdcr-supervisor, wait, --state, hold, --timeout-s, "300"]
    timeout_s: 310
  - run: [cdcr-supervisor, status]
  # SIGTERM: the recorder flushes and closes the file.
  - stop: recorder
  - run: [cdcr-sim, --recording, "{recording}"]
    timeout_s: 120
