// `fleetpick simulate` and `fleetpick compare`: parse options, build the
// scenario and site, call the simulator, write files. Logic lives in sim/.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/report/html_report.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/compare.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::cli {
namespace {

struct ScenarioOptions {
  std::string scenario_file;
  std::vector<std::string> sets;
  int threads = 2;
};

void add_scenario_options(CLI::App* cmd, ScenarioOptions& o) {
  cmd->add_option("--scenario", o.scenario_file, "Scenario YAML (default: the embedded default scenario)");
  cmd->add_option("--set", o.sets, "Override a scenario key, e.g. --set policy.max_dwell=120s (repeatable)");
  cmd->add_option("--threads", o.threads, "Worker threads (results do not depend on it)")->check(CLI::Range(1, 64));
}

Result<sim::Scenario> resolve_scenario(const ScenarioOptions& o) {
  Result<sim::Scenario> scenario = o.scenario_file.empty() ? Result<sim::Scenario>(sim::default_scenario())
                                                           : sim::load_scenario_file(o.scenario_file);
  if (!scenario) return scenario.error();
  for (const auto& set : o.sets) {
    scenario = sim::apply_override(*scenario, set);
    if (!scenario) return scenario.error();
  }
  return scenario;
}

// Progress on stderr, only on a terminal (ninja-style: one line rewritten).
class ProgressBar {
 public:
  explicit ProgressBar(const char* label) : label_(label) {
    const char* term = std::getenv("TERM");
    enabled_ = isatty(STDERR_FILENO) && term && std::string(term) != "dumb";
  }
  ~ProgressBar() {
    if (enabled_ && shown_) std::fprintf(stderr, "\r\x1b[K");
  }
  void update(double fraction) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (shown_ && fraction < 1.0 && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    shown_ = true;
    const int width = 40;
    const int filled = static_cast<int>(fraction * width);
    std::fprintf(stderr, "\r%s [%s%s] %3.0f%%\x1b[K", label_, std::string(static_cast<size_t>(filled), '#').c_str(),
                 std::string(static_cast<size_t>(width - filled), '.').c_str(), 100 * fraction);
    std::fflush(stderr);
  }

 private:
  const char* label_;
  bool enabled_ = false;
  bool shown_ = false;
  std::chrono::steady_clock::time_point last_;
};

int fail(const Error& e) {
  std::cerr << "error: " << e.message << "\n";
  return 1;
}

Status write_report(const nlohmann::ordered_json& data, const std::string& path) {
  return write_html_report(data, path);
}

}  // namespace

void add_simulate_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand("simulate", "Run the digital twin on a scenario (default: the embedded default)");
  struct Options {
    ScenarioOptions scenario;
    std::string out, report;
    bool print_scenario = false;
    bool quiet = false;
    uint32_t replication = 0;
  };
  auto o = std::make_shared<Options>();
  add_scenario_options(cmd, o->scenario);
  cmd->add_option("--out", o->out, "Write summary.json, visits.csv, orders.csv, timeseries.csv here");
  cmd->add_option("--report", o->report, "Write a self-contained HTML report to this file");
  cmd->add_flag("--print-scenario", o->print_scenario, "Print the fully resolved scenario as YAML and exit");
  cmd->add_option("--replication", o->replication, "Replication index (independent random streams)");
  cmd->add_flag("--quiet,-q", o->quiet, "Do not print the summary table");
  cmd->callback([o, &exit_code] {
    auto scenario = resolve_scenario(o->scenario);
    if (!scenario) {
      exit_code.value = fail(scenario.error());
      return;
    }
    if (o->print_scenario) {
      std::cout << sim::scenario_to_yaml(*scenario);
      return;
    }
    auto site = sim::SiteModel::build(*scenario, o->scenario.threads);
    if (!site) {
      exit_code.value = fail(site.error());
      return;
    }
    ProgressBar bar("simulating");
    auto result = sim::simulate(*scenario, **site, o->replication, [&bar](double f) { bar.update(f); });
    if (!result) {
      exit_code.value = fail(result.error());
      return;
    }
    if (auto st = sim::check_invariants(*result); !st) {
      exit_code.value = fail(Error{"internal invariant violated: " + st.error().message});
      return;
    }
    const sim::Kpis kpis = sim::compute_kpis(*result);
    if (!o->quiet) {
      std::cout << sim::summary_table(*scenario, *result, kpis);
      std::cout << fmt::format("\n  site built in {:.2f} s, simulated {} events in {:.2f} s\n",
                               (*site)->build_seconds(), result->events, result->wall_seconds);
    }
    if (!o->out.empty()) {
      if (auto st = sim::write_run_files(o->out, *scenario, **site, *result); !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
    if (!o->report.empty()) {
      if (auto st = write_report(report::simulate_report_data(*scenario, **site, *result), o->report); !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
  });
}

void add_compare_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand("compare", "Compare the baseline and every skip rule with replications and CIs");
  struct Options {
    ScenarioOptions scenario;
    int replications = 5;
    std::vector<std::string> policies;
    std::string out, report;
  };
  auto o = std::make_shared<Options>();
  add_scenario_options(cmd, o->scenario);
  cmd->add_option("--replications,-n", o->replications, "Replications per policy")->check(CLI::Range(1, 1000));
  cmd->add_option("--policies", o->policies, "Subset of policies by name (default: all)");
  cmd->add_option("--out", o->out, "Write compare.json here");
  cmd->add_option("--report", o->report, "Write a self-contained HTML report to this file");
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
        auto it = std::find_if(variants.begin(), variants.end(), [&](const auto& v) { return v.name == name; });
        if (it == variants.end()) {
          std::string names;
          for (const auto& v : variants) {
            if (!names.empty()) names += ", ";
            names += v.name;
          }
          exit_code.value = fail(Error{fmt::format("--policies: unknown policy '{}' (expected one of {})", name, names)});
          return;
        }
        if (it != variants.begin()) chosen.push_back(*it);
      }
      variants = chosen;
    }
    auto site = sim::SiteModel::build(*scenario, o->scenario.threads);
    if (!site) {
      exit_code.value = fail(site.error());
      return;
    }
    auto result = sim::compare_policies(*scenario, **site, variants, o->replications, o->scenario.threads);
    if (!result) {
      exit_code.value = fail(result.error());
      return;
    }
    std::cout << sim::compare_table(*result);
    std::cout << fmt::format("\n  {} runs in {:.2f} s on {} threads\n", variants.size() * static_cast<size_t>(o->replications),
                             result->wall_seconds, o->scenario.threads);
    const auto data = report::compare_report_data(*scenario, **site, *result);
    if (!o->out.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(o->out, ec);
      if (auto st = write_text_file((std::filesystem::path(o->out) / "compare.json").string(), data.dump(2) + "\n"); !st) {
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

}  // namespace fleetpick::cli
