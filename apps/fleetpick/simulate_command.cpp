// `fleetpick simulate`, `fleetpick compare` and `fleetpick verify-run`: parse
// options, check the output paths, build the scenario and site, call the
// simulator, write files (run folders by the commit protocol of
// sim/run_folder.h). Logic lives in sim/.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/report/html_report.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/compare.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/run_folder.h"
#include "fleetpick/sim/simulator.h"
#include "output_paths.h"
#include "progress.h"
#include "scenario_warnings.h"

namespace fleetpick::cli {
namespace {

using Clock = std::chrono::steady_clock;

// A paragraph for the terminal: words joined up to `width` columns a line,
// the first line led by `lead` and the others indented as far.
std::string wrap_words(const std::string& text, size_t width, const std::string& lead) {
  std::string out, line = lead;
  const std::string indent(lead.size(), ' ');
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find(' ', start);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(start, end - start);
    if (line.size() > indent.size() && line.size() + 1 + word.size() > width) {
      out += line + "\n";
      line = indent;
    }
    if (!word.empty()) line += (line.size() > indent.size() ? " " : "") + word;
    start = end + 1;
  }
  if (line.size() > indent.size()) out += line + "\n";
  return out;
}

struct ScenarioOptions {
  std::string scenario_file;
  std::vector<std::string> sets;
  int threads = 2;
};

// A word for a POSIX shell: as it is when it is plain, else single-quoted.
std::string shell_word(const std::string& word) {
  const bool plain = !word.empty() && std::all_of(word.begin(), word.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("_./=:,@%+-", c) != nullptr;
  });
  if (plain) return word;
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// The arguments that name the run's scenario, for a command printed to run
// on the same site: "--scenario FILE --set KEY=VALUE ...".
std::string scenario_arguments(const ScenarioOptions& o) {
  std::string out;
  if (!o.scenario_file.empty()) out += "--scenario " + shell_word(o.scenario_file);
  for (const std::string& set : o.sets)
    out += (out.empty() ? "" : " ") + ("--set " + shell_word(set));
  return out;
}

void add_scenario_options(CLI::App* cmd, ScenarioOptions& o) {
  cmd->add_option("--scenario", o.scenario_file,
                  "Scenario YAML (default: the embedded default scenario)");
  cmd->add_option("--set", o.sets,
                  "Override a scenario key, e.g. --set policy.max_dwell=120s (repeatable)");
  cmd->add_option("--threads", o.threads, "Worker threads (results do not depend on it)")
      ->check(CLI::Range(1, 64));
}

Result<sim::Scenario> resolve_scenario(const ScenarioOptions& o) {
  return sim::resolve_scenario(o.scenario_file, o.sets);
}

int fail(const Error& e) {
  std::cerr << "error: " << e.message << "\n";
  return 1;
}

Status write_report(const nlohmann::ordered_json& data, const std::string& path) {
  return write_text_file(path, render_html_report(data));
}

Result<std::unique_ptr<sim::SiteModel>> build_site(const sim::Scenario& scenario, int threads,
                                                   Clock::duration& elapsed) {
  const auto start = Clock::now();
  Progress progress("building site");
  auto site =
      sim::SiteModel::build(scenario, threads, [&progress](double f) { progress.update(f); });
  elapsed = Clock::now() - start;
  return site;
}

}  // namespace

void add_simulate_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "simulate", "Run the digital twin on a scenario (default: the embedded default)");
  struct Options {
    ScenarioOptions scenario;
    std::string out, report, report_data;
    bool print_scenario = false;
    bool quiet = false;
    bool force = false;
    uint32_t replication = 0;
  };
  auto o = std::make_shared<Options>();
  add_scenario_options(cmd, o->scenario);
  cmd->add_option("--out", o->out,
                  "Write summary.json, visits.csv, orders.csv, timeseries.csv and manifest.json "
                  "here (docs/output.md)");
  cmd->add_option("--report", o->report, "Write a self-contained HTML report to this file");
  cmd->add_option("--report-data", o->report_data,
                  "Write the report's data (JSON, docs/report-data.md) to this file: for your own "
                  "tools, or `fleetpick report --data` later");
  cmd->add_flag("--print-scenario", o->print_scenario,
                "Print the fully resolved scenario as YAML and exit");
  cmd->add_option("--replication", o->replication,
                  "Replication index (independent random streams)");
  cmd->add_flag("--quiet,-q", o->quiet, "Do not print the summary table");
  cmd->add_flag("--force", o->force, "Allow an output to overwrite an input file");
  cmd->callback([o, &exit_code] {
    auto scenario = resolve_scenario(o->scenario);
    if (!scenario) {
      exit_code.value = fail(scenario.error());
      return;
    }
    if (o->print_scenario) {
      std::cout << sim::scenario_to_yaml_with_absolute_paths(*scenario);
      return;
    }
    const InputFiles inputs = scenario_inputs(o->scenario.scenario_file, *scenario);
    if (auto st = check_run_outputs(
            o->out, {{"--report", o->report}, {"--report-data", o->report_data}}, o->force, inputs);
        !st) {
      exit_code.value = fail(st.error());
      return;
    }
    warn_about_scenario(*scenario);
    Clock::duration build_time{};
    auto site = build_site(*scenario, o->scenario.threads, build_time);
    if (!site) {
      exit_code.value = fail(site.error());
      return;
    }
    // The records stream to the run folder's temporaries as they finish
    // (sim/records.h), or are only counted: the run keeps none in memory.
    sim::DiscardRecords discard;
    sim::RecordSink* records = &discard;
    std::unique_ptr<sim::StreamedRunFiles> streamed;
    std::error_code ec;
    const bool out_is_new = !o->out.empty() && !std::filesystem::exists(o->out, ec);
    // A failed run leaves the folder as it was: its temporaries go with the
    // sink, and a folder this run created goes if nothing else is in it.
    const auto abandon_out = [&] {
      streamed.reset();
      std::error_code ignored;
      if (out_is_new) std::filesystem::remove(o->out, ignored);
    };
    if (!o->out.empty()) {
      auto files = sim::StreamedRunFiles::open(o->out, **site);
      if (!files) {
        exit_code.value = fail(files.error());
        abandon_out();
        return;
      }
      streamed = std::move(*files);
      records = streamed.get();
    }
    const Millis shift = scenario->shift;
    const auto sim_start = Clock::now();
    Result<sim::SimResult> result = Error{"not run"};
    {
      Progress progress("simulating", [shift](double f) {
        return format_sim_time(
                   Millis{static_cast<int64_t>(f * static_cast<double>(shift.count()))}) +
               " of " + format_sim_time(shift);
      });
      result = sim::simulate(
          *scenario, **site, o->replication, [&progress](double f) { progress.update(f); },
          records);
    }
    const auto sim_time = Clock::now() - sim_start;
    if (!result) {
      exit_code.value = fail(result.error());
      abandon_out();
      return;
    }
    if (auto st = sim::check_invariants(*result); !st) {
      exit_code.value = fail(Error{"internal invariant violated: " + st.error().message});
      abandon_out();
      return;
    }
    const sim::Kpis kpis = sim::compute_kpis(*result);
    if (!o->quiet) {
      std::cout << sim::summary_table(*scenario, *result, kpis);
      std::cout << fmt::format("\n  site built in {}, simulated {} events in {}\n",
                               format_wall_time(build_time), group_digits(result->events),
                               format_wall_time(sim_time));
    }
    if (streamed) {
      if (auto st = sim::write_streamed_run_files(*streamed, *scenario, *result, o->replication);
          !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
    if (!o->report.empty() || !o->report_data.empty()) {
      const auto data = report::simulate_report_data(*scenario, **site, *result);
      if (!o->report_data.empty())
        if (auto st = write_text_file(o->report_data, data.dump(2) + "\n"); !st) {
          exit_code.value = fail(st.error());
          return;
        }
      if (!o->report.empty())
        if (auto st = write_report(data, o->report); !st) {
          exit_code.value = fail(st.error());
          return;
        }
    }
  });
}

void add_compare_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "compare", "Compare the baseline and every skip rule with replications and CIs");
  struct Options {
    ScenarioOptions scenario;
    int replications = 5;
    std::vector<std::string> policies;
    std::string out, report;
    bool force = false;
    bool quiet = false;
  };
  auto o = std::make_shared<Options>();
  add_scenario_options(cmd, o->scenario);
  cmd->add_option("--replications,-n", o->replications, "Replications per policy")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--policies", o->policies, "Subset of policies by name (default: all)");
  cmd->add_option("--out", o->out, "Write compare.json and manifest.json here (docs/output.md)");
  cmd->add_option("--report", o->report, "Write a self-contained HTML report to this file");
  cmd->add_flag("--quiet,-q", o->quiet, "Do not print the comparison table");
  cmd->add_flag("--force", o->force, "Allow an output to overwrite an input file");
  cmd->callback([o, &exit_code] {
    auto scenario = resolve_scenario(o->scenario);
    if (!scenario) {
      exit_code.value = fail(scenario.error());
      return;
    }
    auto variants = sim::standard_policy_variants(scenario->policy);
    if (!o->policies.empty()) {
      std::vector<sim::PolicyVariant> chosen{variants.front()};
      for (const auto& name : o->policies) {
        auto it = std::find_if(variants.begin(), variants.end(),
                               [&](const auto& v) { return v.name == name; });
        if (it == variants.end()) {
          std::string names;
          for (const auto& v : variants) {
            if (!names.empty()) names += ", ";
            names += v.name;
          }
          exit_code.value = usage_error(
              fmt::format("--policies: unknown policy '{}' (expected one of {})", name, names));
          return;
        }
        if (std::count(o->policies.begin(), o->policies.end(), name) > 1) {
          exit_code.value =
              usage_error(fmt::format("--policies: '{}' is given twice; name each once", name));
          return;
        }
        if (it != variants.begin()) chosen.push_back(*it);
      }
      variants = chosen;
    }
    const InputFiles inputs = scenario_inputs(o->scenario.scenario_file, *scenario);
    if (auto st = check_run_outputs(o->out, {{"--report", o->report}}, o->force, inputs); !st) {
      exit_code.value = fail(st.error());
      return;
    }
    warn_about_scenario(*scenario);
    Clock::duration build_time{};
    auto site = build_site(*scenario, o->scenario.threads, build_time);
    if (!site) {
      exit_code.value = fail(site.error());
      return;
    }
    const auto compare_start = Clock::now();
    Result<sim::CompareResult> result = Error{"not run"};
    {
      const size_t total = variants.size() * static_cast<size_t>(o->replications);
      Progress progress("comparing", [total](double f) {
        return fmt::format("{} of {} runs", std::llround(f * static_cast<double>(total)), total);
      });
      result = sim::compare_policies(
          *scenario, **site, variants, o->replications, o->scenario.threads,
          [&progress](size_t done, size_t total) {
            progress.update(static_cast<double>(done) / static_cast<double>(total));
          });
    }
    const auto compare_time = Clock::now() - compare_start;
    if (!result) {
      exit_code.value = fail(result.error());
      return;
    }
    if (!o->quiet) {
      std::cout << sim::compare_table(*result);
      const sim::SkipVerdict verdict = sim::skip_verdict(
          *result, {scenario->orders.saturation, scenario->policy.max_dwell,
                    scenario_arguments(o->scenario), scenario->policy.adaptive.enabled});
      std::cout << "\n" << wrap_words("Does skipping pay here? " + verdict.text, 100, "");
      for (const std::string& note : verdict.notes) std::cout << wrap_words(note, 100, "  - ");
      if (!verdict.command.empty()) std::cout << "\n    " << verdict.command << "\n";
      std::cout << fmt::format("\n  site built in {}, {} runs in {} on {} threads\n",
                               format_wall_time(build_time),
                               variants.size() * static_cast<size_t>(o->replications),
                               format_wall_time(compare_time), o->scenario.threads);
    }
    const auto data =
        report::compare_report_data(*scenario, **site, *result, scenario_arguments(o->scenario));
    if (!o->out.empty()) {
      nlohmann::ordered_json policies = nlohmann::ordered_json::array();
      for (const auto& v : variants) policies.push_back(v.name);
      const sim::RunIdentity identity{"compare",
                                      sim::scenario_sha256(*scenario),
                                      {{"replications", o->replications}, {"policies", policies}}};
      if (auto st =
              sim::write_run_folder(o->out, identity, {{"compare.json", data.dump(2) + "\n"}});
          !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
    if (!o->report.empty()) {
      if (auto st = write_report(data, o->report); !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
  });
}

void add_verify_run_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "verify-run",
      "Check that a run folder (simulate/compare --out) is complete: every file of its "
      "manifest.json present with its size and SHA-256");
  auto dir = std::make_shared<std::string>();
  cmd->add_option("dir", *dir, "Run folder")->required();
  cmd->callback([dir, &exit_code] {
    auto run = sim::verify_run_folder(*dir);
    if (!run) {
      std::string message = run.error().message;
      for (size_t start = 0; start <= message.size();) {
        size_t end = message.find('\n', start);
        if (end == std::string::npos) end = message.size();
        std::cerr << "error: " << message.substr(start, end - start) << "\n";
        start = end + 1;
      }
      exit_code.value = 1;
      return;
    }
    std::cout << fmt::format("ok: {}: complete {} run {}, {} file{} as in its manifest\n", *dir,
                             run->command, run->run_id, run->files, run->files == 1 ? "" : "s");
  });
}

}  // namespace fleetpick::cli
