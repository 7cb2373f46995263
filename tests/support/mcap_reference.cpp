#include "tests/support/mcap_reference.hpp"

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

namespace cdcr::test_support {

nlohmann::json mcap_reference_reader(const std::filesystem::path& path) {
  const std::filesystem::path dir = CDCR_MCAP_CHECK_DIR;
  if (std::string(CDCR_NODE).empty()) {
    ADD_FAILURE() << "node was not found at configure time: tools/setup.sh installs nodejs";
    return {};
  }
  if (!std::filesystem::exists(dir / "node_modules" / "@mcap" / "core")) {
    ADD_FAILURE() << dir / "node_modules" << " is missing: tools/setup.sh installs it (npm ci in tests/mcap)";
    return {};
  }
  const std::string command = std::string(CDCR_NODE) + " " + (dir / "check_mcap.mjs").string() + " " + path.string() + " 2>&1";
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
    ADD_FAILURE() << "@mcap/core refused the file: " << out;
    return {};
  }
  return nlohmann::json::parse(out);
}

}  // namespace cdcr::test_support
