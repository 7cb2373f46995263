# cdcr-plant (plant/service/, docs/services.md). Every value here is the code default
# (plant/service/plant_service_config.hpp). The rig itself is the `plant:` section
# (deploy/config/plant_rig.yaml; deploy/config/system.yaml holds every section of the system).
plant_service:              # cdcr-plant (docs/services.md)
  period_s: 0.001           # s, one control cycle = one plant step (>= plant.substep_s) [1.0e-4, 1.0]
  water: true               # under water (overrides plant.water.enabled): the paper's condition
  seed: 1                   # sensor noise and water current [0, 4611686018427387904]
  lockstep:                 # --clock lockstep only (docs/services.md "Lockstep")
    # hello needed before cycle 1 (motor_bridge, imu_estimator, supervisor, controller:NAME)
    require: [motor_bridge, imu_estimator, supervisor]
    min_controllers: 1      # and at least this many controllers [0, 16]
    # s wall: a silent member is dropped, a missing torque replaced by the previous [0.001, 3600.0]
    ack_timeout_s: 2.0
  realtime_factor: 1.0      # --clock wall only: simulated seconds per wall second [0.001, 1000.0]
  # cycles: bound on the age of the sample behind an applied command (counted beyond) [0, 20]
  pipeline_delay_cycles: 2
  duration_s: 0.0           # s simulated; 0 = run until stopped, > 0: exit 0 after it (tests) [0.0, 1.0e+7]
