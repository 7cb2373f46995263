#pragma once
/// @file
/// The exit-code convention of every cdcr executable and the frame of a main() that keeps it: the
/// services, the tools and the drivers' emulators alike (DDS-free).

#include <cstdio>
#include <functional>
#include <string>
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

/// A service's `--print-config`: prints the configuration it would run with (its sections of the
/// --config file, or the defaults), every key with its documentation, as a file it reads back.
class PrintConfigFlag {
 public:
  /// Adds the flag to `app`.
  explicit PrintConfigFlag(CLI::App& app);
  PrintConfigFlag(const PrintConfigFlag&) = delete;   // the app holds a pointer to asked_
  PrintConfigFlag& operator=(const PrintConfigFlag&) = delete;
  /// When the flag was given: prints `config.print()` on stdout and returns true (the main then
  /// exits with kOk before starting anything).
  bool asked() const noexcept { return asked_; }
  template <class Config>
  bool print_if_asked(const Config& config) const {
    if (!asked_) return false;
    const std::string text = config.print();
    std::fwrite(text.data(), 1, text.size(), stdout);
    return true;
  }

 private:
  bool asked_ = false;
};

}  // namespace cdcr
