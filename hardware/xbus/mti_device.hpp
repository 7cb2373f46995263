#pragma once
/// @file
/// A session with an Xsens MTi over Xbus on a serial port: open, configure the outputs
/// (GoToConfig, ReqDID, SetOutputConfiguration, GoToMeasurement, each acknowledged), then read
/// MTData2 samples.

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hardware/xbus/messages.hpp"
#include "hardware/xbus/mtdata2.hpp"
#include "hardware/xbus/serial_port.hpp"
#include "hardware/xbus/xbus.hpp"

namespace cdcr::xbus {

/// A failed open or configuration step; `device_gone` when the port reported the device gone.
class DeviceError : public std::runtime_error {
 public:
  DeviceError(const std::string& what, bool device_gone) : std::runtime_error(what), device_gone_(device_gone) {}
  bool device_gone() const noexcept { return device_gone_; }

 private:
  bool device_gone_;
};

struct MtiDeviceConfig {
  std::string device_path = "/dev/ttyUSB0";
  std::uint32_t baud_rate = 115200;            ///< MTi-600 factory default
  std::uint16_t output_rate_hz = 100;          ///< rate of the vector outputs
  std::chrono::nanoseconds ack_timeout{std::chrono::milliseconds(500)};
  int configure_retries = 3;                   ///< attempts of GoToConfig (the device may be busy streaming)
  std::size_t max_payload = 2048;              ///< longest accepted Xbus payload
};

/// The outputs this project configures: PacketCounter, SampleTimeFine and StatusWord in every
/// packet; Quaternion (float, ENU), Acceleration and RateOfTurn (float) at `rate_hz`.
std::vector<OutputSetting> default_outputs(std::uint16_t rate_hz);

enum class ReadStatus : std::uint8_t {
  kOk = 0,
  kTimeout,       ///< no MTData2 within the timeout
  kDeviceGone,    ///< the port reported the device gone: close and reopen
  kIoError,       ///< another I/O error (see last_error())
  kDeviceError,   ///< the device sent an Error message (last_device_error())
  kNotOpen,
};
const char* to_string(ReadStatus status) noexcept;

/// One MTData2 sample with the host's CLOCK_MONOTONIC time of the read that completed it.
struct MtiSample {
  MtData2Sample data;
  std::uint64_t receive_ns = 0;
};

struct MtiCounters {
  ParserCounters parser;           ///< of the current and every earlier connection
  std::uint64_t samples_ok = 0;
  std::uint64_t samples_dropped = 0;    ///< packet counter gaps (wrap-aware)
  std::uint64_t counter_repeats = 0;    ///< a packet counter equal to the previous one
  std::uint64_t corrupt_packets = 0;    ///< MTData2 whose items do not fit (decode kCorrupt)
  std::uint64_t unknown_items = 0;      ///< MTData2 items skipped by their size
  std::uint64_t device_errors = 0;      ///< Error messages received
  std::uint64_t other_messages = 0;     ///< frames of another MID while measuring (ignored)
  std::uint64_t wakeups_answered = 0;
};

class MtiDevice {
 public:
  /// Validates the configuration (std::invalid_argument naming the value); does not open.
  explicit MtiDevice(MtiDeviceConfig config);

  /// Opens the port. Throws DeviceError (device_gone when it does not exist or went away) or
  /// std::invalid_argument (baud rate).
  void open();
  /// GoToConfig (retried; a device still streaming MTData2 is fine), ReqDID, SetOutputConfiguration
  /// with `outputs`, GoToMeasurement, each acknowledged within ack_timeout. Throws DeviceError with
  /// the step and, for an Error reply, the code's text.
  void configure(const std::vector<OutputSetting>& outputs);
  void close() noexcept;
  bool is_open() const noexcept { return port_.has_value() && port_->is_open(); }

  /// The next MTData2 sample within `timeout`. Real-time path: noexcept, no allocation.
  ReadStatus read_sample(std::chrono::nanoseconds timeout, MtiSample& out) noexcept;

  const MtiCounters& counters() const noexcept;
  std::optional<std::uint32_t> device_id() const noexcept { return device_id_; }
  ErrorMessage last_device_error() const noexcept { return last_device_error_; }
  /// errno text of the last I/O failure.
  std::string last_error() const;
  const MtiDeviceConfig& config() const noexcept { return config_; }

 private:
  enum class Wait : std::uint8_t { kFrame, kTimeout, kGone, kIoError };
  Wait next_frame(std::chrono::steady_clock::time_point deadline, Frame& frame) noexcept;
  void send(const std::vector<std::uint8_t>& bytes, const char* step);
  // Waits for `ack_mid`; an Error -> DeviceError; false on timeout.
  bool await_ack(std::uint8_t ack_mid, const char* step, std::vector<std::uint8_t>* ack_payload);
  void handle_measurement_frame(const Frame& frame, MtiSample& out, bool& got) noexcept;

  MtiDeviceConfig config_;
  std::optional<SerialPort> port_;
  FrameParser parser_;
  std::array<std::uint8_t, 4096> rx_{};
  std::size_t rx_begin_ = 0, rx_end_ = 0;
  std::uint64_t rx_time_ns_ = 0;
  mutable MtiCounters counters_;
  ParserCounters parser_base_;   // parser counters of earlier connections
  std::optional<std::uint32_t> device_id_;
  ErrorMessage last_device_error_;
  bool have_counter_ = false;
  std::uint16_t last_counter_ = 0;
};

}  // namespace cdcr::xbus
