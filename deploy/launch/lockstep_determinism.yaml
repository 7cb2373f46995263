# A short deterministic lockstep run (tests/multiprocess: MultiProcess.LockstepRunsAreDeterministic
# runs it twice and compares the figures): every process of the launch is a lockstep member from
# cycle 1 and no service gives up on a cycle because of the load (lockstep_deterministic.yaml), the
# run starts at a named cycle and the switch at a named trajectory time, so the tables of two runs
# are bit-identical. It runs from any folder (its config paths are relative to this file's folder,
# {launch_dir}):
#
#   build/bin/cdcr-launch deploy/launch/lockstep_determinism.yaml
#
# The figures land in {log_dir}/summary.json (cdcr-sim --json).

environment:
  CDCR_CLOCK: lockstep

recording: "{log_dir}/recording.mcap"
stop_grace_s: 5
# While a script step runs (the switch step waits ~10 s of plant time for its cycle), every 10 s: the
# plant's newest status line (cycle, plant time, real-time factor).
progress: {process: plant, match: "real-time factor", period_s: 10}

processes:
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
    args: [serve, --active, fnitsmc-a, --standby, ann-b, --config, "{launch_dir}/short_approach_supervisor.yaml"]

script:
  - run: [cdcr-supervisor, wait, --state, idle, --timeout-s, "20"]
    timeout_s: 30
  # Accepted at once (refused, exit 4, until the estimator's first valid tip_state reached the
  # supervisor: tried again meanwhile); starts at cycle 1500 whenever the request came before it.
  - run: [cdcr-supervisor, run, circle, --duration-s, "1", --at-cycle, "1500", --timeout-s, "10"]
    timeout_s: 20
    attempts: 40
    retry_delay_s: 0.25
  # Planned against the pending run: effective at the cycle where its track reaches 0.5 s.
  - run: [cdcr-supervisor, switch, ann-b, --at-s, "0.5", --timeout-s, "60", --switch-wait-s, "300"]
    timeout_s: 310
    # Refused (exit 4) while the supervisor has seen fewer than two cycles (no period yet): again.
    attempts: 20
    retry_delay_s: 0.25
  - run: [cdcr-supervisor, wait, --state, hold, --timeout-s, "300"]
    timeout_s: 310
  - stop: recorder
  - run: [cdcr-sim, --recording, "{recording}", --json, "{log_dir}/summary.json"]
    timeout_s: 120
