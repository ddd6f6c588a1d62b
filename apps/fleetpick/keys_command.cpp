// `fleetpick keys`: the scenario keys from the one schema (scenario_schema.h),
// as a terminal table or, with --markdown, the reference of docs/scenario.md.
#include <fmt/format.h>

#include <iostream>

#include "commands.h"
#include "fleetpick/sim/scenario_schema.h"

namespace fleetpick::cli {
namespace {
// CLI11 binds options to storage that outlives parsing; the app is one per
// process, so the command's options are too.
struct KeysOptions {
  bool markdown = false;
};
KeysOptions& keys_options() {
  static KeysOptions options;
  return options;
}
}  // namespace

void add_keys_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd =
      app.add_subcommand("keys", "List every scenario key with its type, default and range");
  KeysOptions& options = keys_options();
  cmd->add_flag("--markdown", options.markdown, "Print the reference tables of docs/scenario.md");
  cmd->callback([&options, &exit_code] {
    if (options.markdown) {
      std::cout << sim::scenario_reference_markdown();
    } else {
      const sim::Scenario defaults = sim::default_scenario();
      for (const auto& key : sim::scenario_schema()) {
        YAML::Emitter value;
        value.SetMapFormat(YAML::Flow);
        value.SetSeqFormat(YAML::Flow);
        value << key.write(defaults);
        std::cout << fmt::format("{:<42} {:<24} {:<14} {}\n", key.path, key.type, value.c_str(),
                                 key.range);
      }
    }
    exit_code.value = 0;
  });
}

}  // namespace fleetpick::cli
