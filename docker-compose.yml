# The simulation of deploy/launch/sim_demo.yaml, one container per process (docs/deployment.md,
# "Containers"). Run it and collect the recording with
#
#   deploy/compose/run_sim.sh            # build, up until the run ends, then the tracking table
#
# which is, by hand:
#
#   mkdir -p cdcr-logs/compose
#   CDCR_UID=$(id -u) CDCR_GID=$(id -g) docker-compose up --build --abort-on-container-exit --exit-code-from run
#   CDCR_UID=$(id -u) CDCR_GID=$(id -g) docker-compose run --rm report     # cdcr-sim --recording
#
# The recording lands in ./cdcr-logs/${CDCR_RUN:-compose}/recording.mcap on the host.
#
# Fast DDS needs the containers to share the host's network (UDP loopback, discovery) and IPC
# namespace (its shared-memory segments and locks in /dev/shm): network_mode host and ipc host on
# every service. The PID namespaces stay separate: Fast DDS 2.9 adds a random part to the PID in
# its GUID prefix, so processes that are all PID 1 in their containers do not collide.
#
# Environment (shell or ./.env): CDCR_DOMAIN (0), CDCR_CLOCK (lockstep; wall: real time, 1 kHz),
# CDCR_RUN (compose: the recording's folder under ./cdcr-logs), CDCR_UID / CDCR_GID (10001: the
# image's user; set them to yours so the recording is yours and the bind mount writable),
# CDCR_IMAGE (cdcr:latest).
#
# Restart policies as deploy/launch/system.yaml: the estimator and the controllers restart on
# failure (at most 5 times; a controller comes back in shadow), plant, bridge and supervisor do not.
# They act under `up -d` (the system kept running, docs/deployment.md); with
# --abort-on-container-exit any container's end stops the whole run, as in sim_demo.yaml.

x-cdcr-service: &cdcr-service
  image: ${CDCR_IMAGE:-cdcr:latest}
  build:
    context: .
    dockerfile: Dockerfile
  network_mode: host
  ipc: host
  user: "${CDCR_UID:-10001}:${CDCR_GID:-10001}"
  working_dir: /usr/local/share/cdcr
  environment: &cdcr-environment
    CDCR_DOMAIN: "${CDCR_DOMAIN:-0}"
    CDCR_CLOCK: "${CDCR_CLOCK:-lockstep}"
    FASTRTPS_DEFAULT_PROFILES_FILE: /usr/local/share/cdcr/qos/cdcr_qos.xml
    CDCR_QOS_PROFILE: cdcr_local_udp
  volumes:
    - ./cdcr-logs/${CDCR_RUN:-compose}:/var/lib/cdcr/logs
  # SIGTERM, then this long before SIGKILL (the launch files' stop_grace_s is 5 s).
  stop_grace_period: 10s
  restart: "no"

services:
  # First, so that it records from the plant's first cycle on (it does not take part in lockstep).
  recorder:
    <<: *cdcr-service
    command: [cdcr-recorder, --out, /var/lib/cdcr/logs/recording.mcap]

  plant:
    <<: *cdcr-service
    command: [cdcr-plant, --config, deploy/launch/lockstep_deterministic.yaml]
    depends_on: [recorder]  # start order only (compose 1.29 cannot wait for its readers)

  motor_bridge:
    <<: *cdcr-service
    command: [cdcr-motor-bridge, --config, deploy/launch/lockstep_deterministic.yaml]

  imu_estimator:
    <<: *cdcr-service
    command: [cdcr-imu-estimator, --config, deploy/launch/lockstep_deterministic.yaml]
    restart: on-failure:5

  fnitsmc-a:
    <<: *cdcr-service
    command: [cdcr-controller, --id, fnitsmc-a, --algorithm, fnitsmc,
              --config, deploy/launch/lockstep_deterministic.yaml]
    restart: on-failure:5

  ann-b:
    <<: *cdcr-service
    command: [cdcr-controller, --id, ann-b, --algorithm, ann-fnitsmc,
              --config, deploy/launch/lockstep_deterministic.yaml]
    restart: on-failure:5

  supervisor:
    <<: *cdcr-service
    # Named, not "the first controller seen" (which depends on start-up timing).
    command: [cdcr-supervisor, serve, --active, fnitsmc-a, --standby, ann-b]

  # One shot: the script of sim_demo.yaml. Its exit ends `up --abort-on-container-exit`.
  run:
    <<: *cdcr-service
    command: [deploy/compose/run_circle.sh]
    depends_on: [recorder, plant, motor_bridge, imu_estimator, fnitsmc-a, ann-b, supervisor]

  # Not started by `up` (profile report): `docker-compose run --rm report` once the system stopped
  # and the recorder closed the file. Any cdcr-sim flag can follow instead, e.g. `--json ...`.
  report:
    <<: *cdcr-service
    profiles: [report]
    command: [cdcr-sim, --recording, /var/lib/cdcr/logs/recording.mcap]
