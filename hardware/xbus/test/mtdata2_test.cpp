// MTData2 decoding: the public example packets, precisions, frames, broken and unknown items.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "hardware/xbus/mtdata2.hpp"
#include "hardware/xbus/test/golden_packets.hpp"

namespace cdcr::xbus {
namespace {

using Bytes = std::vector<std::uint8_t>;
// MT Manager prints 8 decimals of float32 values.
constexpr double kPrinted = 6e-8;

void expect_near3(const std::array<double, 3>& v, double x, double y, double z, double tol = kPrinted) {
  EXPECT_NEAR(v[0], x, tol);
  EXPECT_NEAR(v[1], y, tol);
  EXPECT_NEAR(v[2], z, tol);
}

void expect_near4(const std::array<double, 4>& v, double w, double x, double y, double z, double tol = kPrinted) {
  EXPECT_NEAR(v[0], w, tol);
  EXPECT_NEAR(v[1], x, tol);
  EXPECT_NEAR(v[2], y, tol);
  EXPECT_NEAR(v[3], z, tol);
}

TEST(MtData2, GoldenPacket6) {
  MtData2Sample s;
  const DecodeResult r = decode_mtdata2(test::golden_6(), s);
  ASSERT_EQ(r.status, DecodeStatus::kOk);
  EXPECT_EQ(r.unknown_items, 0u);
  EXPECT_EQ(s.present, field::kPacketCounter | field::kSampleTimeFine | field::kQuaternion | field::kStatusWord);
  EXPECT_EQ(s.packet_counter, 18050);
  EXPECT_EQ(s.sample_time_fine, 29686846u);
  expect_near4(s.q_EnuS, 0.94455600, -0.32308814, 0.01374718, -0.05691256);
  EXPECT_EQ(s.status_word, 0b00000000010000000000000000000011u);
}

TEST(MtData2, GoldenPacket1AllFields) {
  MtData2Sample s;
  const DecodeResult r = decode_mtdata2(test::golden_1(), s);
  ASSERT_EQ(r.status, DecodeStatus::kOk);
  EXPECT_EQ(r.unknown_items, 1u);   // BaroPressure 0x3010 is not decoded here: skipped by its size
  EXPECT_EQ(s.packet_counter, 42581);
  EXPECT_EQ(s.sample_time_fine, 5719854u);
  expect_near4(s.q_EnuS, 0.99801278, -0.00879299, 0.00492375, -0.06220087);
  expect_near3(s.acceleration_S_mps2, -0.07915300, -0.16655955, 9.82217598, 1e-6);
  expect_near3(s.delta_v_S_mps, -0.00019816, -0.00041607, 0.02455544);
  expect_near3(s.free_acceleration_Enu_mps2, 0.00798240, 0.01110620, 0.02673912);
  expect_near3(s.rate_of_turn_S_radps, -0.00541657, -0.00458360, 0.00792891);
  expect_near4(s.delta_q, 1.0, -0.00000677, -0.00000573, 0.00000991);
  expect_near3(s.magnetic_field_S_au, -0.30001938, 1.42270923, 0.58756894);
  EXPECT_EQ(s.status_word, 0x00400003u);
  EXPECT_FALSE(s.has(field::kTemperature));
}

TEST(MtData2, GoldenPacket4Temperature) {
  MtData2Sample s;
  ASSERT_EQ(decode_mtdata2(test::golden_4(), s).status, DecodeStatus::kOk);
  EXPECT_EQ(s.packet_counter, 37261);
  EXPECT_DOUBLE_EQ(s.temperature_degC, 37.625);   // 42 16 80 00 is exact in float32
  expect_near3(s.acceleration_S_mps2, -0.05550629, 9.81465530, 0.21842313, 1e-6);
}

TEST(MtData2, GoldenPacket5Saturated) {
  MtData2Sample s;
  ASSERT_EQ(decode_mtdata2(test::golden_5(), s).status, DecodeStatus::kOk);
  EXPECT_EQ(s.status_word, 0b00000000010010000001010000000001u);
  EXPECT_EQ(s.status_word & 0x2u, 0u);   // "expect that FilterValid isn't high"
  expect_near3(s.acceleration_S_mps2, -30.28455162, -29.60960007, -71.76024628, 1e-5);
}

TEST(MtData2, Precisions) {
  // Each precision's encoding computed here from its definition, decoded back.
  const double v[3] = {-1.25, 0.5, 9.75};
  for (std::uint16_t p = 0; p < 4; ++p) {
    MtData2Writer w;
    w.reals(xdi::kAcceleration | p, v);
    MtData2Sample s;
    ASSERT_EQ(decode_mtdata2(w.payload(), s).status, DecodeStatus::kOk) << p;
    expect_near3(s.acceleration_S_mps2, -1.25, 0.5, 9.75, 0.0);   // all exact in every precision
  }
  // 12.20 by hand: int32 = value * 2^20.
  Bytes p{0x40, 0x21, 12};
  for (double x : v) {
    const auto fixed = static_cast<std::uint32_t>(static_cast<std::int32_t>(x * 1048576.0));
    for (int b = 3; b >= 0; --b) p.push_back(static_cast<std::uint8_t>(fixed >> (8 * b)));
  }
  MtData2Sample s;
  ASSERT_EQ(decode_mtdata2(p, s).status, DecodeStatus::kOk);
  expect_near3(s.acceleration_S_mps2, -1.25, 0.5, 9.75, 0.0);
  // 16.32 by hand: u32 fraction then int16 integer part. -1.25 = -2 + 0.75: fraction 0xC0000000, int -2.
  const Bytes q{0x80, 0x22, 18, 0xC0, 0x00, 0x00, 0x00, 0xFF, 0xFE,   // -1.25
                0x80, 0x00, 0x00, 0x00, 0x00, 0x00,                     // 0.5
                0x00, 0x00, 0x00, 0x01, 0x00, 0x03};                    // 3 + 2^-32
  ASSERT_EQ(decode_mtdata2(q, s).status, DecodeStatus::kOk);
  expect_near3(s.rate_of_turn_S_radps, -1.25, 0.5, 3.0 + std::ldexp(1.0, -32), 0.0);
  // A fixed 16.32 value needs 6 bytes: the float size for it is corrupt.
  const Bytes bad{0x80, 0x22, 12, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(decode_mtdata2(bad, s).status, DecodeStatus::kCorrupt);
}

TEST(MtData2, FramesAreConvertedToEnu) {
  // A sensor rotated +30 deg about ENU's up axis; the device reports it in NED and NWU.
  const double a = 30.0 * M_PI / 180.0;
  const std::array<double, 4> q_enu{std::cos(a / 2), 0, 0, std::sin(a / 2)};
  // q_L = conj(q_Enu_from_L) * q_Enu, written out: NED = 180 deg about (x+y)/sqrt2; NWU = +90 deg about z.
  const double h = std::sqrt(0.5);
  auto mul = [](const std::array<double, 4>& p, const std::array<double, 4>& r) {
    return std::array<double, 4>{p[0] * r[0] - p[1] * r[1] - p[2] * r[2] - p[3] * r[3],
                                 p[0] * r[1] + p[1] * r[0] + p[2] * r[3] - p[3] * r[2],
                                 p[0] * r[2] - p[1] * r[3] + p[2] * r[0] + p[3] * r[1],
                                 p[0] * r[3] + p[1] * r[2] - p[2] * r[1] + p[3] * r[0]};
  };
  const std::array<double, 4> q_ned = mul({0, -h, -h, 0}, q_enu);
  const std::array<double, 4> q_nwu = mul({h, 0, 0, -h}, q_enu);
  // Free acceleration 1 m/s^2 east, 2 north, 3 up in each frame's axes.
  const double f_ned[3] = {2, 1, -3}, f_nwu[3] = {2, -1, 3};
  for (const auto& [bits, q, f] : {std::tuple{std::uint16_t{0x4}, q_ned, f_ned}, std::tuple{std::uint16_t{0x8}, q_nwu, f_nwu}}) {
    MtData2Writer w;
    w.reals(xdi::kQuaternion | 0x3 | bits, q);   // double precision
    w.reals(xdi::kFreeAcceleration | bits, std::span<const double>(f, 3));
    // The sensor's x axis, 30 deg from east toward north, is 60 deg from north toward east (NED yaw)
    // and -60 deg in NWU; its z axis (up) is down in NED: roll 180 deg there.
    const double rpy_l[3] = {bits == 0x4 ? 180.0 : 0.0, 0, bits == 0x4 ? 60.0 : -60.0};
    w.reals(xdi::kEulerAngles | 0x3 | bits, rpy_l);
    MtData2Sample s;
    ASSERT_EQ(decode_mtdata2(w.payload(), s).status, DecodeStatus::kOk);
    const double sign = s.q_EnuS[0] < 0 ? -1.0 : 1.0;   // q and -q are the same rotation
    expect_near4({sign * s.q_EnuS[0], sign * s.q_EnuS[1], sign * s.q_EnuS[2], sign * s.q_EnuS[3]}, q_enu[0], 0, 0,
                 q_enu[3], 1e-12);
    expect_near3(s.free_acceleration_Enu_mps2, 1, 2, 3, 1e-6);
    expect_near3(s.euler_rpy_deg, 0, 0, 30.0, 1e-9);
    EXPECT_EQ(s.orientation_frame, bits == 0x4 ? LocalFrame::kNed : LocalFrame::kNwu);
  }
}

TEST(MtData2, UnknownItemsAreSkippedBySize) {
  MtData2Writer w;
  w.raw(0x9990, Bytes(7, 0xEE));       // not a decoded id
  w.raw(0x2010 | 0xC, Bytes(16, 0));   // frame bits 0xC: no such frame
  w.u16(xdi::kPacketCounter, 7);
  MtData2Sample s;
  const DecodeResult r = decode_mtdata2(w.payload(), s);
  EXPECT_EQ(r.status, DecodeStatus::kOk);
  EXPECT_EQ(r.unknown_items, 2u);
  EXPECT_EQ(s.packet_counter, 7);
}

TEST(MtData2, BrokenItemsAreCorruptAndNeverReadOutside) {
  MtData2Sample s;
  // Size runs past the payload.
  Bytes b = test::golden_6();
  b.resize(b.size() - 1);
  EXPECT_EQ(decode_mtdata2(b, s).status, DecodeStatus::kCorrupt);
  // An id without its size byte.
  EXPECT_EQ(decode_mtdata2(Bytes{0x10, 0x20}, s).status, DecodeStatus::kCorrupt);
  // PacketCounter of 4 bytes, quaternion of 3 floats.
  EXPECT_EQ(decode_mtdata2(Bytes{0x10, 0x20, 4, 0, 0, 0, 1}, s).status, DecodeStatus::kCorrupt);
  Bytes q{0x20, 0x10, 12};
  q.resize(15, 0);
  EXPECT_EQ(decode_mtdata2(q, s).status, DecodeStatus::kCorrupt);
  // Every prefix of a valid packet decodes or is corrupt, never crashes (ASan in the fuzz build).
  const Bytes g1 = test::golden_1();
  for (std::size_t n = 0; n <= g1.size(); ++n) {
    const DecodeResult r = decode_mtdata2(std::span<const std::uint8_t>(g1.data(), n), s);
    EXPECT_TRUE(r.status == DecodeStatus::kOk || r.status == DecodeStatus::kCorrupt);
  }
  EXPECT_EQ(decode_mtdata2({}, s).status, DecodeStatus::kOk);
  EXPECT_EQ(s.present, 0u);
}

}  // namespace
}  // namespace cdcr::xbus
