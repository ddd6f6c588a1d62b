// `fleetpick report --data report.json --out report.html`: renders a report
// data file (docs/report-data.md) as a self-contained HTML page. --data may
// name a compare or sweep --out folder instead: its compare.json or
// sweep.json.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/report/html_report.h"
#include "output_paths.h"

namespace fleetpick::cli {
namespace {

// The report data file that --data names: the file itself, or the one in a
// compare or sweep run folder. A simulate run folder holds none (its report
// data is written only when asked for), which the error says.
Result<std::string> report_data_file(const std::string& data) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(data, ec)) return data;
  for (const char* name : {"compare.json", "sweep.json"}) {
    const fs::path file = fs::path(data) / name;
    if (fs::is_regular_file(file, ec)) return file.string();
  }
  if (fs::is_regular_file(fs::path(data) / "summary.json", ec))
    return Error{fmt::format(
        "--data {}: a simulate run folder, which holds no report data; write it with simulate "
        "--report-data FILE (or the page at once with --report FILE.html)",
        data)};
  return Error{fmt::format(
      "--data {}: a folder without compare.json or sweep.json; expected a report data file or "
      "the --out folder of compare or sweep",
      data)};
}

}  // namespace

void add_report_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "report",
      "Render a report data file (JSON, docs/report-data.md) as a self-contained HTML page");
  struct Options {
    std::string data;
    std::string out;
    bool force = false;
  };
  // Lives as long as the callback: CLI11 keeps the subcommand (and so this
  // shared state) alive until the app is destroyed.
  auto options = std::make_shared<Options>();
  cmd->add_option("--data", options->data,
                  "Report data JSON (simulate --report-data), or a compare or sweep --out folder "
                  "(its compare.json or sweep.json)")
      ->required();
  cmd->add_option("--out", options->out, "HTML file to write")->required();
  cmd->add_flag("--force", options->force, "Allow --out to overwrite the --data file");
  cmd->callback([options, &exit_code] {
    auto data_file = report_data_file(options->data);
    if (!data_file.ok()) {
      fmt::print(stderr, "fleetpick report: {}\n", data_file.error().message);
      exit_code.value = 1;
      return;
    }
    Status checked = check_output_file("--out", options->out);
    if (checked && !options->force)
      checked =
          check_not_an_input("--out", options->out, {{"the report data (--data)", *data_file}});
    if (!checked) {
      fmt::print(stderr, "fleetpick report: {}\n", checked.error().message);
      exit_code.value = 1;
      return;
    }
    auto data = load_report_data(*data_file);
    if (!data.ok()) {
      fmt::print(stderr, "fleetpick report: {}\n", data.error().message);
      exit_code.value = 1;
      return;
    }
    if (Status s = write_text_file(options->out, render_html_report(*data)); !s.ok()) {
      fmt::print(stderr, "fleetpick report: {}\n", s.error().message);
      exit_code.value = 1;
      return;
    }
    if (!html_report_has_bundle()) {
      fmt::print(stderr,
                 "fleetpick report: note: built without the web bundle (FLEETPICK_BUILD_WEB=OFF); "
                 "{} has no charts\n",
                 options->out);
    }
    exit_code.value = 0;
  });
}

}  // namespace fleetpick::cli
