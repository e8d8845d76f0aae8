#pragma once
// Command-line wiring of `jamdem figures` (driver/studies/figures.hpp), kept out of main.cpp.
#include <CLI/CLI.hpp>

namespace jamdem {

void add_figures_cli(CLI::App& app);

}  // namespace jamdem
