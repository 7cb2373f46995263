#pragma once
/// @file
/// The ECB Ethernet gateway's framing (innfos wiki, Ethernet_Communication_Protocol):
/// `0xEE | address | command | length u16 BE | data | CRC16 | 0xED`, the CRC present only with data.
/// CRC16: the page's table-driven CRC16_1 (init 0xFF/0xFF, the Modbus tables) over the data bytes only;
/// its high-table byte is sent first, which is the Modbus CRC-16 (poly 0xA001 reflected, init 0xFFFF) sent
/// low byte first. Checked against the page's frames (EE 06 2A 00 01 01 7E 80 ED and others, see the tests).
/// The page's own replies with one data byte (EE 00 44 00 01 01 ED, EE 06 07 00 01 01 ED) carry no CRC:
/// the parser accepts that form (counted) unless told to be strict.

#include <cstddef>
#include <cstdint>
#include <span>

#include "hardware/innfos/innfos_protocol.hpp"

namespace cdcr::innfos {

inline constexpr std::uint8_t kEcbHeader = 0xEE;
inline constexpr std::uint8_t kEcbTerminator = 0xED;
/// Largest frame this code builds or accepts: 6 bytes of framing, CRC and kMaxParams data bytes.
inline constexpr std::size_t kEcbMaxFrame = 8 + kMaxParams;

/// CRC16 of the ECB page, as the 16-bit value whose high byte is sent first.
std::uint16_t ecb_crc16(std::span<const std::uint8_t> data) noexcept;

/// Writes the frame of `m` into `out`; returns its size, 0 if `out` is too small.
std::size_t encode_ecb(const Message& m, std::span<std::uint8_t> out) noexcept;

/// The ECB handshake `EE 00 44 00 00 ED` (send first; the gateway answers EE 00 44 00 01 01 ED).
Message make_ecb_handshake() noexcept;

/// Parses a stream of ECB frames (a UDP datagram may hold several), counting what it rejects.
class EcbParser {
 public:
  struct Counters {
    std::uint64_t frames = 0;
    std::uint64_t frames_without_crc = 0;  ///< accepted in the page's no-CRC reply form
    std::uint64_t bad_header = 0;
    std::uint64_t bad_terminator = 0;
    std::uint64_t bad_crc = 0;
    std::uint64_t bad_length = 0;          ///< truncated, or more data than kMaxParams
  };
  explicit EcbParser(bool require_crc = false) noexcept : require_crc_(require_crc) {}

  /// Parses one frame at the start of `buf`. Sets `consumed` to the bytes to skip: the frame's size on ok; on
  /// an error the rest of `buf` (a datagram is not resynchronised inside: the ECB sends whole frames).
  Status parse(std::span<const std::uint8_t> buf, Message& out, std::size_t& consumed) noexcept;
  const Counters& counters() const noexcept { return counters_; }

 private:
  bool require_crc_;
  Counters counters_;
};

}  // namespace cdcr::innfos
