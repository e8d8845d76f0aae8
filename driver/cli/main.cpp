// jamdem: command line.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "backends/backend.hpp"
#include "driver/base/build_info.hpp"
#include "driver/base/errors.hpp"
#include "driver/cli/cli_figures.hpp"
#include "driver/cli/cli_run.hpp"
#include "driver/cli/cli_stability.hpp"
#include "driver/cli/run.hpp"
#include "driver/scene/scene.hpp"

namespace {

// What escapes a subcommand, worded once with the exit status of its kind
// (driver/base/errors.hpp). Called inside a catch block.
int report_escaped() {
  try {
    throw;
  } catch (const jamdem::Error& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return jamdem::code(e.status());
  } catch (const std::exception& e) {
    std::cerr << "jamdem: error: " << e.what() << "\n";
    return jamdem::code(jamdem::Exit::Failed);
  }
}

}  // namespace

namespace {

// The subcommands with nothing to set up: they print and end the parse with status 0.
void add_listings(CLI::App& app) {
  app.add_subcommand("backends", "List the backends and whether this build has them")->final_callback([] {
    for (const auto& b : jamdem::list_backends())
      std::printf("%-10s %-13s %s\n", b.name.c_str(),
                  !b.compiled ? "not compiled"
                  : b.runs    ? "available"
                              : "cpu lacks it",
                  b.note.c_str());
    throw CLI::Success();
  });
  app.add_subcommand("default-scene", "Print the embedded default scene")->final_callback([] {
    std::fputs(jamdem::kDefaultScene, stdout);
    throw CLI::Success();
  });
}

// An unknown first word is named with the list of subcommands (CLI11 would say only that
// a subcommand is required). Returns false after the message.
bool known_subcommand(const CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return true;
  std::string names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->get_name() == argv[1]) return true;
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  std::cerr << "jamdem: error: unknown subcommand '" << argv[1] << "'; one of: " << names << " (jamdem --help)\n";
  return false;
}

}  // namespace

// Every subcommand runs from its CLI11 callback and ends the parse with its exit status;
// command-line errors are bad input (exit 2, the README's exit-code table), not CLI11's own
// codes (105-109); --help still exits 0 with its text. What escapes a subcommand is worded
// once here, with the status of its kind (driver/base/errors.hpp).
int main(int argc, char** argv) {
  using jamdem::code, jamdem::Exit;
  jamdem::set_command_line(argc, argv);
  CLI::App app{"jamdem " JAMDEM_VERSION ": discrete-element engine for 2D frictional disk packings"};
  app.require_subcommand(1);
  app.set_version_flag("--version", jamdem::engine_id(), "Print the version and the commit of this build and exit");
  jamdem::RunOptions ro;
  CLI::App* run = jamdem::add_run_cli(app, ro);
  jamdem::add_stability_cli(app, *run, ro);  // run --force and the guards; check, accuracy
  jamdem::add_figures_cli(app);
  jamdem::add_sweep_cli(app);
  add_listings(app);
  if (!known_subcommand(app, argc, argv)) return code(Exit::BadInput);
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {  // a subcommand finished with this status
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    const bool sub = argc > 1 && argv[1][0] != '-';
    std::cerr << "jamdem: error: " << e.what() << " (jamdem " << (sub ? argv[1] : "") << (sub ? " " : "")
              << "--help)\n";
    return code(Exit::BadInput);
  } catch (...) {
    return report_escaped();
  }
  return 0;
}
