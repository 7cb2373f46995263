// cdcr-presets: the preset files of deploy/config that hold every default, and system.yaml, written
// from the code's one declaration of each key (config/archive.hpp): a preset is its opening comment
// (kept as written) and the services' --print-config sections of the built-in defaults. --check (a
// ctest) fails when a file differs, so a preset can no longer drift from the code.
#include <cstdio>
#include <filesystem>
#include <map>
#include <fstream>
#include <stdexcept>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "config/cli_main.hpp"
#include "config/archive.hpp"
#include "config/config.hpp"
#include "controller/service/controller_service.hpp"
#include "estimator/service/imu_estimator.hpp"
#include "motor_bridge/bridge_config.hpp"
#include "plant/service/plant_service_config.hpp"

namespace {

using namespace cdcr;

template <class Config>
std::string defaults_print() {
  return Config::from_config(config::ConfigFile::load("")).print();
}

/// The top-level section `name` of a print (its line and the indented or comment lines below it).
std::string section_of(const std::string& text, std::string_view name) {
  std::istringstream lines(text);
  std::string line, body;
  bool inside = false;
  while (std::getline(lines, line)) {
    if (!line.empty() && line[0] != ' ' && line[0] != '#') inside = line.starts_with(std::string(name) + ":");
    if (inside) body += line + "\n";
  }
  if (body.empty()) throw std::runtime_error("the defaults' print has no section " + std::string(name));
  return body;
}

struct Preset {
  std::string_view file;                    // in deploy/config
  std::vector<std::string_view> sections;   // its top-level sections, in order; none: kept as written
  std::string (*print)();                   // the defaults of the service that owns the sections
};

// The presets system.yaml is made of, in its order. supervisor.yaml is a deployment's (its
// trajectory_dir is not the code default, which is none): kept as written.
const std::vector<Preset> kPresets{
    {"rig.yaml", {"rig"}, defaults_print<plant_service::PlantServiceConfig>},
    // The rig's own defaults, which cdcr-sim reads too (cdcr-plant prints water.enabled as its
    // plant_service.water sets it).
    {"plant_rig.yaml", {"plant"}, [] { return config::print_params("plant", plant::PlantParams{}); }},
    {"model.yaml", {"model"}, defaults_print<control::ControllerServiceConfig>},
    {"controllers.yaml", {"controllers"}, defaults_print<control::ControllerServiceConfig>},
    {"estimator.yaml", {"estimator", "feedback"}, defaults_print<estimation::ImuEstimatorConfig>},
    {"plant_service.yaml", {"plant_service"}, defaults_print<plant_service::PlantServiceConfig>},
    {"motor_bridge.yaml", {"motor_bridge"}, defaults_print<bridge::BridgeConfig>},
    {"imu_estimator.yaml", {"imu_estimator"}, defaults_print<estimation::ImuEstimatorConfig>},
    {"controller_service.yaml", {"controller_service"}, defaults_print<control::ControllerServiceConfig>},
    {"supervisor.yaml", {}, nullptr},
};

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path.string() + ": cannot be read (is --dir the presets' folder?)");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// The opening comment of a file: its lines up to the first that is neither a comment nor blank.
std::string opening_comment(const std::string& text) {
  std::size_t end = 0;
  while (end < text.size() && (text[end] == '#' || text[end] == '\n')) {
    const std::size_t eol = text.find('\n', end);
    end = eol == std::string::npos ? text.size() : eol + 1;
  }
  return text.substr(0, end);
}

bool is_comment_or_blank(const std::string& line) { return line.empty() || line[0] == '#'; }

/// What a person wrote around the generated sections, kept as written: the comment lines (and blank
/// ones) right before each section's line, and those after the last section.
struct KeptComments {
  std::map<std::string, std::string, std::less<>> before;   // by section name
  std::string trailing;
};

KeptComments kept_comments(const std::string& text) {
  KeptComments kept;
  std::istringstream lines(text);
  std::string line, block;
  while (std::getline(lines, line)) {
    if (is_comment_or_blank(line)) {
      block += line + "\n";
    } else {
      if (line[0] != ' ') kept.before[line.substr(0, line.find(':'))] = block;
      block.clear();
    }
  }
  kept.trailing = block;
  return kept;
}

constexpr std::string_view kSystemHeader =
    "# The whole system in one file: every section of the presets in this folder, at the code defaults.\n"
    "# Each service reads its own sections and ignores the rest, so one file can be passed to all:\n"
    "#   cdcr-plant --config deploy/config/system.yaml   (and the same for every service)\n"
    "# Written by cdcr-presets --write from the presets it is made of (a test checks it).\n";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cdcr-presets: writes (--write) or checks (--check, exit 1 on a difference) the preset files of "
               "deploy/config that hold every default, and system.yaml, from the code's declaration of each key"};
  std::string dir = "deploy/config";
  bool write = false;
  app.add_option("--dir", dir, "the presets' folder")->capture_default_str()->check(CLI::ExistingDirectory);
  app.add_flag("--write", write, "write the files (default: check them)");
  app.add_flag("--check", [&](std::int64_t) { write = false; }, "only compare (the default)");
  return run_cli_main(app, argc, argv, "cdcr-presets", [&] {
    // CLI11 checks a given --dir, not the default: run from elsewhere than the tree's root it is wrong.
    if (!std::filesystem::is_directory(dir))
      throw std::invalid_argument("--dir " + dir + " is not a folder (run from the source tree's root, or give --dir)");
    std::string system(kSystemHeader);
    int differing = 0;
    const auto settle = [&](const std::filesystem::path& path, const std::string& text) {
      if (read_file(path) == text) return;
      if (write) {
        std::ofstream out(path);
        out << text;
        if (!out.flush()) throw std::runtime_error(path.string() + ": cannot be written");
        std::printf("wrote %s\n", path.c_str());
      } else {
        std::fprintf(stderr, "cdcr-presets: %s differs from the code's defaults (cdcr-presets --write)\n", path.c_str());
        ++differing;
      }
    };
    for (const Preset& preset : kPresets) {
      const std::filesystem::path path = std::filesystem::path(dir) / preset.file;
      std::string text = read_file(path);
      if (!preset.sections.empty()) {
        const std::string print = preset.print();
        const KeptComments kept = kept_comments(text);
        text = opening_comment(text);   // the first section's comment lines are the file's opening
        for (std::size_t i = 0; i < preset.sections.size(); ++i) {
          const std::string_view name = preset.sections[i];
          if (const auto it = kept.before.find(name); i > 0 && it != kept.before.end()) text += it->second;
          text += section_of(print, name);
        }
        text += kept.trailing;
      }
      settle(path, text);
      system += "\n# ---- from " + std::string(preset.file) + " ----\n" + text;
    }
    settle(std::filesystem::path(dir) / "system.yaml", system);
    return differing == 0 ? exit_code::kOk : exit_code::kRuntimeError;
  });
}
