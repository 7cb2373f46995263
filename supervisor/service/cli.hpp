#pragma once
/// @file
/// `cdcr-supervisor`: the daemon (`serve`, also with no subcommand) and its client subcommands.

namespace cdcr::supervisor {

/// Parses argv and runs the subcommand; returns the process exit code (services/node.hpp).
int supervisor_main(int argc, char** argv);

}  // namespace cdcr::supervisor
