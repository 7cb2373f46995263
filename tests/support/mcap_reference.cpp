#include "tests/support/mcap_reference.hpp"

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

namespace cdcr::test_support {
namespace {

/// Runs `node tests/mcap/SCRIPT ARGS` and returns the JSON it printed; null (with a GoogleTest
/// failure naming `who` and what it said) if node, the npm packages or the script refused.
nlohmann::json run_node_check(const std::string& script, const std::string& args, const std::string& who) {
  const std::filesystem::path dir = CDCR_MCAP_CHECK_DIR;
  if (std::string(CDCR_NODE).empty()) {
    ADD_FAILURE() << "node was not found at configure time: tools/setup.sh installs nodejs";
    return {};
  }
  if (!std::filesystem::exists(dir / "node_modules" / "@mcap" / "core")) {
    ADD_FAILURE() << dir / "node_modules" << " is missing: tools/setup.sh installs it (npm ci in tests/mcap)";
    return {};
  }
  const std::string command = std::string(CDCR_NODE) + " " + (dir / script).string() + " " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    ADD_FAILURE() << "cannot run " << command;
    return {};
  }
  std::string out;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  const int status = ::pclose(pipe);
  if (status != 0) {
    ADD_FAILURE() << who << " refused the file: " << out;
    return {};
  }
  return nlohmann::json::parse(out);
}

}  // namespace

nlohmann::json mcap_reference_reader(const std::filesystem::path& path) {
  return run_node_check("check_mcap.mjs", path.string(), "@mcap/core");
}

nlohmann::json mcap_decode_check(const std::filesystem::path& path) {
  return run_node_check("check_decode.mjs", path.string() + " " + CDCR_ROS2_MSG_DIR,
                        "Foxglove's omgidl and ROS 2 message readers");
}

}  // namespace cdcr::test_support
