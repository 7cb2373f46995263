# sim_demo.yaml with DDS Security on (issue 4, "DDS Security"; docs/security.md): every process
# authenticated with its own identity, every control topic encrypted, each topic written only by the
# identities the permissions allow. The same run, the same table as sim_demo.yaml.
#
#   deploy/security/make_pki.sh                                              # once: build/pki
#   build/bin/cdcr-launch deploy/launch/sim_demo_secure.yaml                 # lockstep: deterministic
#   build/bin/cdcr-launch deploy/launch/sim_demo_secure.yaml --clock wall    # real time, 1 kHz
#
# CDCR_SECURITY_DIR names the PKI folder for every process (make_pki.sh's build/pki of the source
# tree, found from this file's folder, so it runs from any folder); CDCR_IDENTITY is the operator's, so the script's client commands
# (cdcr-supervisor wait|run|switch|status) run as the operator, and every service names its own
# identity with --identity. Without build/pki every service stops at once with exit code 2 and the
# missing file's name.

environment:
  CDCR_CLOCK: lockstep        # --clock wall on the command line wins
  CDCR_SECURITY_DIR: "{launch_dir}/../../build/pki"
  CDCR_IDENTITY: operator     # the script's client commands; each service names its own below

recording: "{log_dir}/recording.mcap"
stop_grace_s: 5
# While a script step runs (the switch step waits ~10 s of plant time for its cycle), every 10 s: the
# plant's newest status line (cycle, plant time, real-time factor).
progress: {process: plant, match: "real-time factor", period_s: 10}
# One process a second: Fast DDS 2.9.1 sometimes never completes the matching of a pair of secure
# participants that authenticate at the same moment (docs/security.md: 3 starts in 4 failed with
# every process at once, about 1 in 6 with one a second). If the script's first steps time out,
# run the demo again.
start_gap_s: 1

processes:
  # First, so that it records from the plant's first cycle on (it does not take part in lockstep).
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}", --identity, recorder]
  - name: plant
    command: cdcr-plant
    # lockstep_deterministic.yaml: lockstep only (members, timeouts), as in sim_demo.yaml
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml", --identity, plant]
  - name: motor_bridge
    command: cdcr-motor-bridge
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml", --identity, motor_bridge]
  - name: imu_estimator
    command: cdcr-imu-estimator
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml", --identity, imu_estimator]
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc, --config, "{launch_dir}/lockstep_deterministic.yaml", --identity, controller-fnitsmc-a]
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc, --config, "{launch_dir}/lockstep_deterministic.yaml", --identity, controller-ann-b]
  - name: supervisor
    command: cdcr-supervisor
    # Named, not "the first controller seen" (which depends on start-up timing).
    args: [serve, --active, fnitsmc-a, --standby, ann-b, --identity, supervisor]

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
