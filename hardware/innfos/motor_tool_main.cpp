// cdcr-motor-tool: bring-up helper for the INNFOS drives (scan, read positions for zeroing, alarms, clear
// alarms, disable) over the ECB gateway (UDP) or SocketCAN. Not RT; every request waits for its reply.
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "hardware/innfos/motor_group.hpp"
#include "config/archive.hpp"
#include "config/cli_main.hpp"

namespace innfos = cdcr::innfos;

namespace {
struct Options {
  std::string config_file;
  std::string transport = "udp";
  std::string host = "192.168.1.30";
  int port = 2000;
  std::string can_interface = "can0";
  std::vector<int> addresses;
  double timeout_s = 0.1;
};

bool ask(innfos::Transport& t, const innfos::Message& q, double timeout_s, innfos::Reply& r, double scale_A) {
  innfos::Message m;
  if (innfos::transact(t, q, m, timeout_s) != innfos::Status::ok) return false;
  return innfos::decode_reply(m, scale_A, r) == innfos::Status::ok;
}

/// The tool once its flags are parsed; throws as run_guarded expects (invalid_argument: bad input).
int run(const CLI::App& app, Options& o, const std::string& level) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("motor_tool"));
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");   // the services' line format
  const std::string sub = app.get_subcommands().front()->get_name();

  innfos::MotorGroupConfig config;
  if (!o.config_file.empty())
    config = cdcr::config::read_params<innfos::MotorGroupConfig>(
        cdcr::config::ConfigFile::load(o.config_file).section("motor_bridge").section("hardware"));
  // Flags given on the command line win over the file.
  if (app.count("--transport") || o.config_file.empty()) config.transport = o.transport;
  if (app.count("--gateway-host") || o.config_file.empty()) config.gateway_host = o.host;
  if (app.count("--gateway-port") || o.config_file.empty()) config.gateway_port = o.port;
  if (app.count("--can-interface") || o.config_file.empty()) config.can_interface = o.can_interface;
  std::vector<int> addresses = o.addresses;
  if (addresses.empty() && sub != "scan") addresses.assign(config.addresses.begin(), config.addresses.end());

  auto transport = innfos::open_transport(config);
  if (sub == "scan" && addresses.empty()) {
    if (config.transport == "udp") {
      // The ECB's query (EE 00 02 00 00 ED): every actuator answers its id and serial, "about 0.5 s".
      if (transport->send(innfos::make_read(0, innfos::cmd::ecb_query)) != innfos::Status::ok)
        throw std::runtime_error("cannot send the ECB query");
      const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(800);
      innfos::Message m;
      while (std::chrono::steady_clock::now() < end)
        if (transport->receive(m, std::chrono::milliseconds(50)) == innfos::Status::ok &&
            m.command == innfos::cmd::ecb_query && m.length == 4) {
          std::printf("drive %3d: serial %08X\n", m.address, static_cast<unsigned>(innfos::params_i32(m)));
          addresses.push_back(m.address);
        }
    } else {
      for (int a = 1; a <= 254; ++a) addresses.push_back(a);
    }
    if (!app.count("--timeout")) o.timeout_s = 0.02;  // 254 heartbeats x 20 ms: 5 s at most
  }
  const double scale = config.current_full_scale_A;
  int failures = 0;
  std::vector<double> positions;
  for (const int a8 : addresses) {
    const auto a = static_cast<std::uint8_t>(a8);
    innfos::Reply r;
    if (sub == "scan") {
      if (!ask(*transport, innfos::make_heartbeat(a), o.timeout_s, r, scale)) continue;
      innfos::Reply mode, cs, en;
      const bool m_ok = ask(*transport, innfos::make_read(a, innfos::cmd::read_mode), o.timeout_s, mode, scale);
      const bool e_ok = ask(*transport, innfos::make_read(a, innfos::cmd::read_enabled), o.timeout_s, en, scale);
      const bool c_ok = ask(*transport, innfos::make_read(a, innfos::cmd::read_current_scale), o.timeout_s, cs, scale);
      std::printf("drive %3d: answers; mode %s; %s; current full scale %s\n", a8,
                  m_ok ? std::to_string(static_cast<int>(mode.value)).c_str() : "?",
                  e_ok ? (en.success ? "enabled" : "disabled") : "enable state ?",
                  c_ok ? fmt::format("{:.2f} A", cs.value).c_str() : "?");
      positions.push_back(0);
    } else if (sub == "read") {
      innfos::Reply pos, spd, cur;
      if (!ask(*transport, innfos::make_read(a, innfos::cmd::read_position), o.timeout_s, pos, scale) ||
          !ask(*transport, innfos::make_read(a, innfos::cmd::read_speed), o.timeout_s, spd, scale) ||
          !ask(*transport, innfos::make_read(a, innfos::cmd::read_current), o.timeout_s, cur, scale)) {
        std::printf("drive %3d: no reply\n", a8);
        ++failures;
        positions.push_back(0.0);
        continue;
      }
      std::printf("drive %3d: position %.6f rev, speed %.2f rpm, current %.3f A (device side)\n", a8, pos.value,
                  spd.value, cur.value);
      positions.push_back(pos.value);
    } else if (sub == "alarms") {
      if (!ask(*transport, innfos::make_read_alarm(a), o.timeout_s, r, scale)) {
        std::printf("drive %3d: no reply\n", a8);
        ++failures;
        continue;
      }
      std::printf("drive %3d: alarm 0x%04X", a8, r.alarm_bits);
      for (std::uint32_t bit = 1; bit <= 0x8000; bit <<= 1)
        if (r.alarm_bits & bit) std::printf(" [%s]", innfos::alarm::name(bit));
      std::printf("\n");
    } else if (sub == "clear-alarms") {
      const bool ok = ask(*transport, innfos::make_clear_alarm(a), o.timeout_s, r, scale) && r.success;
      std::printf("drive %3d: %s\n", a8, ok ? "alarm cleared" : "clear not acknowledged");
      failures += ok ? 0 : 1;
    } else if (sub == "disable") {
      innfos::Message zero;
      (void)innfos::make_current(a, 0.0, zero);
      (void)transport->send(zero);
      const bool ok = ask(*transport, innfos::make_enable(a, false), o.timeout_s, r, scale) && r.success;
      std::printf("drive %3d: %s\n", a8, ok ? "disabled" : "disable not acknowledged");
      failures += ok ? 0 : 1;
    }
  }
  if (sub == "scan") {
    std::printf("%zu drive(s) answered via %s\n", positions.size(), transport->describe().c_str());
    return positions.empty() ? 1 : 0;
  }
  if (sub == "read" && failures == 0) {
    std::string line = "zero_position_rev: [";
    for (std::size_t i = 0; i < positions.size(); ++i)
      line += fmt::format("{}{:.6f}", i ? ", " : "", positions[i]);
    std::printf("%s]\n", line.c_str());
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"cdcr-motor-tool: INNFOS drive bring-up. Subcommands: scan, read, alarms, clear-alarms, disable.\n"
               "Exit codes: 0 ok, 1 a drive did not answer or failed, 2 bad flag or configuration."};
  app.require_subcommand(1);
  app.fallthrough();   // the options also after the subcommand (cdcr-motor-tool scan --gateway-port 2000)
  app.add_option("--config", o.config_file, "YAML with motor_bridge.hardware (transport, gateway, addresses)")
      ->check(CLI::ExistingFile);
  app.add_option("--transport", o.transport, "udp (ECB gateway) or socketcan")
      ->check(CLI::IsMember({"udp", "socketcan"}));
  app.add_option("--gateway-host", o.host, "ECB gateway address (factory 192.168.1.30)");
  app.add_option("--gateway-port", o.port, "ECB gateway UDP port (factory 2000)")->check(CLI::Range(1, 65535));
  app.add_option("--can-interface", o.can_interface, "SocketCAN interface (can0, vcan0)");
  app.add_option("--addresses", o.addresses, "device ids (default: the config's, or 1..254 for scan)")
      ->delimiter(',')->check(CLI::Range(1, 254));
  app.add_option("--timeout", o.timeout_s, "reply timeout per request in s")->check(CLI::Range(1e-3, 10.0));
  std::string level = "warn";
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  app.add_subcommand("scan", "list the drives (udp: the ECB query 0x02; socketcan: a heartbeat to each of 1..254, or --addresses) with "
                             "their mode, enable state and current full scale");
  app.add_subcommand("read", "print position/speed/current and the YAML line zero_position_rev: [...]");
  app.add_subcommand("alarms", "print each drive's alarm code and its meaning");
  app.add_subcommand("clear-alarms", "clear each drive's alarm (after fixing its cause)");
  app.add_subcommand("disable", "current 0, then disable each drive");
  return cdcr::run_cli_main(app, argc, argv, "cdcr-motor-tool", [&] { return run(app, o, level); });
}
