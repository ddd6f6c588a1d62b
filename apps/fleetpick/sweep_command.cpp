// `fleetpick sweep` and `fleetpick size` (docs/sweep.md): parse and check
// every option and grid value before any run, check the output paths, run,
// print, and write the run folder (sim/run_folder.h) and the report. Logic
// lives in sim/sweep.h and sim/sizing.h.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/report/html_report.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/run_folder.h"
#include "fleetpick/sim/sizing.h"
#include "fleetpick/sim/sweep.h"
#include "output_paths.h"
#include "progress.h"
#include "scenario_warnings.h"

namespace fleetpick::cli {
namespace {

using Clock = std::chrono::steady_clock;

int fail(const Error& e) {
  std::cerr << "error: " << e.message << "\n";
  return 1;
}

}  // namespace

void add_sweep_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "sweep",
      "Run a grid of scenario values with replications; response curves and the best point");
  struct Options {
    std::string scenario_file;
    std::vector<std::string> sets, grids;
    int replications = 5;
    int threads = 2;
    std::string objective = "units_per_hour";
    std::string out, report;
    bool force = false;
    bool quiet = false;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--scenario", o->scenario_file,
                  "Scenario YAML (default: the embedded default scenario)");
  cmd->add_option("--set", o->sets, "Override a scenario key at every point (repeatable)");
  cmd->add_option("--grid", o->grids,
                  "A swept key and its values: key=v1,v2,... or key=from..to:step (repeatable: "
                  "cartesian product)")
      ->required();
  cmd->add_option("--replications,-n", o->replications,
                  "Replications per point (common random numbers)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--threads", o->threads, "Worker threads (results do not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--objective", o->objective,
                  "KPI[:max|min] that picks the best point (default units_per_hour)");
  cmd->add_option("--out", o->out,
                  "Write sweep.csv, sweep.json and manifest.json here (docs/sweep.md)");
  cmd->add_option("--report", o->report, "Write a self-contained HTML report with response curves");
  cmd->add_flag("--quiet,-q", o->quiet, "Do not print the sweep table");
  cmd->add_flag("--force", o->force, "Allow an output to overwrite an input file");
  cmd->callback([o, &exit_code] {
    std::vector<sim::GridAxis> axes;
    for (const auto& g : o->grids) {
      auto axis = sim::parse_grid(g);
      if (!axis) {
        exit_code.value = fail(axis.error());
        return;
      }
      axes.push_back(std::move(axis).value());
    }
    auto objective = sim::parse_objective(o->objective);
    if (!objective) {
      exit_code.value = usage_error(objective.error().message);
      return;
    }
    auto base = sim::resolve_scenario(o->scenario_file, o->sets);
    if (!base) {
      exit_code.value = fail(base.error());
      return;
    }
    auto points = sim::expand_grid(o->scenario_file, o->sets, axes);
    if (!points) {
      exit_code.value = fail(points.error());
      return;
    }
    InputFiles inputs = scenario_inputs(o->scenario_file, *base);
    for (const auto& p : *points) {
      InputFiles more = scenario_inputs("", p.scenario);
      inputs.insert(inputs.end(), more.begin(), more.end());
    }
    if (auto st = check_run_outputs(o->out, {{"--report", o->report}}, o->force, inputs); !st) {
      exit_code.value = fail(st.error());
      return;
    }
    for (const auto& p : *points) warn_about_scenario(p.scenario);
    const size_t n_points = points->size();
    const auto start = Clock::now();
    Result<sim::SweepResult> result = Error{"not run"};
    {
      const size_t total = n_points * static_cast<size_t>(o->replications);
      Progress progress("sweeping", [total](double f) {
        return fmt::format("{} of {} runs", std::llround(f * static_cast<double>(total)), total);
      });
      result =
          sim::run_sweep(axes, std::move(points).value(), o->replications, o->threads, *objective,
                         [&progress](size_t done, size_t total) {
                           progress.update(static_cast<double>(done) / static_cast<double>(total));
                         });
    }
    const auto elapsed = Clock::now() - start;
    if (!result) {
      exit_code.value = fail(result.error());
      return;
    }
    if (!o->quiet) {
      std::cout << sim::sweep_table(*result);
      std::cout << fmt::format("\n  {} sites built, {} runs in {} on {} threads\n",
                               result->site_builds, n_points * static_cast<size_t>(o->replications),
                               format_wall_time(elapsed), o->threads);
    }
    const auto data = report::sweep_report_data(*base, *result);
    if (!o->out.empty()) {
      nlohmann::ordered_json grid = nlohmann::ordered_json::array();
      for (const auto& a : result->axes) grid.push_back({{"key", a.key}, {"values", a.values}});
      const sim::RunIdentity identity{
          "sweep",
          sim::scenario_sha256(*base),
          {{"replications", o->replications}, {"grid", grid}, {"objective", o->objective}}};
      if (auto st = sim::write_run_folder(
              o->out, identity,
              {{"sweep.csv", sim::sweep_csv(*result)}, {"sweep.json", data.dump(2) + "\n"}});
          !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
    if (!o->report.empty()) {
      if (auto st = write_text_file(o->report, render_html_report(data)); !st) {
        exit_code.value = fail(st.error());
        return;
      }
    }
  });
}

namespace {

// The end of a "no mix" error: how many evaluated mixes failed on charging
// alone, and what to change.
std::string charging_hint(size_t failed_on_charging) {
  if (failed_on_charging == 0) return "";
  return fmt::format(
      "; {} of the mixes met the rest but their chargers cannot keep the fleet charged (or "
      "missed a charger_load target): add chargers (layout.generate.chargers), raise "
      "charging.rate_per_hour, or pass --allow-draining-batteries",
      failed_on_charging);
}

size_t failed_on_charging(const std::vector<sim::MixEvaluation>& steps) {
  return static_cast<size_t>(
      std::count_if(steps.begin(), steps.end(),
                    [](const sim::MixEvaluation& m) { return m.meets_rest && !m.pass; }));
}

// The error of a confirming run that did not pass.
Error marginal(const sim::MixEvaluation& confirm) {
  return Error{confirm.meets_rest
                   ? "in the confirming run the chargers cannot keep the fleet charged (or a "
                     "charger_load target fails): the mix is marginal on charging; add chargers "
                     "or try more replications (-n)"
                   : "the confirming run does not meet every target: the mix is marginal; try "
                     "more replications (-n)"};
}

// `size --chargers`: a search per charger count, then the cheapest of all.
int size_with_chargers(const sim::Scenario& scenario, const sim::SizingRequest& request,
                       sim::CountRange chargers, int threads) {
  if (Status st = sim::check_charger_sizing(scenario); !st) return usage_error(st.error().message);
  std::cout << fmt::format(
      "sizing: chargers {}..{}, robots {}..{}, pickers {}..{}, {} replications per mix, cost "
      "{}/charger-hour + {}/robot-hour + {}/picker-hour (a step's cost is its mix's, without "
      "the chargers)\n",
      chargers.lo, chargers.hi, request.robots.lo, request.robots.hi, request.pickers.lo,
      request.pickers.hi, request.replications, request.costs.charger_hour,
      request.costs.robot_hour, request.costs.picker_hour);
  const auto start = Clock::now();
  size_t step = 0;
  int shown = -1;
  auto result = sim::size_fleet_and_chargers(
      scenario, request, chargers, threads, [&](int c, const sim::MixEvaluation& m) {
        if (c != shown) std::cout << fmt::format("chargers {}:\n", shown = c);
        std::cout << fmt::format("step {:>3}  {}\n", ++step, sim::format_mix(m, request.targets))
                  << std::flush;
      });
  if (!result) return fail(result.error());
  const auto elapsed = Clock::now() - start;
  std::cout << fmt::format("\n  {:>8}  {:>6}  {:>7}  {}\n", "chargers", "robots", "pickers",
                           "cost/h (chargers + mix)");
  for (const sim::ChargerCount& c : result->counts) {
    if (!c.result.best) {
      std::cout << fmt::format("  {:>8}  {:>6}  {:>7}  no mix meets the targets\n", c.chargers, "-",
                               "-");
      continue;
    }
    const sim::MixEvaluation& b = *c.result.best;
    std::cout << fmt::format("  {:>8}  {:>6}  {:>7}  {:.6g} ({:.6g} + {:.6g})\n", c.chargers,
                             b.robots, b.pickers, *c.total_cost_per_hour,
                             c.chargers * request.costs.charger_hour, b.cost_per_hour);
  }
  if (!result->stopped.empty()) std::cout << fmt::format("  {}\n", result->stopped);
  size_t mixes = 0;
  for (const sim::ChargerCount& c : result->counts) mixes += c.result.steps.size();
  std::cout << fmt::format(
      "\n  {} charger counts, {} mixes evaluated, {} runs in {} on {} threads\n",
      result->counts.size(), mixes, result->runs, format_wall_time(elapsed), threads);
  if (!result->best) {
    size_t on_charging = 0;
    for (const sim::ChargerCount& c : result->counts)
      on_charging += failed_on_charging(c.result.steps);
    return fail(Error{fmt::format(
        "no mix meets the targets with chargers {}..{}, robots {}..{} and pickers {}..{} (with {} "
        "replications at 95 % confidence){}",
        chargers.lo, chargers.hi, request.robots.lo, request.robots.hi, request.pickers.lo,
        request.pickers.hi, request.replications, charging_hint(on_charging))});
  }
  const sim::ChargerCount& best = result->counts[*result->best];
  std::cout << fmt::format("\ncheapest: chargers {}, robots {}, pickers {}, cost {:.6g}/h\n",
                           best.chargers, best.result.best->robots, best.result.best->pickers,
                           *best.total_cost_per_hour);
  std::cout << fmt::format("confirming run (fresh replications {}..{}), mix cost only:\n  {}\n",
                           request.replications, 2 * request.replications - 1,
                           sim::format_mix(*best.result.confirmation, request.targets));
  if (!best.result.confirmation->pass) return fail(marginal(*best.result.confirmation));
  return 0;
}

}  // namespace

void add_size_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "size",
      "Find the cheapest robots + pickers mix that meets every --target with 95 % confidence");
  struct Options {
    std::string scenario_file;
    std::vector<std::string> sets, targets, costs;
    std::string robots, pickers, chargers;
    int replications = 5;
    int threads = 2;
    bool allow_falling_behind = false;
    bool allow_draining_batteries = false;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--scenario", o->scenario_file,
                  "Scenario YAML (default: the embedded default scenario)");
  cmd->add_option("--set", o->sets, "Override a scenario key (repeatable)");
  cmd->add_flag("--allow-falling-behind", o->allow_falling_behind,
                "Let a mix whose order queue grows (more orders wait for a robot at the end than "
                "its fleet carries) pass on its targets alone");
  cmd->add_flag("--allow-draining-batteries", o->allow_draining_batteries,
                "With charging.enabled: let a mix whose chargers cannot give back what its fleet "
                "drains (charger_load > 1) pass on the rest");
  cmd->add_option("--target", o->targets,
                  "KPI>=value or KPI<=value, e.g. units_per_hour>=3000 (repeatable)")
      ->required();
  cmd->add_option("--cost", o->costs,
                  "robot_hour=COST, picker_hour=COST and charger_hour=COST (cost per hour of "
                  "each; default 1)");
  cmd->add_option("--chargers", o->chargers,
                  "With charging.enabled and a generated layout: size the chargers too, lo..hi "
                  "(layout.generate.chargers), the cheapest counting charger_hour");
  cmd->add_option("--robots", o->robots,
                  "Robot counts to search, lo..hi (default 1..2x the scenario's)");
  cmd->add_option("--pickers", o->pickers,
                  "Picker counts to search, lo..hi (default 1..2x the scenario's)");
  cmd->add_option("--replications,-n", o->replications,
                  "Replications per mix (at least 2, for the CI)")
      ->check(CLI::Range(2, 1000));
  cmd->add_option("--threads", o->threads, "Worker threads (results do not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->callback([o, &exit_code] {
    sim::SizingRequest request;
    request.replications = o->replications;
    request.threads = o->threads;
    request.allow_falling_behind = o->allow_falling_behind;
    request.allow_draining_batteries = o->allow_draining_batteries;
    for (const auto& t : o->targets) {
      auto target = sim::parse_target(t);
      if (!target) {
        exit_code.value = usage_error(target.error().message);
        return;
      }
      request.targets.push_back(*target);
    }
    request.costs = {1.0, 1.0, 1.0};
    for (const auto& c : o->costs) {
      if (auto st = sim::parse_cost(c, request.costs); !st) {
        exit_code.value = usage_error(st.error().message);
        return;
      }
    }
    auto scenario = sim::resolve_scenario(o->scenario_file, o->sets);
    if (!scenario) {
      exit_code.value = fail(scenario.error());
      return;
    }
    auto robots = o->robots.empty()
                      ? Result<sim::CountRange>(sim::CountRange{1, 2 * scenario->robots.count})
                      : sim::parse_count_range(o->robots, "--robots", 1);
    // The default range is 1..2x the scenario's own count, which 0 pickers
    // cannot give.
    auto pickers =
        !o->pickers.empty() ? sim::parse_count_range(o->pickers, "--pickers", 0)
        : scenario->pickers.count > 0
            ? Result<sim::CountRange>(sim::CountRange{1, 2 * scenario->pickers.count})
            : Result<sim::CountRange>(
                  Error{"the scenario has pickers.count 0, so there is no default --pickers range "
                        "(1..2x the count): give one, e.g. --pickers 1..10"});
    if (!robots || !pickers) {
      exit_code.value = usage_error(!robots ? robots.error().message : pickers.error().message);
      return;
    }
    request.robots = *robots;
    request.pickers = *pickers;
    warn_about_scenario(*scenario);
    if (o->chargers.empty() &&
        std::any_of(o->costs.begin(), o->costs.end(),
                    [](const std::string& c) { return c.rfind("charger_hour", 0) == 0; }))
      std::cerr << "warning: --cost charger_hour is read only with --chargers\n";
    if (!o->chargers.empty()) {
      auto chargers = sim::parse_count_range(o->chargers, "--chargers", 1);
      if (!chargers) {
        exit_code.value = usage_error(chargers.error().message);
        return;
      }
      exit_code.value = size_with_chargers(*scenario, request, *chargers, o->threads);
      return;
    }
    Progress building("building site");
    auto site =
        sim::SiteModel::build(*scenario, o->threads, [&building](double f) { building.update(f); });
    if (!site) {
      exit_code.value = fail(site.error());
      return;
    }
    std::cout << fmt::format(
        "sizing: robots {}..{}, pickers {}..{}, {} replications per mix, cost {}/robot-hour + "
        "{}/picker-hour\n",
        request.robots.lo, request.robots.hi, request.pickers.lo, request.pickers.hi,
        request.replications, request.costs.robot_hour, request.costs.picker_hour);
    const auto start = Clock::now();
    size_t step = 0;
    auto result = sim::size_fleet(*scenario, **site, request, [&](const sim::MixEvaluation& m) {
      std::cout << fmt::format("step {:>3}  {}\n", ++step, sim::format_mix(m, request.targets))
                << std::flush;
    });
    if (!result) {
      exit_code.value = fail(result.error());
      return;
    }
    const auto elapsed = Clock::now() - start;
    if (!result->best) {
      std::cout << fmt::format("\n  {} mixes evaluated, {} runs in {}\n", result->steps.size(),
                               result->runs, format_wall_time(elapsed));
      exit_code.value = fail(Error{
          fmt::format("no mix meets the targets within robots {}..{} and pickers {}..{} "
                      "(with {} replications at 95 % "
                      "confidence){}{}",
                      request.robots.lo, request.robots.hi, request.pickers.lo, request.pickers.hi,
                      request.replications, charging_hint(failed_on_charging(result->steps)),
                      sim::demand_cap_hint(result->steps, request.targets))});
      return;
    }
    const auto& best = *result->best;
    const auto& confirm = *result->confirmation;
    const size_t full_grid = static_cast<size_t>(request.robots.hi - request.robots.lo + 1) *
                             static_cast<size_t>(request.pickers.hi - request.pickers.lo + 1);
    std::cout << fmt::format("\ncheapest mix: robots {}, pickers {}, cost {:.6g}/h\n", best.robots,
                             best.pickers, best.cost_per_hour);
    std::cout << fmt::format("confirming run (fresh replications {}..{}):\n  {}\n",
                             request.replications, 2 * request.replications - 1,
                             sim::format_mix(confirm, request.targets));
    std::cout << fmt::format(
        "\n  {} mixes evaluated of {} in the full grid, {} runs in {} on {} threads\n",
        result->steps.size(), full_grid, result->runs, format_wall_time(elapsed), o->threads);
    if (!confirm.pass) exit_code.value = fail(marginal(confirm));
  });
}

}  // namespace fleetpick::cli
