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

/// Runs tests/mcap/check_decode.mjs over `path`: every message decoded twice, by Foxglove's readers
/// (nobody here wrote them either) with the channel's omgidl schema (what Foxglove shows) and with the
/// generated ROS 2 .msg files of cdcr_msgs (what `ros2 topic echo` would), compared field by field.
/// Returns {"counts": {topic: n}, "problems": [...], "first": {topic: its first message as the IDL
/// decodes it, 64-bit integers as strings}} (problems empty when both agree on every field), or null
/// with a GoogleTest failure if a reader refused a schema or a message.
nlohmann::json mcap_decode_check(const std::filesystem::path& path);

}  // namespace cdcr::test_support
