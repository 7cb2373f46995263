#pragma once
/// @file
/// A fake MTi on a pseudo-terminal, written from the public protocol facts (hardware.md), for tests
/// and for rehearsing without the device: the driver opens the pty's slave through a symlink the
/// emulator owns. It answers GoToConfig, ReqDID, SetOutputConfiguration (an Error 0x21 for a rate
/// that does not divide its base rate) and GoToMeasurement, acknowledges a WakeUp ack, and streams
/// MTData2 of a still IMU (ENU: gravity on +z, optional noise) with the configured outputs, or the
/// raw bytes a test queued. It is not the device: what a real MTi-630 answers is unverified.

#include <atomic>
#include <condition_variable>
#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "hardware/xbus/messages.hpp"

namespace cdcr::xbus {

struct EmulatorOptions {
  std::string link_path;                ///< symlink to the pty slave (replaced if it exists)
  std::uint16_t base_rate_hz = 400;     ///< accepted output rates divide it
  std::uint16_t initial_rate_hz = 100;  ///< streams the default outputs at this rate from start()
  bool start_measuring = true;          ///< a powered-up MTi streams before anyone configures it
  std::uint32_t device_id = 0x06300001; ///< answered to ReqDID (an arbitrary value)
  double accel_noise_mps2 = 0.0;        ///< standard deviation of the white noise on each axis
  double gyro_noise_radps = 0.0;
  std::uint32_t seed = 1;
  double gravity_mps2 = 9.81;
  bool wakeup_before_config_ack = false; ///< sends a WakeUp (as after power-up) before the GoToConfig ack
};

struct EmulatorStats {
  std::uint64_t go_to_config = 0;
  std::uint64_t req_did = 0;
  std::uint64_t set_output_configuration = 0;
  std::uint64_t refused_configurations = 0;
  std::uint64_t go_to_measurement = 0;
  std::uint64_t wakeup_acks = 0;
  std::uint64_t packets_streamed = 0;     ///< generated MTData2 frames written
  std::uint64_t raw_chunks_written = 0;   ///< queued raw chunks written
  std::uint64_t connections = 0;          ///< ptys created
  std::uint64_t bytes_dropped = 0;        ///< not written: the driver did not read for ~20 ms
  bool measuring = false;
  std::uint16_t rate_hz = 0;
  std::uint16_t next_counter = 0;         ///< packet counter of the next generated packet
};

class MtiEmulator {
 public:
  /// Throws std::invalid_argument for an empty link path or a zero rate.
  explicit MtiEmulator(EmulatorOptions options);
  ~MtiEmulator();
  MtiEmulator(const MtiEmulator&) = delete;
  MtiEmulator& operator=(const MtiEmulator&) = delete;

  /// Creates the pty and the symlink and starts the device thread. Throws std::system_error.
  void start();
  void stop() noexcept;
  /// Unplugs: closes the master and removes the symlink (the driver sees EIO / POLLHUP, then ENOENT).
  void disconnect();
  /// Plugs in again: a new pty at the same symlink, in measurement mode with the last outputs.
  void reconnect();

  /// Bytes written, in order, one chunk per stream tick instead of a generated packet (while
  /// measuring), e.g. golden packets, garbage, broken frames.
  void queue_raw(std::vector<std::uint8_t> bytes);
  /// Bytes written at once, measuring or not.
  void write_now(std::vector<std::uint8_t> bytes);
  /// Holds (false) or resumes (true) the stream while measuring, without any message: a device whose
  /// samples stop for a moment.
  void set_streaming(bool streaming);
  /// The next generated packet's counter jumps by `n` (n packets lost on the way).
  void skip_counter(std::uint16_t n);
  std::size_t queued() const;

  EmulatorStats stats() const;
  std::vector<OutputSetting> outputs() const;
  /// The slave device of the current pty (empty while disconnected).
  std::string slave_path() const;

  /// The MTData2 payload of the still IMU for packet `counter` with `outputs` (no noise). Public for
  /// tests: the values the driver must decode.
  static std::vector<std::uint8_t> still_payload(const std::vector<OutputSetting>& outputs, std::uint16_t counter,
                                                 std::uint32_t sample_time_fine, std::uint16_t rate_hz,
                                                 double gravity_mps2, const double accel_noise[3],
                                                 const double gyro_noise[3], std::uint64_t packet_index);

 private:
  enum class Request : std::uint8_t { kNone, kDisconnect, kReconnect };
  void run() noexcept;
  void open_pty();
  void close_pty() noexcept;
  void handle(std::uint8_t mid, const std::vector<std::uint8_t>& payload);
  void write_bytes(const std::vector<std::uint8_t>& bytes) noexcept;
  void tick();
  void do_request(Request r);

  EmulatorOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  Request request_ = Request::kNone;
  bool paused_ = false;
  std::uint64_t requests_done_ = 0;
  int master_fd_ = -1;
  int slave_keep_fd_ = -1;   // keeps the master from seeing a hang-up while no driver is attached
  std::string slave_path_;
  std::deque<std::vector<std::uint8_t>> raw_queue_;
  std::vector<OutputSetting> outputs_;
  EmulatorStats stats_;
  std::uint32_t sample_time_fine_ = 0;
  std::chrono::steady_clock::time_point clock_origin_ = std::chrono::steady_clock::now();   ///< device time 0
  std::uint64_t packet_index_ = 0;
  std::mt19937 rng_;
};

}  // namespace cdcr::xbus
