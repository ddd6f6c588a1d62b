// Each CLI subcommand registers itself on the root CLI11 app. A command's
// callback returns through the exit code it stores; errors go to stderr.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace fleetpick::cli {

// Where subcommands leave their process exit code (0 = success).
struct ExitCode {
  int value = 0;
};

// The exit codes of docs/output.md: 1 bad input (a file, a scenario key, an
// output refused), 2 a usage error: an unknown command or option, a missing
// argument, or a flag's value malformed or out of its range (as CLI11's
// own checks answer).
inline constexpr int kExitBadInput = 1;
inline constexpr int kExitUsage = 2;

// Prints "error: MESSAGE" to stderr; returns kExitUsage.
int usage_error(const std::string& message);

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
