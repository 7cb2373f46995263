# The rig computer's half of deploy/launch/sim_demo.yaml across two hosts (docs/deployment.md):
# discovery server, plant (simulation), motor bridge, estimator, in lockstep with
# lockstep_deterministic.yaml as in sim_demo.yaml. No script: it runs until SIGINT/SIGTERM; the
# workstation's half (workstation_sim_demo.yaml) runs the circle, the switch and the table. Start
# this side first, from the source tree (the config paths are relative):
#
#   CDCR_QOS_HOST_FILE=deploy/hosts/lab/rig.xml build/bin/cdcr-launch deploy/launch/rig_sim_demo.yaml
#   ... workstation_sim_demo.yaml on the workstation ..., then Ctrl-C here.
#
# The plant waits (lockstep) for the hello of every service of both halves, so the start order of
# the two hosts does not matter. tests/multihost runs this pair in two network namespaces.

environment:
  CDCR_CLOCK: lockstep        # --clock wall on the command line wins
  CDCR_QOS_PROFILE: cdcr_net_ds

stop_grace_s: 5

processes:
  - name: discovery_server
    command: bash
    args: [-c, 'exec fast-discovery-server -x "cdcr_discovery_server@${CDCR_QOS_HOST_FILE:?CDCR_QOS_HOST_FILE must name the rig host profile file (deploy/hosts/lab/rig.xml or make_host_profiles.sh output)}"']
    ready: "Server is running"
    ready_timeout_s: 10
  - name: plant
    command: cdcr-plant
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml", --identity, plant]
  - name: motor_bridge
    command: cdcr-motor-bridge
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml", --identity, motor_bridge]
  - name: imu_estimator
    command: cdcr-imu-estimator
    args: [--config, "{launch_dir}/lockstep_deterministic.yaml", --identity, imu_estimator]
