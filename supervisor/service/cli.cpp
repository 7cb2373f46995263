#include "supervisor/service/cli.hpp"

#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "config/cli_checks.hpp"
#include "services/node.hpp"
#include "supervisor/service/client.hpp"
#include "supervisor/service/supervisor_node.hpp"

namespace cdcr::supervisor {
namespace {

int print_reply(const ClientReply& reply) {
  std::FILE* stream = reply.exit_code == cdcr::exit_code::kOk ? stdout : stderr;
  std::fprintf(stream, "%s\n", reply.message.c_str());
  return reply.exit_code;
}

}  // namespace

int supervisor_main(int argc, char** argv) {
  dds::NodeOptions node;
  try {
    node = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-supervisor: %s\n", e.what());
    return cdcr::exit_code::kUsage;
  }
  CLI::App app{
      "cdcr-supervisor: the state machine, health monitor, trajectory source and controller switch of the CDCR "
      "services (docs/services.md), and its client commands. Without a subcommand it serves."};
  app.require_subcommand(0, 1);
  dds::add_node_options(app, node);   // also before a subcommand, and for the default `serve`

  ClientOptions client;
  const auto add_client = [&](CLI::App* sub, double default_timeout_s) {
    dds::add_node_options(*sub, node);
    client.timeout_s = default_timeout_s;
    sub->add_option("--timeout-s", client.timeout_s, "seconds to wait for the supervisor's answer")
        ->capture_default_str()
        ->check(cdcr::cli::kPositive);
  };

  CLI::App* serve_cmd = app.add_subcommand("serve", "run the supervisor daemon (the default)");
  dds::add_node_options(*serve_cmd, node);
  std::string active_name, standby_name;
  serve_cmd->add_option("--active", active_name,
                        "controller active from the start (overrides supervisor.default_active; default: the first seen)");
  serve_cmd->add_option("--standby", standby_name,
                        "its standby (overrides supervisor.default_standby; default: the next one seen)");
  const cdcr::PrintConfigFlag print_config(app), serve_print_config(*serve_cmd);

  CLI::App* status_cmd = app.add_subcommand("status", "print the system status: state, controllers, health, counters");
  add_client(status_cmd, 2.0);
  bool json = false;
  status_cmd->add_flag("--json", json, "print JSON (for scripts)");

  CLI::App* switch_cmd = app.add_subcommand(
      "switch", "make controller NAME active; answers once the motor bridge applies it (or fails after 2 s of cycles)");
  add_client(switch_cmd, 2.0);
  std::string switch_name;
  double at_s = -1.0;
  switch_cmd->add_option("NAME", switch_name, "the controller's --id")->required();
  switch_cmd->add_option("--at-s", at_s, "trajectory time at which the switch takes effect (default: now + lead cycles)")
      ->check(cdcr::cli::kNonNegative);
  switch_cmd->add_option("--switch-wait-s", client.switch_wait_s,
                         "once a supervisor answered the discovery, wait this long for the handover")
      ->capture_default_str()
      ->check(cdcr::cli::kNonNegative);

  CLI::App* run_cmd = app.add_subcommand("run", "run a trajectory: approach its start, track it, hold its end");
  add_client(run_cmd, 2.0);
  std::string trajectory;
  double duration_s = 0.0;
  run_cmd->add_option("TRAJECTORY", trajectory, "circle, spiral, or the name of a CSV file (t_s,x_m,y_m,z_m) in the supervisor's trajectory_dir, e.g. square.csv (a name, never a path: the file is read on the supervisor's host)")->required();
  auto* duration_opt = run_cmd->add_option("--duration-s", duration_s,
                                           "duration of circle/spiral (default: supervisor.trajectory_duration_s, 5 s)")
                           ->check(cdcr::cli::kPositive);
  std::uint64_t at_cycle = 0;
  run_cmd->add_option("--at-cycle", at_cycle,
                      "start at this control cycle (deterministic in lockstep; refused if already past). The reply "
                      "comes when the run is accepted, not when it starts (default 0: now)")
      ->check(cdcr::cli::kCount);

  CLI::App* hold_cmd = app.add_subcommand("hold", "hold the current reference position");
  add_client(hold_cmd, 2.0);
  CLI::App* estop_cmd = app.add_subcommand("estop", "emergency stop: zero torque until reset");
  add_client(estop_cmd, 2.0);
  CLI::App* reset_cmd = app.add_subcommand("reset", "leave fault or e-stop for idle");
  add_client(reset_cmd, 2.0);

  CLI::App* wait_cmd = app.add_subcommand(
      "wait", "block until cdcr/system_status meets every condition given (exit 0), the timeout passes (exit 3), or "
              "the system is in fault or e-stop and the condition needs a run (exit 5, at once)");
  std::string wait_state, wait_segment;
  double wait_time = 0.0;
  dds::add_node_options(*wait_cmd, node);
  double wait_timeout_s = 60.0;
  wait_cmd->add_option("--state", wait_state, "idle, running, hold, fault or estop")
      ->check(CLI::IsMember({"idle", "running", "hold", "fault", "estop"}));
  auto* wait_time_opt = wait_cmd->add_option("--trajectory-time", wait_time,
                                             "trajectory time reached (s, on the tracked trajectory or its hold)");
  wait_cmd->add_option("--segment", wait_segment, "track or hold (also none, approach)")
      ->check(CLI::IsMember({"none", "approach", "track", "hold"}));
  bool wait_ready = false;
  wait_cmd->add_flag("--ready", wait_ready,
                     "ready for `run`: bridge and estimator alive, an active controller, no fault or e-stop");
  wait_cmd->add_option("--timeout-s", wait_timeout_s, "give up after this many seconds")
      ->capture_default_str()
      ->check(cdcr::cli::kPositive);

  return cdcr::run_cli_main(app, argc, argv, "cdcr-supervisor", [&]() -> int {
    const bool serving = serve_cmd->parsed() || app.get_subcommands().empty();
    dds::setup_logging(serving ? "supervisor" : "supervisor-client", node.log_level);
    if (serving) return serve(node, active_name, standby_name, print_config.asked() || serve_print_config.asked());

    const dds::Participant participant = dds::make_participant(node);
    if (status_cmd->parsed()) {
      const StatusReport report = query_status(participant, client);
      if (report.reply.exit_code != cdcr::exit_code::kOk) return print_reply(report.reply);
      std::printf("%s\n", json ? format_status_json(report).c_str() : format_status_text(report).c_str());
      return cdcr::exit_code::kOk;
    }
    if (switch_cmd->parsed())
      return print_reply(send_request(participant, msg::COMMAND_SWITCH, switch_name, at_s, client));
    if (run_cmd->parsed()) {
      std::string argument = trajectory;
      const bool named = trajectory == "circle" || trajectory == "spiral";
      if (!named) {
        if (duration_opt->count() > 0)
          throw std::invalid_argument("--duration-s applies to circle and spiral; a waypoint file sets its own times");
        // The supervisor runs on this host but maybe in another directory.
        std::error_code ec;
        const auto absolute = std::filesystem::absolute(trajectory, ec);
        if (!ec && std::filesystem::exists(absolute)) argument = absolute.lexically_normal().string();
      }
      return print_reply(send_request(participant, msg::COMMAND_RUN, argument,
                                      duration_opt->count() > 0 ? duration_s : -1.0, client, at_cycle));
    }
    if (hold_cmd->parsed()) return print_reply(send_request(participant, msg::COMMAND_HOLD, "", -1.0, client));
    if (estop_cmd->parsed()) return print_reply(send_request(participant, msg::COMMAND_ESTOP, "", -1.0, client));
    if (reset_cmd->parsed()) return print_reply(send_request(participant, msg::COMMAND_RESET, "", -1.0, client));
    if (wait_cmd->parsed()) {
      WaitCondition condition;
      if (!wait_state.empty()) condition.state = parse_state(wait_state);
      if (!wait_segment.empty()) condition.segment = parse_segment(wait_segment);
      if (wait_time_opt->count() > 0) condition.trajectory_time_s = wait_time;
      condition.ready = wait_ready;
      const WaitResult result = wait_for_status(participant, condition, wait_timeout_s);
      std::fprintf(result.exit_code == cdcr::exit_code::kOk ? stdout : stderr, "%s\n", result.message.c_str());
      return result.exit_code;
    }
    return cdcr::exit_code::kUsage;
  });
}

}  // namespace cdcr::supervisor
