// fleetpick: warehouse order picking with AMRs and human pickers.
#include <CLI/CLI.hpp>

#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"fleetpick: collaborative AMR order picking - layouts, simulation, reports"};
  app.require_subcommand(1);
  fleetpick::cli::ExitCode exit_code;
  fleetpick::cli::add_layout_command(app, exit_code);
  fleetpick::cli::add_simulate_command(app, exit_code);
  fleetpick::cli::add_compare_command(app, exit_code);
  fleetpick::cli::add_report_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every other parse error is a usage error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  return exit_code.value;
}
