// cdcr-launch FILE: starts the processes of a launch file, runs its script, stops them all.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <iostream>

#include "services/node.hpp"
#include "services/stop_signals.hpp"
#include "tools/launch/launcher.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  CLI::App app{
      "cdcr-launch: starts the processes of a launch file (deploy/launch/*.yaml), runs its script or,\n"
      "without one, runs until SIGINT/SIGTERM, then stops everything (SIGTERM, grace, SIGKILL).\n"
      "--domain, --clock, --qos, --qos-host, --qos-profile, --security, --rt-priority, --log-level and\n"
      "--ros2-names, when given, reach every child through CDCR_DOMAIN, CDCR_CLOCK, FASTRTPS_DEFAULT_PROFILES_FILE,\n"
      "CDCR_QOS_HOST_FILE, CDCR_QOS_PROFILE, CDCR_SECURITY_DIR, CDCR_RT_PRIORITY, CDCR_LOG_LEVEL and\n"
      "CDCR_ROS2_NAMES (over the\n"
      "file's environment; a child's own --log-level in the file wins); each process names its own --identity.\n"
      "Exit: 0 done or stopped, 1 a required process or a script step failed, 2 bad launch file or flag."};
  app.set_help_flag("-h,--help", "print this help and exit");
  dds::NodeOptions node;
  try {
    node = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::cerr << "cdcr-launch: " << e.what() << "\n";
    return cdcr::exit_code::kUsage;
  }
  dds::add_node_options(app, node);
  // Per-process flags: refused below with the reason, and not listed in --help (group "" hides them).
  app.get_option("--config")->group("");
  app.get_option("--identity")->group("");
  std::string file;
  app.add_option("file", file, "launch file (YAML)")->required()->check(CLI::ExistingFile);
  std::string log_dir;
  app.add_option("--log-dir", log_dir, "directory for the per-process logs (default: cdcr-logs/<file>-<time>-<pid>)");
  bool dry_run = false;
  app.add_flag("--dry-run", dry_run, "print what would be started and exit");
  double start_gap_s = -1.0;
  app.add_option("--start-gap-s", start_gap_s, "pause between the starts of the processes (default: the file's start_gap_s, 0)")
      ->check(CLI::Range(0.0, 60.0));
  double stop_grace_s = -1.0;
  app.add_option("--stop-grace-s", stop_grace_s, "SIGTERM -> SIGKILL grace (default: the file's stop_grace_s, 5)")
      ->check(CLI::Range(0.0, 600.0));

  return cdcr::run_cli_main(app, argc, argv, "launch", [&]() -> int {
    dds::setup_logging("launch", node.log_level);
    if (app.count("--config") > 0) {
      throw std::invalid_argument("--config: cdcr-launch takes none; give each process its --config in the launch file's args");
    }
    if (app.count("--identity") > 0) {
      throw std::invalid_argument("--identity: cdcr-launch takes none; give each process its --identity in the launch file's args");
    }
    launch::LaunchOptions options;
    if (app.count("--domain") > 0) options.domain_id = node.domain_id;
    if (app.count("--clock") > 0) options.clock = std::string(dds::to_string(node.clock));
    if (app.count("--qos") > 0) options.qos_file = node.qos_file;
    if (app.count("--qos-profile") > 0) options.qos_profile = node.participant_profile;
    if (app.count("--qos-host") > 0) options.host_qos_file = node.host_qos_file;
    if (app.count("--security") > 0) options.security_dir = node.security_dir;
    if (app.count("--rt-priority") > 0) options.rt_priority = node.rt_priority;
    if (app.count("--log-level") > 0) options.log_level = node.log_level;
    options.ros2_names = app.count("--ros2-names") > 0;
    if (stop_grace_s >= 0.0) options.stop_grace_s = stop_grace_s;
    if (start_gap_s >= 0.0) options.start_gap_s = start_gap_s;
    options.log_dir = log_dir;

    launch::Launcher launcher(launch::LaunchFile::load(file), options, dry_run);
    if (dry_run) {
      launcher.describe(std::cout);
      return cdcr::exit_code::kOk;
    }
    std::atomic<bool> stop{false};
    dds::StopOnSignals signals([&stop](int signal_number) {
      spdlog::info("signal {}: stopping", signal_number);
      stop.store(true);
    });
    return launcher.run(stop, std::cout);
  });
}
