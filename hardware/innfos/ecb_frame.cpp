#include "hardware/innfos/ecb_frame.hpp"

namespace cdcr::innfos {

std::uint16_t ecb_crc16(std::span<const std::uint8_t> data) noexcept {
  // Bitwise form of the page's table-driven CRC16_1 (the tables are Modbus CRC-16's).
  std::uint16_t crc = 0xFFFF;
  for (const std::uint8_t b : data) {
    crc ^= b;
    for (int i = 0; i < 8; ++i) crc = (crc & 1) ? static_cast<std::uint16_t>((crc >> 1) ^ 0xA001) : crc >> 1;
  }
  // CRC16_1 returns (chCRCHi << 8) | chCRCLo where chCRCHi is Modbus' low byte.
  return static_cast<std::uint16_t>((crc << 8) | (crc >> 8));
}

std::size_t encode_ecb(const Message& m, std::span<std::uint8_t> out) noexcept {
  if (m.length > kMaxParams) return 0;
  const std::size_t size = 6 + m.length + (m.length > 0 ? 2 : 0);
  if (out.size() < size) return 0;
  out[0] = kEcbHeader;
  out[1] = m.address;
  out[2] = m.command;
  out[3] = 0;
  out[4] = m.length;
  for (int i = 0; i < m.length; ++i) out[5 + i] = m.params[i];
  std::size_t n = 5 + m.length;
  if (m.length > 0) {
    const std::uint16_t crc = ecb_crc16(std::span<const std::uint8_t>(m.params.data(), m.length));
    out[n++] = static_cast<std::uint8_t>(crc >> 8);
    out[n++] = static_cast<std::uint8_t>(crc);
  }
  out[n++] = kEcbTerminator;
  return n;
}

Message make_ecb_handshake() noexcept { return make_read(0x00, cmd::ecb_handshake); }

Status EcbParser::parse(std::span<const std::uint8_t> buf, Message& out, std::size_t& consumed) noexcept {
  consumed = buf.size();
  if (buf.size() < 6) {
    ++counters_.bad_length;
    return Status::bad_length;
  }
  if (buf[0] != kEcbHeader) {
    ++counters_.bad_header;
    return Status::bad_frame;
  }
  const std::size_t len = (std::size_t{buf[3]} << 8) | buf[4];
  if (len > kMaxParams) {
    ++counters_.bad_length;
    return Status::bad_length;
  }
  auto fill = [&](std::size_t frame_size) {
    out = Message{};
    out.address = buf[1];
    out.command = buf[2];
    out.length = static_cast<std::uint8_t>(len);
    for (std::size_t i = 0; i < len; ++i) out.params[i] = buf[5 + i];
    consumed = frame_size;
    ++counters_.frames;
  };
  if (len == 0) {
    if (buf[5] != kEcbTerminator) {
      ++counters_.bad_terminator;
      return Status::bad_frame;
    }
    fill(6);
    return Status::ok;
  }
  const std::size_t with_crc = 8 + len;
  if (buf.size() >= with_crc && buf[with_crc - 1] == kEcbTerminator) {
    const std::uint16_t crc = ecb_crc16(buf.subspan(5, len));
    const std::uint16_t got = static_cast<std::uint16_t>((buf[5 + len] << 8) | buf[6 + len]);
    if (crc == got) {
      fill(with_crc);
      return Status::ok;
    }
    // A no-CRC frame followed by another frame can also put 0xED there: only then is it not a CRC error.
    const bool next_frame = buf.size() > 6 + len && buf[5 + len] == kEcbTerminator && buf[6 + len] == kEcbHeader;
    if (require_crc_ || !next_frame) {
      ++counters_.bad_crc;
      return Status::bad_frame;
    }
  }
  const std::size_t without_crc = 6 + len;
  if (!require_crc_ && buf.size() >= without_crc && buf[without_crc - 1] == kEcbTerminator &&
      (buf.size() == without_crc || buf[without_crc] == kEcbHeader)) {
    fill(without_crc);
    ++counters_.frames_without_crc;
    return Status::ok;
  }
  if (buf.size() < with_crc) {
    ++counters_.bad_length;
    return Status::bad_length;
  }
  ++counters_.bad_terminator;
  return Status::bad_frame;
}

}  // namespace cdcr::innfos
