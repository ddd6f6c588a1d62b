// Result files of a run: a JSON summary, CSVs of visits, orders and the time
// series, and an optional event log; plus the terminal summary table.
// Output is byte-identical for identical results (fixed column order, shortest
// round-trip number formatting, no timestamps or wall times in files).
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/run_folder.h"
#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

nlohmann::ordered_json summary_json(const Scenario& scenario, const SimResult& result,
                                    const Kpis& kpis);
std::string visits_csv(const SiteModel& site, const SimResult& result);
std::string orders_csv(const SimResult& result);
// One row of each (what the two above write per record).
void append_visit_row(std::string& out, const SiteModel& site, const VisitRecord& v);
void append_order_row(std::string& out, const OrderRecord& o);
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

// visits.csv and orders.csv written as the run goes (simulate() with this
// as its RecordSink), to temporaries in a run folder: open() prepares the
// folder (prepare_run_folder) and writes the headers; rows are buffered and
// appended in blocks, digested as they go. Nothing in the folder changes
// until write_streamed_run_files() commits; a sink destroyed before that
// deletes its temporaries. A write error is kept and returned by close().
class StreamedRunFiles final : public RecordSink {
 public:
  static Result<std::unique_ptr<StreamedRunFiles>> open(const std::string& dir,
                                                        const SiteModel& site);
  ~StreamedRunFiles() override;
  void visit(const VisitRecord& v) override;
  void order(const OrderRecord& o) override;
  const std::string& dir() const;
  // Flushes and closes both files: visits.csv then orders.csv.
  Result<std::vector<PreparedRunFile>> close();

  struct Impl;

 private:
  explicit StreamedRunFiles(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// write_run_files for a result whose records went to `streamed` (its
// folder): the same files, bytes and manifest.
Status write_streamed_run_files(StreamedRunFiles& streamed, const Scenario& scenario,
                                const SimResult& result, uint32_t replication);

// The robot states the outputs list (summary.json's robot_time, the
// time series' columns, the text summary, the report), in RobotState order:
// the five always, "charging" only with charging.enabled, "out_of_service"
// only when some robot was out of service, so the outputs of runs without
// them stay as they were.
std::vector<RobotState> listed_robot_states(const SimResult& result);
// The state's name in those outputs ("driving", ..., "out_of_service").
std::string_view robot_state_name(RobotState state);

// traffic.model: zones: the `n` aisles with the most blocked time (ties:
// lower zone index), indices into TrafficBooks' per-aisle vectors; only
// aisles with some blocked time.
std::vector<size_t> worst_aisles(const TrafficBooks& traffic, int n);

// charging.enabled: the battery the fleet drained per hour of the KPIs'
// window, against the most its chargers can give back per hour (chargers x
// charging.rate_per_hour), both in % of one battery per hour. A drain above
// the supply cannot last: the levels fall shift after shift, whatever they
// start at, which one run from full batteries hides. nullopt without
// charging or without a window.
struct EnergyBalance {
  double drain_per_hour = 0;  // as it was in the window
  // The least it could be at the same work with every charger busy: robots
  // on a charger drain nothing by the hour.
  double drain_with_every_charger_busy = 0;
  double supply_per_hour = 0;
  bool lasts() const { return drain_with_every_charger_busy <= supply_per_hour; }
  // The share of the time the chargers must be busy to give back what is
  // drained (> 1: they cannot).
  double charger_load() const {
    return supply_per_hour > 0 ? drain_with_every_charger_busy / supply_per_hour : 0.0;
  }
};
// From this load on the text summary warns that the chargers are near their
// limit: as any queue near saturation, robots wait for them for long.
inline constexpr double kChargersNearTheirLimit = 0.9;
std::optional<EnergyBalance> energy_balance(const SimResult& result);

// A readable table of the main KPIs for the terminal, headed by the command
// that ran (`fleetpick simulate: ...`, `fleetpick serve: ...`) and the skip
// policy as configured: its fixed max_dwell, or the adaptive limit's rule
// and bounds.
std::string summary_table(const Scenario& scenario, const SimResult& result, const Kpis& kpis,
                          std::string_view command = "simulate");

}  // namespace fleetpick::sim
