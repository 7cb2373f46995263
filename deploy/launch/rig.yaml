# The rig computer's side of a two-host system (docs/deployment.md, "Two hosts"): the discovery
# server, the plant (the simulated rig; on hardware: its drivers), the motor bridge and the IMU
# estimator. The controllers, the supervisor and the recorder run on the workstation
# (workstation.yaml). Runs until SIGINT/SIGTERM, like system.yaml; systemd runs it as cdcr-rig.service.
#
#   CDCR_QOS_HOST_FILE=deploy/hosts/lab/rig.xml CDCR_DOMAIN=0 \
#     build/bin/cdcr-launch deploy/launch/rig.yaml [--qos-profile cdcr_net_peers] [--clock lockstep]
#
# Addresses are in the host profile file only (deploy/hosts/make_host_profiles.sh), named by
# CDCR_QOS_HOST_FILE (or cdcr-launch --qos-host FILE, passed on to every child).
# Participant profile cdcr_net_ds (every process a client of the discovery server below);
# --qos-profile cdcr_net_peers on this launcher and on the workstation's selects initial peers
# instead (the server then runs unused). Every service names its DDS Security identity (deploy/security/make_pki.sh):
# it takes effect only when CDCR_SECURITY_DIR is set (with security use cdcr_net_peers: the discovery
# server is not a secure participant; docs/deployment.md).
# Wall clock (real time, 1 kHz) by default: the rig's mode. The estimator is restarted when it
# crashes; plant and bridge are not: their end stops this side (exit 1, naming it), and systemd's
# Restart=on-failure restarts the whole side.

environment:
  CDCR_CLOCK: wall
  CDCR_QOS_PROFILE: cdcr_net_ds

processes:
  # fast-discovery-server (Debian's fastdds-tools, the same Fast DDS 2.9.1) with the SERVER profile of
  # the host file: UDP on the rig's address only, fixed prefix and port. A shell only to read the
  # file's name from the environment; exec, so SIGTERM reaches the server itself.
  - name: discovery_server
    command: bash
    args: [-c, 'exec fast-discovery-server -x "cdcr_discovery_server@${CDCR_QOS_HOST_FILE:?CDCR_QOS_HOST_FILE must name the rig host profile file (deploy/hosts/lab/rig.xml or make_host_profiles.sh output)}"']
    ready: "Server is running"
    ready_timeout_s: 10
    restart: on-failure
    max_restarts: 5
    delay_s: 1.0
  - name: plant
    command: cdcr-plant
    args: [--identity, plant]
  - name: motor_bridge
    command: cdcr-motor-bridge
    args: [--identity, motor_bridge]
  - name: imu_estimator
    command: cdcr-imu-estimator
    args: [--identity, imu_estimator]
    restart: on-failure
    max_restarts: 5
    delay_s: 0.5
