#pragma once
/// @file
/// cdcr-imu-driver's configuration: the `imu_driver:` section (deploy/config/imu_driver.yaml).

#include <cstdint>
#include <string>

#include "hardware/imu_driver/imu_driver_logic.hpp"
#include "hardware/xbus/mti_device.hpp"

namespace cdcr::config { class ConfigFile; }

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

  /// The `imu_driver:` section's keys (config/archive.hpp), bounds included; from_config reads them,
  /// print() prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.visit("device", device, "the MTi's serial port; prefer a stable /dev/serial/by-id/... link");
    a.visit("baud_rate", baud_rate, "MUST equal the rate stored in the MTi (factory 115200: set it with MT Manager)",
            std::uint32_t{50}, std::uint32_t{4000000});
    a.visit("output_rate_hz", output_rate_hz, "Hz of Quaternion, Acceleration, RateOfTurn (MTi-630: at most 400)",
            std::uint16_t{1}, std::uint16_t{2000});
    a.visit("reconnect_period_s", reconnect_period_s, "s between attempts to reopen + reconfigure a missing device",
            0.01, 600.0);
    a.visit("read_timeout_s", read_timeout_s, "s without a sample while measuring -> treated as a lost device", 0.01,
            60.0);
    a.visit("ack_timeout_s", ack_timeout_s, "s per configuration message (GoToConfig, ReqDID, ...)", 0.01, 10.0);
    a.visit("configure_retries", configure_retries, "GoToConfig attempts (a streaming device may miss the first)", 1,
            100);
    a.visit("max_payload_bytes", max_payload_bytes, "longer Xbus payloads are counted as oversized and dropped",
            std::uint32_t{64}, std::uint32_t{65535});
    a.visit("stats_period_s", stats_period_s, "s between info log lines with every counter", 0.1, 3600.0);
    a.section("mounting", mounting, "how the MTi sits on the robot (docs/hardware.md, bring-up step 2), w x y z");
  }
  /// What the bounds above cannot say: an empty device, a baud rate termios lacks or that cannot
  /// carry output_rate_hz samples (10 bits per byte on the wire, 10 % margin), a read timeout
  /// shorter than two samples, a mounting quaternion whose norm is not 1 within 1e-3. Throws
  /// std::invalid_argument naming "imu_driver.key", the value and the limit.
  void validate() const;

  /// From a configuration file (built-in defaults: every default); the mounting's quaternions
  /// normalised. Throws std::invalid_argument naming "file: imu_driver.key", the value and the limit.
  static ImuDriverConfig from_config(const config::ConfigFile& file);
  /// The section it reads (imu_driver), as YAML with every key's documentation.
  std::string print() const;
};

}  // namespace cdcr::imu_driver
