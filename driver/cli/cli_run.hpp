#pragma once
// Command-line wiring of `jamdem run` and `jamdem sweep`, kept out of main.cpp: their
// options, and callbacks that run the subcommand and end the parse with its exit status.
#include <CLI/CLI.hpp>

#include "driver/cli/run.hpp"

namespace jamdem {

// `run`; ro must outlive the parse (the stability options are added to the same subcommand).
CLI::App* add_run_cli(CLI::App& app, RunOptions& ro);
void add_sweep_cli(CLI::App& app);

}  // namespace jamdem
