// Result files of a run: a JSON summary, CSVs of visits, orders and the time
// series, and an optional event log; plus the terminal summary table.
// Output is byte-identical for identical results (fixed column order, shortest
// round-trip number formatting, no timestamps or wall times in files).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/run_folder.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

nlohmann::ordered_json summary_json(const Scenario& scenario, const SimResult& result,
                                    const Kpis& kpis);
std::string visits_csv(const SiteModel& site, const SimResult& result);
std::string orders_csv(const SimResult& result);
std::string timeseries_csv(const SimResult& result);
std::string events_csv(const SimResult& result);

// summary.json, visits.csv, orders.csv, timeseries.csv, and events.csv when
// the scenario asks for the event log (docs/output.md).
std::vector<RunFile> run_files(const Scenario& scenario, const SiteModel& site,
                               const SimResult& result);

// SHA-256 of scenario_to_yaml(scenario): names the resolved scenario in
// manifests.
std::string scenario_sha256(const Scenario& scenario);

// Writes run_files() and the manifest into dir, creating it, by the commit
// protocol of run_folder.h: dir holds this complete run or its previous one.
Status write_run_files(const std::string& dir, const Scenario& scenario, const SiteModel& site,
                       const SimResult& result, uint32_t replication);

// traffic.model: zones: the `n` aisles with the most blocked time (ties:
// lower zone index), indices into TrafficBooks' per-aisle vectors; only
// aisles with some blocked time.
std::vector<size_t> worst_aisles(const TrafficBooks& traffic, int n);

// A readable table of the main KPIs for the terminal.
std::string summary_table(const Scenario& scenario, const SimResult& result, const Kpis& kpis);

}  // namespace fleetpick::sim
