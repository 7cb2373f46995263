#include "hardware/innfos/innfos_protocol.hpp"

#include <cmath>
#include <limits>

namespace cdcr::innfos {

const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::ok: return "ok";
    case Status::out_of_range: return "out of range";
    case Status::bad_length: return "bad length";
    case Status::bad_frame: return "bad frame";
    case Status::unknown_command: return "unknown command";
    case Status::timeout: return "timeout";
    case Status::error: return "error";
  }
  return "?";
}

const char* alarm::name(std::uint32_t bits) noexcept {
  if (bits == 0) return "none";
  const std::uint32_t bit = bits & (~bits + 1);
  switch (bit) {
    case over_voltage: return "over-voltage (>45 V)";
    case under_voltage: return "under-voltage (<15 V)";
    case stall: return "stall";
    case over_temperature: return "over-temperature";
    case parameter_rw: return "parameter read/write";
    case multiturn_count: return "multi-turn count (battery)";
    case inverter_temp_sensor: return "inverter temperature sensor";
    case can_communication: return "CAN communication";
    case motor_temp_sensor: return "motor temperature sensor";
    case step_too_large: return "step too large";
    case drv_protection: return "DRV protection";
    case encoder: return "encoder";
    default: return "unknown";
  }
}

bool operator==(const Message& a, const Message& b) noexcept {
  if (a.address != b.address || a.command != b.command || a.length != b.length) return false;
  for (int i = 0; i < a.length && i < kMaxParams; ++i)
    if (a.params[i] != b.params[i]) return false;
  return true;
}

Status to_can(const Message& m, CanFrame& out) noexcept {
  if (m.length > 7) return Status::bad_length;
  out = CanFrame{};
  out.id = m.address;
  out.dlc = static_cast<std::uint8_t>(1 + m.length);
  out.data[0] = m.command;
  for (int i = 0; i < m.length; ++i) out.data[1 + i] = m.params[i];
  return Status::ok;
}

Status from_can(const CanFrame& f, Message& out) noexcept {
  // The protocol uses 8 of the 11 id bits (the address); anything above is not ours.
  if (f.id > 0xFF || f.dlc < 1 || f.dlc > 8) return Status::bad_frame;
  out = Message{};
  out.address = static_cast<std::uint8_t>(f.id);
  out.command = f.data[0];
  out.length = static_cast<std::uint8_t>(f.dlc - 1);
  for (int i = 0; i < out.length; ++i) out.params[i] = f.data[1 + i];
  return Status::ok;
}

namespace {
template <class Int>
Status to_iq(double value, int q, Int& out) noexcept {
  if (!std::isfinite(value)) return Status::out_of_range;
  const double scaled = std::nearbyint(std::ldexp(value, q));
  if (scaled < static_cast<double>(std::numeric_limits<Int>::min()) ||
      scaled > static_cast<double>(std::numeric_limits<Int>::max()))
    return Status::out_of_range;
  out = static_cast<Int>(scaled);
  return Status::ok;
}

void put_i32(Message& m, std::int32_t v) noexcept {
  const auto u = static_cast<std::uint32_t>(v);
  m.length = 4;
  m.params[0] = static_cast<std::uint8_t>(u >> 24);
  m.params[1] = static_cast<std::uint8_t>(u >> 16);
  m.params[2] = static_cast<std::uint8_t>(u >> 8);
  m.params[3] = static_cast<std::uint8_t>(u);
}

Message with_byte(std::uint8_t address, std::uint8_t command, std::uint8_t byte) noexcept {
  Message m;
  m.address = address;
  m.command = command;
  m.length = 1;
  m.params[0] = byte;
  return m;
}

Status make_iq24_setpoint(std::uint8_t address, std::uint8_t command, double value, double limit,
                          Message& out) noexcept {
  if (!std::isfinite(value) || std::abs(value) > limit) return Status::out_of_range;
  std::int32_t raw = 0;
  if (const Status s = to_iq24(value, raw); s != Status::ok) return s;
  out = Message{};
  out.address = address;
  out.command = command;
  put_i32(out, raw);
  return Status::ok;
}
}  // namespace

Status to_iq24(double value, std::int32_t& out) noexcept { return to_iq(value, 24, out); }
double from_iq24(std::int32_t raw) noexcept { return std::ldexp(static_cast<double>(raw), -24); }
Status to_iq8(double value, std::int16_t& out) noexcept { return to_iq(value, 8, out); }
double from_iq8(std::int16_t raw) noexcept { return std::ldexp(static_cast<double>(raw), -8); }

Message make_read(std::uint8_t address, std::uint8_t command) noexcept {
  Message m;
  m.address = address;
  m.command = command;
  return m;
}
Message make_heartbeat(std::uint8_t address) noexcept { return make_read(address, cmd::heartbeat); }
Message make_enable(std::uint8_t address, bool enable) noexcept {
  return with_byte(address, cmd::enable, enable ? 0x01 : 0x00);
}
Message make_mode(std::uint8_t address, Mode mode) noexcept {
  return with_byte(address, cmd::set_mode, static_cast<std::uint8_t>(mode));
}
Message make_clear_alarm(std::uint8_t address) noexcept { return make_read(address, cmd::clear_alarm); }
Message make_read_alarm(std::uint8_t address) noexcept { return make_read(address, cmd::read_alarm); }

// Current and speed setpoints are fractions in [-1, 1] (protocol pages, notes under Fig. 5); the position is
// in revolutions over the whole IQ24 range (127.99999994 is the largest IQ24 value).
Status make_current(std::uint8_t address, double fraction, Message& out) noexcept {
  return make_iq24_setpoint(address, cmd::set_current, fraction, 1.0, out);
}
Status make_speed(std::uint8_t address, double fraction, Message& out) noexcept {
  return make_iq24_setpoint(address, cmd::set_speed, fraction, 1.0, out);
}
Status make_position(std::uint8_t address, double position_rev, Message& out) noexcept {
  return make_iq24_setpoint(address, cmd::set_position, position_rev, 128.0, out);
}

std::int32_t params_i32(const Message& m) noexcept {
  const std::uint32_t u = (std::uint32_t{m.params[0]} << 24) | (std::uint32_t{m.params[1]} << 16) |
                          (std::uint32_t{m.params[2]} << 8) | std::uint32_t{m.params[3]};
  return static_cast<std::int32_t>(u);
}
std::uint16_t params_u16(const Message& m) noexcept {
  return static_cast<std::uint16_t>((m.params[0] << 8) | m.params[1]);
}

Message make_ack(std::uint8_t address, std::uint8_t command, bool success) noexcept {
  return with_byte(address, command, success ? 0x01 : 0x00);
}
Message make_iq24_reply(std::uint8_t address, std::uint8_t command, std::int32_t raw) noexcept {
  Message m = make_read(address, command);
  put_i32(m, raw);
  return m;
}
Message make_u16_reply(std::uint8_t address, std::uint8_t command, std::uint16_t raw) noexcept {
  Message m = make_read(address, command);
  m.length = 2;
  m.params[0] = static_cast<std::uint8_t>(raw >> 8);
  m.params[1] = static_cast<std::uint8_t>(raw);
  return m;
}

Status decode_reply(const Message& m, double current_full_scale_A, Reply& out) noexcept {
  out = Reply{};
  out.address = m.address;
  out.command = m.command;
  switch (m.command) {
    case cmd::heartbeat:
    case cmd::enable:
    case cmd::set_mode:
    case cmd::clear_alarm:
    case cmd::ecb_handshake:
    case cmd::read_enabled:
      if (m.length != 1) return Status::bad_length;
      out.success = m.params[0] == 0x01;
      out.value = m.params[0];
      return Status::ok;
    case cmd::read_mode:
      if (m.length != 1) return Status::bad_length;
      out.success = true;
      out.value = m.params[0];
      return Status::ok;
    case cmd::read_current:
    case cmd::read_speed:
    case cmd::read_position: {
      if (m.length != 4) return Status::bad_length;
      const double v = from_iq24(params_i32(m));
      out.success = true;
      out.value = m.command == cmd::read_current ? v * current_full_scale_A
                  : m.command == cmd::read_speed ? v * kSpeedFullScale_rpm
                                                 : v;
      return Status::ok;
    }
    case cmd::read_current_scale:
      if (m.length != 2) return Status::bad_length;
      out.success = true;
      out.value = from_iq8(static_cast<std::int16_t>(params_u16(m)));
      return Status::ok;
    case cmd::read_alarm:
      if (m.length != 2) return Status::bad_length;
      out.success = true;
      out.alarm_bits = params_u16(m);
      return Status::ok;
    case cmd::ecb_query:
      if (m.length != 4) return Status::bad_length;
      out.success = true;
      out.value = static_cast<double>(static_cast<std::uint32_t>(params_i32(m)));  // serial number
      return Status::ok;
    default:
      return Status::unknown_command;
  }
}

}  // namespace cdcr::innfos
