#pragma once
/// @file
/// The four INNFOS drives of the rig, as the motor bridge's hardware backend uses them once per control
/// cycle: enable in current mode, torque setpoints -> current setpoints, position/speed/current read back,
/// heartbeat and alarm supervision, disable on shutdown and e-stop (docs/hardware_motors.md).

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "hardware/innfos/transport.hpp"
#include "config/rate_limit.hpp"

namespace cdcr::innfos {

/// Section `hardware:` of motor_bridge.
struct MotorGroupConfig {
  std::string transport = "udp";                     ///< udp | socketcan
  std::string gateway_host = "192.168.1.30";         ///< ECB factory address (Ethernet page)
  int gateway_port = 2000;
  std::string can_interface = "can0";
  std::array<int, 4> addresses{1, 2, 3, 4};          ///< device ids of cables 0..3 (distinct, 1..254)
  std::array<int, 4> direction{1, 1, 1, 1};          ///< +1/-1: positive output angle winds the cable in
  std::array<double, 4> zero_position_rev{};         ///< device position (revolutions as reported) at rest
  double gear_ratio = 6.0;                           ///< device revolutions per output revolution (unverified)
  double torque_constant_Nm_per_A = 0.6;             ///< output side (QDD-NU80-6: 19.8 N m peak = 33 A x 0.6)
  double current_full_scale_A = kNu80CurrentFullScale_A;  ///< IQ24 1.0 <-> this current
  double max_current_A = 10.0;                       ///< setpoints beyond it are clamped, counted (6 N m)
  double heartbeat_period_s = 0.05;
  double heartbeat_timeout_s = 0.2;                  ///< also the position-reply timeout (encoder stale)
  double alarm_poll_period_s = 0.1;
  double feedback_period_s = 0.0;                    ///< reads at most this often (0: every poll)
  double response_timeout_s = 0.1;                   ///< configuration step replies
  double handshake_timeout_s = 0.5;                  ///< ECB handshake at open

  /// Its keys (config/archive.hpp): config::read_params<MotorGroupConfig>(section) reads them (the
  /// section motor_bridge.hardware, bounds included), print_params prints them.
  template <class Archive>
  void serialize(Archive& a) {
    a.choice("transport", transport, {{"udp", "udp"}, {"socketcan", "socketcan"}},
             "udp: the ECB Ethernet gateway; socketcan: a CAN adapter (can_interface)");
    a.visit("gateway_host", gateway_host, "transport udp: the ECB's address (factory 192.168.1.30)");
    a.visit("gateway_port", gateway_port, "transport udp: the ECB's UDP port", 1, 65535);
    a.visit("can_interface", can_interface, "transport socketcan: the interface (bitrate 1000000)");
    a.visit("addresses", addresses, "device ids of cables 0..3, distinct, 1..254");
    a.visit("direction", direction, "+1/-1 per cable: positive output angle winds the cable in");
    a.visit("zero_position_rev", zero_position_rev, "device revolutions at the rest pose (cdcr-motor-tool read)");
    a.visit("gear_ratio", gear_ratio, "device revolutions per output revolution (unverified)", 1e-3, 1000.0);
    a.visit("torque_constant_Nm_per_A", torque_constant_Nm_per_A, "N m/A, output side (QDD-NU80-6: 0.6)", 1e-4,
            100.0);
    a.visit("current_full_scale_A", current_full_scale_A, "A at IQ24 1.0 (the drive's current scale)", 1e-3, 1000.0);
    a.visit("max_current_A", max_current_A, "A, setpoints beyond it are clamped and counted", 0.0,
            current_full_scale_A);
    a.visit("heartbeat_period_s", heartbeat_period_s, "s between heartbeats to each drive", 1e-3, 10.0);
    a.visit("heartbeat_timeout_s", heartbeat_timeout_s, "s, a drive silent this long is a drive fault (> period)",
            1e-3, 60.0);
    a.visit("alarm_poll_period_s", alarm_poll_period_s, "s between alarm reads", 1e-3, 60.0);
    a.visit("feedback_period_s", feedback_period_s,
            "s, position/speed/current reads at most this often (0: every cycle)", 0.0, 1.0);
    a.visit("response_timeout_s", response_timeout_s, "s, a configuration step's reply", 1e-3, 10.0);
    a.visit("handshake_timeout_s", handshake_timeout_s, "s, the ECB handshake at open", 1e-3, 60.0);
  }
  /// What the bounds above cannot say (each list entry, distinct addresses, the heartbeat timeout
  /// above its period). Throws std::invalid_argument "section.key = value ..."; `section` names the
  /// keys in the message.
  void validate(std::string_view section = "motor_bridge.hardware") const;
};

/// Opens the transport the configuration names (the ECB handshake included). Throws std::runtime_error.
std::unique_ptr<Transport> open_transport(const MotorGroupConfig& config);

/// One cable's drive, output side, direction applied.
struct DriveFeedback {
  double angle_rad = 0.0;    ///< from the rest pose (zero_position_rev)
  double speed_radps = 0.0;
  double torque_Nm = 0.0;    ///< measured current x torque constant
};

class MotorGroup {
 public:
  struct Counters {
    std::uint64_t replies = 0;
    std::uint64_t bad_replies = 0;           ///< wrong length, unknown command
    std::uint64_t bad_frames = 0;            ///< rejected by the transport's framing (CRC, terminator, ...)
    std::uint64_t unknown_address = 0;       ///< replies from a device not in the group
    std::uint64_t send_errors = 0;
    std::uint64_t timeouts = 0;              ///< position replies missing past the timeout (per onset)
    std::uint64_t clamps = 0;                ///< current setpoints clamped at max_current_A
    std::uint64_t rejected_setpoints = 0;    ///< not finite, or not encodable (nothing sent)
    std::uint64_t commands_while_disabled = 0;
    std::uint64_t heartbeat_losses = 0;      ///< onsets of a missing heartbeat
    std::uint64_t alarms = 0;                ///< onsets of a non-zero alarm code
    std::uint64_t failed_acks = 0;           ///< disable/enable replies missing or 0x00
  };

  /// Not RT. Throws std::invalid_argument for a bad configuration (duplicate address, ...).
  MotorGroup(std::unique_ptr<Transport> transport, const MotorGroupConfig& config);
  /// Disables every drive (best effort) and logs.
  ~MotorGroup();
  MotorGroup(const MotorGroup&) = delete;
  MotorGroup& operator=(const MotorGroup&) = delete;

  /// Not RT. Heartbeat each drive, read its alarm (a set alarm throws: clear it deliberately with
  /// cdcr-motor-tool clear-alarms), enable, mode = current, current 0, first feedback read; verifies every
  /// reply; throws std::runtime_error naming the drive (address) and what failed, after disabling every
  /// drive again. Clears the latched faults of lost heartbeats (the drives were checked again).
  void enable_current_mode();
  /// Current 0 and disable every drive, waiting up to response_timeout_s for the acknowledgements (missing
  /// ones counted and logged). Idempotent.
  void disable_all() noexcept;
  /// Current 0 and disable to every drive, sent only: nothing read, none of this group's state or
  /// counters touched. For a watchdog's thread while the loop that owns this group is hung
  /// (dds::WaitLoop::set_hang_hook), so the drives do not keep the last current with nobody
  /// commanding them; the process ends right after. Beside the hung thread it is as safe as the
  /// transport's send (SocketCAN, UDP: one write(2) a frame; the transport's own send counters may
  /// race with a send of the hung thread). A frame the bus refuses is not sent again.
  void emergency_disable() const noexcept;
  bool enabled() const noexcept { return enabled_; }

  /// RT, once per cycle; now_ns on CLOCK_MONOTONIC (std::chrono::steady_clock). Drains the replies, updates
  /// feedback / heartbeat / alarm state, sends the reads (position, speed, current) and, when due, heartbeat
  /// and alarm reads. Non-blocking, no allocation.
  void poll(std::uint64_t now_ns) noexcept;
  /// RT: output torque -> current setpoint (torque / torque constant, direction applied, clamped at
  /// max_current_A, counted); no-op (counted) while disabled.
  void command_torque(const std::array<double, 4>& torque_Nm) noexcept;

  const std::array<DriveFeedback, 4>& feedback() const noexcept { return feedback_; }
  /// Per cable c, bits << (8*c): 0x4 MOTOR_DRIVE_FAULT (alarm, or heartbeat missing for heartbeat_timeout_s;
  /// a heartbeat lost while enabled latches it until enable_current_mode()),
  /// 0x10 MOTOR_ENCODER_STALE (no position reply within heartbeat_timeout_s).
  std::uint32_t fault_flags() const noexcept;
  std::uint32_t alarm_code(int cable) const noexcept;
  /// Current setpoint last sent to cable c, amperes at the device (direction applied).
  double commanded_current_A(int cable) const noexcept;
  const Counters& counters() const noexcept { return counters_; }
  const MotorGroupConfig& config() const noexcept { return config_; }
  Transport& transport() noexcept { return *transport_; }

  static constexpr std::uint32_t kDriveFault = 0x4;      // = MOTOR_DRIVE_FAULT (idl/cdcr_msgs.idl)
  static constexpr std::uint32_t kEncoderStale = 0x10;   // = MOTOR_ENCODER_STALE
  static constexpr int kMaxRepliesPerPoll = 256;

 private:
  struct Drive {
    std::uint8_t address = 0;
    double position_rev = 0.0, speed_rpm = 0.0, current_A = 0.0;
    std::uint64_t last_heartbeat_ns = 0, last_position_ns = 0;  // 0: never
    bool heartbeat_lost = true, stale = true;
    bool fault_latched = false;   // heartbeat lost while enabled: a fault until enabled again
    std::uint32_t alarm = 0;
    double commanded_A = 0.0;
    // Acknowledgement of the last configuration request (command byte, success) seen by dispatch().
    std::uint8_t ack_command = 0xFF;
    bool ack_seen = false, ack_success = false;
  };

  int index_of(std::uint8_t address) const noexcept;
  /// False for an undecodable reply (counted) or a heartbeat that did not say success.
  bool dispatch(const Message& m, std::uint64_t now_ns) noexcept;
  void enable_each();
  void update_feedback(int c) noexcept;
  void send_counted(const Message& m) noexcept;
  bool request_ack(int c, const Message& request, double timeout_s) noexcept;
  void read_blocking(int c, std::uint8_t command, const char* what);

  std::unique_ptr<Transport> transport_;
  MotorGroupConfig config_;
  std::array<Drive, 4> drives_{};
  std::array<DriveFeedback, 4> feedback_{};
  Counters counters_;
  bool enabled_ = false;
  std::uint64_t next_heartbeat_ns_ = 0, next_alarm_ns_ = 0, next_feedback_ns_ = 0;
  std::uint64_t heartbeat_period_ns_, heartbeat_timeout_ns_, alarm_period_ns_, feedback_period_ns_;
  RateLimit log_limit_{1'000'000'000};
};

}  // namespace cdcr::innfos
