#pragma once
// Command-line wiring of accuracy and stability, kept out of main.cpp:
// the run options --force and the guard limits, and the subcommands `check` and
// `accuracy`. Each subcommand runs from its CLI11 callback and ends the parse with its
// exit status.
#include <CLI/CLI.hpp>

#include "driver/cli/run.hpp"

namespace jamdem {

void add_stability_cli(CLI::App& app, CLI::App& run, RunOptions& ro);

}  // namespace jamdem
