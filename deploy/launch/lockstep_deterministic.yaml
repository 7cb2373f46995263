# Lockstep timing for runs that must be bit-identical (sim_demo.yaml, lockstep_determinism.yaml, the
# fault-free lockstep tests in tests/multiprocess): pass it to every service with --config.
#
# - The plant waits for the hello of every service of the launch, the two controllers included, so
#   each is a member from cycle 1 on (with the default list, any one controller, the second joins at
#   a cycle that depends on start-up timing, and so do its shadow state and everything after a
#   switch to it).
# - The give-up timeouts are wall time (docs/services.md, "the input rule"): with the defaults
#   (0.05 s) a service stalled by a loaded machine gives up on a cycle (holds, or the failsafe) and
#   the run depends on the load; measured on the shared 2-core machine: stalls of up to ~1 s, 5 to
#   15 give-ups per run. Here they only serve to detect a dead process, which these runs do not
#   have: a crash costs input_timeout_s per cycle until the plant drops the member (ack_timeout_s).
# Every other value keeps the code defaults (deploy/config/*.yaml).
plant_service:
  lockstep:
    require: [motor_bridge, imu_estimator, supervisor, "controller:fnitsmc-a", "controller:ann-b"]
    ack_timeout_s: 20.0
motor_bridge:
  input_timeout_s: 5.0
imu_estimator:
  input_timeout_s: 5.0
controller_service:
  input_timeout_s: 5.0
