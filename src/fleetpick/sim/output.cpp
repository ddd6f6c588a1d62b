#include "fleetpick/sim/output.h"

#include <fmt/compile.h>
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <iterator>
#include <numeric>
#include <optional>
#include <tuple>

#include "fleetpick/core/csv.h"
#include "fleetpick/core/sha256.h"

namespace fleetpick::sim {
namespace {
const char* kRobotStateNames[kRobotStates] = {"driving", "dwelling", "served",        "station",
                                              "idle",    "charging", "out_of_service"};
const char* kPickerStateNames[kPickerStates] = {"walking", "picking", "idle", "station"};

// The stations' figures are written with several stations of a kind, or
// when a station's queue had not drained at the end: a one-station run's
// outputs otherwise stay as they were, but a queue that never drains must
// not look fast (its served robots' mean wait alone would hide it).
bool shows_stations(const SimResult& r) {
  int inductions = 0;
  bool queued_at_end = false;
  for (const StationStats& s : r.stations) {
    inductions += s.induction ? 1 : 0;
    queued_at_end = queued_at_end || s.queued_at_end > 0;
  }
  return queued_at_end || inductions > 1 || r.stations.size() - static_cast<size_t>(inductions) > 1;
}

// The picker states they list: "station" only with staffed stations.
int picker_states(const SimResult& r) {
  return r.staff.empty() ? kPickerStates - 1 : kPickerStates;
}

double share(int64_t part, double whole) {
  return whole > 0 ? static_cast<double>(part) / whole : 0.0;
}

double mean_s(int64_t total_ms, int64_t count) {
  return count > 0 ? static_cast<double>(total_ms) / 1000.0 / static_cast<double>(count) : 0.0;
}

// The text summary's note of a queue that had not drained at the end.
std::string queued_at_end(int64_t robots, int64_t wait_ms) {
  if (robots == 0) return "";
  return fmt::format("; {} still queued at the end, waiting {:.1f} s on average so far", robots,
                     mean_s(wait_ms, robots));
}

// The station, charging and staff books over the KPIs' window [warm_up,
// horizon): the run's less their value at warm_up (the same books without
// a warm-up).
struct WindowBooks {
  double window_ms = 0;  // horizon - warm_up
  std::vector<StationStats> stations;
  std::optional<ChargingStats> charging;
  int64_t charging_ms = 0;  // robot time in the charging state
  std::vector<StaffStats> staff;
};

WindowBooks window_books(const SimResult& r);
std::optional<EnergyBalance> energy_balance(const SimResult& r, const WindowBooks& w);

}  // namespace

std::optional<EnergyBalance> energy_balance(const SimResult& r) {
  return energy_balance(r, window_books(r));
}

namespace {

// energy_balance() over books the caller has already taken.
std::optional<EnergyBalance> energy_balance(const SimResult& r, const WindowBooks& w) {
  if (!w.charging || w.window_ms <= 0) return std::nullopt;
  const double hours = w.window_ms / 3.6e6;
  const double robots = r.robots;
  const double chargers = std::min<double>(w.charging->chargers, robots);
  const double per_robot_hour = w.charging->drain_per_hour;
  const double by_time = (w.charging->drained - w.charging->drained_by_distance) / hours;
  EnergyBalance b;
  b.drain_per_hour = w.charging->drained / hours;
  // One robot charges at a charger: more chargers than robots give no more.
  b.supply_per_hour = chargers * w.charging->rate_per_hour;
  // A robot on a charger drains nothing by the hour, so with every charger
  // busy (the most that can be given back) the hourly drain is at most
  // (robots - chargers) x drain_per_hour; fewer robots may have been on a
  // charger in this run.
  const double on_chargers =
      per_robot_hour > 0 ? std::clamp(robots - by_time / per_robot_hour, 0.0, robots) : robots;
  b.drain_with_every_charger_busy =
      w.charging->drained_by_distance / hours +
      std::max(0.0, by_time - std::max(0.0, chargers - on_chargers) * per_robot_hour);
  return b;
}

WindowBooks window_books(const SimResult& r) {
  const CounterSnapshot& at = r.at_warm_up;
  const WindowTimes times = window_times(r);
  WindowBooks w;
  w.window_ms = static_cast<double>(times.window.count());
  w.stations = r.stations;
  for (size_t k = 0; k < w.stations.size() && k < at.stations.size(); ++k) {
    w.stations[k].served -= at.stations[k].served;
    w.stations[k].wait_ms -= at.stations[k].wait_ms;
  }
  w.charging_ms = times.robot_state_ms[static_cast<size_t>(RobotState::kCharging)];
  w.charging = r.charging;
  if (w.charging && at.charging) {
    w.charging->charges -= at.charging->charges;
    w.charging->queue_ms -= at.charging->queue_ms;
    w.charging->drained -= at.charging->drained;
    w.charging->drained_by_distance -= at.charging->drained_by_distance;
  }
  w.staff = r.staff;
  for (size_t i = 0; i < w.staff.size() && i < at.staff.size(); ++i) {
    StaffStats& st = w.staff[i];
    const StaffStats& before = at.staff[i];
    for (size_t s = 0; s < st.state_ms.size() && s < before.state_ms.size(); ++s)
      st.state_ms[s] -= before.state_ms[s];
    st.to_station_ms -= before.to_station_ms;
    st.recalls -= before.recalls;
    st.taken -= before.taken;
    st.staff_wait_ms -= before.staff_wait_ms;
  }
  return w;
}
}  // namespace

std::vector<RobotState> listed_robot_states(const SimResult& r) {
  std::vector<RobotState> states = {RobotState::kDriving, RobotState::kDwelling,
                                    RobotState::kServed, RobotState::kStation, RobotState::kIdle};
  if (r.charging) states.push_back(RobotState::kCharging);
  const auto out = static_cast<size_t>(RobotState::kOutOfService);
  if (out < r.robot_state_ms.size() && r.robot_state_ms[out] > 0)
    states.push_back(RobotState::kOutOfService);
  return states;
}

std::string_view robot_state_name(RobotState state) {
  return kRobotStateNames[static_cast<size_t>(state)];
}

std::vector<size_t> worst_aisles(const TrafficBooks& t, int n) {
  std::vector<size_t> order(t.aisle_blocked_ms.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::erase_if(order, [&](size_t a) { return t.aisle_blocked_ms[a] <= 0; });
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return t.aisle_blocked_ms[a] > t.aisle_blocked_ms[b];
  });
  if (order.size() > static_cast<size_t>(std::max(0, n))) order.resize(static_cast<size_t>(n));
  return order;
}

nlohmann::ordered_json summary_json(const Scenario& scenario, const SimResult& r,
                                    const Kpis& kpis) {
  nlohmann::ordered_json j;
  j["schema"] = "fleetpick.summary/1";
  j["scenario"] = scenario.name;
  j["seed"] = scenario.seed;
  j["shift_s"] = to_seconds(r.horizon);
  // Only with a warm-up: the outputs of a run without one stay as they were.
  if (r.warm_up > Millis{0}) {
    j["warm_up_s"] = to_seconds(r.warm_up);
    j["orders_open_at_warm_up"] = orders_open_at_warm_up(r);
  }
  j["robots"] = r.robots;
  j["pickers"] = r.pickers;
  auto& k = j["kpis"];
  const auto& defs = kpi_definitions();
  for (size_t i = 0; i < defs.size(); ++i) k[defs[i].key] = kpis.values[i];
  const Summary dwell_served = summarize(visit_dwells_s(r, true));
  j["dwell_served_s"] = {{"mean", dwell_served.mean}, {"p50", dwell_served.p50},
                         {"p90", dwell_served.p90},   {"p99", dwell_served.p99},
                         {"max", dwell_served.max},   {"count", dwell_served.count}};
  // The window's, as the KPIs (the whole run without a warm-up).
  const WindowTimes times = window_times(r);
  for (const RobotState s : listed_robot_states(r))
    j["robot_time"][kRobotStateNames[static_cast<size_t>(s)]] =
        times.robot_share(static_cast<size_t>(s), r.robots);
  for (int s = 0; s < picker_states(r); ++s)
    j["picker_time"][kPickerStateNames[s]] = times.picker_share(static_cast<size_t>(s), r.pickers);
  j["picker_time"]["distance_m"] = times.picker_distance_m;
  j["totals"] = {{"lines_ordered", r.lines_total},
                 {"lines_picked", r.lines_picked},
                 {"units_ordered", r.units_total},
                 {"units_picked", r.units_picked},
                 {"visits_open_at_end", r.visits_open_at_end},
                 {"orders_waiting_at_end", r.orders_waiting_at_end},
                 {"fleet_order_capacity", r.fleet_order_capacity},
                 {"events", r.events},
                 {"policy_decisions", r.policy_decisions}};
  j["little"] = {{"orders_in_system_mean", (r.order_wip_area - r.at_warm_up.order_wip_area) /
                                               static_cast<double>(times.window.count())}};
  // Only with traffic on: the outputs of a run without it stay as they were.
  // Over the window, as the KPIs.
  if (const TrafficBooks t = window_traffic(r); t.on()) {
    const int64_t blocked = blocked_ms(t);
    auto& tj = j["traffic"];
    tj["model"] = "zones";
    tj["blocked_total_h"] = static_cast<double>(blocked) / 3.6e6;
    tj["blocked_mean_per_robot_s"] =
        r.robots > 0 ? static_cast<double>(blocked) / 1000.0 / r.robots : 0.0;
    tj["blocked_share_of_robot_time"] =
        share(blocked, static_cast<double>(r.robots) * static_cast<double>(times.window.count()));
    tj["blocks"] = t.blocks;
    tj["max_wait_s"] = static_cast<double>(t.max_wait_ms) / 1000.0;
    auto& worst = tj["worst_aisles"];
    worst = nlohmann::ordered_json::array();
    for (size_t a : worst_aisles(t, scenario.traffic.report_aisles))
      worst.push_back({{"aisle", t.aisle_number[a]},
                       {"lanes", t.aisle_lanes[a]},
                       {"capacity", t.aisle_capacity[a]},
                       {"blocked_s", static_cast<double>(t.aisle_blocked_ms[a]) / 1000.0},
                       {"blocks", t.aisle_blocks[a]},
                       {"entries", t.aisle_entries[a]}});
  }
  // Stations, charging and staff: over the window, as the KPIs.
  const WindowBooks w = window_books(r);
  if (shows_stations(r)) {
    auto& st = j["stations"];
    st = nlohmann::ordered_json::array();
    for (const StationStats& s : w.stations)
      st.push_back(
          {{"name", s.name},
           {"kind", s.induction ? "induction" : "packing"},
           {"fiducial", s.fiducial},
           {"robots_served", s.served},
           {"queue_wait_mean_s", mean_s(s.wait_ms, s.served)},
           {"robots_queued_at_end", s.queued_at_end},
           {"queued_at_end_wait_mean_s", mean_s(s.queued_at_end_wait_ms, s.queued_at_end)}});
  }
  if (w.charging) {
    const double charging_ms = static_cast<double>(w.charging_ms);
    const double window_robot_time = static_cast<double>(r.robots) * w.window_ms;
    j["charging"] = {
        {"chargers", w.charging->chargers},
        {"charges", w.charging->charges},
        {"charge_time_share", window_robot_time > 0 ? charging_ms / window_robot_time : 0.0},
        {"robots_unavailable_mean", w.window_ms > 0 ? charging_ms / w.window_ms : 0.0},
        {"queue_wait_mean_s", mean_s(w.charging->queue_ms, w.charging->charges)},
        {"robots_queued_at_end", w.charging->queued_at_end},
        {"queued_at_end_wait_mean_s",
         mean_s(w.charging->queued_at_end_wait_ms, w.charging->queued_at_end)},
        {"lowest_level_pct", w.charging->lowest_level_in_window}};
    if (const auto balance = energy_balance(r, w)) {
      j["charging"]["drain_pct_per_hour"] = balance->drain_per_hour;
      j["charging"]["drain_pct_per_hour_every_charger_busy"] =
          balance->drain_with_every_charger_busy;
      j["charging"]["charger_supply_pct_per_hour"] = balance->supply_per_hour;
      j["charging"]["lasts"] = balance->lasts();
    }
  }
  // Only with staffed stations, per kind: the staff's time serving, walking
  // back, picking, and the robots' wait for staff with a lane free.
  if (!w.staff.empty()) {
    auto& sj = j["staff"];
    sj = nlohmann::ordered_json::array();
    for (const StaffStats& st : w.staff) {
      const double time = static_cast<double>(st.staff) * w.window_ms;
      sj.push_back(
          {{"kind", st.induction ? "induction" : "packing"},
           {"staff", st.staff},
           {"serving_share", share(st.state_ms[static_cast<size_t>(PickerState::kStation)], time)},
           {"to_station_share", share(st.to_station_ms, time)},
           {"picking_share", share(st.state_ms[static_cast<size_t>(PickerState::kPicking)], time)},
           {"recalls", st.recalls},
           {"robots_taken", st.taken},
           {"staff_wait_mean_s", mean_s(st.staff_wait_ms, st.taken)}});
    }
  }
  auto& hourly = j["per_hour"];
  hourly = nlohmann::ordered_json::array();
  const int64_t per_hour_bins = std::max<int64_t>(1, 3'600'000 / r.series.interval.count());
  for (size_t b = 0; b < r.series.bins(); b += static_cast<size_t>(per_hour_bins)) {
    int64_t units = 0, lines = 0, orders = 0;
    for (size_t i = b; i < std::min(r.series.bins(), b + static_cast<size_t>(per_hour_bins)); ++i) {
      units += r.series.units[i];
      lines += r.series.lines[i];
      orders += r.series.orders[i];
    }
    hourly.push_back({{"hour", b / static_cast<size_t>(per_hour_bins)},
                      {"units", units},
                      {"lines", lines},
                      {"orders", orders}});
  }
  return j;
}

namespace {
constexpr const char* kVisitsHeader =
    "robot,fiducial,x,y,arrival_s,dwell_end_s,service_end_s,dwell_s,served,return_visit,skips_"
    "before,lines,units,picker\n";
constexpr const char* kOrdersHeader =
    "order_id,release_s,inducted_s,packed_s,cycle_s,robot,lines,units,lines_picked\n";
}  // namespace

namespace {
// Rows are written by the million: integers through format_int and times
// through append_seconds, the same text as "{}" without fmt's format-string
// parsing and shortest-double search (tests/sim/golden_test holds the bytes).
template <typename Int>
void append_int(std::string& out, Int value) {
  const fmt::format_int text(value);
  out.append(text.data(), text.size());
}
void append_field_seconds(std::string& out, Millis t) {
  append_seconds(out, t.count());
  out += ',';
}
}  // namespace

void append_visit_row(std::string& out, const SiteModel& site, const VisitRecord& v) {
  const Point2 p = site.point(v.site);
  append_int(out, v.robot);
  out += ',';
  append_int(out, v.fiducial.value);
  fmt::format_to(std::back_inserter(out), FMT_COMPILE(",{},{},"), p.x, p.y);
  append_field_seconds(out, v.arrival);
  append_field_seconds(out, v.dwell_end);
  append_field_seconds(out, v.service_end);
  append_field_seconds(out, v.dwell());
  out += v.served ? "1," : "0,";
  out += v.return_visit ? "1," : "0,";
  append_int(out, v.skips_before);
  out += ',';
  append_int(out, v.lines);
  out += ',';
  append_int(out, v.units);
  out += ',';
  append_int(out, v.picker);
  out += '\n';
}

void append_order_row(std::string& out, const OrderRecord& o) {
  if (o.external_id.find_first_of(",\"\n\r") == std::string::npos)
    out += o.external_id;
  else
    out += csv_escape(o.external_id);
  out += ',';
  append_field_seconds(out, o.release);
  if (o.inducted) append_seconds(out, o.inducted->count());
  out += ',';
  if (o.packed) append_seconds(out, o.packed->count());
  out += ',';
  if (o.packed) append_seconds(out, (*o.packed - o.release).count());
  out += ',';
  append_int(out, o.robot);
  out += ',';
  append_int(out, o.lines);
  out += ',';
  append_int(out, o.units);
  out += ',';
  append_int(out, o.lines_picked);
  out += '\n';
}

std::string visits_csv(const SiteModel& site, const SimResult& r) {
  std::string out = kVisitsHeader;
  for (const auto& v : r.visits) append_visit_row(out, site, v);
  return out;
}

std::string orders_csv(const SimResult& r) {
  std::string out = kOrdersHeader;
  for (const auto& o : r.orders) append_order_row(out, o);
  return out;
}

namespace {
// One streamed file: rows gather in `buffer` and go to the temporary in
// blocks, through the digest.
struct StreamedFile {
  std::string name;
  PendingFile file;
  Sha256 sha;
  uint64_t size = 0;
  std::string buffer;
  Status status;

  static constexpr size_t kBlock = size_t{1} << 20;
  void flush() {
    if (buffer.empty()) return;
    sha.update(buffer);
    size += buffer.size();
    if (status) status = file.append(buffer);
    buffer.clear();
  }
  void maybe_flush() {
    if (buffer.size() >= kBlock) flush();
  }
};
}  // namespace

struct StreamedRunFiles::Impl {
  std::string dir;
  const SiteModel* site = nullptr;
  std::optional<StreamedFile> visits, orders;
  bool closed = false;
};

Result<std::unique_ptr<StreamedRunFiles>> StreamedRunFiles::open(const std::string& dir,
                                                                 const SiteModel& site) {
  if (auto st = prepare_run_folder(dir); !st) return st.error();
  auto impl = std::make_unique<Impl>();
  impl->dir = dir;
  impl->site = &site;
  for (auto [slot, name, header] : {std::tuple{&impl->visits, "visits.csv", kVisitsHeader},
                                    std::tuple{&impl->orders, "orders.csv", kOrdersHeader}}) {
    auto file = PendingFile::open((std::filesystem::path(dir) / name).string());
    if (!file) return file.error();
    slot->emplace(StreamedFile{name, std::move(*file), Sha256{}, 0, header, {}});
  }
  return std::unique_ptr<StreamedRunFiles>(new StreamedRunFiles(std::move(impl)));
}

StreamedRunFiles::StreamedRunFiles(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StreamedRunFiles::~StreamedRunFiles() = default;
const std::string& StreamedRunFiles::dir() const { return impl_->dir; }

void StreamedRunFiles::visit(const VisitRecord& v) {
  append_visit_row(impl_->visits->buffer, *impl_->site, v);
  impl_->visits->maybe_flush();
}

void StreamedRunFiles::order(const OrderRecord& o) {
  append_order_row(impl_->orders->buffer, o);
  impl_->orders->maybe_flush();
}

Result<std::vector<PreparedRunFile>> StreamedRunFiles::close() {
  if (impl_->closed) return Error{"streamed run files: closed twice"};
  impl_->closed = true;
  std::vector<PreparedRunFile> out;
  for (std::optional<StreamedFile>* slot : {&impl_->visits, &impl_->orders}) {
    StreamedFile& f = **slot;
    f.flush();
    if (!f.status) return f.status.error();
    if (auto st = f.file.close(); !st) return st.error();
    out.push_back(PreparedRunFile{f.name, std::move(f.file), f.size, f.sha.hex()});
  }
  return out;
}

std::string timeseries_csv(const SimResult& r) {
  std::string out = "t_s,units,lines,orders,visits,skips";
  const std::vector<RobotState> robot_states = listed_robot_states(r);
  for (const RobotState s : robot_states)
    out += fmt::format(",robot_{}", kRobotStateNames[static_cast<size_t>(s)]);
  for (int s = 0; s < picker_states(r); ++s) out += fmt::format(",picker_{}", kPickerStateNames[s]);
  out += "\n";
  const TimeSeries& ts = r.series;
  for (size_t b = 0; b < ts.bins(); ++b) {
    const int64_t start = static_cast<int64_t>(b) * ts.interval.count();
    const int64_t width = std::min(ts.interval.count(), r.horizon.count() - start);
    out += fmt::format("{},{},{},{},{},{}", static_cast<double>(start) / 1000.0, ts.units[b],
                       ts.lines[b], ts.orders[b], ts.visits[b], ts.skips[b]);
    for (const RobotState s : robot_states)
      out += fmt::format(",{}", share(ts.robot_state_ms[static_cast<size_t>(s)][b],
                                      static_cast<double>(r.robots) * static_cast<double>(width)));
    for (int s = 0; s < picker_states(r); ++s)
      out += fmt::format(",{}", share(ts.picker_state_ms[static_cast<size_t>(s)][b],
                                      static_cast<double>(r.pickers) * static_cast<double>(width)));
    out += "\n";
  }
  return out;
}

std::string events_csv(const SimResult& r) {
  std::string out = "t_ms,event,robot,picker,site\n";
  for (const auto& e : r.event_log)
    out += fmt::format("{},{},{},{},{}\n", e.at.count(), e.event, e.robot, e.picker, e.site);
  return out;
}

std::vector<RunFile> run_files(const Scenario& scenario, const SiteModel& site,
                               const SimResult& result) {
  const Kpis kpis = compute_kpis(result);
  std::vector<RunFile> files;
  files.push_back({"summary.json", summary_json(scenario, result, kpis).dump(2) + "\n"});
  files.push_back({"visits.csv", visits_csv(site, result)});
  files.push_back({"orders.csv", orders_csv(result)});
  files.push_back({"timeseries.csv", timeseries_csv(result)});
  if (scenario.output.event_log) files.push_back({"events.csv", events_csv(result)});
  return files;
}

std::string scenario_sha256(const Scenario& scenario) {
  return sha256_hex(scenario_to_yaml(scenario));
}

Status write_run_files(const std::string& dir, const Scenario& scenario, const SiteModel& site,
                       const SimResult& result, uint32_t replication) {
  RunIdentity identity{"simulate", scenario_sha256(scenario), {{"replication", replication}}};
  return write_run_folder(dir, identity, run_files(scenario, site, result));
}

Status write_streamed_run_files(StreamedRunFiles& streamed, const Scenario& scenario,
                                const SimResult& result, uint32_t replication) {
  const std::string& dir = streamed.dir();
  auto records = streamed.close();
  if (!records) return records.error();
  const Kpis kpis = compute_kpis(result);
  std::vector<RunFile> at_hand = {
      {"summary.json", summary_json(scenario, result, kpis).dump(2) + "\n"},
      {"timeseries.csv", timeseries_csv(result)}};
  if (scenario.output.event_log) at_hand.push_back({"events.csv", events_csv(result)});
  // The manifest's order, as write_run_files: summary, visits, orders,
  // time series, events.
  std::vector<PreparedRunFile> files;
  for (size_t i = 0; i < at_hand.size(); ++i) {
    auto p = prepare_run_file(dir, at_hand[i]);
    if (!p) return p.error();
    files.push_back(std::move(*p));
    if (i == 0)
      for (auto& r : *records) files.push_back(std::move(r));
  }
  RunIdentity identity{"simulate", scenario_sha256(scenario), {{"replication", replication}}};
  return commit_run_folder(dir, identity, std::move(files));
}

namespace {

// When a robot skips: after max_dwell, or after the adaptive limit, which is
// derived live from the load within its bounds (docs/dwell-policy.md).
std::string dwell_limit_text(const DwellPolicyDef& policy) {
  if (!policy.adaptive.enabled) return format_duration(policy.max_dwell);
  const AdaptiveDwellDef& a = policy.adaptive;
  return fmt::format(
      "an adaptive limit ({:g} x the expected picker wait, picker cycle {}, within {}..{})",
      a.wait_multiple, format_duration(a.picker_cycle), format_duration(a.min_dwell),
      format_duration(a.max_dwell));
}

}  // namespace

std::string summary_table(const Scenario& scenario, const SimResult& r, const Kpis& k,
                          std::string_view command) {
  std::string out;
  // In tenths of an hour where that is exact; a 90 s shift is no "0.0 h".
  const std::string shift = r.horizon.count() % 360'000 == 0
                                ? fmt::format("{:.1f} h", to_seconds(r.horizon) / 3600.0)
                                : format_duration(r.horizon);
  out += fmt::format("fleetpick {}: {} (seed {}), {} robots, {} pickers, {} shift\n", command,
                     scenario.name, scenario.seed, r.robots, r.pickers, shift);
  out += fmt::format(
      "policy: {}\n\n",
      scenario.policy.skipping_enabled
          ? fmt::format("skip after {} to {} ({}), radius {} m", dwell_limit_text(scenario.policy),
                        to_string(scenario.policy.rule), to_string(scenario.policy.resequence),
                        scenario.policy.region_radius_m)
          : std::string("baseline (never skip)"));
  if (r.warm_up > Millis{0})
    out += fmt::format("KPIs over {} .. {} (warm-up {} left out)\n\n", format_duration(r.warm_up),
                       format_duration(r.horizon), format_duration(r.warm_up));
  auto row = [&](const std::string& label, const std::string& value) {
    out += fmt::format("  {:<30} {:>14}\n", label, value);
  };
  row("Units per hour", fmt::format("{:.1f}", k.get("units_per_hour")));
  row("Lines per hour", fmt::format("{:.1f}", k.get("lines_per_hour")));
  row("Orders per hour", fmt::format("{:.1f}", k.get("orders_per_hour")));
  row("Orders completed / released",
      fmt::format("{:.0f} / {:.0f}", k.get("orders_completed"), k.get("orders_released")));
  // The window's orders balance: open at its start + released - completed.
  if (r.warm_up > Millis{0})
    row("Orders open at warm-up / end",
        fmt::format("{} / {:.0f}", orders_open_at_warm_up(r), k.get("orders_open")));
  row("At end: orders waiting / dwelling",
      fmt::format("{} / {}", r.orders_waiting_at_end, r.visits_open_at_end));
  row("Visits", fmt::format("{:.0f}", k.get("visits")));
  // A statistic of no sample is no figure: the KPIs hold 0 there, which
  // would read as the best possible value.
  const bool no_visits = k.get("visits") == 0, none_completed = k.get("orders_completed") == 0;
  row("Dwell mean / p50 (s)",
      no_visits ? "n/a (no visit)"
                : fmt::format("{:.1f} / {:.1f}", k.get("dwell_mean_s"), k.get("dwell_p50_s")));
  row("Dwell p90 / p99 / max (s)",
      no_visits ? "n/a (no visit)"
                : fmt::format("{:.1f} / {:.1f} / {:.1f}", k.get("dwell_p90_s"),
                              k.get("dwell_p99_s"), k.get("dwell_max_s")));
  row("Skips / returns / twice", fmt::format("{:.0f} / {:.0f} / {:.0f}", k.get("skips"),
                                             k.get("returns"), k.get("skipped_twice")));
  row("Order cycle mean / p95 (min)",
      none_completed ? "n/a (none packed)"
                     : fmt::format("{:.1f} / {:.1f}", k.get("order_cycle_mean_s") / 60,
                                   k.get("order_cycle_p95_s") / 60));
  row("Robot utilisation", fmt::format("{:.1f} %", 100 * k.get("robot_utilisation")));
  row("Picker utilisation", fmt::format("{:.1f} %", 100 * k.get("picker_utilisation")));
  const WindowTimes times = window_times(r);
  std::string states;
  for (const RobotState s : listed_robot_states(r))
    states += fmt::format("{}{} {:.0f}%", states.empty() ? "" : ", ",
                          kRobotStateNames[static_cast<size_t>(s)],
                          100 * times.robot_share(static_cast<size_t>(s), r.robots));
  out += fmt::format("  {:<30} {}\n", "Robot time", states);
  std::string pstates;
  for (int s = 0; s < picker_states(r); ++s)
    pstates += fmt::format("{}{} {:.0f}%", s ? ", " : "", kPickerStateNames[s],
                           100 * times.picker_share(static_cast<size_t>(s), r.pickers));
  out += fmt::format("  {:<30} {}, {:.1f} km walked\n", "Picker time", pstates,
                     times.picker_distance_m / 1000);
  if (const TrafficBooks t = window_traffic(r); t.on()) {
    const int64_t blocked = blocked_ms(t);
    row("Blocked at aisle mouths (h)", fmt::format("{:.2f}", static_cast<double>(blocked) / 3.6e6));
    row("Blocked per robot mean (s)",
        fmt::format("{:.1f}",
                    r.robots > 0 ? static_cast<double>(blocked) / 1000.0 / r.robots : 0.0));
    std::string worst;
    for (size_t a : worst_aisles(t, scenario.traffic.report_aisles))
      worst += fmt::format("{}{} ({:.0f} s)", worst.empty() ? "" : ", ", t.aisle_number[a],
                           static_cast<double>(t.aisle_blocked_ms[a]) / 1000.0);
    out += fmt::format("  {:<30} {}\n", "Most blocked aisles", worst.empty() ? "none" : worst);
  }
  const WindowBooks w = window_books(r);
  const auto balance = energy_balance(r, w);
  if (w.charging) {
    const double charging_ms = static_cast<double>(w.charging_ms);
    out += fmt::format(
        "  {:<30} {} charges at {} chargers, {:.1f} % of robot time, {:.2f} robots unavailable, "
        "lowest level {:.1f} %{}\n",
        "Charging", w.charging->charges, w.charging->chargers,
        100 * share(w.charging_ms, static_cast<double>(r.robots) * w.window_ms),
        w.window_ms > 0 ? charging_ms / w.window_ms : 0.0, w.charging->lowest_level_in_window,
        queued_at_end(w.charging->queued_at_end, w.charging->queued_at_end_wait_ms));
    if (balance)
      out += fmt::format(
          "  {:<30} {:.0f} %/h drained, chargers' most {:.0f} %/h ({} x {:g} %/h): {}\n",
          "Battery balance", balance->drain_per_hour, balance->supply_per_hour,
          w.charging->chargers, scenario.charging.rate_per_hour,
          balance->lasts() ? fmt::format("busy at least {:.0f} % of the time to keep up",
                                         100 * balance->charger_load())
                           : fmt::format("{:.1f} x what they can give back, with every one busy",
                                         balance->charger_load()));
  }
  for (const StaffStats& st : w.staff) {
    const double time = static_cast<double>(st.staff) * w.window_ms;
    out += fmt::format(
        "  {:<30} {} staff: serving {:.1f} %, walking back {:.1f} %, picking {:.1f} %; robots' "
        "wait for staff mean {:.1f} s\n",
        fmt::format("Staff ({})", st.induction ? "induction" : "packing"), st.staff,
        100 * share(st.state_ms[static_cast<size_t>(PickerState::kStation)], time),
        100 * share(st.to_station_ms, time),
        100 * share(st.state_ms[static_cast<size_t>(PickerState::kPicking)], time),
        mean_s(st.staff_wait_ms, st.taken));
  }
  if (shows_stations(r))
    for (const StationStats& s : w.stations)
      out += fmt::format(
          "  {:<30} {} robots, queue wait mean {:.1f} s{}\n",
          fmt::format("Station {} ({})", s.name, s.induction ? "induction" : "packing"), s.served,
          mean_s(s.wait_ms, s.served), queued_at_end(s.queued_at_end, s.queued_at_end_wait_ms));
  if (balance && balance->lasts() && balance->charger_load() >= kChargersNearTheirLimit)
    out += fmt::format(
        "\nwarning: the chargers are near their limit: to give back what the fleet drains they "
        "must be busy at least {:.0f} % of the time, so robots queue for them for long and a "
        "longer run does fewer units per hour than this one (docs/model.md \"Charging\")\n",
        100 * balance->charger_load());
  if (balance && !balance->lasts())
    out += fmt::format(
        "\nwarning: the chargers cannot keep the fleet charged: even with every charger busy "
        "the fleet drains {:.0f} %/h of battery at this rate of work, and its {} chargers give "
        "back at most {:.0f} %/h, so the levels fall by at least {:.1f} %/h per robot whatever "
        "they start at; a longer shift, or the next one, runs the robots down (more chargers, a "
        "faster charge, or fewer robots idling on shift: docs/model.md \"Charging\")\n",
        balance->drain_with_every_charger_busy, r.charging->chargers, balance->supply_per_hour,
        r.robots > 0
            ? (balance->drain_with_every_charger_busy - balance->supply_per_hour) / r.robots
            : 0.0);
  if (!keeps_up(r))
    out += fmt::format(
        "\nwarning: the site falls behind its demand: {} orders wait for a robot at the end, more "
        "than the {} its fleet carries at once ({} robots x {} totes), so the queue grew; the "
        "rates above are what the site manages, not what was asked of it (more robots or pickers: "
        "fleetpick size)\n",
        r.orders_waiting_at_end, r.fleet_order_capacity, r.robots,
        scenario.order_server.totes_per_robot);
  return out;
}

}  // namespace fleetpick::sim
