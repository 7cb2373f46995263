// SocketCAN: needs a virtual CAN interface (vcan module + CAP_NET_ADMIN); skipped with the reason otherwise.
#include <linux/can.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <cstdlib>
#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "hardware/innfos/emulator.hpp"
#include "hardware/innfos/motor_group.hpp"

namespace cdcr::innfos {
namespace {

std::string run(const std::string& command) {
  std::string out;
  if (FILE* p = ::popen((command + " 2>&1").c_str(), "r")) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    ::pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

TEST(SocketCan, MissingInterfaceIsNamed) {
  try {
    SocketCanTransport t("cdcrnocan9");
    FAIL() << "opened a missing interface";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cdcrnocan9"), std::string::npos) << e.what();
  }
}

TEST(SocketCan, MotorGroupOverVcan) {
  const std::string ifname = "vcancdcr6";
  run("ip link del dev " + ifname);
  const std::string add = run("ip link add dev " + ifname + " type vcan");
  const std::string up = run("ip link set up " + ifname);
  if (!add.empty() || !up.empty() || ::if_nametoindex(ifname.c_str()) == 0)
    GTEST_SKIP() << "cannot create a vcan interface here (needs the vcan module and CAP_NET_ADMIN): "
                 << (add.empty() ? up : add);

  // The device side: the emulator's SocketCAN server on the same interface.
  EmulatorConfig ec;
  Emulator emulator(ec);
  emulator.start_can(ifname);
  MotorGroupConfig c;
  c.transport = "socketcan";
  c.can_interface = ifname;
  c.response_timeout_s = 0.5;
  {
    MotorGroup g(open_transport(c), c);
    g.enable_current_mode();
    for (const int a : ec.addresses) EXPECT_TRUE(emulator.drive(a).enabled);
    // 1.2 N m / 0.6 N m/A = 2 A on every drive (direction +1), as a fraction of the 33 A full scale.
    const double expected_fraction = 1.2 / c.torque_constant_Nm_per_A / c.current_full_scale_A;
    g.command_torque({1.2, 1.2, 1.2, 1.2});
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    bool received = false;
    while (!received && std::chrono::steady_clock::now() < deadline) {
      g.poll(static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::steady_clock::now().time_since_epoch()).count()));
      received = true;
      for (const int a : ec.addresses)
        received = received && std::abs(emulator.drive(a).current_fraction - expected_fraction) < 1e-7;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    EXPECT_TRUE(received);
    EXPECT_EQ(g.fault_flags(), 0u);
  }
  for (const int a : ec.addresses) EXPECT_FALSE(emulator.drive(a).enabled);
  emulator.stop();
  run("ip link del dev " + ifname);
}

}  // namespace
}  // namespace cdcr::innfos
