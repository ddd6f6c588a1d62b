// `fleetpick report --data report.json --out report.html`: renders a report
// data file (docs/report-data.md) as a self-contained HTML page.
#include <fmt/format.h>

#include <cstdio>
#include <string>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/report/html_report.h"
#include "output_paths.h"

namespace fleetpick::cli {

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
                  "Report data JSON: simulate --report-data, or compare.json or sweep.json of a "
                  "compare/sweep --out folder")
      ->required();
  cmd->add_option("--out", options->out, "HTML file to write")->required();
  cmd->add_flag("--force", options->force, "Allow --out to overwrite the --data file");
  cmd->callback([options, &exit_code] {
    Status checked = check_output_file("--out", options->out);
    if (checked && !options->force)
      checked =
          check_not_an_input("--out", options->out, {{"the report data (--data)", options->data}});
    if (!checked) {
      fmt::print(stderr, "fleetpick report: {}\n", checked.error().message);
      exit_code.value = 1;
      return;
    }
    auto data = load_report_data(options->data);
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
