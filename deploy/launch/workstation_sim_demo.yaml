# The workstation's half of deploy/launch/sim_demo.yaml across two hosts (docs/deployment.md): the
# controllers (FNITSMC active, ANN-FNITSMC in shadow), the supervisor, the recorder, and sim_demo's
# script: the circle from cycle 3000, the switch to ANN-FNITSMC at 2.5 s of trajectory, the hold,
# the tracking table per segment. The rig computer runs rig_sim_demo.yaml. From the source tree:
#
#   CDCR_QOS_HOST_FILE=deploy/hosts/lab/workstation.xml \
#     build/bin/cdcr-launch deploy/launch/workstation_sim_demo.yaml
#
# Same processes, arguments and script as sim_demo.yaml (see its comments for the timeouts and the
# retries), plus the DDS Security identities (used only when CDCR_SECURITY_DIR is set).

environment:
  CDCR_CLOCK: lockstep        # --clock wall on the command line wins
  CDCR_QOS_PROFILE: cdcr_net_ds

recording: "{log_dir}/recording.mcap"
stop_grace_s: 5

processes:
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}", --identity, recorder]
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc, --config, "{launch_dir}/lockstep_deterministic.yaml",
           --identity, controller-fnitsmc-a]
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc, --config, "{launch_dir}/lockstep_deterministic.yaml",
           --identity, controller-ann-b]
  - name: supervisor
    command: cdcr-supervisor
    args: [serve, --active, fnitsmc-a, --standby, ann-b, --identity, supervisor]

script:
  # The client commands discover the supervisor through the server on the rig: give them time.
  - run: [cdcr-supervisor, wait, --state, idle, --timeout-s, "60", --identity, operator]
    timeout_s: 70
  - run: [cdcr-supervisor, run, circle, --at-cycle, "3000", --timeout-s, "10", --identity, operator]
    timeout_s: 20
    attempts: 40
    retry_delay_s: 0.25
  - run: [cdcr-supervisor, switch, ann-b, --at-s, "2.5", --timeout-s, "60", --switch-wait-s, "300",
          --identity, operator]
    timeout_s: 310
    attempts: 20
    retry_delay_s: 0.25
  - run: [cdcr-supervisor, wait, --state, hold, --timeout-s, "300", --identity, operator]
    timeout_s: 310
  - run: [cdcr-supervisor, status, --identity, operator]
  # SIGTERM: the recorder flushes and closes the file.
  - stop: recorder
  - run: [cdcr-sim, --recording, "{recording}", --json, "{log_dir}/summary.json"]
    timeout_s: 120
