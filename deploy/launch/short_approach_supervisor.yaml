# cdcr-supervisor for lockstep_determinism.yaml: a shorter approach (1 s blend + 0.5 s hold instead
# of 4 + 2 s) so that two runs fit in a CI test; the other keys keep the code defaults
# (deploy/config/supervisor.yaml).
supervisor:
  approach_ramp_s: 1.0
  approach_hold_s: 0.5
