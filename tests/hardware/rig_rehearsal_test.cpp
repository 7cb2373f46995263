// The rig's launch file without the devices: cdcr-launch runs deploy/launch/rig_hardware_emulated.yaml
// (the INNFOS drive emulator on UDP loopback, the MTi emulator on a pseudo-terminal, the motor bridge
// with backend hardware, the IMU driver, the estimator: the processes of rig_hardware.yaml), and the
// test watches the data path over DDS: the bridge's cycles at its period, one imu_raw(k) per cycle
// on the bridge's clock, the estimator's tip at rest, no drive fault; SIGINT stops everything with
// exit 0 and the drives disabled. Domain 92.
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <regex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "config/config.hpp"
#include "services/node.hpp"
#include "tests/support/harness.hpp"
#include "tools/launch/process_group.hpp"

namespace cdcr {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using test_harness::file_text;

constexpr std::uint32_t kDomain = 92;

TEST(RigRehearsal, HardwareLaunchFileRunsOnTheEmulatorsEndToEnd) {
  for (const char* exe : {test_harness::kLaunchExe, test_harness::kBridgeExe, test_harness::kEstimatorExe})
    if (exe == nullptr) GTEST_SKIP() << "a service executable is not built";
  const fs::path source(CDCR_SOURCE_DIR);
  const config::ConfigFile rig_file = config::ConfigFile::load(source / "deploy/config/rig_hardware_emulated.yaml");
  // As the bridge reads it (bridge_config.hpp: default 1 ms, within [0.1 ms, 100 ms]).
  const double period_s = rig_file.section("motor_bridge").number("period_s", 1e-3, 1e-4, 0.1);
  const fs::path log_dir = fs::path(CDCR_BINARY_DIR) / "hardware-logs";
  fs::create_directories(log_dir);
  const fs::path launcher_log = log_dir / "launch.log";
  fs::remove(launcher_log);   // ProcessGroup appends

  dds::Participant participant(kDomain, std::string(dds::qos::kParticipantLocalUdp), CDCR_QOS_FILE);
  dds::Reader<msg::MotorRaw> motor_raw(participant, dds::topics::kMotorRaw.name, dds::qos::kRecordReader);
  // The IMU path is BEST_EFFORT: its own (best-effort, deeper) reader profile.
  dds::Reader<msg::ImuRaw> imu_raw(participant, dds::topics::kImuRaw);
  dds::Reader<msg::TipState> tip(participant, dds::topics::kTipState.name, dds::qos::kRecordReader);
  dds::Reader<msg::MotorState> state(participant, dds::topics::kMotorState.name, dds::qos::kRecordReader);

  launch::ProcessGroup group(5000ms);
  const auto id = group.start(launch::ProcessSpec{
      "launch",
      {test_harness::kLaunchExe, (source / "deploy/launch/rig_hardware_emulated.yaml").string(), "--domain",
       std::to_string(kDomain)},
      {},
      launcher_log});

  std::map<std::uint64_t, msg::MotorRaw> raws;
  std::map<std::uint64_t, msg::ImuRaw> imus;
  std::map<std::uint64_t, msg::TipState> tips;
  std::uint32_t fault_flags_seen = 0;
  std::uint64_t states = 0;
  const auto poll = [&] {
    msg::MotorRaw r;
    while (motor_raw.take(r) == dds::Result::kOk) raws[r.header().cycle()] = r;
    msg::ImuRaw i;
    while (imu_raw.take(i) == dds::Result::kOk) imus[i.header().cycle()] = i;
    msg::TipState t;
    while (tip.take(t) == dds::Result::kOk) tips[t.header().cycle()] = t;
    msg::MotorState s;
    while (state.take(s) == dds::Result::kOk) {
      ++states;
      fault_flags_seen |= s.fault_flags();
    }
  };
  // Up to 30 s for the start (discovery, the emulators, the drives' enable), then 4 s observed.
  const auto start_deadline = std::chrono::steady_clock::now() + 30s;
  while (tips.empty() && std::chrono::steady_clock::now() < start_deadline && group.running(id)) {
    poll();
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_FALSE(tips.empty()) << "no tip_state within 30 s; launcher log " << launcher_log << ":\n"
                             << file_text(launcher_log);
  raws.clear();
  imus.clear();
  tips.clear();
  const auto wall0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - wall0 < 4s) {
    poll();
    std::this_thread::sleep_for(2ms);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  ASSERT_TRUE(group.running(id)) << file_text(launcher_log);
  ASSERT_TRUE(group.signal(id, SIGINT));
  const launch::ExitStatus exit = group.wait(id, 20s);
  EXPECT_TRUE(exit.success()) << exit.describe() << "\n" << file_text(launcher_log);

  // The bridge's clock: cycles at period_s (an overrun restarts the clock and loses cycles: at most
  // 40 % of them on a loaded shared machine, never more than the wall time holds), t_s = k * period.
  ASSERT_GT(raws.size(), 100u);
  const auto& first = raws.begin()->second;
  const auto& last = raws.rbegin()->second;
  const double cycles = static_cast<double>(last.header().cycle() - first.header().cycle());
  EXPECT_GT(cycles * period_s / wall_s, 0.6) << cycles << " cycles in " << wall_s << " s";
  EXPECT_LT(cycles * period_s / wall_s, 1.1) << cycles << " cycles in " << wall_s << " s";
  EXPECT_GE(last.t_s() - first.t_s(), cycles * period_s - 1e-9);   // overruns only add time
  // One imu_raw(k) for (nearly) every motor_raw(k), on the bridge's clock, from a still IMU.
  std::size_t matched = 0;
  std::vector<double> offsets_s;
  for (const auto& [k, imu] : imus) {
    const auto raw = raws.find(k);
    if (raw == raws.end()) continue;
    ++matched;
    offsets_s.push_back(std::abs(imu.t_s() - raw->second.t_s()));
    const auto& f = imu.specific_force_B_mps2();
    EXPECT_NEAR(f[2], 9.81, 0.5) << "cycle " << k;
    const auto& q = imu.q_WB();
    EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0, 1e-6);
  }
  // Two free-running 400 Hz clocks (the bridge's, the emulated MTi's): near zero phase a cycle
  // finds no fresh sample now and then (counted by the driver), and this observer's reader of the
  // best-effort IMU topic drops samples when the host is overloaded: 90-95 % arrive on a quiet
  // machine, 31 % were seen with two busy loops beside the eight processes. One imu_raw(k) per
  // cycle exactly is the IMU driver's DDS test (hardware/imu_driver/test); here: the path works.
  EXPECT_GT(static_cast<double>(matched), 0.25 * static_cast<double>(raws.size()))
      << matched << " imu_raw of " << raws.size() << " cycles";
  // Most IMU samples are within two of their periods of the cycle they are published with (the 95th
  // percentile: single stalls of a loaded machine aside).
  ASSERT_FALSE(offsets_s.empty());
  std::sort(offsets_s.begin(), offsets_s.end());
  const double p95_s = offsets_s[offsets_s.size() * 95 / 100];
  EXPECT_LT(p95_s, 2 * period_s + 0.005) << "median " << offsets_s[offsets_s.size() / 2] << " s";
  std::printf("[ figures ] %zu cycles in %.2f s, %zu with imu_raw, imu t_s - cycle t_s: median %.2f ms, p95 %.2f ms\n",
              raws.size(), wall_s, matched, offsets_s[offsets_s.size() / 2] * 1e3, p95_s * 1e3);
  // The estimator: a tip for the cycles, at rest (encoders at zero, IMU still) and valid at the end.
  EXPECT_GT(static_cast<double>(tips.size()), 0.6 * static_cast<double>(raws.size()));
  ASSERT_FALSE(tips.empty());
  const msg::TipState& t = tips.rbegin()->second;
  EXPECT_NE(t.status_flags() & msg::TIP_VALID, 0u);
  EXPECT_NEAR(t.p_WT_m()[0], 0.0, 0.01);
  EXPECT_NEAR(t.p_WT_m()[1], 0.0, 0.01);
  EXPECT_NEAR(t.p_WT_m()[2], 0.30, 0.01);
  EXPECT_GT(states, 100u);
  EXPECT_EQ(fault_flags_seen, 0u) << std::hex << fault_flags_seen;

  // The bridge disabled the drives on the way out (its log, in the launcher's log directory).
  std::smatch m;
  const std::string launch_text = file_text(launcher_log);
  ASSERT_TRUE(std::regex_search(launch_text, m, std::regex("logs in (\\S+)"))) << launch_text;
  const std::string bridge_log = file_text(fs::path(m[1].str()) / "motor_bridge.log");
  EXPECT_NE(bridge_log.find("innfos: disable sent to all drives (0 not acknowledged)"), std::string::npos)
      << bridge_log.substr(bridge_log.size() > 3000 ? bridge_log.size() - 3000 : 0);
}

}  // namespace
}  // namespace cdcr
