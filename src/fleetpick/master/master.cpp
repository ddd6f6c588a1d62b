#include "fleetpick/master/master.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/order_builder.h"

namespace fleetpick::master {

namespace ctl = fleetpick::controller;
namespace v5 = fleetpick::vda5050;
using Steady = std::chrono::steady_clock;

namespace {

double ms_since(Steady::time_point t) {
  return std::chrono::duration<double, std::milli>(Steady::now() - t).count();
}

LatencySummary summarise(std::vector<double> samples) {
  LatencySummary s;
  s.count = samples.size();
  if (samples.empty()) return s;
  std::sort(samples.begin(), samples.end());
  const auto at = [&](double q) {
    const size_t i = static_cast<size_t>(std::ceil(q * static_cast<double>(samples.size()))) - 1;
    return samples[std::min(i, samples.size() - 1)];
  };
  s.p50_ms = at(0.50);
  s.p99_ms = at(0.99);
  s.max_ms = samples.back();
  return s;
}

// Bounded memory for long runs: keep every sample up to this many, then a
// deterministic thinning (every other one) so the tail stays represented.
void keep_sample(std::vector<double>& samples, double value) {
  constexpr size_t kMax = 200'000;
  if (samples.size() >= kMax) {
    size_t j = 0;
    for (size_t i = 0; i < samples.size(); i += 2) samples[j++] = samples[i];
    samples.resize(j);
  }
  samples.push_back(value);
}

}  // namespace

std::vector<std::string> default_serials(int robots, const std::string& prefix) {
  std::vector<std::string> serials;
  for (int i = 1; i <= robots; ++i) serials.push_back(fmt::format("{}-{:03}", prefix, i));
  return serials;
}

Result<std::unique_ptr<Master>> Master::create(const SiteModel& site, MasterOptions options,
                                               spdlog::logger& logger) {
  if (options.serials.empty()) return Error{"vda5050 master: no robots (serials) given"};
  if (auto st = v5::check_topic_level("--vda-manufacturer", options.manufacturer); !st)
    return st.error();
  for (const auto& serial : options.serials)
    if (auto st = v5::check_topic_level("robot serial", serial); !st) return st.error();
  if (!(options.speed > 0) || !std::isfinite(options.speed))
    return Error{fmt::format("vda5050 master: speed: expected > 0, got {}", options.speed)};
  if (options.state_timeout <= std::chrono::milliseconds{0})
    return Error{"vda5050 master: --vda-state-timeout: expected > 0"};
  if (options.mqtt.client_id.empty()) options.mqtt.client_id = "fleetpick-master";
  if (options.run_id.empty()) {
    // Base 36 of the start time: 8 characters until the year 2059.
    uint64_t ms = static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                            std::chrono::system_clock::now().time_since_epoch())
                                            .count());
    do {
      options.run_id.insert(options.run_id.begin(),
                            "0123456789abcdefghijklmnopqrstuvwxyz"[ms % 36]);
      ms /= 36;
    } while (ms > 0);
  }
  if (options.run_id.size() > 16 ||
      !std::all_of(options.run_id.begin(), options.run_id.end(),
                   [](char c) { return std::isalnum(static_cast<unsigned char>(c)); }))
    return Error{fmt::format("vda5050 master: run id '{}': expected 1 to 16 letters and digits",
                             options.run_id)};
  std::unique_ptr<Master> master(new Master(site, std::move(options), logger));
  if (master->robot_of_serial_.size() != master->vehicles_.size())
    return Error{"vda5050 master: robot serials must be unique"};
  Master* self = master.get();
  auto client = v5::MqttClient::create(
      self->options_.mqtt, [self](v5::MqttMessage m) { self->on_message(std::move(m)); });
  if (!client) return client.error();
  master->client_ = std::move(client).value();
  for (v5::Topic t : {v5::Topic::kConnection, v5::Topic::kState, v5::Topic::kVisualization,
                      v5::Topic::kFactsheet}) {
    const auto filter =
        v5::topic_filter(t, self->options_.manufacturer, self->options_.interface_name,
                         self->options_.major_version);
    if (auto st = master->client_->subscribe(filter, v5::delivery_for(t).qos); !st)
      return st.error();
  }
  return master;
}

Master::Master(const SiteModel& site, MasterOptions options, spdlog::logger& logger)
    : site_(site), options_(std::move(options)), logger_(logger) {
  vehicles_.resize(options_.serials.size());
  for (size_t k = 0; k < vehicles_.size(); ++k) {
    Vehicle& v = vehicles_[k];
    v.serial = options_.serials[k];
    v.prefix = fmt::format("{}/{}/{}/{}/", options_.interface_name, options_.major_version,
                           options_.manufacturer, v.serial);
    v.stamp = std::make_unique<v5::HeaderStamper>(options_.manufacturer, v.serial,
                                                  options_.protocol, v5::system_wall_clock());
    v.rng = Rng(options_.seed, StreamKind::kStation, 1'000'000 + k);
    v.position = site_.point(site_.induction_site());
    robot_of_serial_.emplace(v.serial, static_cast<uint32_t>(k));
    went_out_.push_back(RobotId{static_cast<uint32_t>(k)});
    v.out_listed = true;
  }
  for (size_t s = 0; s < site_.site_count(); ++s)
    site_of_node_.emplace(v5::fiducial_node_id(site_.fiducial(s).value), static_cast<uint32_t>(s));
}

Master::~Master() {
  // Stop the network thread first: no callback may run into a half-destroyed
  // master.
  if (client_) client_->disconnect();
  client_.reset();
}

int Master::robot_count() const { return static_cast<int>(vehicles_.size()); }

void Master::on_message(v5::MqttMessage message) {
  std::function<void()> notify;
  {
    std::lock_guard lock(inbox_mu_);
    const bool was_empty = inbox_.empty();
    inbox_.push_back(Received{std::move(message), Steady::now()});
    if (was_empty) notify = notify_;
  }
  if (notify) notify();
}

void Master::set_notify(std::function<void()> notify) {
  std::lock_guard lock(inbox_mu_);
  notify_ = std::move(notify);
}

Millis Master::site_timeout() const {
  return Millis{static_cast<int64_t>(
      std::ceil(static_cast<double>(options_.state_timeout.count()) * options_.speed))};
}

std::optional<uint32_t> Master::site_of_node(const std::string& node_id) const {
  const auto it = site_of_node_.find(node_id);
  if (it == site_of_node_.end()) return std::nullopt;
  return it->second;
}

uint32_t Master::nearest_site(Point2 at) const {
  uint32_t best = static_cast<uint32_t>(site_.induction_site());
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t s = 0; s < site_.site_count(); ++s) {
    const Point2 p = site_.point(s);
    const double d = std::hypot(p.x - at.x, p.y - at.y);
    if (d < best_d) {
      best_d = d;
      best = static_cast<uint32_t>(s);
    }
  }
  return best;
}

v5::Waypoint Master::waypoint(uint32_t s) const {
  const auto& fiducial = site_.warehouse().fiducials.all()[s];
  return v5::Waypoint{v5::fiducial_node_id(fiducial.id.value), fiducial.pose.x, fiducial.pose.y,
                      fiducial.pose.yaw()};
}

namespace {
constexpr const char* kCannotWait =
    "its factsheet lists no waitForTrigger action: it cannot wait for a picker";
}  // namespace

std::string Master::next_action_id(Vehicle& v, char kind) {
  return fmt::format("{}-{}-{}{}", v.serial, options_.run_id, kind, ++v.action_counter);
}

bool Master::is_ours(const Vehicle& v, std::string_view order_id) const {
  const std::string prefix = fmt::format("{}-{}-T", v.serial, options_.run_id);
  if (!order_id.starts_with(prefix)) return false;
  std::string_view rest = order_id.substr(prefix.size());
  rest = rest.substr(0, rest.find('.'));
  uint32_t trip = 0;
  const auto [end, ec] = std::from_chars(rest.data(), rest.data() + rest.size(), trip);
  return ec == std::errc{} && end == rest.data() + rest.size() && trip <= v.trip;
}

void Master::bad(const std::string& robot, const std::string& reason, const std::string& detail) {
  uint64_t n;
  {
    std::lock_guard lock(stats_mu_);
    ++bad_[reason];
    n = ++bad_per_robot_[{robot, reason}];
  }
  if (n <= 10 || n % 100 == 0)
    logger_.warn("event=vda_bad_message robot={} reason=\"{}\" count={} detail=\"{}\"", robot,
                 reason, n, detail.substr(0, 300));
}

void Master::report(Vehicle& v, Millis at, ctl::Event event,
                    std::optional<Steady::time_point> state_at) {
  // Keep the robot's reports in time order (a timed report may be due
  // after one that comes now).
  auto it = v.reports.end();
  while (it != v.reports.begin() && std::prev(it)->event.at > at) --it;
  v.reports.insert(it, Report{live::TimedEvent{at, std::move(event)}, state_at});
}

void Master::published(Vehicle& v, Steady::time_point started) {
  std::lock_guard lock(stats_mu_);
  ++sent_;
  keep_sample(publish_ms_, ms_since(started));
  if (v.pending_since) keep_sample(state_to_decision_ms_, ms_since(*v.pending_since));
  v.pending_since.reset();
}

void Master::send_order(Vehicle& v, v5::Order order) {
  const auto started = Steady::now();
  order.header = v.stamp->next(v5::Topic::kOrder);
  const auto d = v5::delivery_for(v5::Topic::kOrder);
  if (auto st = client_->publish(v.prefix + "order", v5::to_json(order).dump(), d.qos, d.retain);
      !st)
    logger_.warn("event=vda_publish_failed robot={} topic=order order={} detail=\"{}\"", v.serial,
                 order.order_id, st.error().message);
  v.tracker.expect_order(order.order_id, order.order_update_id);
  if (!v.order || v.order->order_id != order.order_id) v.order_seen = false;
  v.order_sent_at = started;
  v.order = std::move(order);
  published(v, started);
}

void Master::send_instant(Vehicle& v, v5::Action action) {
  const auto started = Steady::now();
  v5::InstantActions m;
  m.header = v.stamp->next(v5::Topic::kInstantActions);
  const std::string type = action.action_type;
  m.actions.push_back(std::move(action));
  const auto d = v5::delivery_for(v5::Topic::kInstantActions);
  if (auto st =
          client_->publish(v.prefix + "instantActions", v5::to_json(m).dump(), d.qos, d.retain);
      !st)
    logger_.warn("event=vda_publish_failed robot={} topic=instantActions action={} detail=\"{}\"",
                 v.serial, type, st.error().message);
  published(v, started);
}

void Master::apply(Millis now, const ctl::Command& command) {
  last_now_ = std::max(last_now_, now);
  std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        if constexpr (requires { c.robot; }) {
          if (c.robot.value >= vehicles_.size()) return;
          Vehicle& v = vehicles_[c.robot.value];
          if constexpr (std::is_same_v<C, ctl::RobotTakenOut>) {
            if (v.lost_timed) {
              const double ms = ms_since(v.lost_at);
              {
                std::lock_guard lock(stats_mu_);
                keep_sample(requeue_ms_, ms);
              }
              logger_.warn(
                  "event=vda_requeued robot={} reason=\"{}\" orders_requeued={} orders_kept={} "
                  "requeue_ms={:.1f}",
                  v.serial, v.out_reason, c.requeued.size(), c.kept.size(), ms);
              v.lost_timed = false;
            }
            return;
          }
          if (v.out) return;  // nobody listens; it is resynchronised when back
          if constexpr (std::is_same_v<C, ctl::QueueForInduction>) {
            report(v, now, ctl::RobotAtInduction{c.robot});
          } else if constexpr (std::is_same_v<C, ctl::LoadOrderSet>) {
            ++v.trip;
            v.order_serial = 0;
            v.new_order_needed = true;
            report(v, now + sample_duration(options_.induction_s, v.rng),
                   ctl::InductionDone{c.robot});
          } else if constexpr (std::is_same_v<C, ctl::LeaveStop>) {
            // The skip: the waiting node is base, so cancel (docs/vda5050.md).
            v.cancel_id = next_action_id(v, 'c');
            v.cancel_sent_at = Steady::now();
            send_instant(v, v5::cancel_order(v.cancel_id));
            v.goal.reset();
            v.new_order_needed = true;
          } else if constexpr (std::is_same_v<C, ctl::DriveTo>) {
            v.goal = Goal{c.site, c.destination};
            dispatch(c.robot, now);
          }
        }
      },
      command);
}

void Master::arrive(RobotId id, uint32_t site, Millis now,
                    std::optional<Steady::time_point> state_at) {
  Vehicle& v = vehicles_[id.value];
  v.triggered_wait.clear();
  const ctl::Destination dest = v.goal->destination;
  v.goal.reset();
  v.wait_arrived = dest == ctl::Destination::kStop && !v.wait_id.empty();
  report(v, now, ctl::RobotArrived{id, SiteId{site}}, state_at);
  if (dest == ctl::Destination::kPacking)
    report(v, now + sample_duration(options_.packing_s, v.rng), ctl::RobotUnloaded{id});
}

void Master::dispatch(RobotId id, Millis now) {
  Vehicle& v = vehicles_[id.value];
  if (!v.goal || v.goal->sent || v.out || !v.have_state) return;
  if (!v.cancel_id.empty()) return;  // waits for the state confirming it
  const uint32_t target = v.goal->site.value;
  // The stop it was served at: the picker confirmed through us. (Seen
  // arrived means its waitForTrigger runs: the vehicle starts a node's
  // actions on reaching it.)
  if (v.wait_arrived && !v.wait_triggered) {
    send_instant(v, v5::trigger_action(next_action_id(v, 't'), v.wait_id));
    v.wait_triggered = true;
    v.triggered_wait = v.wait_id;
    v.trigger_sent_at = Steady::now();
  }
  v.wait_arrived = false;
  uint32_t from = v.at_site.value_or(nearest_site(v.position));
  if (from == target && !v.driving) {
    v.wait_id.clear();
    arrive(id, target, now, std::nullopt);  // already there: nothing to drive
    return;
  }
  // The stops: the target, then (for a pick) the robot's other stops and
  // packing as horizon.
  std::vector<v5::Stop> stops;
  const auto add = [&](uint32_t s, bool pick) {
    if (s == from) return;
    v5::Stop stop;
    stop.at = waypoint(s);
    stop.pick = pick;
    if (pick) stop.action_id = next_action_id(v, 'w');
    stop.length = site_.distance(from, s);
    stops.push_back(std::move(stop));
    from = s;
  };
  add(target, v.goal->destination == ctl::Destination::kStop);
  const std::string wait_id = stops.empty() ? std::string() : stops.front().action_id;
  if (v.goal->destination == ctl::Destination::kStop && plan_) {
    bool after_target = false;
    const live::RoutePlan plan = plan_(id);
    for (SiteId s : plan.stops) {
      if (!after_target) {
        after_target = s.value == target;
        continue;
      }
      add(s.value, true);
    }
    // The packing station the controller chose for this tour (stations.rule),
    // not the layout's first one.
    add(plan.packing ? plan.packing->value : static_cast<uint32_t>(site_.packing_site()), false);
  }

  const bool can_update = !v.new_order_needed && v.order && [&] {
    const auto dp = v5::decision_point(*v.order);
    const auto& last = v.tracker.last();
    return dp && last && last->order_id == v.order->order_id &&
           last->order_update_id == v.order->order_update_id && last->last_node_id == dp->node_id &&
           last->last_node_sequence_id == dp->sequence_id;
  }();
  Result<v5::Order> order = Error{"no order"};
  if (can_update) {
    order = v5::build_update(*v.order, stops, options_.allowed_deviation_xy);
    // 2.1.0 (6.6.2) resends the stitching node unchanged, actions included,
    // and the vehicle does not run them again. 2.0.0 vehicles (npm
    // vda-5050-lib 1.4.0) append a stitching node's actions to the node
    // and run them again, so there a finished waitForTrigger would wait a
    // second time: send the 2.0.0 stitching node without actions.
    if (order && options_.protocol == v5::ProtocolVersion::kV2_0_0)
      order->nodes.front().actions.clear();
  } else {
    const auto& last = v.tracker.last();
    if (last && !last->node_states.empty()) {
      // It still holds an order we will not continue: cancel it first.
      v.cancel_id = next_action_id(v, 'c');
      v.cancel_sent_at = Steady::now();
      send_instant(v, v5::cancel_order(v.cancel_id));
      return;
    }
    v5::OrderSpec spec;
    spec.order_id =
        v.order_serial == 0
            ? fmt::format("{}-{}-T{}", v.serial, options_.run_id, v.trip)
            : fmt::format("{}-{}-T{}.{}", v.serial, options_.run_id, v.trip, v.order_serial);
    ++v.order_serial;
    spec.map_id = options_.map_id;
    spec.start = waypoint(v.at_site.value_or(nearest_site(v.position)));
    spec.stops = std::move(stops);
    // A vehicle that never reported a node stands somewhere near it.
    spec.allowed_deviation_xy =
        !v.last_node_id.empty()
            ? options_.allowed_deviation_xy
            : std::max(options_.allowed_deviation_xy,
                       std::hypot(spec.start.x - v.position.x, spec.start.y - v.position.y) + 0.1);
    order = v5::build_order(spec);
    // Where it stands it may face any way: a theta on the first node would
    // make a vehicle refuse the order until it turned (vda-5050-lib's
    // virtual AGV does, with its default 0.35 rad tolerance).
    if (order && order->nodes.front().node_position)
      order->nodes.front().node_position->theta.reset();
  }
  if (!order) {
    logger_.error("event=vda_order_failed robot={} detail=\"{}\"", v.serial, order.error().message);
    return;
  }
  // The target is the first node after the one the order starts from.
  v.goal->target_sequence = order->nodes.front().sequence_id + 2;
  v.goal->sent = true;
  v.new_order_needed = false;
  v.wait_id = wait_id;
  v.wait_triggered = false;
  send_order(v, std::move(order).value());
}

void Master::log_broker_link(bool connected) {
  // Said when the link comes up, when it is lost, and while it stays down
  // (first after a short grace, since connecting takes a moment, then once
  // a minute): a broker that is down or mistyped is otherwise silent, the
  // robots just never report.
  const auto grace = options_.broker_unreachable_after;
  constexpr auto kRepeat = std::chrono::seconds(60);
  const auto steady_now = Steady::now();
  const std::string broker = fmt::format("{}:{}", options_.mqtt.host, options_.mqtt.port);
  if (connected != was_connected_) {
    was_connected_ = connected;
    if (connected) {
      logger_.info("event=vda_broker_connected broker={}", broker);
      link_down_said_.reset();
    } else {
      link_down_since_ = steady_now;
      logger_.warn("event=vda_broker_lost broker={}", broker);
      link_down_said_.reset();  // the grace applies again: unreachable after it
    }
    return;
  }
  if (connected) return;
  const auto down = steady_now - link_down_since_;
  if (link_down_said_ ? steady_now - *link_down_said_ < kRepeat : down < grace) return;
  link_down_said_ = steady_now;
  logger_.warn(
      "event=vda_broker_unreachable broker={} down_s={} detail=\"robots get no orders "
      "and report nothing until the broker is reachable\"",
      broker, std::chrono::duration_cast<std::chrono::seconds>(down).count());
}

std::vector<live::TimedEvent> Master::poll(Millis now) {
  last_now_ = std::max(last_now_, now);
  std::deque<Received> inbox;
  {
    std::lock_guard lock(inbox_mu_);
    inbox.swap(inbox_);
  }
  // Our own link: nobody is timed out while it is down, and a reconnect
  // starts every robot's clock again.
  const bool connected = client_->connected();
  if (const uint64_t connects = client_->connects(); connects != seen_connects_) {
    seen_connects_ = connects;
    for (Vehicle& v : vehicles_) v.last_heard = now;
    if (connects > 1) logger_.info("event=vda_broker_reconnected connects={}", connects);
  }
  log_broker_link(connected);
  for (const Received& r : inbox) handle(r, now);
  if (!connected) {
    for (Vehicle& v : vehicles_) v.last_heard = now;
  } else {
    const Millis timeout = site_timeout();
    for (uint32_t k = 0; k < vehicles_.size(); ++k) {
      Vehicle& v = vehicles_[k];
      if (!v.out && now - v.last_heard > timeout)
        take_out(RobotId{k}, fmt::format("no state for {} ms", options_.state_timeout.count()),
                 Steady::now());
    }
  }
  std::vector<live::TimedEvent> due;
  for (Vehicle& v : vehicles_) {
    while (!v.reports.empty() && v.reports.front().event.at <= now) {
      if (v.reports.front().state_at) {
        std::lock_guard lock(stats_mu_);
        keep_sample(state_to_decision_ms_, ms_since(*v.reports.front().state_at));
      }
      due.push_back(std::move(v.reports.front().event));
      v.reports.pop_front();
    }
  }
  std::stable_sort(
      due.begin(), due.end(),
      [](const live::TimedEvent& a, const live::TimedEvent& b) { return a.at < b.at; });
  return due;
}

void Master::handle(const Received& received, Millis now) {
  {
    std::lock_guard lock(stats_mu_);
    ++received_;
  }
  const v5::MqttMessage& m = received.message;
  auto address = v5::parse_topic(m.topic);
  if (!address) return bad("?", "bad topic", address.error().message);
  const auto it = robot_of_serial_.find(address->serial_number);
  if (it == robot_of_serial_.end() || address->manufacturer != options_.manufacturer)
    return bad(address->serial_number, "unknown robot", m.topic);
  const RobotId id{it->second};
  Vehicle& v = vehicles_[id.value];
  if (m.payload.size() > options_.max_message_bytes)
    return bad(v.serial, "oversized message",
               fmt::format("{}: {} bytes, more than {}", m.topic, m.payload.size(),
                           options_.max_message_bytes));
  const auto check_header = [&](const v5::Header& h) {
    if (h.serial_number == v.serial && h.manufacturer == options_.manufacturer) return true;
    bad(v.serial, "header names another vehicle",
        fmt::format("{} header says {}/{}", m.topic, h.manufacturer, h.serial_number));
    return false;
  };
  switch (address->topic) {
    case v5::Topic::kConnection: {
      if (m.payload.empty()) return;  // a retained message being cleared
      auto c = v5::parse_connection(m.payload);
      if (!c) return bad(v.serial, "malformed connection", c.error().message);
      if (!check_header(c->header)) return;
      handle_connection(id, *c, now, received.at);
      return;
    }
    case v5::Topic::kState:
      handle_state(id, received, now);
      return;
    case v5::Topic::kVisualization: {
      auto vis = v5::parse_visualization(m.payload);
      if (!vis) return bad(v.serial, "malformed visualization", vis.error().message);
      if (!check_header(vis->header)) return;
      if (vis->agv_position) v.position = Point2{vis->agv_position->x, vis->agv_position->y};
      return;
    }
    case v5::Topic::kFactsheet: {
      if (m.payload.empty()) return;
      auto f = v5::parse_factsheet(m.payload);
      if (!f) return bad(v.serial, "malformed factsheet", f.error().message);
      if (!check_header(f->header)) return;
      const bool waits = std::any_of(f->agv_actions.begin(), f->agv_actions.end(),
                                     [](auto& a) { return a.action_type == v5::kWaitForTrigger; });
      logger_.info("event=vda_factsheet robot={} series=\"{}\" speed_max={} waitForTrigger={}",
                   v.serial, f->series_name, f->speed_max, waits ? "yes" : "NOT LISTED");
      // A pick is a wait at the face until a person confirms it: without
      // waitForTrigger the vehicle would drive on at once.
      v.cannot_wait = !waits;
      if (!waits) {
        if (v.out) {
          v.out_reason = kCannotWait;  // what keeps it out now
        } else {
          take_out(id, kCannotWait, received.at, /*still_talking=*/true);
        }
      }
      return;
    }
    case v5::Topic::kOrder:
    case v5::Topic::kInstantActions:
      return bad(v.serial, "master topic", m.topic);  // not subscribed; a broker without ACL
  }
}

void Master::handle_connection(RobotId id, const v5::Connection& c, Millis now,
                               Steady::time_point received_at) {
  Vehicle& v = vehicles_[id.value];
  v.connection = c.connection_state == v5::ConnectionState::kOnline    ? "online"
                 : c.connection_state == v5::ConnectionState::kOffline ? "offline"
                                                                       : "connection_broken";
  if (c.connection_state == v5::ConnectionState::kOnline) {
    if (!v.online) logger_.info("event=vda_robot_online robot={}", v.serial);
    v.online = true;
    v.last_heard = now;
    // It may have restarted: its headerIds begin again, and its order is
    // whatever its next state says.
    // A vehicle that kept its order (a broker restart) goes on; one that
    // restarted counts its headerIds from 0 again (handle_state resyncs on
    // that) and reports no order (OrderChanged: lost). An ONLINE that comes
    // late (QoS 1 behind QoS 0 states in the broker's queue) changes
    // nothing for a robot already talking.
    if (!v.have_state) v.tracker.resync();
    return;
  }
  v.online = false;
  take_out(id, std::string(v5::to_string(c.connection_state)), received_at);
}

void Master::take_out(RobotId id, std::string reason, Steady::time_point at, bool still_talking) {
  Vehicle& v = vehicles_[id.value];
  if (v.out) return;
  v.out = true;
  v.out_reason = std::move(reason);
  v.lost_at = at;
  v.lost_timed = true;
  v.goal.reset();
  v.reports.clear();
  v.cancel_id.clear();
  v.wait_id.clear();
  v.triggered_wait.clear();
  v.new_order_needed = true;
  v.have_state = false;
  // A vehicle still talking keeps its header order: a reordered older state
  // (without the FATAL error) must not bring it back.
  if (!still_talking) v.tracker.resync();
  if (!v.out_listed) {
    went_out_.push_back(id);
    v.out_listed = true;
    v.out_reported = false;
  }
  logger_.warn("event=vda_robot_lost robot={} reason=\"{}\"", v.serial, v.out_reason);
}

void Master::handle_state(RobotId id, const Received& received, Millis now) {
  Vehicle& v = vehicles_[id.value];
  auto state = v5::parse_state(received.message.payload);
  if (!state) return bad(v.serial, "malformed state", state.error().message);
  if (state->header.serial_number != v.serial ||
      state->header.manufacturer != options_.manufacturer)
    return bad(v.serial, "header names another vehicle",
               fmt::format("{}/{}", state->header.manufacturer, state->header.serial_number));
  // On another map its nodes are that map's: not an unknown node of ours,
  // but a robot that cannot take our orders.
  const bool other_map = state->agv_position && state->agv_position->map_id != options_.map_id;
  std::optional<uint32_t> node;
  if (!state->last_node_id.empty() && !other_map) {
    node = site_of_node(state->last_node_id);
    if (!node) return bad(v.serial, "unknown node", state->last_node_id);
  }
  // A vehicle that restarted counts from 0 again: take its states afresh.
  if (const auto& last = v.tracker.last();
      last && state->header.header_id + 5 < last->header.header_id) {
    logger_.info("event=vda_header_restart robot={} header_id={} was={}", v.serial,
                 state->header.header_id, last->header.header_id);
    v.tracker.resync();
  }
  v.last_heard = now;
  v.heard = true;
  v.online = true;  // a vehicle that talks is connected, announced or not
  v.connection = "online";
  const uint64_t stale_before = v.tracker.stale();
  const auto events = v.tracker.fold(*state);
  // A state older than one already folded (reordered, redelivered) says
  // nothing of now: not its position, its map or its errors (a FATAL robot
  // would come back on the state before the error).
  if (v.tracker.stale() > stale_before) return;
  if (state->agv_position) v.position = Point2{state->agv_position->x, state->agv_position->y};
  // Not an event of the tracker's: a state that only moves the vehicle to
  // another map takes it out all the same.
  v.wrong_map = other_map;
  const std::string map_reason = v.wrong_map
                                     ? fmt::format("it reports map '{}', not '{}'",
                                                   state->agv_position->map_id, options_.map_id)
                                     : "";
  // A robot out of service is judged on every state: what keeps it out
  // (its map, its factsheet, a wait) may have gone without a state event.
  if (events.empty() && v.have_state && !v.out && !v.wrong_map) {
    // Stale, or only the position moved: but a command it has not taken
    // may be lost.
    resend_lost(v);
    return;
  }
  v.have_state = true;
  if (node) {
    v.at_site = node;
    v.last_node_id = state->last_node_id;
  }
  if (v.order && state->order_id == v.order->order_id) v.order_seen = true;
  v.driving = state->driving;
  v.paused = state->paused.value_or(false);
  v.battery = state->battery_state.battery_charge;
  v.charging = state->battery_state.charging;
  v.errors = state->errors;

  const v5::VehicleError* fatal_error = nullptr;
  for (const auto& e : state->errors)
    if (e.error_level == v5::ErrorLevel::kFatal && fatal_error == nullptr) fatal_error = &e;
  const bool fatal = fatal_error != nullptr;
  std::optional<std::string> lost;  // why the order we sent is gone
  bool refused = false;             // lost because the vehicle refused it

  for (const auto& event : events) {
    if (const auto* reached = std::get_if<v5::NodeReached>(&event)) {
      if (v.goal && v.goal->sent && v.order && reached->order_id == v.order->order_id &&
          reached->sequence_id == v.goal->target_sequence && !v.out) {
        const auto site = site_of_node(reached->node_id);
        if (!site || *site != v.goal->site.value) {
          // The sequence id of a node of the previous order: a vehicle
          // may report a new orderId before its new last node.
          logger_.debug("event=vda_node_mismatch robot={} node={} sequence={}", v.serial,
                        reached->node_id, reached->sequence_id);
          continue;
        }
        arrive(id, *site, now, received.at);
      }
    } else if (const auto* changed = std::get_if<v5::ActionChanged>(&event)) {
      const bool ended =
          changed->to == v5::ActionStatus::kFinished || changed->to == v5::ActionStatus::kFailed;
      if (!v.cancel_id.empty() && changed->action_id == v.cancel_id && ended) {
        v.cancel_id.clear();
        v.wait_id.clear();
        v.wait_arrived = false;
        v.pending_since = received.at;  // the new order is this state's decision
      } else if (!v.wait_id.empty() && changed->action_id == v.wait_id) {
        if (changed->to == v5::ActionStatus::kFinished && !v.wait_triggered)
          logger_.info("event=vda_confirmed_on_robot robot={} action={}", v.serial, v.wait_id);
        if (changed->to == v5::ActionStatus::kFailed && v.cancel_id.empty() && v.wait_arrived &&
            !v.out) {
          // Aborted on the robot while it dwelt: it leaves the stop.
          logger_.warn("event=vda_wait_failed robot={} action={} detail=\"{}\"", v.serial,
                       v.wait_id, changed->result_description);
          v.wait_id.clear();
          v.wait_arrived = false;
          v.new_order_needed = true;
          report(v, now, ctl::RobotLeft{id}, received.at);
        }
      }
    } else if (const auto* raised = std::get_if<v5::ErrorRaised>(&event)) {
      logger_.warn("event=vda_robot_error robot={} level={} type={} detail=\"{}\"", v.serial,
                   v5::to_string(raised->error.error_level), raised->error.error_type,
                   raised->error.error_description.value_or(""));
      // The vehicle refused what we sent (6.6.2 / 6.11): its lines go to
      // others and it starts afresh.
      const auto& type = raised->error.error_type;
      if ((type == "orderError" || type == "orderUpdateError" || type == "noRouteError" ||
           type == "validationError") &&
          v.goal && v.goal->sent && !v.out) {
        lost = fmt::format("it refused order {}: {}", v.order ? v.order->order_id : "?",
                           raised->error.error_description.value_or(raised->error.error_type));
        refused = true;
        // The first time at once; then it waits longer for each refusal in
        // a row, rather than being sent order after order it refuses.
        ++v.refusals;
        const auto wait = std::chrono::seconds(
            v.refusals <= 1 ? 0
                            : std::min<int64_t>(int64_t{1} << std::min(v.refusals - 1, 9), 300));
        v.back_not_before = Steady::now() + wait;
        if (wait.count() > 0)
          *lost += fmt::format(" ({} refusals in a row: back in {} s at the earliest)", v.refusals,
                               wait.count());
      }
    } else if (const auto* changed_order = std::get_if<v5::OrderChanged>(&event)) {
      // A vehicle may lag behind what we sent (an update still on its way,
      // or lost and sent again by resend_lost), and after a cancel it still
      // names the cancelled order: orders of ours are fine. One it does
      // not have any more (it restarted: "") or one of somebody else's
      // means the order we drive it by is gone.
      const bool ours = is_ours(v, changed_order->order_id);
      if (!ours && !v.out) {
        if (!changed_order->order_id.empty())
          bad(v.serial, "unknown order", changed_order->order_id);
        // (Not before it ever showed our order: it may simply not have
        // taken it yet, and resend_lost covers a lost one.)
        if (v.order && v.order_seen)
          lost = fmt::format("it reports order '{}', not ours ({})", changed_order->order_id,
                             v.order->order_id);
      }
    }
  }

  if (fatal) {
    std::string reason = fmt::format("FATAL error: {}", fatal_error->error_type);
    if (fatal_error->error_description) reason += ": " + *fatal_error->error_description;
    if (v.out) {
      v.out_reason = std::move(reason);  // what keeps it out now
    } else {
      take_out(id, std::move(reason), Steady::now(), /*still_talking=*/true);
    }
  }
  if (v.wrong_map) {
    if (v.out) {
      if (!fatal) v.out_reason = map_reason;
    } else {
      take_out(id, map_reason, Steady::now(), /*still_talking=*/true);
    }
  }
  if (lost && !v.out) take_out(id, *lost, Steady::now(), /*still_talking=*/refused);
  // It took one: the order and update we sent, with no refusal raised.
  // (A refused update keeps the orderId, so the id alone is no sign.)
  if (!lost && v.order && state->order_id == v.order->order_id &&
      state->order_update_id == v.order->order_update_id)
    v.refusals = 0;
  // What keeps it out now, for GET /v1/robots (a FATAL error that cleared
  // no longer does, if the factsheet still would).
  if (v.out && !fatal && !v.wrong_map && v.cannot_wait) v.out_reason = kCannotWait;
  // Back only once the controller has been told it went out (it handles
  // out_of_service() after this poll's reports).
  if (v.out && v.online && !fatal && !v.wrong_map && !v.cannot_wait && v.out_reported &&
      Steady::now() >= v.back_not_before) {
    // Back: the controller sends it on to the open lines of the orders it
    // kept, to packing, or to induction; an order it still holds is
    // cancelled by the next dispatch.
    v.out = false;
    v.out_listed = false;
    v.have_state = true;
    v.new_order_needed = true;
    if (!v.at_site) v.at_site = nearest_site(v.position);
    logger_.info("event=vda_robot_back robot={} at={} was=\"{}\"", v.serial,
                 v5::fiducial_node_id(site_.fiducial(*v.at_site).value), v.out_reason);
    report(v, now, ctl::RobotBackInService{id, SiteId{*v.at_site}}, received.at);
    return;
  }
  resend_lost(v);
  dispatch(id, now);
  v.pending_since.reset();
}

void Master::resend_lost(Vehicle& v) {
  const auto& last = v.tracker.last();
  if (!last || v.out) return;
  const auto wall = Steady::now();
  const auto overdue = [&](Steady::time_point sent) { return wall - sent > options_.resend_after; };
  const auto count = [&] {
    std::lock_guard lock(stats_mu_);
    ++resent_;
  };
  // A cancel the state lists (running: the vehicle brakes to its next
  // node) is taken; only one it does not list may be lost.
  const bool cancel_listed = std::any_of(last->action_states.begin(), last->action_states.end(),
                                         [&](const auto& a) { return a.action_id == v.cancel_id; });
  if (!v.cancel_id.empty() && !cancel_listed && overdue(v.cancel_sent_at)) {
    logger_.info("event=vda_resend robot={} what=cancelOrder action={}", v.serial, v.cancel_id);
    v.cancel_sent_at = wall;
    send_instant(v, v5::cancel_order(v.cancel_id));
    count();
  }
  if (!v.triggered_wait.empty()) {
    const auto it = std::find_if(last->action_states.begin(), last->action_states.end(),
                                 [&](const auto& a) { return a.action_id == v.triggered_wait; });
    const bool waiting =
        it != last->action_states.end() && (it->action_status == v5::ActionStatus::kRunning ||
                                            it->action_status == v5::ActionStatus::kWaiting);
    // Kept until the robot leaves the node (dispatch of its next drive
    // clears it on arrival): a vehicle that runs the wait again is
    // triggered again.
    if (waiting && overdue(v.trigger_sent_at)) {
      logger_.info("event=vda_resend robot={} what=trigger wait={}", v.serial, v.triggered_wait);
      v.trigger_sent_at = wall;
      send_instant(v, v5::trigger_action(next_action_id(v, 't'), v.triggered_wait));
      count();
    }
  }
  if (v.goal && v.goal->sent && v.order &&
      (last->order_id != v.order->order_id || last->order_update_id != v.order->order_update_id) &&
      overdue(v.order_sent_at)) {
    logger_.info("event=vda_resend robot={} what=order order={} update={}", v.serial,
                 v.order->order_id, v.order->order_update_id);
    v5::Order again = *v.order;
    send_order(v, std::move(again));
    count();
  }
}

Point2 Master::robot_position(RobotId robot, Millis) const {
  if (robot.value >= vehicles_.size()) return site_.point(site_.induction_site());
  return vehicles_[robot.value].position;
}

std::vector<RobotId> Master::out_of_service() {
  for (RobotId id : went_out_) vehicles_[id.value].out_reported = true;
  return std::exchange(went_out_, {});
}

Status Master::pause(RobotId id, bool paused) {
  if (id.value >= vehicles_.size())
    return Error{
        fmt::format("robot {}: the fleet has robots 0 to {}", id.value, vehicles_.size() - 1)};
  Vehicle& v = vehicles_[id.value];
  if (v.out || !v.online)
    return Error{fmt::format("robot {} ({}) is out of service ({}): it cannot be paused", id.value,
                             v.serial, v.out_reason)};
  send_instant(v, v5::simple_instant(paused ? "startPause" : "stopPause",
                                     next_action_id(v, paused ? 'p' : 'r')));
  return {};
}

std::optional<Millis> Master::next_report_time() const {
  std::optional<Millis> next;
  const auto consider = [&](Millis t) {
    if (!next || t < *next) next = t;
  };
  const Millis timeout = site_timeout();
  for (const Vehicle& v : vehicles_) {
    if (!v.reports.empty()) consider(v.reports.front().event.at);
    if (!v.out) consider(v.last_heard + timeout + Millis{1});
  }
  return next;
}

std::optional<server::VehicleLink> Master::vehicle_link(RobotId robot) const {
  if (robot.value >= vehicles_.size()) return std::nullopt;
  const Vehicle& v = vehicles_[robot.value];
  server::VehicleLink link;
  link.serial = v.serial;
  link.connection = v.connection;
  link.in_service = !v.out;
  if (v.out) link.out_reason = v.out_reason;
  link.battery_percent = v.battery;
  link.charging = v.charging;
  link.driving = v.driving;
  link.paused = v.paused;
  for (const auto& e : v.errors) {
    std::string text = e.error_type;
    if (e.error_description) text += ": " + *e.error_description;
    (e.error_level == v5::ErrorLevel::kFatal ? link.fatal : link.warnings).push_back(text);
  }
  // Kept while it is out: when it was last heard of is what an operator
  // looking at a robot out of service wants to know.
  if (v.heard) link.last_heard = v.last_heard;
  return link;
}

std::vector<server::Gauge> Master::metrics() const {
  std::lock_guard lock(stats_mu_);
  std::vector<server::Gauge> out;
  out.push_back({"fleetpick_vda5050_messages_total",
                 "VDA 5050 messages",
                 {{"direction", "in"}},
                 static_cast<double>(received_)});
  out.push_back({"fleetpick_vda5050_messages_total",
                 "VDA 5050 messages",
                 {{"direction", "out"}},
                 static_cast<double>(sent_)});
  out.push_back({"fleetpick_vda5050_resent_total",
                 "Commands sent again (not seen taken)",
                 {},
                 static_cast<double>(resent_)});
  for (const auto& [reason, n] : bad_)
    out.push_back({"fleetpick_vda5050_bad_messages_total",
                   "VDA 5050 messages ignored, by reason",
                   {{"reason", reason}},
                   static_cast<double>(n)});
  int online = 0, in_service = 0;
  for (const Vehicle& v : vehicles_) {
    online += v.online ? 1 : 0;
    in_service += v.out ? 0 : 1;
  }
  out.push_back({"fleetpick_vda5050_vehicles",
                 "Vehicles by link",
                 {{"link", "online"}},
                 static_cast<double>(online)});
  out.push_back({"fleetpick_vda5050_vehicles",
                 "Vehicles by link",
                 {{"link", "in_service"}},
                 static_cast<double>(in_service)});
  out.push_back({"fleetpick_vda5050_broker_connected",
                 "1 while the master is connected",
                 {},
                 client_ && client_->connected() ? 1.0 : 0.0});
  return out;
}

std::map<std::string, uint64_t> Master::bad_messages() const {
  std::lock_guard lock(stats_mu_);
  return bad_;
}
uint64_t Master::messages_received() const {
  std::lock_guard lock(stats_mu_);
  return received_;
}
uint64_t Master::resent() const {
  std::lock_guard lock(stats_mu_);
  return resent_;
}
uint64_t Master::messages_sent() const {
  std::lock_guard lock(stats_mu_);
  return sent_;
}
LatencySummary Master::state_to_decision() const {
  std::lock_guard lock(stats_mu_);
  return summarise(state_to_decision_ms_);
}
LatencySummary Master::command_publish() const {
  std::lock_guard lock(stats_mu_);
  return summarise(publish_ms_);
}
LatencySummary Master::requeue() const {
  std::lock_guard lock(stats_mu_);
  return summarise(requeue_ms_);
}
bool Master::broker_connected() const { return client_ && client_->connected(); }

bool Master::wait_subscribed(std::chrono::milliseconds timeout) {
  return client_ && client_->wait_subscribed(timeout);
}

}  // namespace fleetpick::master
