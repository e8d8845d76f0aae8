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

}  // namespace jamdem::cli
