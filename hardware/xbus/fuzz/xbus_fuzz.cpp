// libFuzzer target: the Xbus parser fed the input in chunks whose sizes come from the input itself,
// every frame's payload through the MTData2 decoder and the configuration decoders.
#include <cstddef>
#include <cstdint>

#include "hardware/xbus/messages.hpp"
#include "hardware/xbus/mtdata2.hpp"
#include "hardware/xbus/xbus.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cdcr::xbus;
  if (size == 0) return 0;
  // First byte: chunk size and the parser's payload bound (small bounds exercise "oversized").
  const std::size_t chunk = 1 + data[0] % 64;
  FrameParser parser(data[0] & 0x80 ? 300 : 2048);
  MtData2Sample sample;
  std::size_t at = 1;
  std::uint64_t frames = 0;
  while (at < size) {
    const std::size_t n = size - at < chunk ? size - at : chunk;
    parser.feed_all(std::span<const std::uint8_t>(data + at, n), [&](const Frame& f) {
      ++frames;
      if (f.payload.size() > parser.max_payload()) __builtin_trap();
      if (f.message_id == mid::kMtData2) (void)decode_mtdata2(f.payload, sample);
      if (f.message_id == mid::kSetOutputConfigurationAck) (void)parse_output_configuration(f.payload);
      if (f.message_id == mid::kDeviceId) (void)parse_device_id(f.payload);
      if (f.message_id == mid::kError) (void)parse_error(f.payload);
    });
    at += n;
  }
  if (parser.counters().frames_ok != frames) __builtin_trap();
  // The decoder alone on the raw input (no framing).
  (void)decode_mtdata2(std::span<const std::uint8_t>(data, size), sample);
  return 0;
}
