// The IMU driver without DDS: the t_s rule, the status mapping, the sample slot, the configuration.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "hardware/imu_driver/imu_driver_config.hpp"
#include "hardware/imu_driver/imu_driver_logic.hpp"
#include "hardware/xbus/test/golden_packets.hpp"
#include "services/config.hpp"

namespace cdcr::imu_driver {
namespace {

std::string error_of(const std::string& yaml) {
  try {
    ImuDriverConfig::from_yaml(YAML::Load(yaml), "test.yaml");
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
  fill_imu_raw(s, 1.25, out);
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
  const ImuDriverConfig file = dds::load_service_config<ImuDriverConfig>(CDCR_IMU_DRIVER_YAML);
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
  const ImuDriverConfig defaults = ImuDriverConfig::from_yaml(YAML::Node(YAML::NodeType::Map), "defaults");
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
}

}  // namespace
}  // namespace cdcr::imu_driver
