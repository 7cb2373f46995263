#include "supervisor/service/supervisor_core.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "config/config.hpp"

namespace cdcr::supervisor {

SupervisorSettings SupervisorSettings::from_config(const YAML::Node& root, const std::string& origin) {
  const config::ConfigSection s(root, "supervisor", origin);
  s.allow_only({"approach_ramp_s", "approach_hold_s", "switch_lead_cycles", "switch_min_lead_cycles",
                "switch_reply_timeout_s", "status_period_s", "trajectory_duration_s", "trajectory_dir", "default_active",
                "default_standby", "controller_alive_s", "health", "fault", "workspace", "reachability_step_s"});
  SupervisorSettings out;
  out.approach_ramp_s = s.number("approach_ramp_s", out.approach_ramp_s, 0.0, 600.0);
  out.approach_hold_s = s.number("approach_hold_s", out.approach_hold_s, 0.0, 600.0);
  out.switch_lead_cycles = static_cast<std::uint64_t>(
      s.integer("switch_lead_cycles", static_cast<long long>(out.switch_lead_cycles), 1, 1'000'000));
  out.switch_min_lead_cycles = static_cast<std::uint64_t>(
      s.integer("switch_min_lead_cycles", static_cast<long long>(out.switch_min_lead_cycles), 1, 1'000'000));
  out.switch_reply_timeout_s = s.number("switch_reply_timeout_s", out.switch_reply_timeout_s, 0.01, 600.0);
  out.status_period_s = s.number("status_period_s", out.status_period_s, 0.001, 10.0);
  out.trajectory_duration_s = s.number("trajectory_duration_s", out.trajectory_duration_s, 0.001, 86400.0);
  if (const std::string dir = s.text("trajectory_dir", ""); !dir.empty()) {
    const std::filesystem::path p(dir);
    // Relative to the file that says it, so a preset works from any working folder.
    out.trajectory_dir = p.is_absolute() || origin == "defaults" ? p : std::filesystem::path(origin).parent_path() / p;
    std::error_code ec;
    if (!std::filesystem::is_directory(out.trajectory_dir, ec))
      throw std::invalid_argument(fmt::format("{} = '{}' is not a folder ({})", s.where("trajectory_dir"), dir,
                                              out.trajectory_dir.string()));
  }
  out.default_active = s.text("default_active", out.default_active);
  out.default_standby = s.text("default_standby", out.default_standby);
  out.controller_alive_s = s.number("controller_alive_s", out.controller_alive_s, 0.01, 60.0);
  out.reachability_step_s = s.number("reachability_step_s", out.reachability_step_s, 1e-4, 1.0);

  const config::ConfigSection health(root["supervisor"] ? root["supervisor"] : YAML::Node(), "health",
                                  origin + ": supervisor");
  health.allow_only({"lost_after_s", "deadline_window_s"});
  out.lost_after_s = health.number("lost_after_s", out.lost_after_s, 0.01, 60.0);
  out.deadline_window_s = health.number("deadline_window_s", out.deadline_window_s, 0.01, 600.0);

  const config::ConfigSection fault(root["supervisor"] ? root["supervisor"] : YAML::Node(), "fault",
                                 origin + ": supervisor");
  fault.allow_only({"after_lost_s", "failsafe_s", "starved_fraction", "starved_window_s", "tracking_error_m",
                    "tracking_error_s"});
  out.fault_after_lost_s = fault.number("after_lost_s", out.fault_after_lost_s, 0.0, 600.0);
  out.fault_failsafe_s = fault.number("failsafe_s", out.fault_failsafe_s, 0.0, 600.0);
  out.fault_starved_fraction = fault.number("starved_fraction", out.fault_starved_fraction, 0.0, 1.0);
  out.fault_starved_window_s = fault.number("starved_window_s", out.fault_starved_window_s, 0.01, 600.0);
  out.fault_tracking_error_m = fault.number("tracking_error_m", out.fault_tracking_error_m, 0.0, 1.0);
  out.fault_tracking_error_s = fault.number("tracking_error_s", out.fault_tracking_error_s, 0.0, 600.0);

  const config::ConfigSection ws(root["supervisor"] ? root["supervisor"] : YAML::Node(), "workspace",
                              origin + ": supervisor");
  ws.allow_only({"min_arc_length_m", "max_arc_length_m"});
  out.min_arc_length_m = ws.number("min_arc_length_m", out.min_arc_length_m, 0.0, 10.0);
  out.max_arc_length_m = ws.number("max_arc_length_m", out.max_arc_length_m, 0.0, 10.0);
  if (!(out.max_arc_length_m > out.min_arc_length_m))
    throw std::invalid_argument(fmt::format("{} = {} must be above workspace.min_arc_length_m = {}",
                                            ws.where("max_arc_length_m"), out.max_arc_length_m,
                                            out.min_arc_length_m));
  if (!out.default_active.empty() && out.default_active == out.default_standby)
    throw std::invalid_argument(fmt::format("{} = '{}' must differ from supervisor.default_active",
                                            s.where("default_standby"), out.default_standby));
  return out;
}

}  // namespace cdcr::supervisor
