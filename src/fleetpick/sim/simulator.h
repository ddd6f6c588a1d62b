// The digital twin: a discrete-event simulation of a collaborative picking
// site (patent FIG. 1, FIG. 10). Robots are inducted with an order set at an
// induction station, drive along grid distances to each stop, signal and
// dwell until a picker arrives, are served, and unload at a packing station.
// Pickers walk the same grid distances and are directed to waiting robots by
// a dispatch rule. The dwell policy (fleetpick/dwell) decides at max dwell
// whether a robot leaves without service, and where it goes next.
//
// Every decision is the controller's (controller/controller.h), the same code
// the live server runs; this module is the simulated world around it, on the
// event clock: motion and walking times, service-time draws, the stations'
// lanes and queues, and the accounting (visits, orders, time series, state
// times, the event log). docs/server.md, "Controller", draws the line.
//
// docs/model.md states precisely what is modelled and what is not.
//
// Determinism: the same Scenario and SiteModel give identical results, bit
// for bit, on any machine and thread count. Each robot, picker and station has
// its own random stream; all tie-breaks are by id.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/controller/config.h"
#include "fleetpick/sim/records.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/site/site_model.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick::sim {

// The site (site/site_model.h) and the controller (controller/controller.h)
// are shared with the live server; the simulator is the world around them.
using fleetpick::SiteModel;

// kCharging: at a charger, charging or queued for it (charging.enabled only;
// the outputs list it only then). kOutOfService: taken out of service (a
// live fleet's fault, a vehicle that stopped reporting) until it is back; the
// outputs list it only when some robot was (output.h listed_robot_states).
enum class RobotState : uint8_t {
  kDriving,
  kDwelling,
  kServed,
  kStation,
  kIdle,
  kCharging,
  kOutOfService
};
// kStation: a staffed station's picker at its station, serving it
// (induction.staff / packing.staff > 0 only; the outputs list it only then).
// Its walk back there books as kWalking.
enum class PickerState : uint8_t { kWalking, kPicking, kIdle, kStation };
constexpr int kRobotStates = 7;
constexpr int kPickerStates = 4;

struct TimeSeries {
  Millis interval{0};
  std::vector<int64_t> units, lines, orders, visits, skips;
  // [state][bin] milliseconds of robot (picker) time in the bin.
  std::vector<std::vector<int64_t>> robot_state_ms;
  std::vector<std::vector<int64_t>> picker_state_ms;
  size_t bins() const { return units.size(); }
};

struct EventLogEntry {
  Millis at{0};
  std::string event;
  int32_t robot = -1;
  int32_t picker = -1;
  int64_t site = -1;
};

// traffic.model: zones (docs/model.md "Traffic"): time robots stood at a
// full aisle's mouth. Whole-run totals, warm-up included (the outputs
// subtract CounterSnapshot::traffic, which cuts the waits open at warm_up
// there, as the state times are cut); a wait still open at the end counts up
// to the horizon. A block and an entry count when the robot enters the
// aisle. Empty vectors: traffic off.
struct TrafficBooks {
  std::vector<int64_t> robot_blocked_ms;  // by robot
  // By zone (a pick aisle of Warehouse::aisles, in that order).
  std::vector<int> aisle_number, aisle_lanes, aisle_capacity;
  std::vector<int64_t> aisle_blocked_ms, aisle_blocks, aisle_entries;
  int64_t blocks = 0;  // waits at a mouth (of any length > 0)
  int64_t max_wait_ms = 0;
  // The longest wait's part from warm_up on (max_wait_ms without one).
  int64_t max_wait_ms_in_window = 0;
  bool on() const { return !aisle_number.empty() || !robot_blocked_ms.empty(); }
};

// One induction or packing station's books (the whole run, warm-up
// included; the outputs subtract CounterSnapshot::stations): robots it
// finished serving, and their total time queued for a lane (booked whole
// when its service starts). The robots still queued when the run ended are
// booked apart, with their wait so far, so a queue that never drains shows
// as one (its served robots' mean wait alone would hide it).
struct StationStats {
  std::string name;
  bool induction = true;
  uint64_t fiducial = 0;  // its printed marker number
  int64_t served = 0;
  int64_t wait_ms = 0;
  int64_t queued_at_end = 0, queued_at_end_wait_ms = 0;
};

// The chargers' books with charging.enabled (the whole run, warm-up
// included; the outputs subtract CounterSnapshot::charging): charges
// started, robot time queued for a charger (part of the charging state,
// booked whole when the charge starts), and the lowest battery level any
// robot reached (%, >= 0; a drive's energy is booked when it starts), over
// the run and from the warm-up on (the same without one).
struct ChargingStats {
  int chargers = 0;
  int64_t charges = 0;
  int64_t queue_ms = 0;
  // Robots at a charger still waiting for it when the run ended, and their
  // wait so far (as StationStats).
  int64_t queued_at_end = 0, queued_at_end_wait_ms = 0;
  double lowest_level = 100.0;
  double lowest_level_in_window = 100.0;
  // Battery drained, in % of one battery summed over the robots (hourly
  // and per km), to the end of the run (the snapshot: to warm_up): with the
  // chargers' most, chargers x rate_per_hour, it tells whether the fleet
  // can stay charged beyond this run (energy_balance, output.h).
  double drained = 0.0;
  double drained_by_distance = 0.0;  // of it, per km driven
  // The scenario's charging.rate_per_hour and charging.drain_per_hour (%
  // of one battery per hour), so that the books alone give the balance.
  double rate_per_hour = 0.0;
  double drain_per_hour = 0.0;
};

// The staff of one kind of station (induction.staff / packing.staff > 0;
// docs/model.md "Staffed stations"), over the whole run (the warm-up is not
// left out; the outputs subtract CounterSnapshot::staff), as StationStats:
// every station of the kind together.
struct StaffStats {
  bool induction = true;
  int staff = 0;                  // pickers on the kind's stations, all of them
  std::vector<int64_t> state_ms;  // their time by PickerState (serving: kStation)
  int64_t to_station_ms = 0;      // of kWalking: walking back to their station
  int64_t recalls = 0;            // walks back to their station
  int64_t taken =
      0;  // robots its staff took from the queues (inducted, or parked for want of work)
  // Robot time queued with a lane free but none of the station's staff
  // there to serve it (part of StationStats::wait_ms).
  int64_t staff_wait_ms = 0;
};

// Counters the world keeps as running totals, as they stood at a moment
// (the scenario's warm_up): the KPIs subtract them (sim/metrics.h). State
// times are exact at that moment (open segments cut there); a distance is
// booked whole when its drive starts or its walk ends.
struct CounterSnapshot {
  int64_t lines_picked = 0, units_picked = 0;
  std::vector<int64_t> robot_state_ms;   // by RobotState; empty = all 0
  std::vector<int64_t> picker_state_ms;  // by PickerState; empty = all 0
  double picker_distance_m = 0;
  double robot_distance_m = 0;
  double order_wip_area = 0;  // SimResult::order_wip_area up to that instant
  // The stations', chargers' and staff's books (empty / nullopt: all 0);
  // the staff's state times and walks back cut at that moment too.
  std::vector<StationStats> stations;
  std::optional<ChargingStats> charging;
  std::vector<StaffStats> staff;
  TrafficBooks traffic;  // off (empty) without traffic
};

struct SimResult {
  Millis horizon{0};
  // The KPIs' window is [warm_up, horizon); the counters at warm_up (all 0
  // without a warm-up, or before the world reached it).
  Millis warm_up{0};
  CounterSnapshot at_warm_up;
  int robots = 0, pickers = 0;
  // The records (sim/records.h), unless they were streamed to a sink:
  // then both are empty and `stats` holds what is computed from them.
  std::vector<VisitRecord> visits;  // completed visits (served or skipped)
  std::vector<OrderRecord> orders;  // every released order
  std::optional<RunStats> stats;    // set only when streamed
  // Streamed: the most records held at once waiting to be final (visits
  // and orders), the measure of what streaming keeps in memory.
  size_t records_buffered_peak = 0;
  TimeSeries series;
  std::vector<int64_t> robot_state_ms;   // totals by RobotState
  std::vector<int64_t> picker_state_ms;  // totals by PickerState
  double picker_distance_m = 0;
  double robot_distance_m = 0;
  std::vector<StationStats> stations;     // every induction, then every packing station
  std::optional<ChargingStats> charging;  // only with charging.enabled
  std::vector<StaffStats> staff;          // one per kind with staff; empty: none
  int64_t lines_total = 0, lines_picked = 0, units_total = 0, units_picked = 0;
  int64_t lines_short = 0;         // of lines_picked: fewer units found (external pickers)
  int64_t visits_open_at_end = 0;  // robots still dwelling when the shift ended
  // Orders released that no robot had taken when the shift ended (queued or
  // in the backlog), and how many orders the fleet carries at once (robots
  // x totes_per_robot). A site that keeps up with its demand ends with at
  // most one fleet load waiting; more, and the queue grew: its rates are
  // what the site manages, not what was asked of it (kpi keeps_up).
  int64_t orders_waiting_at_end = 0;
  int64_t fleet_order_capacity = 0;
  // orders.saturation: the queue is kept full on purpose (no demand to
  // keep up with), so the site always keeps up.
  bool saturation = false;
  // Time-integral of orders in the system (released, not packed), order-ms.
  double order_wip_area = 0;
  uint64_t events = 0;
  uint64_t policy_decisions = 0;
  std::vector<EventLogEntry> event_log;
  TrafficBooks traffic;
  double wall_seconds = 0;
};

using ProgressFn = std::function<void(double fraction_of_shift)>;

// Runs one replication. `replication` selects independent random streams
// (0 = the scenario seed itself); the same replication index under two
// policies uses common random numbers.
// `records`: where visit and order records go as they finish (then not
// kept in the result; sim/records.h), or nullptr to keep them in memory.
// REQUIRES: site was built from a scenario with the same layout section.
Result<SimResult> simulate(const Scenario& scenario, const SiteModel& site,
                           uint32_t replication = 0, const ProgressFn& progress = nullptr,
                           RecordSink* records = nullptr);

// The controller's configuration for a scenario: order_server.*, policy.*,
// pickers.* (dispatch, awareness, zones, visibility) and the speeds and mean
// stop service the policy's estimates use.
controller::ControllerConfig controller_config(const Scenario& scenario);

// Checks the run's invariants; returns the first violation. On streamed
// records, the checks RunStats::check made as they came.
// Every unit picked at most once (and picked + open = ordered), time never
// goes back within each robot's visits, a robot serves one stop at a time, a
// picker serves one robot at a time.
Status check_invariants(const SimResult& result);

}  // namespace fleetpick::sim
