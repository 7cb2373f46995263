#pragma once
/// @file
/// Xsens Xbus framing (MTi-600 series, e.g. the MTi-630): message ids, encoding a frame, and a
/// streaming parser that resynchronises on the preamble. Facts: ../shared/design/hardware.md and
/// Xsens' BSD-licensed XsMessage C code (xsmessage.c, as shipped in MRPT): preamble 0xFA, bus id
/// 0xFF, LEN 0xFF means a big-endian u16 length follows (payloads of 255 bytes and more), the bytes
/// from the bus id through the checksum sum to 0 modulo 256.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace cdcr::xbus {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kBusIdMaster = 0xFF;
inline constexpr std::uint8_t kExtendedLength = 0xFF;   ///< LEN value announcing a u16 length
inline constexpr std::size_t kMaxStandardPayload = 254;  ///< longer payloads use the extended length
inline constexpr std::size_t kMaxPayloadLimit = 0xFFFF;  ///< what the u16 extended length can carry

/// Message ids (hardware.md's table).
namespace mid {
inline constexpr std::uint8_t kReqDid = 0x00;
inline constexpr std::uint8_t kDeviceId = 0x01;
inline constexpr std::uint8_t kGoToMeasurement = 0x10;
inline constexpr std::uint8_t kGoToMeasurementAck = 0x11;
inline constexpr std::uint8_t kSetBaudrate = 0x18;
inline constexpr std::uint8_t kGoToConfig = 0x30;
inline constexpr std::uint8_t kGoToConfigAck = 0x31;
inline constexpr std::uint8_t kReqData = 0x34;
inline constexpr std::uint8_t kMtData2 = 0x36;
inline constexpr std::uint8_t kWakeUp = 0x3E;
inline constexpr std::uint8_t kWakeUpAck = 0x3F;
inline constexpr std::uint8_t kReset = 0x40;
inline constexpr std::uint8_t kError = 0x42;
inline constexpr std::uint8_t kSetOutputConfiguration = 0xC0;
inline constexpr std::uint8_t kSetOutputConfigurationAck = 0xC1;
}  // namespace mid

/// Text of an Error message's code (hardware.md); "unknown error code" for the others.
std::string_view error_text(std::uint8_t code) noexcept;

/// Frame size on the wire for a payload of `payload_size` bytes (header, extended length, checksum).
constexpr std::size_t frame_size(std::size_t payload_size) noexcept {
  return payload_size + (payload_size > kMaxStandardPayload ? 7 : 5);
}

/// Appends the frame (preamble, bus id, mid, length, payload, checksum) to `out`. Throws
/// std::invalid_argument for a payload longer than 65535 bytes. Not for the real-time path.
void append_frame(std::vector<std::uint8_t>& out, std::uint8_t message_id, std::span<const std::uint8_t> payload,
                  std::uint8_t bus_id = kBusIdMaster);
/// The frame of `message_id` with `payload`, as append_frame.
std::vector<std::uint8_t> encode_frame(std::uint8_t message_id, std::span<const std::uint8_t> payload = {},
                                       std::uint8_t bus_id = kBusIdMaster);

/// One frame the parser accepted. `payload` points into the parser's buffer: valid until the next
/// feed() or next() call.
struct Frame {
  std::uint8_t bus_id = 0;
  std::uint8_t message_id = 0;
  std::span<const std::uint8_t> payload;
};

/// What the parser saw, since construction.
struct ParserCounters {
  std::uint64_t frames_ok = 0;
  std::uint64_t checksum_errors = 0;   ///< candidate frames dropped for their checksum
  std::uint64_t oversized = 0;         ///< candidates whose length exceeds the configured maximum
  std::uint64_t garbage_bytes = 0;     ///< bytes skipped while looking for a preamble
  std::uint64_t resyncs = 0;           ///< valid frames found after sync was lost (garbage or a dropped candidate)
};

/// Streaming Xbus parser: feed it bytes as they come from the port, in any chunking, and pull the
/// valid frames with next(). A preamble must be followed by the master bus id 0xFF, else it is
/// garbage. A candidate with a bad checksum or a length above max_payload is dropped and the search
/// restarts at the byte after its preamble, so a frame hidden in a truncated one is still found.
/// No allocation after construction; feed() and next() are noexcept.
class FrameParser {
 public:
  /// max_payload: the longest payload accepted (1..65535); throws std::invalid_argument otherwise.
  explicit FrameParser(std::size_t max_payload = 2048);

  /// Copies as many of the `size` bytes as fit into the buffer and returns how many; call next()
  /// until it returns false, then feed the rest. Never returns 0 after next() returned false
  /// (unless size == 0).
  std::size_t feed(const std::uint8_t* data, std::size_t size) noexcept;
  /// The next valid frame in the buffered bytes (true), or false when more bytes are needed.
  bool next(Frame& out) noexcept;
  /// Drops everything buffered (e.g. after a reconnect); counters are kept.
  void reset() noexcept;

  /// Calls on_frame(const Frame&) for every frame in `bytes` (feed + next in a loop).
  template <class F>
  void feed_all(std::span<const std::uint8_t> bytes, F&& on_frame) {
    std::size_t done = 0;
    Frame frame;
    while (done < bytes.size()) {
      done += feed(bytes.data() + done, bytes.size() - done);
      while (next(frame)) on_frame(frame);
    }
  }

  const ParserCounters& counters() const noexcept { return counters_; }
  std::size_t max_payload() const noexcept { return max_payload_; }
  std::size_t buffered() const noexcept { return end_ - begin_; }

 private:
  void drop(std::size_t n) noexcept { begin_ += n; }

  std::size_t max_payload_;
  std::vector<std::uint8_t> buffer_;
  std::size_t begin_ = 0;     // first unconsumed byte
  std::size_t end_ = 0;       // one past the last buffered byte
  std::size_t pending_ = 0;   // size of the frame returned by the last next(), consumed on the next call
  bool lost_sync_ = false;
  ParserCounters counters_;
};

}  // namespace cdcr::xbus
