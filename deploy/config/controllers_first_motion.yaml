# First motion on the real rig (docs/hardware.md, step 6): the PID baseline at a quarter of its
# bandwidth and a low tension ceiling, so a wrong sign or a wrong zero shows as a slow, weak move.
# Only these keys differ from controllers.yaml (missing keys keep the code defaults).
#   cdcr-controller --algorithm pid --id pid-first --config deploy/config/controllers_first_motion.yaml
controllers:
  allocation:
    pretension_N: 2.0        # N, the default (the bridge's failsafe holds the same, model/rig_constants.hpp)
    max_tension_N: 20.0      # N, 0.33 N m on the 15 mm spool (the default allows 360 N)
  pid:                       # triple real pole at -1 rad/s instead of -4: kp = 3 w^2, kd = 3 w, ki = w^3
    kp_per_s2: 3.0
    kd_per_s: 3.0
    ki_per_s3: 1.0
    integral_limit_cm_s: 2.0 # cm s: Ki * limit = 2 cm/s^2 at most from the integrator
