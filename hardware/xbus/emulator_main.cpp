// cdcr-mti-emulator: a fake MTi on a pseudo-terminal (emulator/mti_emulator.hpp), for rehearsing the
// hardware launch without the device. Not the device: see docs/hardware_imu.md.
#include <csignal>

#include <atomic>
#include <chrono>
#include <exception>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "config/cli_main.hpp"
#include "hardware/xbus/emulator/mti_emulator.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  using namespace cdcr::xbus;
  CLI::App app{"cdcr-mti-emulator: a fake Xsens MTi (Xbus over a pseudo-terminal). Creates a pty, links "
               "--link PATH to its slave, answers GoToConfig / ReqDID / SetOutputConfiguration / "
               "GoToMeasurement and streams a still IMU (gravity on +z of ENU, white noise) at the configured "
               "rate. Stops on SIGINT/SIGTERM."};
  EmulatorOptions o;
  std::string log_level = "info";
  double stats_period_s = 5.0;
  o.accel_noise_mps2 = 0.002;
  o.gyro_noise_radps = 0.0005;
  app.add_option("--link", o.link_path, "symlink to create for the device (e.g. /tmp/mti0)")->required();
  app.add_option("--base-rate", o.base_rate_hz, "rates that divide it are accepted, others get Error 0x21")
      ->check(CLI::Range(1, 2000))->capture_default_str();
  app.add_option("--initial-rate", o.initial_rate_hz, "streaming rate before any configuration")
      ->check(CLI::Range(1, 2000))->capture_default_str();
  app.add_option("--accel-noise", o.accel_noise_mps2, "accelerometer white noise, m/s^2 (std dev)")
      ->check(CLI::Range(0.0, 10.0))->capture_default_str();
  app.add_option("--gyro-noise", o.gyro_noise_radps, "gyroscope white noise, rad/s (std dev)")
      ->check(CLI::Range(0.0, 10.0))->capture_default_str();
  app.add_option("--seed", o.seed, "noise seed")->capture_default_str();
  app.add_option("--stats-period", stats_period_s, "seconds between statistics log lines")
      ->check(CLI::Range(0.1, 3600.0))->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  return cdcr::run_cli_main(app, argc, argv, "cdcr-mti-emulator", [&] {
    spdlog::set_pattern("[%H:%M:%S.%e] [mti_emulator] [%^%l%$] %v");   // the services' line format
    spdlog::set_level(spdlog::level::from_str(log_level));
    MtiEmulator emulator(o);
    emulator.start();
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    spdlog::info("MTi emulator on {} -> {}, streaming at {} Hz", o.link_path, emulator.slave_path(),
                 o.initial_rate_hz);
    auto next_stats = std::chrono::steady_clock::now() + std::chrono::duration<double>(stats_period_s);
    while (!g_stop.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (std::chrono::steady_clock::now() >= next_stats) {
        next_stats += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(stats_period_s));
        const EmulatorStats s = emulator.stats();
        spdlog::info("measuring {} at {} Hz: {} packets, GoToConfig {}, SetOutputConfiguration {} ({} refused), "
                     "GoToMeasurement {}, bytes dropped {}",
                     s.measuring, s.rate_hz, s.packets_streamed, s.go_to_config, s.set_output_configuration,
                     s.refused_configurations, s.go_to_measurement, s.bytes_dropped);
      }
    }
    emulator.stop();
    spdlog::info("stopped");
    return cdcr::exit_code::kOk;
  });
}
