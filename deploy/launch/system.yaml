# The whole system, running until Ctrl-C (SIGINT/SIGTERM: every process is stopped, exit 0).
# Drive it with the supervisor's client commands from another terminal (same domain):
#
#   build/bin/cdcr-launch deploy/launch/system.yaml [--domain D] [--clock lockstep]
#   build/bin/cdcr-supervisor status
#   build/bin/cdcr-supervisor run circle
#   build/bin/cdcr-supervisor switch ann-b --at-s 2.5
#   build/bin/cdcr-supervisor hold | estop | reset
#
# Wall clock (real time, 1 kHz) by default: the rig's mode. Controllers and the estimator are
# restarted when they crash (a controller comes back in shadow; the bridge falls back to the standby
# meanwhile); plant, bridge and supervisor are not: their end stops the system (exit 1, naming it).

environment:
  CDCR_CLOCK: wall

recording: "{log_dir}/recording.mcap"

processes:
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}"]
    required: false
  - name: plant
    command: cdcr-plant
  - name: motor_bridge
    command: cdcr-motor-bridge
  - name: imu_estimator
    command: cdcr-imu-estimator
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc]
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc]
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
  - name: supervisor
    command: cdcr-supervisor
    # Named, not "the first controller seen" (which depends on start-up timing).
    args: [serve, --active, fnitsmc-a, --standby, ann-b]
