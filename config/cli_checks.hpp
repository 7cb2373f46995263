#pragma once
// Number checks for command-line flags, with messages that name the value. CLI11 2.1's
// PositiveNumber says "Value 0 not in range 0.000000 to 1797693...(309 digits)" for 0, calls "abc" out
// of range and lets "nan" through; its unsigned parsing wraps "-5" to 2^64 - 5.
#include <cmath>
#include <string>

#include <CLI/CLI.hpp>

namespace cdcr::cli {

namespace detail {
inline CLI::Validator number_check(bool zero_allowed) {
  return CLI::Validator(
      [zero_allowed](std::string& text) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(text, value)) return "'" + text + "' is not a number";
        if (!std::isfinite(value)) return text + " is not a finite number";
        if (zero_allowed ? value < 0.0 : value <= 0.0) return text + (zero_allowed ? " must be >= 0" : " must be > 0");
        return {};
      },
      zero_allowed ? "NUMBER >= 0" : "NUMBER > 0");
}
}  // namespace detail

/// A finite number > 0.
inline const CLI::Validator kPositive = detail::number_check(false);
/// A finite number >= 0.
inline const CLI::Validator kNonNegative = detail::number_check(true);
/// Decimal digits only: for unsigned flags, which CLI11 would otherwise wrap from a minus sign.
inline const CLI::Validator kCount = CLI::Validator(
    [](std::string& text) -> std::string {
      if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
        return "'" + text + "' is not a whole number >= 0";
      return {};
    },
    "INTEGER >= 0");

}  // namespace cdcr::cli
