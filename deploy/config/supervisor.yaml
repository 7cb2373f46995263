# cdcr-supervisor serve (supervisor/service/supervisor_core.hpp), at the code defaults. The supervisor
# also reads the `model:` section (deploy/config/model.yaml) for the approach and the workspace check.
supervisor:
  approach_ramp_s: 4.0          # run: minimum-jerk blend in configuration space to the trajectory's start ...
  approach_hold_s: 2.0          # ... then hold it (as the offline study's warm-up, deploy/config/study.yaml)
  trajectory_duration_s: 5.0    # circle/spiral duration when `run --duration-s` is not given (the paper's 5 s)
  trajectory_dir: ../trajectories  # `run NAME.csv` reads NAME.csv from this folder, never another path
                                #   (relative to this file; "": circle and spiral only)
  switch_lead_cycles: 50        # `switch NAME` without --at-s takes effect this many cycles ahead
  switch_min_lead_cycles: 2     # `switch --at-s T` refused when T is closer than this
  switch_reply_timeout_s: 2.0   # RESULT_FAILED when the bridge has not applied the new controller this long
                                # (plant time) after the effective cycle
  status_period_s: 0.1          # cdcr/system_status period (wall clock)
  default_active: ""            # controller name; "": the first controller seen becomes active ...
  default_standby: ""           # ... and the second standby
  controller_alive_s: 1.0       # `switch` only to a controller whose status is younger than this
  reachability_step_s: 0.001    # `run` checks every trajectory point at this time step
  health:
    lost_after_s: 1.0           # nothing received this long (or liveliness lost): LOST
    deadline_window_s: 1.0      # a deadline miss (or a skipped cable_cmd cycle) within this: DEGRADED
  fault:
    after_lost_s: 5.0           # motor bridge or estimator LOST this long while a trajectory runs: FAULT
                                # (long enough for a lockstep member timeout (2 s) and an estimator restart)
    failsafe_s: 0.5             # the bridge in failsafe this long (plant time) after applying: FAULT;
                                #   also in an e-stop this supervisor did not order (a forged decision)
    starved_fraction: 0.05      # more than this fraction of a window's cycles without the applied
                                # controller's command at the bridge in time (MotorState.commands_missing_total)
                                # while running: FAULT (the loop is starved); 0: off
    starved_window_s: 1.0       # s plant time: that window
    tracking_error_m: 0.08      # the estimator's tip farther than this from the reference ...
    tracking_error_s: 1.0       # ... for this long (plant time) while a trajectory runs: FAULT; 0 m: off
  workspace:
    min_arc_length_m: 0.15      # a reachable tip has a nominal arc length (model: rest_length_m 0.30) ...
    max_arc_length_m: 0.305     # ... within these bounds: the cables only shorten the backbone
