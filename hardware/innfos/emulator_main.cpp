// cdcr-innfos-emulator: INNFOS drives behind an emulated ECB gateway on loopback UDP, for rehearsing the motor
// bridge and the launch file without hardware. Written from the public protocol pages, not checked on a device.
#include <arpa/inet.h>

#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "config/cli_checks.hpp"
#include "config/cli_main.hpp"
#include "hardware/innfos/emulator.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  cdcr::innfos::EmulatorConfig config;
  CLI::App app{"cdcr-innfos-emulator: emulated INNFOS QDD drives behind an ECB gateway (UDP, ECB framing) on\n"
               "loopback. Point motor_bridge.hardware.gateway_host/gateway_port (or cdcr-motor-tool) at it.\n"
               "Exit codes: 0 stopped by SIGINT/SIGTERM, 1 runtime failure, 2 bad flag."};
  app.add_option("--port", config.port, "UDP port (0: ephemeral, printed)")->check(CLI::Range(0, 65535));
  app.add_option("--host", config.host, "IPv4 address to bind (loopback)");
  std::string can_interface;
  app.add_option("--can-interface", can_interface, "also serve this SocketCAN interface (vcan0, ...)");
  app.add_option("--addresses", config.addresses, "device ids, e.g. 1,2,3,4")->delimiter(',')
      ->check(CLI::Range(1, 254));
  app.add_option("--current-full-scale", config.current_full_scale_A, "A at IQ24 1.0")->check(cdcr::cli::kPositive);
  app.add_option("--gear-ratio", config.gear_ratio, "device revolutions per output revolution")
      ->check(cdcr::cli::kPositive);
  std::string level = "info";
  double linger_s = 1.0;
  app.add_option("--linger-s", linger_s,
                 "after SIGINT/SIGTERM, keep answering this long (s) before exiting: real drives outlive the "
                 "process that stops them, and a launcher stops every process at once, so the motor bridge's "
                 "disable on its way out still gets its acknowledgements (at most 4 s: below the launch files' "
                 "5 s stop grace)")
      ->check(CLI::Range(0.0, 4.0))->capture_default_str();
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  // Logs (and run_cli_main's error line) on stderr: stdout carries "port: N" for whoever started it.
  spdlog::set_default_logger(spdlog::stderr_color_mt("innfos_emulator"));
  return cdcr::run_cli_main(app, argc, argv, "cdcr-innfos-emulator", [&] {
    spdlog::set_level(spdlog::level::from_str(level));
    spdlog::set_pattern("[%H:%M:%S.%e] [innfos_emulator] [%^%l%$] %v");   // the services' line format
    in_addr parsed{};
    if (::inet_pton(AF_INET, config.host.c_str(), &parsed) != 1)
      throw std::invalid_argument("--host: '" + config.host + "' is not an IPv4 address (e.g. 127.0.0.1)");
    for (std::size_t i = 0; i < config.addresses.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (config.addresses[i] == config.addresses[j])
          throw std::invalid_argument("--addresses: device id " + std::to_string(config.addresses[i]) +
                                      " is given twice");
    cdcr::innfos::Emulator emulator(config);
    emulator.start();
    if (!can_interface.empty()) {
      emulator.start_can(can_interface);
      spdlog::info("cdcr-innfos-emulator: also on CAN interface {}", can_interface);
    }
    spdlog::info("cdcr-innfos-emulator: {} drives on udp {}:{}", config.addresses.size(), config.host,
                 emulator.port());
    std::printf("port: %d\n", emulator.port());
    std::fflush(stdout);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    while (g_stop == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    spdlog::info("cdcr-innfos-emulator: stopping in {:.1f} s (the drives still answer until then)", linger_s);
    std::this_thread::sleep_for(std::chrono::duration<double>(linger_s));
    emulator.stop();
    return cdcr::exit_code::kOk;
  });
}
