# The workstation's side for TwoHosts.InitialPeersControllersKilledLeaveTheRigInFailsafe
# (multihost_test.cpp): deploy/launch/workstation.yaml's processes, but the controllers are neither
# restarted nor required (their SIGKILL is the fault injected), and a script: the circle, the kill of
# both controllers while tracking, the supervisor's fault. The rig runs deploy/launch/rig.yaml; the test
# starts both sides with --clock lockstep --qos-profile cdcr_net_peers.
# The supervisor uses the short approach (1 s blend + 0.5 s hold) so the track starts sooner.

recording: "{log_dir}/recording.mcap"
stop_grace_s: 5

processes:
  - name: recorder
    command: cdcr-recorder
    args: [--out, "{recording}", --identity, recorder]
  - name: fnitsmc-a
    command: cdcr-controller
    args: [--id, fnitsmc-a, --algorithm, fnitsmc, --identity, controller-fnitsmc-a]
    required: false
  - name: ann-b
    command: cdcr-controller
    args: [--id, ann-b, --algorithm, ann-fnitsmc, --identity, controller-ann-b]
    required: false
  - name: supervisor
    command: cdcr-supervisor
    args: [serve, --active, fnitsmc-a, --standby, ann-b, --config, "{launch_dir}/../../deploy/launch/short_approach_supervisor.yaml",
           --identity, supervisor]

script:
  - run: [cdcr-supervisor, wait, --ready, --timeout-s, "60", --identity, operator]
    timeout_s: 70
  # Refused (exit 4) until the estimator's first valid tip_state reached the supervisor: again.
  - run: [cdcr-supervisor, run, circle, --timeout-s, "10", --identity, operator]
    timeout_s: 20
    attempts: 40
    retry_delay_s: 0.25
  - run: [cdcr-supervisor, wait, --segment, track, --trajectory-time, "0.5", --timeout-s, "60", --identity, operator]
    timeout_s: 70
  - kill: fnitsmc-a
    signal: KILL
  - kill: ann-b
    signal: KILL
  # Fault once the bridge was in its failsafe for fault.failsafe_s (0.5 s of plant time). In lockstep
  # the bridge waits input_timeout_s (50 ms wall) for the dead controller every cycle: ~25 s of wall.
  - run: [cdcr-supervisor, wait, --state, fault, --timeout-s, "150", --identity, operator]
    timeout_s: 160
  # The test stops this launcher (SIGINT: the recorder closes the file) once the rig's bridge log
  # shows the ramp; run by hand, the failsafe (0.5 s hold, 2 s ramp) has long played out by the end.
  - sleep_s: 120
  - stop: recorder
