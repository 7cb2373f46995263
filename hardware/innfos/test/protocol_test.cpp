// Codec and ECB framing against the worked examples of the innfos wiki pages (CAN_Communication_Protocol,
// Ethernet_Communication_Protocol; the Chinese Ethernet page as stored in UserName-wang/innfos-python-sdk,
// tcpip_protocol.txt) and values derived from their stated scaling.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "hardware/innfos/ecb_frame.hpp"
#include "hardware/innfos/innfos_protocol.hpp"

namespace cdcr::innfos {
namespace {

std::vector<std::uint8_t> frame_of(const Message& m) {
  std::uint8_t buf[kEcbMaxFrame];
  const std::size_t n = encode_ecb(m, buf);
  return {buf, buf + n};
}

TEST(InnfosIq, Iq24ScalingFromThePage) {
  std::int32_t raw = 0;
  // Appendix A: "-2.0 to Q24 = -2 x 2^24 = -33554432"; 2147483647 / 2^24 = 127.999999940.
  ASSERT_EQ(to_iq24(-2.0, raw), Status::ok);
  EXPECT_EQ(raw, -33554432);
  ASSERT_EQ(to_iq24(2147483647.0 / 16777216.0, raw), Status::ok);
  EXPECT_EQ(raw, 2147483647);
  EXPECT_EQ(to_iq24(-128.0, raw), Status::ok);
  EXPECT_EQ(raw, std::numeric_limits<std::int32_t>::min());
  raw = 42;
  EXPECT_EQ(to_iq24(128.0, raw), Status::out_of_range);
  EXPECT_EQ(to_iq24(-128.0 - 1.0 / 16777216.0, raw), Status::out_of_range);
  EXPECT_EQ(to_iq24(std::nan(""), raw), Status::out_of_range);
  EXPECT_EQ(raw, 42) << "an out-of-range value must leave the output untouched";
  // Rounding to nearest: half an LSB above 1.0 rounds away, a third of one rounds back.
  ASSERT_EQ(to_iq24(1.0 + 0.6 / 16777216.0, raw), Status::ok);
  EXPECT_EQ(raw, 16777217);
  ASSERT_EQ(to_iq24(1.0 + 0.3 / 16777216.0, raw), Status::ok);
  EXPECT_EQ(raw, 16777216);
}

TEST(InnfosIq, RoundTripsWithinHalfAnLsb) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> v24(-128.0, 127.9999);
  std::uniform_real_distribution<double> v8(-128.0, 127.99);
  for (int i = 0; i < 1000; ++i) {
    const double x = v24(rng);
    std::int32_t r = 0;
    ASSERT_EQ(to_iq24(x, r), Status::ok);
    EXPECT_LE(std::abs(from_iq24(r) - x), 0.5 / 16777216.0 + 1e-15);
    const double y = v8(rng);
    std::int16_t s = 0;
    ASSERT_EQ(to_iq8(y, s), Status::ok);
    EXPECT_LE(std::abs(from_iq8(s) - y), 0.5 / 256.0 + 1e-12);
  }
  std::int16_t s = 0;
  EXPECT_EQ(to_iq8(33.0, s), Status::ok);
  EXPECT_EQ(s, 33 * 256);
  EXPECT_EQ(to_iq8(128.0, s), Status::out_of_range);
}

TEST(InnfosCan, PageExamples) {
  // Example 1: read the speed of ID 1: id 0x01, DLC 1, data 0x05.
  CanFrame f;
  ASSERT_EQ(to_can(make_read(0x01, cmd::read_speed), f), Status::ok);
  EXPECT_EQ(f.id, 0x01u);
  EXPECT_EQ(f.dlc, 1);
  EXPECT_EQ(f.data[0], 0x05);
  // Example 2: set position 5 R on ID 1: "0x0A 0x05 0x00 0x00 0x00" (IQ24(5.0) = 0x05000000).
  Message m;
  ASSERT_EQ(make_position(0x01, 5.0, m), Status::ok);
  ASSERT_EQ(to_can(m, f), Status::ok);
  EXPECT_EQ(f.dlc, 5);
  const std::array<std::uint8_t, 5> expected{0x0A, 0x05, 0x00, 0x00, 0x00};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(f.data[i], expected[i]) << i;
  // Answer to example 1 with _IQ(0.5): "0.5 * 6000 = 3000 RPM".
  CanFrame reply;
  reply.id = 0x01;
  reply.dlc = 5;
  reply.data = {0x05, 0x00, 0x80, 0x00, 0x00};
  Message rm;
  ASSERT_EQ(from_can(reply, rm), Status::ok);
  Reply r;
  ASSERT_EQ(decode_reply(rm, kNu80CurrentFullScale_A, r), Status::ok);
  EXPECT_DOUBLE_EQ(r.value, 0.5 * kSpeedFullScale_rpm);
  // Round trip of a frame and rejection of ids beyond the 8 address bits and of empty frames.
  Message back;
  ASSERT_EQ(from_can(f, back), Status::ok);
  EXPECT_EQ(back, m);
  f.id = 0x101;
  EXPECT_EQ(from_can(f, back), Status::bad_frame);
  f.id = 1;
  f.dlc = 0;
  EXPECT_EQ(from_can(f, back), Status::bad_frame);
}

TEST(InnfosCodec, CurrentScalingAndRanges) {
  // Notes under Fig. 5: a 33 A full scale and _IQ(0.5) is 16.5 A.
  Message m;
  ASSERT_EQ(make_current(0x02, 16.5 / 33.0, m), Status::ok);
  EXPECT_EQ(m.command, cmd::set_current);
  EXPECT_EQ(params_i32(m), 1 << 23);
  Reply r;
  ASSERT_EQ(decode_reply(make_iq24_reply(0x02, cmd::read_current, 1 << 23), 33.0, r), Status::ok);
  EXPECT_DOUBLE_EQ(r.value, 16.5);
  // Setpoints beyond full scale are refused, not wrapped.
  EXPECT_EQ(make_current(0x02, 1.0 + 1e-6, m), Status::out_of_range);
  EXPECT_EQ(make_speed(0x02, -1.5, m), Status::out_of_range);
  EXPECT_EQ(make_position(0x02, 128.0, m), Status::out_of_range);
  EXPECT_EQ(make_current(0x02, std::nan(""), m), Status::out_of_range);
  // Appendix C: "0005 = 0001 over-voltage and 0004 stall".
  ASSERT_EQ(decode_reply(make_u16_reply(0x02, cmd::read_alarm, 0x0005), 33.0, r), Status::ok);
  EXPECT_EQ(r.alarm_bits, alarm::over_voltage | alarm::stall);
  EXPECT_STREQ(alarm::name(0x0004), "stall");
  // Lengths are checked.
  Message bad = make_read(0x02, cmd::read_position);
  bad.length = 3;
  EXPECT_EQ(decode_reply(bad, 33.0, r), Status::bad_length);
  EXPECT_EQ(decode_reply(make_read(0x02, 0x99), 33.0, r), Status::unknown_command);
  // Enable / mode / heartbeat builders: the page's parameter bytes.
  EXPECT_EQ(make_enable(6, true).params[0], 0x01);
  EXPECT_EQ(make_enable(6, false).params[0], 0x00);
  EXPECT_EQ(make_mode(6, Mode::current).params[0], 0x01);
  EXPECT_EQ(make_heartbeat(6).length, 0);
}

TEST(InnfosEcb, FramesOfThePage) {
  // "EE 06 2A 00 01 01 7E 80 ED": enable ID 6, CRC 7E 80 over the data byte 01.
  EXPECT_EQ(frame_of(make_enable(6, true)),
            (std::vector<std::uint8_t>{0xEE, 0x06, 0x2A, 0x00, 0x01, 0x01, 0x7E, 0x80, 0xED}));
  // "EE 06 07 00 01 06 3F 42 ED": trapezoidal position mode.
  EXPECT_EQ(frame_of(make_mode(6, Mode::trapezoid_position)),
            (std::vector<std::uint8_t>{0xEE, 0x06, 0x07, 0x00, 0x01, 0x06, 0x3F, 0x42, 0xED}));
  // "EE 06 0A 00 04 01 00 00 00 01 D8 ED": position 1 R.
  Message pos;
  ASSERT_EQ(make_position(6, 1.0, pos), Status::ok);
  EXPECT_EQ(frame_of(pos),
            (std::vector<std::uint8_t>{0xEE, 0x06, 0x0A, 0x00, 0x04, 0x01, 0x00, 0x00, 0x00, 0x01, 0xD8, 0xED}));
  // Handshake "EE 00 44 00 00 ED" and "read speed of ID 1": EE 01 05 00 00 ED (no data, no CRC).
  EXPECT_EQ(frame_of(make_ecb_handshake()), (std::vector<std::uint8_t>{0xEE, 0x00, 0x44, 0x00, 0x00, 0xED}));
  EXPECT_EQ(frame_of(make_read(1, cmd::read_speed)), (std::vector<std::uint8_t>{0xEE, 0x01, 0x05, 0x00, 0x00, 0xED}));
}

TEST(InnfosEcb, ParsesPublishedReplies) {
  EcbParser parser;
  Message m;
  std::size_t used = 0;
  // Query reply of the page: "EE 06 02 00 04 01 64 5A DF 3B 3F ED" (ID 6, serial 01 64 5A DF).
  const std::vector<std::uint8_t> query{0xEE, 0x06, 0x02, 0x00, 0x04, 0x01, 0x64, 0x5A, 0xDF, 0x3B, 0x3F, 0xED};
  ASSERT_EQ(parser.parse(query, m, used), Status::ok);
  EXPECT_EQ(used, query.size());
  EXPECT_EQ(m.address, 6);
  EXPECT_EQ(params_i32(m), 0x01645ADF);
  // Replies captured from a Gluon arm in UserName-wang/innfos-python-sdk test_crc.py: EE02 02 0004 02BC3A2B 92C7 ED.
  const std::vector<std::uint8_t> captured{0xEE, 0x02, 0x02, 0x00, 0x04, 0x02, 0xBC, 0x3A, 0x2B, 0x92, 0xC7, 0xED};
  ASSERT_EQ(parser.parse(captured, m, used), Status::ok);
  EXPECT_EQ(m.address, 2);
  // Handshake reply of the page, without CRC: "EE 00 44 00 01 01 ED".
  const std::vector<std::uint8_t> hs{0xEE, 0x00, 0x44, 0x00, 0x01, 0x01, 0xED};
  ASSERT_EQ(parser.parse(hs, m, used), Status::ok);
  EXPECT_EQ(m.command, cmd::ecb_handshake);
  EXPECT_EQ(m.params[0], 0x01);
  EXPECT_EQ(parser.counters().frames_without_crc, 1u);
  EXPECT_EQ(parser.counters().frames, 3u);
  EcbParser strict(true);  // strict: the no-CRC form reads as a frame cut short
  EXPECT_EQ(strict.parse(hs, m, used), Status::bad_length);
  EXPECT_EQ(strict.counters().frames, 0u);
  // Two frames in one datagram: the no-CRC ack, then the CRC frame.
  std::vector<std::uint8_t> both = hs;
  both.insert(both.end(), query.begin(), query.end());
  ASSERT_EQ(parser.parse(both, m, used), Status::ok);
  EXPECT_EQ(used, hs.size());
  ASSERT_EQ(parser.parse(std::span(both).subspan(used), m, used), Status::ok);
  EXPECT_EQ(m.command, cmd::ecb_query);
}

TEST(InnfosEcb, RejectsAndCountsBadFrames) {
  EcbParser parser;
  Message m;
  std::size_t used = 0;
  const std::vector<std::uint8_t> good{0xEE, 0x06, 0x2A, 0x00, 0x01, 0x01, 0x7E, 0x80, 0xED};
  auto bad_crc = good;
  bad_crc[6] ^= 0x01;
  EXPECT_EQ(parser.parse(bad_crc, m, used), Status::bad_frame);
  EXPECT_EQ(parser.counters().bad_crc, 1u);
  auto bad_data = good;
  bad_data[5] = 0x00;  // data changed under the same CRC
  EXPECT_EQ(parser.parse(bad_data, m, used), Status::bad_frame);
  EXPECT_EQ(parser.counters().bad_crc, 2u);
  auto bad_end = good;
  bad_end.back() = 0xEC;
  EXPECT_EQ(parser.parse(bad_end, m, used), Status::bad_frame);
  EXPECT_EQ(parser.counters().bad_terminator, 1u);
  auto bad_head = good;
  bad_head[0] = 0xEF;
  EXPECT_EQ(parser.parse(bad_head, m, used), Status::bad_frame);
  EXPECT_EQ(parser.counters().bad_header, 1u);
  const std::vector<std::uint8_t> truncated(good.begin(), good.begin() + 7);
  EXPECT_EQ(parser.parse(truncated, m, used), Status::bad_length);
  auto too_long = good;
  too_long[3] = 0x01;  // 257 data bytes announced
  EXPECT_EQ(parser.parse(too_long, m, used), Status::bad_length);
  EXPECT_EQ(parser.counters().bad_length, 2u);
  EXPECT_EQ(parser.counters().frames, 0u);
  ASSERT_EQ(parser.parse(good, m, used), Status::ok);
  EXPECT_EQ(m, make_enable(6, true));
}

}  // namespace
}  // namespace cdcr::innfos
