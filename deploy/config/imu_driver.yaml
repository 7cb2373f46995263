# cdcr-imu-driver (hardware/imu_driver/, docs/hardware_imu.md). Every value here is the code default
# (hardware/imu_driver/imu_driver_config.hpp); unknown keys are an error. SI units.
imu_driver:
  device: /dev/ttyUSB0         # the MTi's serial port; prefer a stable /dev/serial/by-id/... link
  baud_rate: 921600            # MUST equal the rate stored in the MTi (factory default 115200: set it with
                               # MT Manager first, or use 115200 with output_rate_hz <= 140)
  output_rate_hz: 400          # Quaternion, Acceleration, RateOfTurn (MTi-630: at most 400 Hz for orientation);
                               # which rates the device accepts is unverified: an Error reply names a refusal
  reconnect_period_s: 1.0      # s between attempts to reopen + reconfigure a missing device
  read_timeout_s: 0.5          # s without a sample while measuring -> treated as a lost device
  ack_timeout_s: 0.5           # s per configuration message (GoToConfig, ReqDID, SetOutputConfiguration, ...)
  configure_retries: 3         # GoToConfig attempts (a streaming device may miss the first)
  max_payload_bytes: 2048      # longer Xbus payloads are counted as oversized and dropped
  stats_period_s: 5.0          # s between info log lines with every counter
  mounting:                    # how the MTi sits on the robot (docs/hardware.md, bring-up step 2), w x y z
    q_WE: [1.0, 0.0, 0.0, 0.0] # ENU -> W (the base frame): its heading from east and its tilt
    q_BS: [1.0, 0.0, 0.0, 0.0] # sensor S (the case's axes) -> B (the tip disk: z along the backbone)
