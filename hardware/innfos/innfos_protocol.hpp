#pragma once
/// @file
/// The INNFOS actuator protocol (innfos wiki, CAN_Communication_Protocol and Ethernet_Communication_Protocol,
/// see docs/hardware_motors.md): a message is {device address, command byte, big-endian parameters}; on CAN
/// the id is the address and data[0] the command; through the ECB gateway the same message is framed as in
/// ecb_frame.hpp. Values are IQ24 (value * 2^24 in an int32) or IQ8 (value * 2^8 in an int16); current and
/// speed are fractions of full scale. Everything here is noexcept and allocation-free.

#include <array>
#include <cstdint>

namespace cdcr::innfos {

/// Result of a codec or transport operation (no exceptions on per-cycle paths).
enum class Status : std::uint8_t {
  ok,
  out_of_range,     ///< a value outside the IQ format's or the command's range (nothing sent)
  bad_length,       ///< a frame or message whose length does not fit the command
  bad_frame,        ///< framing error (header, terminator, CRC, CAN id)
  unknown_command,  ///< a reply whose command this decoder does not know
  timeout,
  error,
};
const char* to_string(Status s) noexcept;

/// Command bytes used here (Appendix A of both protocol pages).
namespace cmd {
inline constexpr std::uint8_t heartbeat = 0x00;       ///< "shake hands": reply 0x01, used as the heartbeat
inline constexpr std::uint8_t ecb_query = 0x02;       ///< ECB only: every actuator answers id + serial
inline constexpr std::uint8_t read_current = 0x04;    ///< IQ24 fraction of the current full scale
inline constexpr std::uint8_t read_speed = 0x05;      ///< IQ24 fraction of 6000 rpm
inline constexpr std::uint8_t read_position = 0x06;   ///< IQ24 revolutions
inline constexpr std::uint8_t set_mode = 0x07;        ///< 1 byte (Mode), reply 0x01 / 0x00
inline constexpr std::uint8_t set_current = 0x08;     ///< IQ24 fraction, no reply
inline constexpr std::uint8_t set_speed = 0x09;       ///< IQ24 fraction, no reply
inline constexpr std::uint8_t set_position = 0x0A;    ///< IQ24 revolutions, no reply
inline constexpr std::uint8_t enable = 0x2A;          ///< 1 byte: 0x01 enable / 0x00 disable, reply 0x01 / 0x00
inline constexpr std::uint8_t read_enabled = 0x2B;    ///< reply 0x01 enabled / 0x00 disabled
inline constexpr std::uint8_t ecb_handshake = 0x44;   ///< ECB only, to address 0: reply 0x01
inline constexpr std::uint8_t read_current_scale = 0x53;  ///< IQ8 amperes (ECB page, read command 2)
inline constexpr std::uint8_t read_mode = 0x55;       ///< reply: the Mode byte
inline constexpr std::uint8_t clear_alarm = 0xFE;     ///< reply 0x01 / 0x00
inline constexpr std::uint8_t read_alarm = 0xFF;      ///< reply: 16 alarm bits (Appendix C)
}  // namespace cmd

/// Operating modes (Appendix B).
enum class Mode : std::uint8_t { current = 1, speed = 2, position = 3, trapezoid_position = 6, trapezoid_speed = 7,
                                 homing = 8 };

/// Alarm bits of command 0xFF (Appendix C of the Ethernet page; several may be set at once).
namespace alarm {
inline constexpr std::uint32_t over_voltage = 0x0001;       ///< supply above 45 V
inline constexpr std::uint32_t under_voltage = 0x0002;      ///< supply below 15 V
inline constexpr std::uint32_t stall = 0x0004;              ///< high current without motion for long
inline constexpr std::uint32_t over_temperature = 0x0008;
inline constexpr std::uint32_t parameter_rw = 0x0010;
inline constexpr std::uint32_t multiturn_count = 0x0020;    ///< internal battery low
inline constexpr std::uint32_t inverter_temp_sensor = 0x0040;
inline constexpr std::uint32_t can_communication = 0x0080;
inline constexpr std::uint32_t motor_temp_sensor = 0x0100;
inline constexpr std::uint32_t step_too_large = 0x0200;     ///< position step > 1 R / speed step > 600 rpm
inline constexpr std::uint32_t drv_protection = 0x0400;
inline constexpr std::uint32_t encoder = 0x0800;
/// Name of the lowest set bit of `bits` ("none" for 0, "unknown" for a bit not in the table).
const char* name(std::uint32_t bit) noexcept;
}  // namespace alarm

/// Speed full scale of every INNFOS actuator (IQ24 1.0 <-> 6000 rpm, both protocol pages).
inline constexpr double kSpeedFullScale_rpm = 6000.0;
/// Full range of phase current of the QDD NU80-6 (innfos wiki, QDD-NU80-6_v3_3: "Full range of phase current
/// 33A"); the protocol pages say the IQ24 current is a fraction of this full scale.
inline constexpr double kNu80CurrentFullScale_A = 33.0;
inline constexpr int kMaxParams = 8;

/// One protocol message: device address (0 = broadcast), command byte, `length` parameter bytes.
struct Message {
  std::uint8_t address = 0;
  std::uint8_t command = 0;
  std::uint8_t length = 0;
  std::array<std::uint8_t, kMaxParams> params{};
};
bool operator==(const Message& a, const Message& b) noexcept;

/// A classic CAN 2.0A frame as on the wire (SocketCAN's struct can_frame carries the same fields).
struct CanFrame {
  std::uint32_t id = 0;
  std::uint8_t dlc = 0;
  std::array<std::uint8_t, 8> data{};
};

/// Message -> CAN frame: id = address, data[0] = command, data[1..] = parameters (bad_length if > 7).
Status to_can(const Message& m, CanFrame& out) noexcept;
/// CAN frame -> message (bad_frame for an id above 0xFF or an empty frame).
Status from_can(const CanFrame& f, Message& out) noexcept;

// IQ conversions: value * 2^Q rounded to nearest; out of the format's range -> out_of_range, `out` untouched.
Status to_iq24(double value, std::int32_t& out) noexcept;
double from_iq24(std::int32_t raw) noexcept;
Status to_iq8(double value, std::int16_t& out) noexcept;
double from_iq8(std::int16_t raw) noexcept;

// Builders (requests). Setpoints outside [-1, 1] of full scale (or the IQ24 position range) -> out_of_range.
Message make_read(std::uint8_t address, std::uint8_t command) noexcept;  ///< any request without parameters
Message make_heartbeat(std::uint8_t address) noexcept;
Message make_enable(std::uint8_t address, bool enable) noexcept;
Message make_mode(std::uint8_t address, Mode mode) noexcept;
Message make_clear_alarm(std::uint8_t address) noexcept;
Message make_read_alarm(std::uint8_t address) noexcept;
Status make_current(std::uint8_t address, double fraction_of_full_scale, Message& out) noexcept;
Status make_speed(std::uint8_t address, double fraction_of_full_scale, Message& out) noexcept;
Status make_position(std::uint8_t address, double position_rev, Message& out) noexcept;

/// A decoded reply, values in SI-like units as the device reports them (device side, before any gear ratio).
struct Reply {
  std::uint8_t address = 0;
  std::uint8_t command = 0;
  bool success = false;        ///< acknowledgements (heartbeat, enable, mode, clear alarm, handshake): 0x01
  double value = 0.0;          ///< current_A, speed_rpm, position_rev, current scale A, or the mode byte
  std::uint32_t alarm_bits = 0;
};
/// Decodes a reply of the commands in `cmd` (the value of read_current needs the current full scale).
Status decode_reply(const Message& m, double current_full_scale_A, Reply& out) noexcept;

// Helpers for the emulator and tests: parameter payloads of replies.
Message make_ack(std::uint8_t address, std::uint8_t command, bool success) noexcept;
Message make_iq24_reply(std::uint8_t address, std::uint8_t command, std::int32_t raw) noexcept;
Message make_u16_reply(std::uint8_t address, std::uint8_t command, std::uint16_t raw) noexcept;
std::int32_t params_i32(const Message& m) noexcept;  ///< big-endian int32 of params[0..3]
std::uint16_t params_u16(const Message& m) noexcept;  ///< big-endian uint16 of params[0..1]

}  // namespace cdcr::innfos
