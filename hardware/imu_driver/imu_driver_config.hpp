#pragma once
/// @file
/// cdcr-imu-driver's configuration: the `imu_driver:` section (deploy/config/imu_driver.yaml).

#include <cstdint>
#include <string>

#include <yaml-cpp/yaml.h>

#include "hardware/imu_driver/imu_driver_logic.hpp"
#include "hardware/xbus/mti_device.hpp"

namespace cdcr::imu_driver {

struct ImuDriverConfig {
  std::string device = "/dev/ttyUSB0";   ///< serial device (or a symlink, e.g. /dev/serial/by-id/...)
  std::uint32_t baud_rate = 921600;      ///< must be the MTi's configured rate (factory: 115200)
  std::uint16_t output_rate_hz = 400;    ///< Quaternion, Acceleration, RateOfTurn (MTi-630: <= 400 Hz)
  double reconnect_period_s = 1.0;       ///< between attempts to open + configure a missing device
  double read_timeout_s = 0.5;           ///< no sample this long while measuring: reconnect
  double ack_timeout_s = 0.5;            ///< per configuration message
  int configure_retries = 3;             ///< GoToConfig attempts
  std::uint32_t max_payload_bytes = 2048;
  double stats_period_s = 5.0;           ///< periodic info log with every counter
  Mounting mounting;                     ///< `mounting: {q_WE, q_BS}` (bring-up: docs/hardware.md)

  /// The device session's configuration.
  xbus::MtiDeviceConfig device_config() const;
  /// Bytes on the wire per sample of the configured outputs (xbus::default_outputs).
  static std::size_t frame_bytes();

  /// From a configuration root (empty: defaults). Throws std::invalid_argument naming
  /// "origin: imu_driver.key", the value and the limit, also when baud_rate cannot carry
  /// output_rate_hz samples (10 bits per byte on the wire, 10 % margin).
  static ImuDriverConfig from_yaml(const YAML::Node& root, const std::string& origin);
};

}  // namespace cdcr::imu_driver
