#pragma once
/// @file
/// A device emulator for rehearsal and tests: N INNFOS drives behind an ECB gateway, served over UDP on
/// loopback in ECB framing and, optionally, on a SocketCAN interface. Written from the public protocol pages (docs/hardware_motors.md), NOT checked
/// against a device. Model per drive (output side): J dω/dt = kt·I − b·ω, I = the commanded current while
/// enabled in current mode without an alarm, else 0; the device reports gear_ratio x the output revolutions.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hardware/innfos/ecb_frame.hpp"
#include "hardware/innfos/innfos_protocol.hpp"

namespace cdcr::innfos {

struct EmulatorConfig {
  std::vector<int> addresses{1, 2, 3, 4};
  std::string host = "127.0.0.1";  ///< loopback only: the emulator is no network service
  int port = 0;                    ///< 0: ephemeral (see Emulator::port())
  double current_full_scale_A = kNu80CurrentFullScale_A;
  double torque_constant_Nm_per_A = 0.6;
  double gear_ratio = 6.0;
  double inertia_kgm2 = 0.002;     ///< output side, spool and cable lumped
  double damping_Nms = 0.05;
  bool ack_without_crc = true;     ///< one-byte replies in the page's form (EE 06 07 00 01 01 ED)
};

struct EmulatedDrive {
  int address = 0;
  bool enabled = false;
  std::uint8_t mode = 0;                ///< 0 until set (the device's power-on mode is not documented)
  double current_fraction = 0.0;        ///< last current setpoint (IQ24 fraction of full scale)
  double position_rev = 0.0;            ///< device side, as reported
  double speed_rpm = 0.0;               ///< device side, as reported
  std::uint16_t alarm = 0;
  std::uint64_t current_setpoints = 0;  ///< 0x08 frames received
  std::uint64_t ignored_setpoints = 0;  ///< received while disabled, not in current mode, or in alarm
  std::uint64_t requests = 0;
};

class Emulator {
 public:
  explicit Emulator(EmulatorConfig config);
  ~Emulator();
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;

  /// Binds the UDP socket (throws std::runtime_error) and starts the serving thread.
  void start();
  /// Also (or instead) serves a SocketCAN interface (vcan0, ...) with the same drives: a second thread.
  /// Throws std::runtime_error naming the interface.
  void start_can(const std::string& interface_name);
  /// Stops and joins the threads (idempotent).
  void stop();
  int port() const noexcept { return port_; }

  EmulatedDrive drive(int address) const;        ///< a copy (throws std::out_of_range for an unknown address)
  void set_position(int address, double position_rev);
  void inject_alarm(int address, std::uint16_t bits);
  /// "Gateway dropped": requests are still read but nothing is answered (nor are setpoints applied).
  void set_dropped(bool dropped) noexcept { dropped_ = dropped; }
  /// Replies with data go out with their CRC inverted (a corrupting link).
  void set_corrupt_crc(bool corrupt) noexcept { corrupt_crc_ = corrupt; }
  std::uint64_t bad_frames() const;

  /// The protocol without sockets: the replies to `request` (0 to addresses.size() of them).
  std::size_t handle(const Message& request, std::array<Message, 16>& replies);
  /// Advances the model by dt_s.
  void advance(double dt_s);

 private:
  EmulatedDrive* find(int address);
  void serve();
  void serve_can(int fd);
  void advance_to_now();

  EmulatorConfig config_;
  std::vector<EmulatedDrive> drives_;
  std::vector<double> omega_radps_;
  mutable std::mutex mutex_;
  EcbParser parser_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> running_{false};
  std::atomic<bool> dropped_{false};
  std::atomic<bool> corrupt_crc_{false};
  std::thread thread_;
  std::atomic<bool> can_running_{false};
  std::thread can_thread_;
  int can_fd_ = -1;
  std::chrono::steady_clock::time_point last_advance_ = std::chrono::steady_clock::now();
};

}  // namespace cdcr::innfos
