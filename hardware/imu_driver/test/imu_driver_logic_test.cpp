// The IMU driver without DDS: the t_s rule, the status mapping, the sample slot, the configuration.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "hardware/imu_driver/imu_driver_config.hpp"
#include "hardware/imu_driver/imu_driver_logic.hpp"
#include "hardware/xbus/test/golden_packets.hpp"
#include "config/config.hpp"

namespace cdcr::imu_driver {
namespace {

std::string error_of(const std::string& yaml) {
  try {
    ImuDriverConfig::from_config(config::ConfigFile::parse(yaml, "test.yaml"));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ImuDriverLogic, TimeOnTheBridgesClock) {
  // motor_raw(k) at t_s = 2.5 stamped at 1 s monotonic; the IMU sample arrived 0.5 ms later / earlier.
  EXPECT_DOUBLE_EQ(bridge_time_s(2.5, 1'000'000'000, 1'000'500'000), 2.5 + 500'000 * 1e-9);
  EXPECT_DOUBLE_EQ(bridge_time_s(2.5, 1'000'000'000, 999'250'000), 2.5 - 750'000 * 1e-9);
  EXPECT_DOUBLE_EQ(bridge_time_s(0.0, 5, 5), 0.0);
}

TEST(ImuDriverLogic, StatusWordToFlags) {
  xbus::MtData2Sample s;
  // Golden packet 6: self test + filter valid (0x00400003): no flag.
  ASSERT_EQ(xbus::decode_mtdata2(xbus::test::golden_6(), s).status, xbus::DecodeStatus::kOk);
  EXPECT_EQ(imu_flags(s), 0u);
  // Golden packet 5 (a shake): filter not valid, acc z and gyr y clipping (0x00481401).
  ASSERT_EQ(xbus::decode_mtdata2(xbus::test::golden_5(), s).status, xbus::DecodeStatus::kOk);
  EXPECT_EQ(imu_flags(s), msg::IMU_CLIPPING | msg::IMU_FILTER_INVALID);
  // No status word: the filter state is unknown.
  xbus::MtData2Sample none;
  EXPECT_EQ(imu_flags(none), msg::IMU_FILTER_INVALID);
  // Magnetometer clipping alone (bit 14) is not IMU_CLIPPING: imu_raw carries no magnetic field.
  none.present = xbus::field::kStatusWord;
  none.status_word = 0x2u | (1u << 14);
  EXPECT_EQ(imu_flags(none), 0u);
}

TEST(ImuDriverLogic, FillFromGoldenPacket1) {
  xbus::MtiSample s;
  ASSERT_EQ(xbus::decode_mtdata2(xbus::test::golden_1(), s.data).status, xbus::DecodeStatus::kOk);
  ASSERT_TRUE(complete(s.data));
  msg::ImuRaw out;
  fill_imu_raw(s, 1.25, Mounting{}, out);
  EXPECT_EQ(out.t_s(), 1.25);
  EXPECT_EQ(out.counter(), 42581u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out.specific_force_B_mps2()[i], s.data.acceleration_S_mps2[i]);
    EXPECT_EQ(out.rate_of_turn_B_radps()[i], s.data.rate_of_turn_S_radps[i]);
  }
  EXPECT_NEAR(out.q_WB()[0], 0.99801278, 6e-8);
  EXPECT_NEAR(out.q_WB()[3], -0.06220087, 6e-8);
  EXPECT_EQ(out.status_flags(), 0u);
  xbus::MtData2Sample partial;
  partial.present = xbus::field::kAcceleration | xbus::field::kQuaternion;
  EXPECT_FALSE(complete(partial));
}

TEST(ImuDriverLogic, MountingRotatesIntoTheBodyAndWorldFrames) {
  // By hand: the sensor turned +90 deg about z on the disk, the base turned +90 deg about the vertical
  // from ENU. f_B = R_z(90) f_S = (-f_y, f_x, f_z); with the MTi level and facing east (q_ES = 1),
  // q_WB = R_z(90) * 1 * R_z(90)^-1 = 1.
  const double h = std::sqrt(0.5);
  Mounting m;
  m.q_BS = {h, 0.0, 0.0, h};   // R_z(+90): v_B = R v_S
  m.q_WE = {h, 0.0, 0.0, h};   // R_z(+90): v_W = R v_Enu
  xbus::MtiSample s;
  s.data.acceleration_S_mps2 = {1.0, 2.0, 3.0};
  s.data.rate_of_turn_S_radps = {0.1, -0.2, 0.3};
  s.data.q_EnuS = {1.0, 0.0, 0.0, 0.0};
  msg::ImuRaw out;
  fill_imu_raw(s, 0.0, m, out);
  EXPECT_NEAR(out.specific_force_B_mps2()[0], -2.0, 1e-12);
  EXPECT_NEAR(out.specific_force_B_mps2()[1], 1.0, 1e-12);
  EXPECT_NEAR(out.specific_force_B_mps2()[2], 3.0, 1e-12);
  EXPECT_NEAR(out.rate_of_turn_B_radps()[0], 0.2, 1e-12);
  EXPECT_NEAR(out.rate_of_turn_B_radps()[1], 0.1, 1e-12);
  EXPECT_NEAR(std::abs(out.q_WB()[0]), 1.0, 1e-12);
  // The invariant whatever the rotations: a vector seen in W is the same through either path,
  // R_WB f_B = R_WE R_ES f_S (rotation matrices built from the quaternions by hand).
  const auto R = [](const std::array<double, 4>& q) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    return std::array<std::array<double, 3>, 3>{{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                                                 {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                                                 {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
  };
  const auto apply = [](const std::array<std::array<double, 3>, 3>& r, const std::array<double, 3>& v) {
    std::array<double, 3> o{};
    for (int i = 0; i < 3; ++i) o[i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
    return o;
  };
  const auto unit = [](std::array<double, 4> q) {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (double& v : q) v /= n;
    return q;
  };
  m.q_BS = unit({0.9, 0.1, -0.3, 0.2});
  m.q_WE = unit({0.7, -0.2, 0.1, 0.6});
  s.data.q_EnuS = unit({0.5, 0.5, -0.4, 0.3});
  fill_imu_raw(s, 0.0, m, out);
  std::array<double, 4> q_WB{};
  for (int i = 0; i < 4; ++i) q_WB[i] = out.q_WB()[i];
  std::array<double, 3> f_B{};
  for (int i = 0; i < 3; ++i) f_B[i] = out.specific_force_B_mps2()[i];
  const auto via_body = apply(R(q_WB), f_B);
  const auto via_enu = apply(R(m.q_WE), apply(R(s.data.q_EnuS), s.data.acceleration_S_mps2));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(via_body[i], via_enu[i], 1e-12) << i;
}

TEST(ImuDriverLogic, DeviceClockTakesTheBurstsOfAUsbAdapterOut) {
  // 400 Hz samples sent at T_i = T0 + i * 2.5 ms, 1 ms on the wire, handed over by an adapter in
  // bursts every 16 ms (an FTDI latency timer); the device clock is 30 ppm fast.
  DeviceClock clock(2'000'000'000);
  const std::uint64_t t0_ns = 5'000'000'000;
  double worst_raw_ms = 0.0, worst_mapped_ms = 0.0;
  const std::uint32_t first_ticks = 0xFFFFFF00u;   // wraps after ~26 ms: the unwrap is exercised
  for (int i = 0; i < 4000; ++i) {
    const std::uint64_t sent_ns = t0_ns + static_cast<std::uint64_t>(i) * 2'500'000;
    // The device's own clock, 30 ppm fast, in 10 kHz ticks.
    const auto ticks = static_cast<std::uint32_t>(
        first_ticks + static_cast<std::uint64_t>(std::llround(static_cast<double>(sent_ns - t0_ns) * (1 + 30e-6) / 1e5)));
    const std::uint64_t arrived_ns = sent_ns + 1'000'000;
    const std::uint64_t receive_ns = (arrived_ns / 16'000'000 + 1) * 16'000'000;
    const std::uint64_t host_ns = clock.host_ns(ticks, receive_ns);
    EXPECT_LE(host_ns, receive_ns);
    if (i < 400) continue;   // the first second: the minimum delay is being found
    // The drift moves the mapped time by 30 ppm of up to two windows (0.12 ms) at most.
    const double truth_ms = static_cast<double>(arrived_ns) * 1e-6;
    worst_raw_ms = std::max(worst_raw_ms, static_cast<double>(receive_ns) * 1e-6 - truth_ms);
    worst_mapped_ms = std::max(worst_mapped_ms, std::abs(static_cast<double>(host_ns) * 1e-6 - truth_ms));
  }
  EXPECT_GT(worst_raw_ms, 10.0);    // what the bursts do to the receive times
  EXPECT_LT(worst_mapped_ms, 1.0);  // what is left after the mapping
  std::printf("receive time late by up to %.2f ms, mapped time off by up to %.3f ms\n", worst_raw_ms, worst_mapped_ms);
  // A new connection starts the device time again.
  clock.reset();
  EXPECT_EQ(clock.host_ns(7, 9'000'000'000), 9'000'000'000u);
}

TEST(ImuDriverLogic, SlotHandsOverTheNewestOnce) {
  SampleSlot slot;
  xbus::MtiSample a, b, out;
  a.data.packet_counter = 1;
  b.data.packet_counter = 2;
  EXPECT_FALSE(slot.take_fresh(out));
  EXPECT_FALSE(slot.put(a));
  EXPECT_TRUE(slot.put(b));   // a was never taken: superseded
  ASSERT_TRUE(slot.take_fresh(out));
  EXPECT_EQ(out.data.packet_counter, 2);
  EXPECT_FALSE(slot.take_fresh(out));   // not fresh any more
  EXPECT_FALSE(slot.put(a));
  ASSERT_TRUE(slot.take_fresh(out));
  EXPECT_EQ(out.data.packet_counter, 1);
}

TEST(ImuDriverConfig, TheDocumentedFileHoldsTheDefaults) {
  const ImuDriverConfig file = config::load_service_config<ImuDriverConfig>(CDCR_IMU_DRIVER_YAML);
  const ImuDriverConfig code;
  EXPECT_EQ(file.device, code.device);
  EXPECT_EQ(file.baud_rate, code.baud_rate);
  EXPECT_EQ(file.output_rate_hz, code.output_rate_hz);
  EXPECT_EQ(file.reconnect_period_s, code.reconnect_period_s);
  EXPECT_EQ(file.read_timeout_s, code.read_timeout_s);
  EXPECT_EQ(file.ack_timeout_s, code.ack_timeout_s);
  EXPECT_EQ(file.configure_retries, code.configure_retries);
  EXPECT_EQ(file.max_payload_bytes, code.max_payload_bytes);
  EXPECT_EQ(file.stats_period_s, code.stats_period_s);
  EXPECT_EQ(file.mounting.q_WE, code.mounting.q_WE);
  EXPECT_EQ(file.mounting.q_BS, code.mounting.q_BS);
  const ImuDriverConfig defaults = ImuDriverConfig::from_config(config::ConfigFile::load(""));
  EXPECT_EQ(defaults.baud_rate, code.baud_rate);
}

TEST(ImuDriverConfig, ErrorsNameTheKeyAndTheLimit) {
  EXPECT_NE(error_of("imu_driver: {baud_rate: 100000}").find("imu_driver.baud_rate = 100000 is not a termios rate"),
            std::string::npos);
  EXPECT_NE(error_of("imu_driver: {typo: 1}").find("typo"), std::string::npos);
  EXPECT_NE(error_of("imu_driver: {output_rate_hz: 0}").find("imu_driver.output_rate_hz"), std::string::npos);
  // 73 bytes per sample (6 items), 10 bits a byte, 10 % margin: 115200 baud carries at most 143 Hz.
  EXPECT_EQ(ImuDriverConfig::frame_bytes(), 73u);
  const std::string slow = error_of("imu_driver: {baud_rate: 115200, output_rate_hz: 200}");
  EXPECT_NE(slow.find("cannot carry output_rate_hz = 200"), std::string::npos) << slow;
  EXPECT_EQ(error_of("imu_driver: {baud_rate: 115200, output_rate_hz: 100}"), "");
  EXPECT_NE(error_of("imu_driver: {read_timeout_s: 0.01, output_rate_hz: 100}").find("two sample periods"),
            std::string::npos);
  EXPECT_NE(error_of("imu_driver: {mounting: {q_BS: [1, 0, 0, 0.5]}}").find("imu_driver.mounting.q_BS = [1, 0, 0, 0.5] has norm"),
            std::string::npos)
      << error_of("imu_driver: {mounting: {q_BS: [1, 0, 0, 0.5]}}");
  EXPECT_NE(error_of("imu_driver: {mounting: {q_WE: [1, 0, 0]}}").find("imu_driver.mounting.q_WE must be four numbers"),
            std::string::npos);
  EXPECT_NE(error_of("imu_driver: {mounting: {q_SB: [1, 0, 0, 0]}}").find("q_SB"), std::string::npos);
  EXPECT_NE(error_of("imu_driver: {baud_rate: 115200, output_rate_hz: 200}").find("imu_driver.baud_rate = 115200"),
            std::string::npos);
}

}  // namespace
}  // namespace cdcr::imu_driver
