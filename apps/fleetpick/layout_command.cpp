#include "commands.h"

namespace fleetpick::cli {
void add_layout_command(CLI::App& app, ExitCode& exit_code) {
  auto* layout = app.add_subcommand("layout", "Generate, validate, show, export and render layouts");
  layout->callback([&exit_code] { exit_code.value = 0; });
}
}  // namespace fleetpick::cli
