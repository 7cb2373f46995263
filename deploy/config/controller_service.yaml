# cdcr-controller (controller/service/): its own section. Every value is the code default; unknown
# keys are an error. The service also reads `controllers:` (gains, same format as controllers.yaml,
# passed to Controller::configure) and `model:` (model.yaml) from the same file when present.
controller_service:
  input_timeout_s: 0.05     # lockstep give-up, wall time since the cycle's first input, s [1.0e-4, 10.0]
  status_period_s: 0.05     # cdcr/controller_status period, wall time, s [0.001, 10.0]
  period_s: 0.001           # nominal control period, s (the dt of a first or irregular update) [1.0e-5, 0.1]
  stale_input_max_cycles: 2  # wall clock: oldest input that stands in for a late one, cycles [0, 20]
