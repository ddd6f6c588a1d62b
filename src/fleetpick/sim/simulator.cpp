#include "fleetpick/sim/simulator.h"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <utility>

#include "fleetpick/core/rng.h"
#include "fleetpick/dwell/policy.h"
#include "fleetpick/orders/sequencing.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/sim/engine.h"
#include "fleetpick/sim/site_loader.h"

namespace fleetpick::sim {

// ------------------------------------------------------------ SiteModel ----

Result<std::unique_ptr<SiteModel>> SiteModel::build(const Scenario& scenario, int threads,
                                                    const std::function<void(double)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  auto site = std::unique_ptr<SiteModel>(new SiteModel());
  auto warehouse = load_site_warehouse(scenario);
  if (!warehouse) return warehouse.error();
  site->warehouse_ = std::move(warehouse).value();
  const Warehouse& w = site->warehouse_;
  if (auto st = check_grid_size(w.bounds, scenario.layout.routing_resolution_m, w.name + " (layout.routing_resolution)");
      !st)
    return st.error();
  site->grid_ = std::make_unique<OccupancyGrid>(
      OccupancyGrid::from_warehouse(w, scenario.layout.routing_resolution_m));
  if (auto st = validate_reachability(w, *site->grid_, w.name); !st) return st.error();

  const auto& fiducials = w.fiducials.all();
  const size_t n = fiducials.size();
  site->points_.reserve(n);
  for (const auto& f : fiducials) site->points_.push_back(f.pose.position2d());
  site->places_.assign(n, StopPlace{});
  for (const auto& bin : w.bins.all()) {
    const auto idx = w.fiducials.index_of(bin.fiducial);
    if (!idx) continue;
    site->places_[*idx].aisle = bin.code.aisle;
    site->places_[*idx].along = fiducials[*idx].pose.y;
  }
  auto inductions = w.stations_of(StationKind::kInduction);
  auto packings = w.stations_of(StationKind::kPacking);
  if (inductions.empty()) return Error{fmt::format("{}: the layout has no induction station", w.name)};
  if (packings.empty()) return Error{fmt::format("{}: the layout has no packing station", w.name)};
  site->induction_site_ = *w.fiducials.index_of(inductions.front()->fiducial);
  site->packing_site_ = *w.fiducials.index_of(packings.front()->fiducial);

  const auto& skus = w.slotting.skus();
  site->sku_sites_.resize(skus.size());
  for (size_t i = 0; i < skus.size(); ++i) {
    auto fid = w.fiducial_of_sku(skus[i]);
    if (!fid) return fid.error();
    site->sku_sites_[i] = *w.fiducials.index_of(*fid);
  }

  // All-pairs between sites: n^2 floats (11 MB for the default site, 250 MB
  // for 99 aisles x 40 bays). Computed once, in parallel, then shared.
  constexpr size_t kMatrixLimitBytes = size_t{1536} << 20;
  if (n * n * sizeof(float) > kMatrixLimitBytes)
    return Error{fmt::format("{}: {} fiducials need {} MB of distances, over the {} MB limit", w.name, n,
                             n * n * sizeof(float) >> 20, kMatrixLimitBytes >> 20)};
  site->matrix_.assign(n * n, std::numeric_limits<float>::infinity());
  {
    // Rows are computed in parallel chunks and copied out, so that the oracle
    // never holds more than one chunk next to the matrix.
    constexpr size_t kChunk = 256;
    const size_t row_bytes = n * sizeof(float) + 128;
    DistanceOracle oracle(*site->grid_, site->points_, (kChunk + 1) * row_bytes);
    for (size_t first = 0; first < n; first += kChunk) {
      if (progress) progress(static_cast<double>(first) / static_cast<double>(n));
      std::vector<size_t> chunk;
      for (size_t a = first; a < std::min(n, first + kChunk); ++a) chunk.push_back(a);
      oracle.warm_parallel(chunk, std::max(1, threads));
      for (size_t a : chunk)
        for (size_t b = 0; b < n; ++b) {
          const auto d = oracle.distance(a, b);
          site->matrix_[a * n + b] = d ? static_cast<float>(*d) : std::numeric_limits<float>::infinity();
        }
    }
  }
  site->build_seconds_ =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return site;
}

std::optional<size_t> SiteModel::site_of_sku(std::string_view sku) const {
  const auto idx = warehouse_.slotting.sku_index(sku);
  if (!idx) return std::nullopt;
  return sku_sites_[*idx];
}

// ------------------------------------------------------------ the model ----

namespace {

// Same-instant order: a robot leaving at max dwell goes before a picker
// arriving at that instant (the picker then finds it gone, and does not pick).
enum Priority : uint8_t {
  kPrioDwellTimeout = 0,
  kPrioPickerArrive = 1,
  kPrioServiceDone = 2,
  kPrioRobotArrive = 3,
  kPrioStationDone = 4,
  kPrioFallback = 5,
  kPrioOrderRelease = 6,
};

enum EventKind : uint32_t {
  kOrderRelease,
  kRobotArrive,
  kStationDone,
  kDwellTimeout,
  kVisibilityFallback,
  kPickerArrive,
  kServiceDone,
};

constexpr EventId kNoEvent{UINT64_MAX};

enum class Leg : uint8_t { kToStop, kToPacking, kToInduction };
enum class StationKindIdx : uint8_t { kInduction = 0, kPacking = 1 };

struct Stop {
  uint32_t site = 0;
  std::vector<uint32_t> lines;
  int times_skipped = 0;
};

struct RobotRec {
  RobotState state = RobotState::kIdle;
  Millis since{0};
  Rng rng{0};
  uint32_t site = 0;  // where it is, or where the current drive started
  // Drive in progress.
  uint32_t drive_to = 0;
  Millis drive_start{0}, drive_end{0};
  Leg leg = Leg::kToStop;
  std::vector<uint32_t> orders;
  std::vector<Stop> stops;  // stops[0] is the current/next stop
  Millis dwell_start{0};
  EventId timeout = kNoEvent;
  EventId fallback = kNoEvent;
  StationKindIdx station = StationKindIdx::kInduction;  // while at a station
  bool visible_to_all = false;  // visibility fallback reached
  int32_t claimed_by = -1;      // picker walking to it
  bool waiting = false;         // dwelling and in the waiting list
};

struct PickerRec {
  PickerState state = PickerState::kIdle;
  Millis since{0};
  Rng rng{0};
  uint32_t site = 0;  // idle: where it stands; walking: the lead site
  int zone = 0;
  // Walk in progress: lead-in to `site`, then site -> dest.
  uint32_t dest = 0;
  double lead_m = 0, total_m = 0;
  Millis walk_start{0}, walk_end{0};
  int32_t target = -1;  // robot; -1 walking with nobody to serve
  EventId arrival = kNoEvent;
  Millis busy_until{0};  // end of the service in progress (kPicking)
};

struct LineRec {
  uint32_t order = 0;
  uint32_t site = 0;
  int64_t units = 0;
  LineFunction function = LineFunction::kPick;
  bool picked = false;
};

struct StationRec {
  int lanes = 1;
  int busy = 0;
  std::vector<uint32_t> queue;  // robots, FIFO
  size_t head = 0;
  Rng rng{0};
};

Millis travel_time(double metres, double speed) {
  return Millis{static_cast<int64_t>(std::ceil(metres / speed * 1000.0 - 1e-9))};
}

class Model {
 public:
  Model(const Scenario& s, const SiteModel& site, uint32_t replication, const ProgressFn& progress)
      : s_(s), site_(site), progress_(progress) {
    seed_ = replication == 0 ? s.seed : splitmix64(s.seed ^ splitmix64(0xC0FFEEULL + replication));
  }

  Result<SimResult> run();

 private:
  // Orders and lines
  Status load_orders();
  void release(uint32_t order);
  // orders.saturation: keep the backlog full; an order enters when taken.
  void top_up_saturated();
  void enter_saturated(uint32_t order);
  // Robot flow
  void set_robot_state(uint32_t r, RobotState st);
  void set_picker_state(uint32_t p, PickerState st);
  void station_enqueue(StationKindIdx k, uint32_t r);
  void station_start_next(StationKindIdx k);
  void on_station_done(uint32_t r);
  void begin_order_set(uint32_t r);
  void drive(uint32_t r, uint32_t to, Leg leg);
  void on_robot_arrive(uint32_t r);
  void on_dwell_timeout(uint32_t r);
  void on_fallback(uint32_t r);
  void proceed_after_stop(uint32_t r);
  void wake_idle_robots();
  // Pickers
  void on_picker_arrive(uint32_t p);
  void on_service_done(uint32_t p);
  void robot_needs_help(uint32_t r);
  void picker_free(uint32_t p);
  bool eligible(const PickerRec& picker, Point2 picker_pos, uint32_t r) const;
  double picker_distance_to(const PickerRec& picker, uint32_t site, Millis now) const;
  Point2 picker_position(const PickerRec& picker, Millis now) const;
  Point2 robot_position(const RobotRec& robot, Millis now) const;
  void send_picker(uint32_t p, uint32_t r);
  void remove_waiting(uint32_t r);
  // The record of robot r's visit to its current stop, dwell ending now.
  VisitRecord close_dwell(uint32_t r, bool served) const;
  // Accounting
  void add_segment(std::vector<std::vector<int64_t>>& bins, std::vector<int64_t>& totals, int state,
                   Millis from, Millis to);
  void log(const char* event, int32_t robot, int32_t picker, int64_t site);
  int zone_of_site(uint32_t site) const;

  const Scenario& s_;
  const SiteModel& site_;
  const ProgressFn& progress_;
  uint64_t seed_ = 0;
  EventQueue q_;
  SimResult out_;

  std::vector<Order> orders_;
  std::vector<LineRec> lines_;
  std::vector<std::vector<uint32_t>> order_lines_;
  size_t next_release_ = 0;
  std::vector<bool> taken_;  // orders.saturation: taken by a robot
  std::set<std::tuple<int, int64_t, uint32_t>> pending_;  // (-priority, release, order)

  std::vector<RobotRec> robots_;
  std::vector<PickerRec> pickers_;
  std::vector<StationRec> stations_;  // induction, packing
  std::vector<uint32_t> idle_robots_;  // parked at induction, FIFO
  std::vector<uint32_t> waiting_;      // dwelling robots without a picker, by dwell start
  std::vector<double> region_area_;    // per site, lazily (-1 = not computed)
  std::vector<int> aisle_zone_;        // zone by aisle number
  int64_t orders_in_system_ = 0;
  Millis wip_since_{0};

  // Scratch for policy snapshots.
  std::vector<PolicyItem> items_;
  std::vector<Point2> other_robots_, picker_points_, active_points_;
  std::vector<fleetpick::PickerState> picker_states_;
  std::vector<double> travel_m_;
  Millis mean_stop_service_{0};  // one pick line with its mean units

  // What the policy may know of the site's load when robot r asks.
  SiteLoad site_load(uint32_t r) const;
  Millis picker_time_until_free(const PickerRec& picker, Millis now) const;
};

SiteLoad Model::site_load(uint32_t r) const {
  SiteLoad load;
  load.pickers = s_.pickers.count;
  load.robots_waiting = static_cast<int>(waiting_.size()) - (robots_[r].waiting ? 1 : 0);
  double factor = 1.0;
  for (const RatePiece& piece : s_.orders.stream.profile)
    if (piece.from <= q_.now()) factor = piece.factor;
  load.orders_per_hour = s_.orders.source == OrderSource::kPoisson ? s_.orders.stream.orders_per_hour * factor : 0.0;
  return load;
}

Millis Model::picker_time_until_free(const PickerRec& picker, Millis now) const {
  switch (picker.state) {
    case PickerState::kPicking:
      return std::max(Millis{0}, picker.busy_until - now);
    case PickerState::kWalking:
      // Walking to a robot: it serves that one first.
      return picker.target >= 0 ? std::max(Millis{0}, picker.walk_end - now) + mean_stop_service_ : Millis{0};
    case PickerState::kIdle:
      break;
  }
  return Millis{0};
}

Status Model::load_orders() {
  const Warehouse& w = site_.warehouse();
  if (s_.orders.source == OrderSource::kCsv) {
    auto orders = read_orders_csv(s_.orders.csv, w);
    if (!orders) return orders.error();
    orders_ = std::move(orders).value();
    // Only orders released within the shift take part.
    std::erase_if(orders_, [&](const Order& o) { return o.release >= s_.shift; });
  } else {
    OrderStreamDef stream = s_.orders.stream;
    if (s_.orders.saturation) {
      // A pool larger than the shift can use, at a flat rate; each order is
      // released when taken (take_saturated), so its release time is moot.
      stream.profile.clear();
      stream.orders_per_hour =
          static_cast<double>(saturation_order_count(s_)) / (to_seconds(s_.shift) / 3600.0);
    }
    auto orders = generate_orders(stream, w, s_.shift, seed_);
    if (!orders) return orders.error();
    orders_ = std::move(orders).value();
  }
  order_lines_.resize(orders_.size());
  out_.orders.resize(orders_.size());
  for (size_t o = 0; o < orders_.size(); ++o) {
    OrderRecord& rec = out_.orders[o];
    rec.external_id = orders_[o].external_id;
    rec.release = orders_[o].release;
    rec.due = orders_[o].due;
    for (const OrderLine& line : orders_[o].lines) {
      const auto site = site_.site_of_sku(line.sku);
      if (!site) return Error{fmt::format("order {}: SKU '{}' not found in the slotting table",
                                          orders_[o].external_id, line.sku)};
      order_lines_[o].push_back(static_cast<uint32_t>(lines_.size()));
      lines_.push_back(LineRec{static_cast<uint32_t>(o), static_cast<uint32_t>(*site), line.quantity,
                               line.function, false});
      ++rec.lines;
      rec.units += line.quantity;
      out_.units_total += line.quantity;
    }
  }
  out_.lines_total = static_cast<int64_t>(lines_.size());
  return {};
}

int Model::zone_of_site(uint32_t site) const {
  const int aisle = site_.place(site).aisle;
  if (aisle <= 0 || aisle >= static_cast<int>(aisle_zone_.size())) return -1;  // everyone's
  return aisle_zone_[static_cast<size_t>(aisle)];
}

void Model::log(const char* event, int32_t robot, int32_t picker, int64_t site) {
  if (!s_.output.event_log) return;
  out_.event_log.push_back(EventLogEntry{q_.now(), event, robot, picker, site});
}

void Model::add_segment(std::vector<std::vector<int64_t>>& bins, std::vector<int64_t>& totals,
                        int state, Millis from, Millis to) {
  to = std::min(to, s_.shift);
  if (to <= from) return;
  totals[static_cast<size_t>(state)] += (to - from).count();
  const int64_t w = s_.output.time_series_interval.count();
  auto& row = bins[static_cast<size_t>(state)];
  int64_t t = from.count();
  while (t < to.count()) {
    const int64_t bin = t / w;
    const int64_t bin_end = std::min((bin + 1) * w, to.count());
    row[static_cast<size_t>(bin)] += bin_end - t;
    t = bin_end;
  }
}

void Model::set_robot_state(uint32_t r, RobotState st) {
  RobotRec& robot = robots_[r];
  add_segment(out_.series.robot_state_ms, out_.robot_state_ms, static_cast<int>(robot.state),
              robot.since, q_.now());
  robot.state = st;
  robot.since = q_.now();
}

void Model::set_picker_state(uint32_t p, PickerState st) {
  PickerRec& picker = pickers_[p];
  add_segment(out_.series.picker_state_ms, out_.picker_state_ms, static_cast<int>(picker.state),
              picker.since, q_.now());
  picker.state = st;
  picker.since = q_.now();
}

void Model::release(uint32_t o) {
  pending_.insert({-orders_[o].priority, orders_[o].release.count(), o});
  out_.order_wip_area += static_cast<double>(orders_in_system_) * static_cast<double>((q_.now() - wip_since_).count());
  wip_since_ = q_.now();
  ++orders_in_system_;
  log("order_release", -1, -1, -1);
  wake_idle_robots();
}

void Model::top_up_saturated() {
  // Enough orders queued for every robot to take a full set.
  const size_t want = robots_.size() * static_cast<size_t>(s_.order_server.totes_per_robot);
  while (pending_.size() < want && next_release_ < orders_.size()) {
    const auto o = static_cast<uint32_t>(next_release_++);
    pending_.insert({-orders_[o].priority, 0, o});
  }
}

void Model::enter_saturated(uint32_t o) {
  // The order exists for the site from the moment it is taken.
  OrderRecord& rec = out_.orders[o];
  rec.release = q_.now();
  if (s_.orders.stream.due_after.count() > 0) rec.due = q_.now() + s_.orders.stream.due_after;
  taken_[o] = true;
  out_.order_wip_area += static_cast<double>(orders_in_system_) * static_cast<double>((q_.now() - wip_since_).count());
  wip_since_ = q_.now();
  ++orders_in_system_;
  top_up_saturated();
}

void Model::wake_idle_robots() {
  // One parked robot per queued order set's worth of work, oldest parked first.
  size_t queued = stations_[0].queue.size() - stations_[0].head;
  while (!idle_robots_.empty() && pending_.size() > queued * static_cast<size_t>(s_.order_server.totes_per_robot)) {
    const uint32_t r = idle_robots_.front();
    idle_robots_.erase(idle_robots_.begin());
    station_enqueue(StationKindIdx::kInduction, r);
    ++queued;
  }
}

void Model::station_enqueue(StationKindIdx k, uint32_t r) {
  set_robot_state(r, RobotState::kStation);
  robots_[r].station = k;
  stations_[static_cast<size_t>(k)].queue.push_back(r);
  station_start_next(k);
}

void Model::station_start_next(StationKindIdx k) {
  StationRec& st = stations_[static_cast<size_t>(k)];
  while (st.busy < st.lanes && st.head < st.queue.size()) {
    const uint32_t r = st.queue[st.head++];
    if (st.head > 1024 && st.head * 2 > st.queue.size()) {
      st.queue.erase(st.queue.begin(), st.queue.begin() + static_cast<std::ptrdiff_t>(st.head));
      st.head = 0;
    }
    if (k == StationKindIdx::kInduction) {
      if (pending_.empty()) {  // the work went to a robot ahead in the queue
        set_robot_state(r, RobotState::kIdle);
        idle_robots_.push_back(r);
        continue;
      }
      // The order server assigns the order set as induction starts.
      RobotRec& robot = robots_[r];
      robot.orders.clear();
      while (!pending_.empty() && robot.orders.size() < static_cast<size_t>(s_.order_server.totes_per_robot)) {
        const uint32_t o = std::get<2>(*pending_.begin());
        pending_.erase(pending_.begin());
        if (s_.orders.saturation) enter_saturated(o);
        robot.orders.push_back(o);
        out_.orders[o].inducted = q_.now();
        out_.orders[o].robot = static_cast<int32_t>(r);
      }
      ++st.busy;
      q_.schedule(q_.now() + sample_duration(s_.induction.time_s, st.rng), kPrioStationDone, kStationDone, r);
      log("induction_start", static_cast<int32_t>(r), -1, robot.site);
    } else {
      ++st.busy;
      q_.schedule(q_.now() + sample_duration(s_.packing.time_s, st.rng), kPrioStationDone, kStationDone, r);
      log("unload_start", static_cast<int32_t>(r), -1, robots_[r].site);
    }
  }
}

void Model::on_station_done(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (robot.station == StationKindIdx::kInduction) {
    --stations_[0].busy;
    station_start_next(StationKindIdx::kInduction);
    begin_order_set(r);
    return;
  }
  // Unloaded at packing: the orders are complete.
  --stations_[1].busy;
  for (uint32_t o : robot.orders) {
    out_.orders[o].packed = q_.now();
    const int64_t bin = q_.now().count() / s_.output.time_series_interval.count();
    if (q_.now() < s_.shift) ++out_.series.orders[static_cast<size_t>(bin)];
    out_.order_wip_area += static_cast<double>(orders_in_system_) * static_cast<double>((q_.now() - wip_since_).count());
    wip_since_ = q_.now();
    --orders_in_system_;
  }
  log("unload_done", static_cast<int32_t>(r), -1, robot.site);
  robot.orders.clear();
  station_start_next(StationKindIdx::kPacking);
  drive(r, static_cast<uint32_t>(site_.induction_site()), Leg::kToInduction);
}

void Model::begin_order_set(uint32_t r) {
  RobotRec& robot = robots_[r];
  // Lines at the same fiducial form one stop: the picker serves them together.
  std::vector<Stop> stops;
  for (uint32_t o : robot.orders) {
    for (uint32_t l : order_lines_[o]) {
      const uint32_t site = lines_[l].site;
      auto it = std::find_if(stops.begin(), stops.end(), [&](const Stop& st) { return st.site == site; });
      if (it == stops.end()) {
        stops.push_back(Stop{site, {l}, 0});
      } else {
        it->lines.push_back(l);
      }
    }
  }
  std::vector<size_t> sites;
  sites.reserve(stops.size());
  for (const Stop& st : stops) sites.push_back(st.site);
  std::vector<size_t> order;
  switch (s_.order_server.sequencing) {
    case SequencingMethod::kNearestNeighbor2Opt:
      order = sequence_nearest_neighbor_2opt(
          site_.induction_site(), sites, site_.packing_site(),
          [this](size_t a, size_t b) { return site_.distance(a, b); });
      break;
    case SequencingMethod::kSShape: {
      std::vector<StopPlace> places;
      places.reserve(sites.size());
      for (size_t st : sites) places.push_back(site_.place(st));
      order = sequence_s_shape(sites, places);
      break;
    }
    case SequencingMethod::kAsGiven:
      order = sites;
      break;
  }
  robot.stops.clear();
  for (size_t st : order) {
    auto it = std::find_if(stops.begin(), stops.end(), [&](const Stop& x) { return x.site == st; });
    robot.stops.push_back(std::move(*it));
    stops.erase(it);
  }
  if (robot.stops.empty()) {
    drive(r, static_cast<uint32_t>(site_.packing_site()), Leg::kToPacking);
  } else {
    drive(r, robot.stops.front().site, Leg::kToStop);
  }
}

void Model::drive(uint32_t r, uint32_t to, Leg leg) {
  RobotRec& robot = robots_[r];
  const double metres = site_.distance(robot.site, to);
  set_robot_state(r, RobotState::kDriving);
  robot.drive_to = to;
  robot.leg = leg;
  robot.drive_start = q_.now();
  robot.drive_end = q_.now() + travel_time(metres, s_.robots.speed_mps);
  out_.robot_distance_m += metres;
  q_.schedule(robot.drive_end, kPrioRobotArrive, kRobotArrive, r);
}

void Model::on_robot_arrive(uint32_t r) {
  RobotRec& robot = robots_[r];
  robot.site = robot.drive_to;
  switch (robot.leg) {
    case Leg::kToInduction:
      if (pending_.empty()) {
        set_robot_state(r, RobotState::kIdle);
        idle_robots_.push_back(r);
      } else {
        station_enqueue(StationKindIdx::kInduction, r);
      }
      return;
    case Leg::kToPacking:
      station_enqueue(StationKindIdx::kPacking, r);
      return;
    case Leg::kToStop:
      break;
  }
  set_robot_state(r, RobotState::kDwelling);
  robot.dwell_start = q_.now();
  robot.visible_to_all = false;
  robot.claimed_by = -1;
  log("arrive_stop", static_cast<int32_t>(r), -1, robot.site);
  const Stop& stop = robot.stops.front();
  // The policy owns the gates: whether and when to ask it (dwell/policy.h).
  const auto first = first_check(s_.policy, ArrivalContext{robot.stops.size(), stop.times_skipped, site_load(r)});
  robot.timeout = first ? q_.schedule(q_.now() + *first, kPrioDwellTimeout, kDwellTimeout, r) : kNoEvent;
  if (s_.pickers.awareness == PickerAwareness::kVisibility)
    robot.fallback = q_.schedule(q_.now() + s_.pickers.visibility_fallback, kPrioFallback, kVisibilityFallback, r);
  robot.waiting = true;
  waiting_.push_back(r);
  robot_needs_help(r);
}

Point2 Model::robot_position(const RobotRec& robot, Millis now) const {
  if (robot.state != RobotState::kDriving || robot.drive_end <= robot.drive_start) return site_.point(robot.site);
  const double f = std::clamp(static_cast<double>((now - robot.drive_start).count()) /
                                  static_cast<double>((robot.drive_end - robot.drive_start).count()),
                              0.0, 1.0);
  const Point2 a = site_.point(robot.site), b = site_.point(robot.drive_to);
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

Point2 Model::picker_position(const PickerRec& picker, Millis now) const {
  if (picker.state != PickerState::kWalking) return site_.point(picker.site);
  const double walked = static_cast<double>((now - picker.walk_start).count()) / 1000.0 * s_.pickers.speed_mps;
  const double along = walked - picker.lead_m;
  const double leg = picker.total_m - picker.lead_m;
  if (along <= 0 || leg <= 0) return site_.point(picker.site);
  const double f = std::min(1.0, along / leg);
  const Point2 a = site_.point(picker.site), b = site_.point(picker.dest);
  return Point2{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f};
}

// A feasible walking distance from where the picker is now to `site`: back
// along its path through its lead site, or on through its destination.
double Model::picker_distance_to(const PickerRec& picker, uint32_t site, Millis now) const {
  if (picker.state != PickerState::kWalking) return site_.distance(picker.site, site);
  const double walked = std::min(picker.total_m, static_cast<double>((now - picker.walk_start).count()) /
                                                     1000.0 * s_.pickers.speed_mps);
  const double via_lead = std::abs(walked - picker.lead_m) + site_.distance(picker.site, site);
  const double via_dest = (picker.total_m - walked) + site_.distance(picker.dest, site);
  return std::min(via_lead, via_dest);
}

bool Model::eligible(const PickerRec& picker, Point2 picker_pos, uint32_t r) const {
  const RobotRec& robot = robots_[r];
  switch (s_.pickers.awareness) {
    case PickerAwareness::kAll:
      return true;
    case PickerAwareness::kZone: {
      const int zone = zone_of_site(robot.site);
      return zone < 0 || zone == picker.zone;
    }
    case PickerAwareness::kVisibility:
      return robot.visible_to_all ||
             distance(picker_pos, site_.point(robot.site)) <= s_.pickers.visibility_radius_m;
  }
  return true;
}

void Model::robot_needs_help(uint32_t r) {
  // Nearest eligible idle picker; ties by id.
  int32_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (uint32_t p = 0; p < pickers_.size(); ++p) {
    const PickerRec& picker = pickers_[p];
    if (picker.state != PickerState::kIdle) continue;
    if (!eligible(picker, site_.point(picker.site), r)) continue;
    const double d = site_.distance(picker.site, robots_[r].site);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int32_t>(p);
    }
  }
  if (best >= 0) send_picker(static_cast<uint32_t>(best), r);
}

void Model::remove_waiting(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (!robot.waiting) return;
  robot.waiting = false;
  waiting_.erase(std::find(waiting_.begin(), waiting_.end(), r));
}

void Model::send_picker(uint32_t p, uint32_t r) {
  PickerRec& picker = pickers_[p];
  const Millis now = q_.now();
  const uint32_t target_site = robots_[r].site;
  // From a standstill: lead-in 0 from its site. While walking: whichever of
  // "back through the lead site" and "on through the destination" is shorter.
  uint32_t lead_site = picker.site;
  double lead_m = 0;
  if (picker.state == PickerState::kWalking) {
    const double walked = std::min(picker.total_m, static_cast<double>((now - picker.walk_start).count()) /
                                                       1000.0 * s_.pickers.speed_mps);
    const double via_lead = std::abs(walked - picker.lead_m) + site_.distance(picker.site, target_site);
    const double via_dest = (picker.total_m - walked) + site_.distance(picker.dest, target_site);
    if (via_dest < via_lead) {
      lead_site = picker.dest;
      lead_m = picker.total_m - walked;
    } else {
      lead_m = std::abs(walked - picker.lead_m);
    }
    // Account the distance actually walked on the abandoned walk.
    out_.picker_distance_m += walked;
    q_.cancel(picker.arrival);
  }
  set_picker_state(p, PickerState::kWalking);
  picker.site = lead_site;
  picker.dest = target_site;
  picker.lead_m = lead_m;
  picker.total_m = lead_m + site_.distance(lead_site, target_site);
  picker.walk_start = now;
  picker.walk_end = now + travel_time(picker.total_m, s_.pickers.speed_mps);
  picker.target = static_cast<int32_t>(r);
  picker.arrival = q_.schedule(picker.walk_end, kPrioPickerArrive, kPickerArrive, p);
  robots_[r].claimed_by = static_cast<int32_t>(p);
  remove_waiting(r);
  log("picker_dispatch", static_cast<int32_t>(r), static_cast<int32_t>(p), target_site);
}

void Model::picker_free(uint32_t p) {
  PickerRec& picker = pickers_[p];
  const Millis now = q_.now();
  const Point2 pos = picker_position(picker, now);
  int32_t best = -1;
  double best_key = std::numeric_limits<double>::infinity();
  for (uint32_t r : waiting_) {
    if (!eligible(picker, pos, r)) continue;
    const double key = s_.pickers.dispatch == PickerDispatch::kNearest
                           ? picker_distance_to(picker, robots_[r].site, now)
                           : static_cast<double>(robots_[r].dwell_start.count());
    // waiting_ is in dwell-start order, so strict < keeps the earliest/lowest on ties.
    if (key < best_key || (key == best_key && static_cast<int32_t>(r) < best)) {
      best_key = key;
      best = static_cast<int32_t>(r);
    }
  }
  if (best >= 0) {
    send_picker(p, static_cast<uint32_t>(best));
    return;
  }
  if (picker.state == PickerState::kWalking) {
    // Nobody to serve: walk on to where the robot was, then stand there.
    picker.target = -1;
    return;
  }
  set_picker_state(p, PickerState::kIdle);
}

VisitRecord Model::close_dwell(uint32_t r, bool served) const {
  const RobotRec& robot = robots_[r];
  const Stop& stop = robot.stops.front();
  VisitRecord visit;
  visit.robot = r;
  visit.site = stop.site;
  visit.fiducial = site_.fiducial(stop.site);
  visit.arrival = robot.dwell_start;
  visit.dwell_end = q_.now();
  visit.served = served;
  visit.return_visit = stop.times_skipped > 0;
  visit.skips_before = stop.times_skipped;
  for (uint32_t l : stop.lines) {
    ++visit.lines;
    visit.units += lines_[l].units;
  }
  return visit;
}

void Model::on_picker_arrive(uint32_t p) {
  PickerRec& picker = pickers_[p];
  out_.picker_distance_m += picker.total_m;
  picker.site = picker.dest;
  picker.lead_m = picker.total_m = 0;
  const int32_t target = picker.target;
  picker.target = -1;
  if (target < 0) {
    set_picker_state(p, PickerState::kIdle);
    picker_free(p);
    return;
  }
  const uint32_t r = static_cast<uint32_t>(target);
  RobotRec& robot = robots_[r];
  assert(robot.state == RobotState::kDwelling && robot.claimed_by == static_cast<int32_t>(p));
  // Dwell ends: service of every line at this stop.
  q_.cancel(robot.timeout);
  q_.cancel(robot.fallback);
  Stop& stop = robot.stops.front();
  VisitRecord visit = close_dwell(r, /*served=*/true);
  visit.picker = static_cast<int32_t>(p);
  Millis service{0};
  for (uint32_t l : stop.lines) {
    const LineRec& line = lines_[l];
    switch (line.function) {
      case LineFunction::kPick:
        service += sample_duration(s_.pickers.pick_time_per_line_s, picker.rng);
        for (int64_t u = 0; u < line.units; ++u) service += sample_duration(s_.pickers.pick_time_per_unit_s, picker.rng);
        break;
      case LineFunction::kPlace:
        service += sample_duration(s_.pickers.place_time_per_line_s, picker.rng);
        break;
      case LineFunction::kMaintenance:
        service += sample_duration(s_.pickers.maintenance_time_per_line_s, picker.rng);
        break;
    }
  }
  visit.service_end = q_.now() + service;
  picker.busy_until = visit.service_end;
  out_.visits.push_back(visit);
  set_robot_state(r, RobotState::kServed);
  set_picker_state(p, PickerState::kPicking);
  q_.schedule(visit.service_end, kPrioServiceDone, kServiceDone, p);
  picker.target = target;
  log("service_start", target, static_cast<int32_t>(p), stop.site);
}

void Model::on_service_done(uint32_t p) {
  PickerRec& picker = pickers_[p];
  const uint32_t r = static_cast<uint32_t>(picker.target);
  picker.target = -1;
  RobotRec& robot = robots_[r];
  Stop& stop = robot.stops.front();
  const int64_t bin = q_.now().count() / s_.output.time_series_interval.count();
  const bool in_shift = q_.now() < s_.shift;
  for (uint32_t l : stop.lines) {
    LineRec& line = lines_[l];
    assert(!line.picked && "a unit is picked exactly once");
    line.picked = true;
    ++out_.lines_picked;
    out_.units_picked += line.units;
    ++out_.orders[line.order].lines_picked;
    if (in_shift) {
      ++out_.series.lines[static_cast<size_t>(bin)];
      out_.series.units[static_cast<size_t>(bin)] += line.units;
    }
  }
  if (in_shift) ++out_.series.visits[static_cast<size_t>(bin)];
  log("service_done", static_cast<int32_t>(r), static_cast<int32_t>(p), stop.site);
  robot.claimed_by = -1;
  robot.stops.erase(robot.stops.begin());
  proceed_after_stop(r);
  set_picker_state(p, PickerState::kIdle);
  picker_free(p);
}

void Model::proceed_after_stop(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (robot.stops.empty()) {
    drive(r, static_cast<uint32_t>(site_.packing_site()), Leg::kToPacking);
  } else {
    drive(r, robot.stops.front().site, Leg::kToStop);
  }
}

void Model::on_fallback(uint32_t r) {
  RobotRec& robot = robots_[r];
  if (robot.state != RobotState::kDwelling || !robot.waiting) return;
  robot.visible_to_all = true;
  robot_needs_help(r);
}

void Model::on_dwell_timeout(uint32_t r) {
  RobotRec& robot = robots_[r];
  assert(robot.state == RobotState::kDwelling);
  const Millis now = q_.now();
  // Snapshot for the pure policy: this robot's remaining stops, the others.
  const double radius = s_.policy.region_radius_m;
  items_.clear();
  for (size_t i = 0; i < robot.stops.size(); ++i) {
    const uint32_t st = robot.stops[i].site;
    if (region_area_[st] < 0) region_area_[st] = site_.grid().free_area_within(site_.point(st), radius);
    items_.push_back(PolicyItem{static_cast<uint32_t>(i), site_.point(st), region_area_[st],
                                robot.stops[i].times_skipped});
  }
  other_robots_.clear();
  active_points_.clear();
  for (uint32_t o = 0; o < robots_.size(); ++o) {
    if (o == r) continue;
    other_robots_.push_back(robot_position(robots_[o], now));
    for (const Stop& st : robots_[o].stops) active_points_.push_back(site_.point(st.site));
  }
  picker_points_.clear();
  picker_states_.clear();
  for (const PickerRec& picker : pickers_) {
    const Point2 at = picker_position(picker, now);
    picker_points_.push_back(at);
    picker_states_.push_back(fleetpick::PickerState{at, picker_time_until_free(picker, now), s_.pickers.speed_mps});
  }
  travel_m_.clear();
  for (const Stop& st : robot.stops) travel_m_.push_back(site_.distance(robot.stops.front().site, st.site));
  DwellSnapshot snapshot{now - robot.dwell_start, items_, other_robots_, picker_points_, active_points_};
  if (robot.claimed_by >= 0) {
    const PickerRec& walker = pickers_[static_cast<size_t>(robot.claimed_by)];
    snapshot.picker_eta = std::max(Millis{0}, walker.walk_end - now);
  }
  snapshot.load = site_load(r);
  snapshot.picker_states = picker_states_;
  snapshot.travel_m = travel_m_;
  snapshot.robot_speed_mps = s_.robots.speed_mps;
  snapshot.mean_service_time = mean_stop_service_;
  ++out_.policy_decisions;
  log("policy_ask", static_cast<int32_t>(r), robot.claimed_by, robot.stops.front().site);
  const DwellDecision decision = decide(s_.policy, snapshot);
  const auto* skip = std::get_if<SkipTo>(&decision);
  if (!skip) {
    // Keep waiting; the policy says when to ask again, if ever (¶0064-0065).
    const auto& wait = std::get<KeepWaiting>(decision);
    robot.timeout = wait.recheck_after
                        ? q_.schedule(now + std::max(Millis{1}, *wait.recheck_after), kPrioDwellTimeout, kDwellTimeout, r)
                        : kNoEvent;
    return;
  }

  // Leave without service.
  q_.cancel(robot.fallback);
  Stop& current = robot.stops.front();
  VisitRecord visit = close_dwell(r, /*served=*/false);
  visit.service_end = now;
  out_.visits.push_back(visit);
  const int64_t bin = now.count() / s_.output.time_series_interval.count();
  ++out_.series.skips[static_cast<size_t>(bin)];
  ++current.times_skipped;
  log("skip", static_cast<int32_t>(r), robot.claimed_by, current.site);

  std::vector<Stop> reordered;
  reordered.reserve(robot.stops.size());
  for (size_t idx : skip->new_sequence) reordered.push_back(std::move(robot.stops[idx]));
  robot.stops = std::move(reordered);
  remove_waiting(r);
  const int32_t walker = robot.claimed_by;
  robot.claimed_by = -1;
  drive(r, robot.stops.front().site, Leg::kToStop);
  if (walker >= 0) {
    // The picker walking to it is redirected.
    pickers_[static_cast<size_t>(walker)].target = -1;
    picker_free(static_cast<uint32_t>(walker));
  }
}

Result<SimResult> Model::run() {
  const auto wall_start = std::chrono::steady_clock::now();
  if (auto st = load_orders(); !st) return st.error();
  out_.horizon = s_.shift;
  out_.robots = s_.robots.count;
  out_.pickers = s_.pickers.count;
  const int64_t interval = s_.output.time_series_interval.count();
  const size_t bins = static_cast<size_t>((s_.shift.count() + interval - 1) / interval);
  TimeSeries& ts = out_.series;
  ts.interval = s_.output.time_series_interval;
  ts.units.assign(bins, 0);
  ts.lines.assign(bins, 0);
  ts.orders.assign(bins, 0);
  ts.visits.assign(bins, 0);
  ts.skips.assign(bins, 0);
  ts.robot_state_ms.assign(kRobotStates, std::vector<int64_t>(bins, 0));
  ts.picker_state_ms.assign(kPickerStates, std::vector<int64_t>(bins, 0));
  out_.robot_state_ms.assign(kRobotStates, 0);
  out_.picker_state_ms.assign(kPickerStates, 0);
  region_area_.assign(site_.site_count(), -1.0);
  mean_stop_service_ = from_seconds(mean_of(s_.pickers.pick_time_per_line_s) +
                                    mean_of(s_.orders.stream.units_per_line) * mean_of(s_.pickers.pick_time_per_unit_s));

  // Zones: contiguous blocks of aisles.
  int max_aisle = 0;
  for (size_t i = 0; i < site_.site_count(); ++i) max_aisle = std::max(max_aisle, site_.place(i).aisle);
  aisle_zone_.assign(static_cast<size_t>(max_aisle) + 1, 0);
  const int zones = s_.pickers.awareness == PickerAwareness::kZone ? s_.pickers.zones : 1;
  for (int a = 1; a <= max_aisle; ++a) aisle_zone_[static_cast<size_t>(a)] = (a - 1) * zones / max_aisle;

  stations_.resize(2);
  stations_[0].lanes = s_.induction.lanes;
  stations_[0].rng = Rng(seed_, StreamKind::kStation, 0);
  stations_[1].lanes = s_.packing.lanes;
  stations_[1].rng = Rng(seed_, StreamKind::kStation, 1);

  robots_.resize(static_cast<size_t>(s_.robots.count));
  for (uint32_t r = 0; r < robots_.size(); ++r) {
    robots_[r].rng = Rng(seed_, StreamKind::kRobot, r);
    robots_[r].site = static_cast<uint32_t>(site_.induction_site());
    idle_robots_.push_back(r);
  }
  // Pickers start spread over the pick faces (every k-th site in aisle order).
  std::vector<uint32_t> face_sites;
  for (uint32_t i = 0; i < site_.site_count(); ++i)
    if (site_.place(i).aisle > 0) face_sites.push_back(i);
  pickers_.resize(static_cast<size_t>(s_.pickers.count));
  for (uint32_t p = 0; p < pickers_.size(); ++p) {
    PickerRec& picker = pickers_[p];
    picker.rng = Rng(seed_, StreamKind::kPicker, p);
    picker.zone = static_cast<int>(p % static_cast<uint32_t>(zones));
    if (face_sites.empty()) {
      picker.site = static_cast<uint32_t>(site_.packing_site());
    } else if (zones > 1) {
      // Start inside the own zone.
      std::vector<uint32_t> own;
      for (uint32_t f : face_sites)
        if (zone_of_site(f) == picker.zone) own.push_back(f);
      const auto& pool = own.empty() ? face_sites : own;
      const uint32_t k = p / static_cast<uint32_t>(zones);
      const uint32_t per_zone = (static_cast<uint32_t>(pickers_.size()) + static_cast<uint32_t>(zones) - 1) /
                                static_cast<uint32_t>(zones);
      picker.site = pool[(static_cast<size_t>(k) * pool.size() + pool.size() / 2) / per_zone % pool.size()];
    } else {
      picker.site = face_sites[(static_cast<size_t>(p) * face_sites.size() + face_sites.size() / 2) /
                               pickers_.size()];
    }
  }

  if (s_.orders.saturation) {
    taken_.assign(orders_.size(), false);
    top_up_saturated();
    wake_idle_robots();
  } else if (!orders_.empty()) {
    q_.schedule(orders_[0].release, kPrioOrderRelease, kOrderRelease, 0);
  }
  const int64_t progress_step = std::max<int64_t>(1, s_.shift.count() / 200);
  int64_t next_progress = progress_step;
  Millis last{0};
  while (auto event = q_.pop()) {
    if (event->at >= s_.shift) break;
    assert(event->at >= last && "time never goes back");
    last = event->at;
    switch (event->kind) {
      case kOrderRelease: {
        // Releases are chained one at a time, in release order.
        const auto o = static_cast<uint32_t>(next_release_++);
        if (next_release_ < orders_.size())
          q_.schedule(orders_[next_release_].release, kPrioOrderRelease, kOrderRelease, 0);
        release(o);
        break;
      }
      case kRobotArrive: on_robot_arrive(event->target); break;
      case kStationDone: on_station_done(event->target); break;
      case kDwellTimeout: on_dwell_timeout(event->target); break;
      case kVisibilityFallback: on_fallback(event->target); break;
      case kPickerArrive: on_picker_arrive(event->target); break;
      case kServiceDone: on_service_done(event->target); break;
    }
    if (progress_ && event->at.count() >= next_progress) {
      progress_(static_cast<double>(event->at.count()) / static_cast<double>(s_.shift.count()));
      next_progress = event->at.count() + progress_step;
    }
  }
  // Close the books at the end of the shift.
  const Millis end = s_.shift;
  for (uint32_t r = 0; r < robots_.size(); ++r) {
    add_segment(ts.robot_state_ms, out_.robot_state_ms, static_cast<int>(robots_[r].state), robots_[r].since, end);
    if (robots_[r].state == RobotState::kDwelling) ++out_.visits_open_at_end;
  }
  for (uint32_t p = 0; p < pickers_.size(); ++p)
    add_segment(ts.picker_state_ms, out_.picker_state_ms, static_cast<int>(pickers_[p].state), pickers_[p].since, end);
  out_.order_wip_area += static_cast<double>(orders_in_system_) * static_cast<double>((end - wip_since_).count());
  if (s_.orders.saturation) {
    // Only the orders taken existed for the site; the rest of the pool did not.
    std::vector<OrderRecord> taken;
    out_.lines_total = out_.units_total = 0;
    for (size_t o = 0; o < out_.orders.size(); ++o) {
      if (!taken_[o]) continue;
      out_.lines_total += out_.orders[o].lines;
      out_.units_total += out_.orders[o].units;
      taken.push_back(std::move(out_.orders[o]));
    }
    out_.orders = std::move(taken);
  }
  out_.events = q_.events_processed();
  out_.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (progress_) progress_(1.0);
  return std::move(out_);
}

}  // namespace

Result<SimResult> simulate(const Scenario& scenario, const SiteModel& site, uint32_t replication,
                           const ProgressFn& progress) {
  Model model(scenario, site, replication, progress);
  return model.run();
}

Status check_invariants(const SimResult& result) {
  // Lines: picked at most once is asserted in the model; here the totals.
  int64_t picked_lines = 0;
  for (const auto& o : result.orders) {
    if (o.lines_picked > o.lines)
      return Error{fmt::format("order {}: {} of {} lines picked", o.external_id, o.lines_picked, o.lines)};
    if (o.packed && o.lines_picked != o.lines)
      return Error{fmt::format("order {} packed with {} of {} lines picked", o.external_id, o.lines_picked, o.lines)};
    if (o.inducted && *o.inducted < o.release)
      return Error{fmt::format("order {} inducted before its release", o.external_id)};
    if (o.packed && (!o.inducted || *o.packed < *o.inducted))
      return Error{fmt::format("order {} packed before induction", o.external_id)};
    picked_lines += o.lines_picked;
  }
  if (picked_lines != result.lines_picked) return Error{"line counts disagree between orders and totals"};
  if (result.lines_picked > result.lines_total || result.units_picked > result.units_total)
    return Error{"more picked than ordered"};
  int64_t served_lines = 0;
  // Per robot and per picker, visits must not overlap and must move forward.
  std::vector<std::vector<const VisitRecord*>> by_robot(static_cast<size_t>(result.robots));
  std::vector<std::vector<const VisitRecord*>> by_picker(static_cast<size_t>(result.pickers));
  for (const auto& v : result.visits) {
    if (v.dwell_end < v.arrival || v.service_end < v.dwell_end)
      return Error{fmt::format("visit of robot {} at fiducial {} goes back in time", v.robot, v.fiducial.value)};
    by_robot[v.robot].push_back(&v);
    if (v.served) {
      served_lines += v.lines;
      by_picker[static_cast<size_t>(v.picker)].push_back(&v);
    }
  }
  // Served visits whose service ends after the horizon were started but their
  // lines are not picked within the shift.
  int64_t unfinished = 0;
  for (const auto& v : result.visits)
    if (v.served && v.service_end >= result.horizon) unfinished += v.lines;
  if (served_lines - unfinished != result.lines_picked)
    return Error{fmt::format("{} lines served in visits but {} picked", served_lines - unfinished, result.lines_picked)};
  for (size_t r = 0; r < by_robot.size(); ++r) {
    auto& list = by_robot[r];
    // By start, then end: a zero-length visit sharing its start with the next
    // one must come first, or the longer one would seem to overlap it.
    std::sort(list.begin(), list.end(), [](auto* a, auto* b) {
      return std::pair(a->arrival, a->service_end) < std::pair(b->arrival, b->service_end);
    });
    // Intervals are half-open [start, end): touching ones do not overlap.
    for (size_t i = 1; i < list.size(); ++i)
      if (list[i]->arrival < list[i - 1]->service_end)
        return Error{fmt::format("robot {} is at two stops at once (t={} ms)", r, list[i]->arrival.count())};
  }
  for (size_t p = 0; p < by_picker.size(); ++p) {
    auto& list = by_picker[p];
    // Service is [dwell_end, service_end); ordered as for robots above, since a
    // pick time that rounds to 0 ms gives a zero-length service.
    std::sort(list.begin(), list.end(), [](auto* a, auto* b) {
      return std::pair(a->dwell_end, a->service_end) < std::pair(b->dwell_end, b->service_end);
    });
    for (size_t i = 1; i < list.size(); ++i)
      if (list[i]->dwell_end < list[i - 1]->service_end)
        return Error{fmt::format("picker {} serves two robots at once (t={} ms)", p, list[i]->dwell_end.count())};
  }
  return {};
}

}  // namespace fleetpick::sim
