#pragma once
// Command-line value checks shared by the subcommands. CLI11's range checks let NaN through
// (every comparison with NaN is false), so every numeric option also gets kFinite.
#include <CLI/CLI.hpp>

#include <cmath>
#include <string>

namespace jamdem::cli {

inline const CLI::Validator kFinite(
    [](std::string& s) -> std::string {
      double v = 0;
      try {
        std::size_t used = 0;
        v = std::stod(s, &used);
      } catch (const std::exception&) {
        return {};  // not a number: the option's own parser says so
      }
      if (!std::isfinite(v)) return "value " + s + " is not a finite number";
      return {};
    },
    "FINITE");

// > 0 and finite; >= 0 and finite (CLI11's PositiveNumber prints its bound, DBL_MAX, in full).
inline CLI::Validator bounded_below(bool strict) {
  return CLI::Validator(
      [strict](std::string& s) -> std::string {
        double v = 0;
        try {
          v = std::stod(s);
        } catch (const std::exception&) {
          return "value " + s + " is not a number";
        }
        if (!std::isfinite(v)) return "value " + s + " is not a finite number";
        if (strict ? !(v > 0) : !(v >= 0)) return "value " + s + (strict ? " must be > 0" : " must be >= 0");
        return {};
      },
      strict ? "> 0" : ">= 0");
}
inline const CLI::Validator kPositive = bounded_below(true);
inline const CLI::Validator kNonNegative = bounded_below(false);

}  // namespace jamdem::cli
