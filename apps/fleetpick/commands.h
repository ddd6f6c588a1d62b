// Each CLI subcommand registers itself on the root CLI11 app. A command's
// callback returns through the exit code it stores; errors go to stderr.
#pragma once

#include <CLI/CLI.hpp>

namespace fleetpick::cli {

// Where subcommands leave their process exit code (0 = success).
struct ExitCode {
  int value = 0;
};

void add_layout_command(CLI::App& app, ExitCode& exit_code);
void add_simulate_command(CLI::App& app, ExitCode& exit_code);
void add_compare_command(CLI::App& app, ExitCode& exit_code);
void add_report_command(CLI::App& app, ExitCode& exit_code);
void add_verify_run_command(CLI::App& app, ExitCode& exit_code);
void add_keys_command(CLI::App& app, ExitCode& exit_code);
void add_sweep_command(CLI::App& app, ExitCode& exit_code);
void add_size_command(CLI::App& app, ExitCode& exit_code);
void add_serve_command(CLI::App& app, ExitCode& exit_code);
void add_replay_command(CLI::App& app, ExitCode& exit_code);
void add_vda5050_command(CLI::App& app, ExitCode& exit_code);
void add_agv_sim_command(CLI::App& app, ExitCode& exit_code);

}  // namespace fleetpick::cli
