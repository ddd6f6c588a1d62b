// Key performance indicators of a run, computed from SimResult (pure).
//
// Conventions (docs/model.md): dwell is measured per visit, from arrival at
// the stop until a picker arrives (served) or the robot leaves (skipped);
// visits still open at the end of the shift are excluded. Percentiles are
// nearest-rank. Rates are per hour of the measured window.
//
// The window is [result.warm_up, result.horizon) (the scenario's `warm_up`,
// docs/model.md "Warm-up"): a visit counts if its dwell ended in it, an order
// is completed (and its cycle time counted) if it was packed in it and
// released if it was released in it; units, lines, state times and
// distances are the running totals less their value at warm_up
// (SimResult::at_warm_up). Orders open at the end count whenever released.
// With warm_up 0 the window is the whole run.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fleetpick/sim/simulator.h"

namespace fleetpick::sim {

struct Summary {
  double mean = 0, p50 = 0, p90 = 0, p95 = 0, p99 = 0, max = 0;
  size_t count = 0;
};
// REQUIRES nothing; an empty sample gives zeros.
Summary summarize(std::vector<double> values);

struct KpiDef {
  std::string key;
  std::string label;
  std::string unit;
  bool higher_is_better = true;
  // The count KPI whose 0 means this one had nothing to measure (a dwell
  // over no visit, a cycle time over no packed order): its value, 0, is
  // then no measurement, and must not pass a target or win a sweep. ""
  // when the KPI is always measured.
  std::string sample = {};
  // false: a difference is neither better nor worse in itself, and the
  // reports do not call it so (more visits can be skip-and-return overhead
  // for the same units; busier robots can be robots that drive more).
  // higher_is_better still gives a sweep objective's default direction.
  bool judged = true;
};

// Ordered list of the KPI keys every run reports (the report's kpi_meta).
const std::vector<KpiDef>& kpi_definitions();
// The index of a KPI named in code; throws std::out_of_range for an unknown
// key (a renamed KPI is a bug).
size_t kpi_index(const std::string& key);

struct Kpis;
// Whether KPI `kpi` was measured in these values: it has no sample
// (KpiDef::sample), or its sample is not empty.
bool measured(const Kpis& kpis, size_t kpi);

struct Kpis {
  std::vector<double> values;  // in kpi_definitions() order
  // The value of a KPI, or nullopt when no KPI has that key (e.g. one read
  // from user input).
  std::optional<double> find(const std::string& key) const;
  // For keys named in code: an unknown key is a bug (a renamed KPI), so it
  // throws std::out_of_range naming the key rather than reading as 0.
  double get(const std::string& key) const;
};

Kpis compute_kpis(const SimResult& result);

// The robots' and pickers' state times (ms, by state, as long as the run's)
// and distances over the window: the run's totals less their value at
// warm_up. Every figure summary.json, the text summary and the report give
// for the fleet's time comes from here, so they agree with the KPIs.
struct WindowTimes {
  Millis window{0};  // horizon - warm_up
  std::vector<int64_t> robot_state_ms, picker_state_ms;
  double picker_distance_m = 0, robot_distance_m = 0;
  // A state's share of all robots' (pickers') time in the window; 0 for an
  // empty window or fleet.
  double robot_share(size_t state, int robots) const;
  double picker_share(size_t state, int pickers) const;
};
WindowTimes window_times(const SimResult& result);

// traffic.model: zones: the traffic books over the window, the run's less
// those at warm_up (CounterSnapshot::traffic), and the window's longest
// wait; the run's books without a warm-up. Off (empty) without traffic.
// Every traffic figure of summary.json, the text summary and the report
// comes from here.
TrafficBooks window_traffic(const SimResult& result);
// Robot time blocked at aisle mouths in those books (ms).
int64_t blocked_ms(const TrafficBooks& traffic);

// The record figures of a run: its streamed stats, or those of its
// in-memory records taken in file order (the same numbers either way).
RunStats run_stats(const SimResult& result);

// Dwell (s) of every visit closed in the window, ascending; served_only
// restricts to served visits.
std::vector<double> visit_dwells_s(const SimResult& result, bool served_only = false);
// Release to packing (s) of every order packed in the window, ascending.
std::vector<double> order_cycle_times_s(const SimResult& result);
// Whether the site kept up with its demand: at most one fleet load of
// orders (SimResult::fleet_order_capacity) waits for a robot at the end;
// always under orders.saturation, which keeps the queue full on purpose.
bool keeps_up(const SimResult& result);
// With charging.enabled, the share of the time the chargers must be busy to
// give back what the fleet drains (EnergyBalance::charger_load, output.h;
// > 1: they cannot, and the levels fall shift after shift); 0 without
// charging. It grows with the robots (each drains by the hour; the
// chargers' supply does not grow).
double charger_load(const SimResult& result);

// Orders open at warm_up (RunStats::orders_open_at_warm_up).
int64_t orders_open_at_warm_up(const SimResult& result);

}  // namespace fleetpick::sim
