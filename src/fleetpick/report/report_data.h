// Builds the report data document (docs/report-data.md, schema
// fleetpick.report/1) that the HTML report renders. Pure: no I/O.
#pragma once

#include <nlohmann/json.hpp>

#include "fleetpick/sim/compare.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/simulator.h"
#include "fleetpick/sim/sweep.h"

namespace fleetpick::report {

nlohmann::ordered_json layout_json(const sim::SiteModel& site);
nlohmann::ordered_json simulate_report_data(const sim::Scenario& scenario,
                                            const sim::SiteModel& site,
                                            const sim::SimResult& result);
// `scenario_args`: the run's --scenario and --set arguments, which the skip
// verdict's suggested command repeats (sim::SkipVerdictContext).
nlohmann::ordered_json compare_report_data(const sim::Scenario& scenario,
                                           const sim::SiteModel& site,
                                           const sim::CompareResult& result,
                                           const std::string& scenario_args = "");

// kind "sweep": the swept axes, per-point KPI means with CIs and the best
// point; no layout (points may differ in it). Also the run folder's sweep.json.
nlohmann::ordered_json sweep_report_data(const sim::Scenario& scenario,
                                         const sim::SweepResult& result);

// An empirical CDF of at most max_points points [(x, p)], p in (0, 1].
nlohmann::ordered_json cdf_points(std::vector<double> values, size_t max_points = 400);

}  // namespace fleetpick::report
