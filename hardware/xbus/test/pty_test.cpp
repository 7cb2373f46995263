// The device session (MtiDevice over SerialPort) against the fake MTi on a pseudo-terminal: the
// configuration, the public example packets, injected garbage / bad checksum / truncation, a
// packet counter gap, an unplug and a device reappearing at the same path. The emulator is written
// from the public protocol facts, not checked against a real MTi-630.
#include <gtest/gtest.h>

#include <stdlib.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>

#include "hardware/xbus/emulator/mti_emulator.hpp"
#include "hardware/xbus/mti_device.hpp"
#include "hardware/xbus/test/golden_packets.hpp"

namespace cdcr::xbus {
namespace {

using namespace std::chrono_literals;
using Bytes = std::vector<std::uint8_t>;

class TempDir {
 public:
  TempDir() {
    std::string t = (std::filesystem::temp_directory_path() / "cdcr_xbus_XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
    path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

MtiDeviceConfig device_config(const std::string& path, std::uint16_t rate_hz) {
  MtiDeviceConfig c;
  c.device_path = path;
  c.baud_rate = 921600;
  c.output_rate_hz = rate_hz;
  c.ack_timeout = 300ms;
  return c;
}

// Reads until `pred(sample)` holds or `timeout` passes.
template <class Pred>
bool read_until(MtiDevice& device, MtiSample& s, Pred pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (device.read_sample(50ms, s) == ReadStatus::kOk && pred(s)) return true;
  }
  return false;
}

class PtyTest : public ::testing::Test {
 protected:
  void start(EmulatorOptions o = {}) {
    o.link_path = dir.file("mti0");
    emulator = std::make_unique<MtiEmulator>(o);
    emulator->start();
  }
  TempDir dir;
  std::unique_ptr<MtiEmulator> emulator;
};

TEST_F(PtyTest, ConfiguresAStreamingDeviceAndReadsItsSamples) {
  EmulatorOptions o;
  o.wakeup_before_config_ack = true;
  start(o);
  // A powered-up MTi already streams: wait until it has, so configure() must cope with it.
  const auto end = std::chrono::steady_clock::now() + 2s;
  while (emulator->stats().packets_streamed < 3 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(2ms);
  ASSERT_GE(emulator->stats().packets_streamed, 3u);

  MtiDevice device(device_config(dir.file("mti0"), 200));
  device.open();
  device.configure(default_outputs(200));
  EXPECT_EQ(device.device_id(), 0x06300001u);
  EXPECT_EQ(device.counters().wakeups_answered, 1u);
  const EmulatorStats es = emulator->stats();
  EXPECT_GE(es.go_to_config, 1u);
  EXPECT_EQ(es.set_output_configuration, 1u);
  EXPECT_EQ(es.go_to_measurement, 1u);
  EXPECT_TRUE(es.measuring);
  EXPECT_EQ(es.rate_hz, 200);
  EXPECT_EQ(emulator->outputs(), default_outputs(200));

  MtiSample s;
  int got = 0;
  std::uint16_t previous = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (got < 40) {
    ASSERT_EQ(device.read_sample(500ms, s), ReadStatus::kOk);
    const MtData2Sample& d = s.data;
    ASSERT_TRUE(d.has(field::kPacketCounter) && d.has(field::kQuaternion) && d.has(field::kAcceleration) &&
                d.has(field::kRateOfTurn) && d.has(field::kStatusWord) && d.has(field::kSampleTimeFine));
    if (got > 0) {
      EXPECT_EQ(d.packet_counter, static_cast<std::uint16_t>(previous + 1));
    }
    previous = d.packet_counter;
    // The still IMU: gravity on +z (float32 of 9.81), sensor aligned with ENU.
    EXPECT_EQ(d.acceleration_S_mps2[2], static_cast<double>(9.81f));
    EXPECT_EQ(d.acceleration_S_mps2[0], 0.0);
    EXPECT_EQ(d.q_EnuS[0], 1.0);
    EXPECT_EQ(d.status_word, 3u);
    EXPECT_GT(s.receive_ns, 0u);
    ++got;
  }
  // 40 samples at 200 Hz take ~0.2 s (the first may have been buffered).
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(elapsed_s, 0.15);
  EXPECT_LT(elapsed_s, 1.0);
  EXPECT_EQ(device.counters().samples_dropped, 0u);
  EXPECT_EQ(device.counters().corrupt_packets, 0u);
}

TEST_F(PtyTest, ARefusedRateIsAClearError) {
  start();
  MtiDevice device(device_config(dir.file("mti0"), 300));   // 300 does not divide the emulator's 400 Hz
  device.open();
  try {
    device.configure(default_outputs(300));
    FAIL() << "configure accepted a refused rate";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("SetOutputConfiguration refused: error 0x21 (parameter out of range)"),
              std::string::npos)
        << e.what();
    EXPECT_FALSE(e.device_gone());
  }
  EXPECT_EQ(emulator->stats().refused_configurations, 1u);
  EXPECT_EQ(device.last_device_error().code, 0x21);
}

TEST_F(PtyTest, GoldenPacketsGarbageBadChecksumAndTruncation) {
  start();
  MtiDevice device(device_config(dir.file("mti0"), 100));
  device.open();
  device.configure(default_outputs(100));
  MtiSample s;
  ASSERT_TRUE(read_until(device, s, [](const MtiSample&) { return true; }, 2000ms));
  const MtiCounters before = device.counters();

  const Bytes g1 = test::golden_1(), g4 = test::golden_4(), g6 = test::golden_6();
  const Bytes garbage{0x00, 0xFA, 0x00, 0x55, 0xFA, 0xFA, 0x12};
  Bytes bad = encode_frame(mid::kMtData2, g1);
  bad[10] ^= 0x40;   // a flipped bit in the payload
  const Bytes whole1 = encode_frame(mid::kMtData2, g1);
  const Bytes truncated(whole1.begin(), whole1.begin() + 30);
  emulator->queue_raw(encode_frame(mid::kMtData2, g6));
  emulator->queue_raw(garbage);
  emulator->queue_raw(bad);
  emulator->queue_raw(truncated);
  emulator->queue_raw(whole1);
  emulator->queue_raw(encode_frame(mid::kMtData2, g4));

  ASSERT_TRUE(read_until(device, s, [](const MtiSample& x) { return x.data.packet_counter == 18050; }, 3000ms));
  EXPECT_NEAR(s.data.q_EnuS[1], -0.32308814, 6e-8);
  ASSERT_EQ(device.read_sample(1s, s), ReadStatus::kOk);
  EXPECT_EQ(s.data.packet_counter, 42581);   // the bad and the truncated copies were dropped
  EXPECT_NEAR(s.data.acceleration_S_mps2[2], 9.82217598, 1e-6);
  ASSERT_EQ(device.read_sample(1s, s), ReadStatus::kOk);
  EXPECT_EQ(s.data.packet_counter, 37261);
  EXPECT_DOUBLE_EQ(s.data.temperature_degC, 37.625);

  const MtiCounters after = device.counters();
  EXPECT_EQ(after.parser.checksum_errors - before.parser.checksum_errors, 2u);   // bad + truncated
  EXPECT_GE(after.parser.garbage_bytes - before.parser.garbage_bytes, garbage.size());
  // Sync is lost at the garbage and regained once, at the whole copy of packet 1.
  EXPECT_EQ(after.parser.resyncs - before.parser.resyncs, 1u);
  EXPECT_EQ(after.unknown_items - before.unknown_items, 2u);   // BaroPressure in packets 1 and 4
  EXPECT_EQ(after.corrupt_packets, 0u);
}

TEST_F(PtyTest, PacketCounterGapsAreDroppedSamples) {
  start();
  MtiDevice device(device_config(dir.file("mti0"), 200));
  device.open();
  device.configure(default_outputs(200));
  MtiSample s;
  ASSERT_EQ(device.read_sample(1s, s), ReadStatus::kOk);
  const std::uint64_t dropped_before = device.counters().samples_dropped;
  emulator->skip_counter(5);
  std::uint16_t previous = s.data.packet_counter;
  bool saw_gap = false;
  for (int i = 0; i < 40 && !saw_gap; ++i) {
    ASSERT_EQ(device.read_sample(1s, s), ReadStatus::kOk);
    const auto step = static_cast<std::uint16_t>(s.data.packet_counter - previous);
    if (step != 1) {
      EXPECT_EQ(step, 6);
      saw_gap = true;
    }
    previous = s.data.packet_counter;
  }
  ASSERT_TRUE(saw_gap);
  EXPECT_EQ(device.counters().samples_dropped - dropped_before, 5u);
}

TEST_F(PtyTest, UnplugAndReappearAtTheSamePath) {
  start();
  const std::string path = dir.file("mti0");
  MtiDevice device(device_config(path, 100));
  device.open();
  device.configure(default_outputs(100));
  MtiSample s;
  ASSERT_EQ(device.read_sample(1s, s), ReadStatus::kOk);

  emulator->disconnect();
  ReadStatus r = ReadStatus::kOk;
  const auto end = std::chrono::steady_clock::now() + 2s;
  while (r == ReadStatus::kOk && std::chrono::steady_clock::now() < end) r = device.read_sample(200ms, s);
  EXPECT_EQ(r, ReadStatus::kDeviceGone);
  device.close();
  try {
    device.open();
    FAIL() << "opened a device that is gone";
  } catch (const DeviceError& e) {
    EXPECT_TRUE(e.device_gone());
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }

  emulator->reconnect();
  device.open();
  device.configure(default_outputs(100));
  ASSERT_EQ(device.read_sample(1s, s), ReadStatus::kOk);
  EXPECT_EQ(emulator->stats().connections, 2u);
  EXPECT_EQ(emulator->stats().go_to_measurement, 2u);
}

TEST_F(PtyTest, StopsWhileNobodyReadsTheStream) {
  // Nobody opens the slave: the pty's buffer fills and every packet stalls in write(). stop() used
  // to wait for the mutex that the stalled stream held and never got it (cdcr-mti-emulator ignored
  // SIGINT, 8 runs of 8). A hang, not a speed: the bound is generous.
  EmulatorOptions o;
  o.initial_rate_hz = 2000;
  o.base_rate_hz = 2000;
  start(o);
  std::this_thread::sleep_for(500ms);   // ~4 kB of pty buffer fill in ~30 ms at 2 kHz
  auto stopped = std::async(std::launch::async, [&] { emulator->stop(); });
  if (stopped.wait_for(10s) != std::future_status::ready) {
    std::fprintf(stderr, "FAILED: stop() hangs while the stream stalls\n");
    std::_Exit(1);   // the hung stop() can never be joined: end the test process, fail the test
  }
  EXPECT_GT(emulator->stats().bytes_dropped, 0u) << "the stream never stalled: the test proved nothing";
  EXPECT_FALSE(std::filesystem::exists(dir.file("mti0")));   // stop() unplugged the device
}

TEST(SerialPort, RejectsUnsupportedRatesAndMissingDevices) {
  try {
    SerialPort p("/dev/null", 123456);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("123456"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(is_supported_baud_rate(115200));
  EXPECT_TRUE(is_supported_baud_rate(2000000));
  EXPECT_FALSE(is_supported_baud_rate(100000));
  try {
    SerialPort p("/nonexistent/cdcr_tty", 115200);
    FAIL();
  } catch (const std::system_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cdcr_tty"), std::string::npos) << e.what();
    EXPECT_EQ(e.code().value(), ENOENT);
  }
  EXPECT_THROW(MtiDevice(MtiDeviceConfig{"/dev/x", 1234, 100, 100ms, 3, 2048}), std::invalid_argument);
}

}  // namespace
}  // namespace cdcr::xbus
