#pragma once
/// @file
/// The MCAP format's reference reader, @mcap/core (tests/mcap/check_mcap.mjs, run with node), which
/// nobody here wrote: what it saw of a file, for the tests that check our writer's files with it.

#include <filesystem>

#include <nlohmann/json.hpp>

namespace cdcr::test_support {

/// Runs tests/mcap/check_mcap.mjs over `path` and returns the JSON it printed (profile, messages,
/// counts per topic, opcodes, schemas, channels, the indexed reader's counts, chunk indexes,
/// statistics). Adds a GoogleTest failure naming why and returns null if node or the npm packages
/// are missing (tools/setup.sh installs both) or the reader refused the file.
nlohmann::json mcap_reference_reader(const std::filesystem::path& path);

}  // namespace cdcr::test_support
