#include "supervisor/service/supervisor_core.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

#include <fmt/format.h>

#include "config/archive.hpp"

namespace cdcr::supervisor {

void SupervisorSettings::validate() const {
  if (!(max_arc_length_m > min_arc_length_m))
    throw std::invalid_argument(fmt::format("supervisor.workspace.max_arc_length_m = {} must be above "
                                            "workspace.min_arc_length_m = {}", max_arc_length_m, min_arc_length_m));
  if (!default_active.empty() && default_active == default_standby)
    throw std::invalid_argument(
        fmt::format("supervisor.default_standby = '{}' must differ from supervisor.default_active", default_standby));
}

SupervisorSettings SupervisorSettings::from_config(const config::ConfigFile& file) {
  const config::ConfigSection s = file.section("supervisor");
  SupervisorSettings out = config::read_params<SupervisorSettings>(s);
  if (!out.trajectory_dir.empty()) {
    const std::filesystem::path dir = out.trajectory_dir;
    // Relative to the file that says it, so a preset works from any working folder.
    const bool as_given = dir.is_absolute() || file.origin() == "defaults";
    out.trajectory_dir = as_given ? dir : std::filesystem::path(file.origin()).parent_path() / dir;
    std::error_code ec;
    if (!std::filesystem::is_directory(out.trajectory_dir, ec))
      throw std::invalid_argument(fmt::format("{} = '{}' is not a folder ({})", s.where("trajectory_dir"), dir.string(),
                                              out.trajectory_dir.string()));
  }
  return out;
}

}  // namespace cdcr::supervisor
