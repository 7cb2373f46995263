# The rig's physical constants that several services use, each declared once: a value here goes to
# every section named beside it (config/config.hpp, apply_rig_constants), and a section that sets one
# itself is refused. Every value here is the code default (model/rig_constants.hpp).
rig:                        # physical constants, declared once: each reaches every section that uses it
  spool_radius_m: 0.015     # m, the motors' cable spools: model, plant.motors, estimator, motor_bridge
