# The workstation's side of a two-host system (docs/deployment.md, "Two hosts"): the controllers
# (FNITSMC active, ANN-FNITSMC in shadow), the supervisor and the recorder. The rig computer runs
# the discovery server, the plant, the motor bridge and the estimator (rig.yaml). Runs until
# SIGINT/SIGTERM, like system.yaml; systemd runs it as cdcr-workstation.service. Drive it with the
# supervisor's client commands on the workstation (same domain, host file and profile):
#
#   export CDCR_QOS_HOST_FILE=deploy/hosts/lab/workstation.xml CDCR_QOS_PROFILE=cdcr_net_ds CDCR_DOMAIN=0
#   build/bin/cdcr-launch deploy/launch/workstation.yaml
#   build/bin/cdcr-supervisor status | run circle | switch ann-b --at-s 2.5 | hold | estop | reset
#
# Addresses are in the host profile file only (CDCR_QOS_HOST_FILE); every service names its DDS
# Security identity, used only when CDCR_SECURITY_DIR is set (clients: --identity operator).
# Controllers are restarted when they crash (a controller comes back in shadow; the bridge falls back
# to the standby meanwhile); the supervisor is not: its end stops this side (exit 1, naming it).

environment:
  CDCR_CLOCK: wall
  CDCR_QOS_PROFILE: cdcr_net_ds

recording: "{log_dir}/recording.mcap"

processes:
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}", --identity, recorder]
    required: false
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc, --identity, controller-fnitsmc-a]
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc, --identity, controller-ann-b]
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
  - name: supervisor
    command: cdcr-supervisor
    # Named, not "the first controller seen" (which depends on start-up timing).
    args: [serve, --active, fnitsmc-a, --standby, ann-b, --identity, supervisor]
