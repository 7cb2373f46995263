# cdcr-motor-bridge (motor_bridge/, docs/services.md). Every value here is the code default
# (motor_bridge/bridge_logic.hpp, bridge_config.hpp). SI units.
motor_bridge:
  motor_efficiency: 0.9        # torque = tension * spool_radius_m / motor_efficiency (as tools/sim)
  torque_limit_Nm: 6.0         # N m, output side; beyond it the setpoint is clamped and counted
  # pretension_N, the failsafe's target: controllers.allocation.pretension_N (declared once, there);
  #   set here only in a file without a controllers section (deploy/config/rig_hardware_emulated.yaml)
  max_tension_N: 360.0         # N, cable commands with a tension outside [0, max] are refused
  max_tension_step_N: 10.0     # N per cycle an applied command may move a cable's tension (0: off;
                               #   the controllers' largest step is 1.4 N: this stops a forged jump)
  max_tension_spread_N: 20.0   # N the highest applied tension may be above the lowest (0: off): the
                               #   simulated robot diverges at 40 N on one cable; the demo's largest is 12.6 N
  fallback_after_cycles: 3     # consecutive cycles without the applied controller's cable_cmd
  command_max_age_cycles: 2    # wall clock only: a command this many cycles old still counts (0 in lockstep)
  failsafe:                    # nobody commands: hold the pose, then relax it slowly (docs/services.md)
    hold_s: 0.5                # s of plant time: the last tensions and a spring on each cable's length
    ramp_s: 20.0               # s of plant time, linear: the tensions to the pretension
    stiffness_N_per_m: 10000.0 # N/m on a cable's length from its motor angle (0: tensions alone; <= 1e5)
    damping_N_s_per_m: 100.0   # N s/m on its rate from the motor speed (<= 3000)
    max_spring_N: 10.0         # N the spring and damper add or take at most, per cable
    relax_mps: 0.001           # m/s of cable: after the hold the spring's set point follows the pose
                               #   no faster (<= 0.01), also once the pretension is reached
  input_timeout_s: 0.05        # s of wall time, lockstep only: give up on a cycle's cable_cmd
  backend: sim                 # sim: the rig/* topics of cdcr-plant; hardware: the INNFOS drives of `hardware:`
  period_s: 0.001              # s, backend hardware only: the bridge numbers the cycles at this period
  # hardware: {...}            # the drives (hardware/innfos/motor_group.hpp): see deploy/config/rig_hardware.yaml
# The encoder -> cable length map uses model.rest_length_m (model::NominalParams, default 0.30 m):
# cable_length_m = rest_length_m - spool_radius_m * angle_rad, as TipEkf::correct_encoders.
