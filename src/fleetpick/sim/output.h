// Result files of a run: a JSON summary, CSVs of visits, orders and the time
// series, and an optional event log; plus the terminal summary table.
// Output is byte-identical for identical results (fixed column order, shortest
// round-trip number formatting, no timestamps or wall times in files).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

nlohmann::ordered_json summary_json(const Scenario& scenario, const SimResult& result, const Kpis& kpis);
std::string visits_csv(const SiteModel& site, const SimResult& result);
std::string orders_csv(const SimResult& result);
std::string timeseries_csv(const SimResult& result);
std::string events_csv(const SimResult& result);

// Writes summary.json, visits.csv, orders.csv, timeseries.csv (and events.csv
// when the scenario asks for the event log) into dir, creating it.
Status write_run_files(const std::string& dir, const Scenario& scenario, const SiteModel& site,
                       const SimResult& result);

// A readable table of the main KPIs for the terminal.
std::string summary_table(const Scenario& scenario, const SimResult& result, const Kpis& kpis);

}  // namespace fleetpick::sim
