// Framing, the streaming parser and the configuration messages.
#include <gtest/gtest.h>

#include <numeric>
#include <stdexcept>
#include <vector>

#include "hardware/xbus/messages.hpp"
#include "hardware/xbus/test/golden_packets.hpp"
#include "hardware/xbus/xbus.hpp"

namespace cdcr::xbus {
namespace {

using Bytes = std::vector<std::uint8_t>;

std::vector<Bytes> parse_all(FrameParser& parser, const Bytes& bytes, std::size_t chunk,
                             std::vector<std::uint8_t>* mids = nullptr) {
  std::vector<Bytes> payloads;
  for (std::size_t at = 0; at < bytes.size(); at += chunk) {
    const std::size_t n = std::min(chunk, bytes.size() - at);
    parser.feed_all(std::span<const std::uint8_t>(bytes.data() + at, n), [&](const Frame& f) {
      payloads.emplace_back(f.payload.begin(), f.payload.end());
      if (mids) mids->push_back(f.message_id);
    });
  }
  return payloads;
}

std::uint8_t byte_sum(const Bytes& b, std::size_t from) {
  return static_cast<std::uint8_t>(std::accumulate(b.begin() + static_cast<long>(from), b.end(), 0u));
}

TEST(XbusFrame, KnownFramesFromTheDesignNotes) {
  // hardware.md: GoToConfig FA FF 30 00 D1, GoToMeasurement FA FF 10 00 F1.
  EXPECT_EQ(go_to_config(), (Bytes{0xFA, 0xFF, 0x30, 0x00, 0xD1}));
  EXPECT_EQ(go_to_measurement(), (Bytes{0xFA, 0xFF, 0x10, 0x00, 0xF1}));
  // mtmanager_packets.md, "Configuration Response": GoToConfigAck checksum D0.
  EXPECT_EQ(encode_frame(mid::kGoToConfigAck), (Bytes{0xFA, 0xFF, 0x31, 0x00, 0xD0}));
}

TEST(XbusFrame, SetOutputConfigurationMatchesTheRecordedExample) {
  // mtmanager_packets.md, "SetOutputConfiguration - 0xC0": length 0x30, checksum 0x99.
  const std::vector<OutputSetting> outputs{{0x1020, 0xFFFF}, {0x1060, 0xFFFF}, {0x2010, 400}, {0x4020, 400},
                                           {0x4010, 400},    {0x4030, 400},    {0x8020, 400}, {0x8030, 400},
                                           {0xC020, 100},    {0x0810, 10},     {0x3010, 50},  {0xE020, 0xFFFF}};
  const Bytes frame = set_output_configuration(outputs);
  ASSERT_EQ(frame.size(), 5u + 0x30u);
  EXPECT_EQ(frame[3], 0x30);
  EXPECT_EQ(frame.back(), 0x99);
  const auto back = parse_output_configuration(std::span<const std::uint8_t>(frame.data() + 4, 0x30));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(*back, outputs);
  EXPECT_FALSE(parse_output_configuration(Bytes{1, 2, 3}).has_value());
}

TEST(XbusFrame, ExtendedLengthAbove254Bytes) {
  const Bytes p254(254, 0xAB), p255(255, 0xCD);
  const Bytes f254 = encode_frame(mid::kMtData2, p254);
  const Bytes f255 = encode_frame(mid::kMtData2, p255);
  EXPECT_EQ(f254.size(), 254u + 5u);
  EXPECT_EQ(f254[3], 254);
  ASSERT_EQ(f255.size(), 255u + 7u);
  EXPECT_EQ(f255[3], 0xFF);
  EXPECT_EQ(f255[4], 0x00);
  EXPECT_EQ(f255[5], 0xFF);
  // The checksum covers everything after the preamble, extended length included.
  EXPECT_EQ(byte_sum(f254, 1), 0);
  EXPECT_EQ(byte_sum(f255, 1), 0);
  FrameParser parser(300);
  const auto got = parse_all(parser, f255, 7);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], p255);
  EXPECT_THROW(encode_frame(mid::kMtData2, Bytes(65536)), std::invalid_argument);
}

TEST(XbusParser, AnyChunkingGivesTheSameFrames) {
  Bytes stream;
  const Bytes g6 = test::golden_6(), g1 = test::golden_1();
  append_frame(stream, mid::kMtData2, g6);
  append_frame(stream, mid::kGoToConfigAck, {});
  append_frame(stream, mid::kMtData2, g1);
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 64u, 4096u}) {
    FrameParser parser;
    std::vector<std::uint8_t> mids;
    const auto got = parse_all(parser, stream, chunk, &mids);
    ASSERT_EQ(got.size(), 3u) << "chunk " << chunk;
    EXPECT_EQ(got[0], g6);
    EXPECT_TRUE(got[1].empty());
    EXPECT_EQ(got[2], g1);
    EXPECT_EQ(mids, (std::vector<std::uint8_t>{mid::kMtData2, mid::kGoToConfigAck, mid::kMtData2}));
    EXPECT_EQ(parser.counters().frames_ok, 3u);
    EXPECT_EQ(parser.counters().garbage_bytes, 0u);
    EXPECT_EQ(parser.counters().resyncs, 0u);
    EXPECT_EQ(parser.buffered(), 0u);
  }
}

TEST(XbusParser, GarbageIsSkippedAndCounted) {
  const Bytes g6 = test::golden_6();
  // 0xFA not followed by the bus id 0xFF is garbage too: 3 + 2 + 1 bytes.
  Bytes stream{0x00, 0x13, 0x37, 0xFA, 0x01, 0xFA};
  append_frame(stream, mid::kMtData2, g6);
  FrameParser parser;
  const auto got = parse_all(parser, stream, 5);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], g6);
  EXPECT_EQ(parser.counters().garbage_bytes, 6u);
  EXPECT_EQ(parser.counters().resyncs, 1u);
}

TEST(XbusParser, BadChecksumDropsTheFrameAndResyncsAfterItsPreamble) {
  const Bytes g6 = test::golden_6();
  Bytes bad = encode_frame(mid::kMtData2, g6);
  bad.back() ^= 0x01;
  Bytes stream = bad;
  append_frame(stream, mid::kMtData2, g6);
  FrameParser parser;
  const auto got = parse_all(parser, stream, 3);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], g6);
  EXPECT_EQ(parser.counters().checksum_errors, 1u);
  EXPECT_EQ(parser.counters().resyncs, 1u);
  // Every byte of the bad frame after its preamble was skipped as garbage (none is 0xFA 0xFF).
  EXPECT_EQ(parser.counters().garbage_bytes, bad.size() - 1);
}

TEST(XbusParser, TruncatedFrameDoesNotHideTheNextOne) {
  const Bytes g6 = test::golden_6();
  const Bytes whole = encode_frame(mid::kMtData2, g6);
  Bytes stream(whole.begin(), whole.begin() + 20);   // cut mid-payload: its length swallows the next frame
  stream.insert(stream.end(), whole.begin(), whole.end());
  stream.insert(stream.end(), whole.begin(), whole.end());
  FrameParser parser;
  const auto got = parse_all(parser, stream, 4);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], g6);
  EXPECT_EQ(got[1], g6);
  EXPECT_EQ(parser.counters().checksum_errors, 1u);
}

TEST(XbusParser, PayloadBound) {
  FrameParser parser(100);
  Bytes stream = encode_frame(mid::kMtData2, Bytes(100, 0x11));   // exactly the bound: accepted
  append_frame(stream, mid::kMtData2, Bytes(101, 0x22));          // one above: oversized
  append_frame(stream, mid::kGoToMeasurementAck, {});
  const auto got = parse_all(parser, stream, 16);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].size(), 100u);
  EXPECT_TRUE(got[1].empty());
  EXPECT_EQ(parser.counters().oversized, 1u);
  EXPECT_THROW(FrameParser(0), std::invalid_argument);
  EXPECT_THROW(FrameParser(65536), std::invalid_argument);
}

TEST(XbusParser, ExtendedLengthAboveTheBoundIsOversized) {
  FrameParser parser(254);
  Bytes stream = encode_frame(mid::kMtData2, Bytes(600, 0x00));
  append_frame(stream, mid::kGoToConfigAck, {});
  const auto got = parse_all(parser, stream, 50);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(parser.counters().oversized, 1u);
}

TEST(XbusMessages, ErrorDeviceIdAndWakeUp) {
  EXPECT_EQ(parse_error(Bytes{0x21}).code, 0x21);
  EXPECT_EQ(parse_error(Bytes{0x21}).text(), "parameter out of range");
  EXPECT_EQ(describe(parse_error(Bytes{0x03})), "error 0x03 (period out of range)");
  EXPECT_EQ(error_text(0x04), "message invalid");
  EXPECT_EQ(error_text(0x1E), "timer overflow");
  EXPECT_EQ(error_text(0x20), "baud rate out of range");
  EXPECT_EQ(error_text(0x28), "device error");
  EXPECT_EQ(error_text(0x77), "unknown error code");
  EXPECT_EQ(parse_error({}).code, 0);
  // mtmanager_packets.md, InitMTResults: DeviceID 037003F8.
  EXPECT_EQ(parse_device_id(test::hex("03 70 03 F8")), 0x037003F8u);
  EXPECT_FALSE(parse_device_id(test::hex("03 70 03")).has_value());
  const Bytes ack = wake_up_ack();
  EXPECT_EQ(ack, (Bytes{0xFA, 0xFF, 0x3F, 0x00, static_cast<std::uint8_t>(0x100 - 0xFF - 0x3F + 0x100)}));
  EXPECT_EQ(byte_sum(ack, 1), 0);
  EXPECT_EQ(req_device_id(), (Bytes{0xFA, 0xFF, 0x00, 0x00, 0x01}));
}

}  // namespace
}  // namespace cdcr::xbus
