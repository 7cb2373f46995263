# cdcr-controller (controller/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `controllers:` (gains, same format as controllers.yaml,
# passed to Controller::configure) and `model:` (model.yaml) from the same file when present.
controller_service:
  # lockstep: give up on a cycle this long (wall time) after its first input arrived, and publish
  # UPDATE_INVALID_INPUT with the last tensions (docs/services.md, "the input rule"), s [1.0e-4, 10.0]
  input_timeout_s: 0.05
  status_period_s: 0.05     # cdcr/controller_status period, wall time, s [0.001, 10.0]
  # nominal control period: the dt of the first update after an activation, and of any cycle whose motor_state
  # t_s step is outside (0, 0.1] s (counted), s [1.0e-5, 0.1]
  period_s: 0.001
  # wall clock only (0 in lockstep): an input of the cycle that did not come is stood in for by the newest one
  # received if at most this many cycles old (counted: stale_inputs_total), cycles [0, 20]
  stale_input_max_cycles: 2
