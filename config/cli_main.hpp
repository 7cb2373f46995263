#pragma once
/// @file
/// The exit-code convention of every cdcr executable and the frame of a main() that keeps it: the
/// services, the tools and the drivers' emulators alike (DDS-free).

#include <functional>
#include <string_view>

namespace CLI {
class App;
}

namespace cdcr {

/// Process exit codes of every cdcr executable.
namespace exit_code {
inline constexpr int kOk = 0;            ///< clean stop (including on SIGINT/SIGTERM)
inline constexpr int kRuntimeError = 1;  ///< failed while running (DDS refused an entity, I/O error, ...)
inline constexpr int kUsage = 2;         ///< bad flag, bad or missing configuration file or value
inline constexpr int kNoAnswer = 3;      ///< a client got no answer in time (no supervisor running)
inline constexpr int kRejected = 4;      ///< a client's request was answered with an error result
inline constexpr int kUnreachable = 5;   ///< what a client waits for can no longer come (fault, e-stop)
inline constexpr int kHung = 6;          ///< the service's loop stopped turning (its watchdog ended it)
}  // namespace exit_code

/// Runs a main body with the exit-code convention: returns body()'s code; maps
/// std::invalid_argument (bad input: a flag's value, a configuration) to kUsage and any other
/// exception to kRuntimeError, logging "name: message" at error level first.
int run_guarded(std::string_view name, const std::function<int()>& body);

/// Parses argv with CLI11 and runs `body` under run_guarded. --help prints and returns kOk; a parse
/// error prints CLI11's message and returns kUsage (CLI11's own codes, 105, 109, ..., mean nothing to
/// a launcher).
int run_cli_main(CLI::App& app, int argc, char** argv, std::string_view name, const std::function<int()>& body);

}  // namespace cdcr
