// fleetpick: warehouse order picking with AMRs and human pickers.
//
// No exception leaves main and none ends a worker thread unreported: anything
// unexpected prints "internal error, please report" with the command line and
// the input it named, deletes pending temporaries, and exits 2 (never 134).
// SIGINT/SIGTERM delete pending temporaries and exit 128 + signal
// (fleetpick/core/safe_file.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

#include "commands.h"
#include "fleetpick/core/safe_file.h"

namespace {

// Set before anything can fail; read by the error paths below.
std::string g_command_line;
std::string g_inputs;

std::string shell_word(std::string_view arg) {
  if (!arg.empty() && arg.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                            "0123456789-_=./:,+@%") == std::string_view::npos)
    return std::string(arg);
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The input files named on the command line, for the internal-error message.
std::string named_inputs(int argc, char** argv) {
  std::string out;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    for (std::string_view flag : {"--scenario", "--data", "--ros-map"}) {
      std::string value;
      if (arg == flag && i + 1 < argc) {
        value = argv[i + 1];
      } else if (arg.size() > flag.size() + 1 && arg.substr(0, flag.size()) == flag &&
                 arg[flag.size()] == '=') {
        value = std::string(arg.substr(flag.size() + 1));
      } else {
        continue;
      }
      if (!out.empty()) out += ", ";
      out += std::string(flag) + " " + shell_word(value);
    }
  }
  return out.empty() ? "none named (the embedded defaults, or a layout path)" : out;
}

[[noreturn]] void internal_error(const char* what) noexcept {
  fleetpick::remove_pending_temp_files();
  std::fprintf(stderr, "fleetpick: internal error, please report: %s\n  command: %s\n  input: %s\n",
               what, g_command_line.c_str(), g_inputs.c_str());
  std::fflush(stderr);
  std::_Exit(2);
}

// Reached for an exception that escapes a worker thread or a noexcept function.
[[noreturn]] void on_terminate() noexcept {
  if (const std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      internal_error(x.what());
    } catch (...) {
    }
  }
  internal_error("unknown exception (std::terminate)");
}

// The project version, CMakeLists.txt's project(VERSION), defined by
// apps/fleetpick/CMakeLists.txt (a test holds the two together); the
// fallback is for syntax-only checks of this file.
#ifndef FLEETPICK_VERSION
#define FLEETPICK_VERSION "unknown"
#endif

// CLI11 answers a word that names no command with "A subcommand is
// required" (or, once one was given, with "not expected"): say which word and
// what the commands are instead. Usage error: exit 2.
bool is_unknown_command(CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return false;
  const std::string_view word = argv[1];
  std::string names;
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->check_name(std::string(word))) return false;
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  std::fprintf(stderr, "error: unknown command '%s'; the commands are: %s (fleetpick --help)\n",
               argv[1], names.c_str());
  return true;
}

int run_cli(int argc, char** argv) {
  CLI::App app{"fleetpick: collaborative AMR order picking - layouts, simulation, reports",
               "fleetpick"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("fleetpick ") + FLEETPICK_VERSION,
                       "Print the version and exit");
  fleetpick::cli::ExitCode exit_code;
  fleetpick::cli::add_layout_command(app, exit_code);
  fleetpick::cli::add_simulate_command(app, exit_code);
  fleetpick::cli::add_compare_command(app, exit_code);
  fleetpick::cli::add_report_command(app, exit_code);
  fleetpick::cli::add_verify_run_command(app, exit_code);
  fleetpick::cli::add_keys_command(app, exit_code);
  fleetpick::cli::add_sweep_command(app, exit_code);
  fleetpick::cli::add_size_command(app, exit_code);
  fleetpick::cli::add_serve_command(app, exit_code);
  fleetpick::cli::add_replay_command(app, exit_code);
  fleetpick::cli::add_vda5050_command(app, exit_code);
  fleetpick::cli::add_agv_sim_command(app, exit_code);
  if (argc < 2) {
    // No command: what the commands are (the help), not CLI11's "A
    // subcommand is required". Still a usage error: a script calling
    // `fleetpick` with nothing learns that it ran nothing.
    std::fputs(app.help().c_str(), stderr);
    return fleetpick::cli::kExitUsage;
  }
  if (is_unknown_command(app, argc, argv)) return fleetpick::cli::kExitUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every other parse error is a usage error.
    return app.exit(e) == 0 ? 0 : 2;
  }
  return exit_code.value;
}

}  // namespace

namespace fleetpick::cli {
int usage_error(const std::string& message) {
  std::fprintf(stderr, "error: %s\n", message.c_str());
  return kExitUsage;
}
}  // namespace fleetpick::cli

int main(int argc, char** argv) {
  std::set_terminate(on_terminate);
  try {
    for (int i = 0; i < argc; ++i) g_command_line += (i ? " " : "") + shell_word(argv[i]);
    g_inputs = named_inputs(argc, argv);
    fleetpick::install_interrupt_handlers();
    return run_cli(argc, argv);
  } catch (const std::exception& e) {
    internal_error(e.what());
  } catch (...) {
    internal_error("unknown exception");
  }
}
