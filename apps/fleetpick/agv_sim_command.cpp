// `fleetpick agv-sim`: N simulated VDA 5050 vehicles on an MQTT broker, each
// its own MQTT client with its own credentials (from `fleetpick vda5050
// broker-config`'s credentials.json). The vehicle logic is
// src/fleetpick/vda5050/vehicle_sim.h; this file is the I/O around it: the
// clients, the clock (wall time x --speed), the simulated pickers and the
// fault injection. docs/vda5050.md describes the options.
//
// Each vehicle publishes connection ONLINE (retained, QoS 1; its last will
// is CONNECTIONBROKEN) and its factsheet (retained) on every (re)connect,
// its state every --state-interval and on every change, and with
// --visualization-interval its position and velocity on `visualization`.
//
// --scenario FILE [--set key=value]: the vehicles stand on the scenario's
// induction station (its fiducial's node id "F<id>" and pose), one per
// scenario robot unless --robots says otherwise; robot k is serial
// amr-(k+1), as the master control expects.
//
// Scale: the clients share a few network threads (vda5050/mqtt_pool.h,
// --network-threads), since libmosquitto's own per-client loop is
// select()-based and stops at descriptor 1024 (about 340 vehicles); the
// soft RLIMIT_NOFILE is raised to the hard limit (3 descriptors a vehicle).
//
// Command latency: for every order and instantActions message, receipt wall
// time minus its header timestamp (same machine clock), summarised at the
// end as "command latency p50 X ms p99 Y ms (n=N)".
//
// Output: "agv-sim: N vehicles online on HOST:PORT" once all are connected
// (tests wait for it), event lines with --verbose, and a summary at the end.
// SIGINT/SIGTERM end it cleanly (connection OFFLINE, then DISCONNECT).
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "fleetpick/core/rng.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/site/site_model.h"
#include "fleetpick/vda5050/broker_config.h"
#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/latency.h"
#include "fleetpick/vda5050/mqtt_pool.h"
#include "fleetpick/vda5050/topics.h"
#include "fleetpick/vda5050/vehicle_sim.h"

namespace fleetpick::cli {
namespace {

using namespace fleetpick::vda5050;
using Clock = std::chrono::steady_clock;

struct AgvSimOptions {
  std::string broker = "127.0.0.1:1883";
  std::string credentials;
  int robots = 0;
  std::string manufacturer;
  std::string serial_prefix = "amr";
  std::string map_id = "site";
  std::string start_file;
  std::string scenario_file;
  std::vector<std::string> sets;
  double visualization_interval = 0;
  int network_threads = 0;
  std::string protocol = "2.1.0";
  double velocity = 1.0;
  double speed = 1.0;
  double state_interval = 1.0;
  // The master's trigger: `serve`'s own pickers (simulated or people)
  // confirm each pick; with both confirming, every pick was confirmed twice.
  std::string pickers = "master";
  double pick_time = 10.0;
  uint64_t seed = 1;
  double duration = 0;
  std::vector<std::string> drop_robot;
  std::vector<std::string> kill_connection;
  std::vector<std::string> garbage_publisher;
  bool verbose = false;
};
AgvSimOptions& agv_sim_options() {
  static AgvSimOptions options;
  return options;
}

// "SERIAL@SECONDS" or "SERIAL@SECONDS+DOWN".
struct Fault {
  std::string serial;
  double at = 0;     // sim seconds
  double down = -1;  // sim seconds; < 0: forever
};

Result<Fault> parse_fault(const std::string& flag, const std::string& text, bool with_down) {
  const size_t at = text.find('@');
  if (at == std::string::npos || at == 0)
    return Error{fmt::format("{} {}: expected SERIAL@SECONDS{}", flag, text,
                             with_down ? "[+DOWN_SECONDS]" : "")};
  Fault f;
  f.serial = text.substr(0, at);
  std::string rest = text.substr(at + 1);
  const size_t plus = rest.find('+');
  try {
    if (plus != std::string::npos) {
      if (!with_down) return Error{fmt::format("{} {}: no +DOWN allowed", flag, text)};
      f.down = std::stod(rest.substr(plus + 1));
      rest = rest.substr(0, plus);
    }
    size_t used = 0;
    f.at = std::stod(rest, &used);
    if (used != rest.size() || !std::isfinite(f.at) || f.at < 0) throw std::invalid_argument("");
  } catch (const std::exception&) {
    return Error{fmt::format("{} {}: expected SERIAL@SECONDS with SECONDS >= 0", flag, text)};
  }
  return f;
}

struct Received {
  MqttMessage message;
  std::chrono::system_clock::time_point at;  // wall time of receipt (latency)
};

struct Vehicle {
  std::unique_ptr<VehicleSim> sim;
  std::unique_ptr<HeaderStamper> stamp;
  std::unique_ptr<PooledMqttClient> client;
  std::string serial;
  std::string prefix;  // uagv/v2/M/serial/
  Rng rng{0};
  std::mutex mu;
  std::deque<Received> inbox;
  std::atomic<bool> announce{false};  // (re)connected: publish ONLINE + factsheet
  Clock::time_point next_state{};
  Clock::time_point next_visualization{};
  std::vector<std::pair<std::string, Millis>> picks;  // waitForTrigger -> due
  bool dropped = false;
  bool killed = false;
  Millis revive_at{-1};
  bool garbage = false;
  uint64_t garbage_sent = 0;
};

struct Counters {
  uint64_t in = 0, bad_in = 0, out = 0, publish_failed = 0, orders = 0, rejected = 0, triggers = 0;
  uint64_t bad_timestamps = 0;
  LatencySamples latency;
};

// Lifts the soft descriptor limit to the hard one: every vehicle holds three
// (its socket and libmosquitto's internal socket pair).
void raise_fd_limit(size_t vehicles) {
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) != 0) return;
  if (r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    (void)::setrlimit(RLIMIT_NOFILE, &r);
    (void)::getrlimit(RLIMIT_NOFILE, &r);
  }
  const rlim_t need = 3 * vehicles + 64;
  if (r.rlim_cur != RLIM_INFINITY && r.rlim_cur < need)
    std::cerr << fmt::format(
        "fleetpick agv-sim: warning: {} vehicles need about {} file descriptors, the limit is {} "
        "(raise `ulimit -Hn`)\n",
        vehicles, need, static_cast<uint64_t>(r.rlim_cur));
}

// Where --scenario's vehicles stand: the induction station's fiducial, named
// and placed as the master control names and places nodes.
Result<Waypoint> scenario_start(const sim::Scenario& scenario) {
  auto site = SiteModel::build(scenario, 2);
  if (!site) return site.error();
  const size_t s = (*site)->induction_site();
  const Fiducial& f = (*site)->warehouse().fiducials.all()[s];
  return Waypoint{fiducial_node_id(f.id.value), f.pose.x, f.pose.y, f.pose.yaw()};
}

Factsheet make_factsheet(const AgvSimOptions& o) {
  Factsheet f;
  f.series_name = "fleetpick-agv-sim";
  f.series_description = "fleetpick's simulated collaborative picking AMR";
  f.speed_max = std::max(o.velocity, 0.02);
  f.default_state_interval = o.state_interval;
  f.agv_actions = {{"waitForTrigger", {"NODE"}, "waits on the node until the picker confirms"},
                   {"cancelOrder", {"INSTANT"}, {}},
                   {"startPause", {"INSTANT"}, {}},
                   {"stopPause", {"INSTANT"}, {}},
                   {"stateRequest", {"INSTANT"}, {}},
                   {"factsheetRequest", {"INSTANT"}, {}},
                   {std::string(kTriggerAction),
                    {"INSTANT"},
                    "confirms the waitForTrigger named by the actionId parameter"}};
  return f;
}

Result<std::vector<Waypoint>> load_starts(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error{fmt::format("--start {}: cannot read", path)};
  std::stringstream ss;
  ss << in.rdbuf();
  const auto j = nlohmann::json::parse(ss.str(), nullptr, false);
  if (!j.is_array())
    return Error{fmt::format("--start {}: expected a JSON array of {{nodeId, x, y, theta}}", path)};
  std::vector<Waypoint> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& e = j[i];
    if (!e.is_object() || !e.contains("nodeId") || !e["nodeId"].is_string() || !e.contains("x") ||
        !e["x"].is_number() || !e.contains("y") || !e["y"].is_number())
      return Error{
          fmt::format("--start {}: [{}]: expected nodeId (string), x, y (numbers)", path, i)};
    out.push_back({e["nodeId"].get<std::string>(), e["x"].get<double>(), e["y"].get<double>(),
                   e.value("theta", 0.0)});
  }
  return out;
}

int run_agv_sim(const AgvSimOptions& o) {
  const auto fail = [](const std::string& msg) {
    std::cerr << "fleetpick agv-sim: " << msg << "\n";
    return 2;
  };
  // Broker address.
  std::string host = o.broker;
  int port = 1883;
  if (const size_t colon = o.broker.rfind(':'); colon != std::string::npos) {
    host = o.broker.substr(0, colon);
    try {
      port = std::stoi(o.broker.substr(colon + 1));
    } catch (const std::exception&) {
      return fail(fmt::format("--broker {}: expected HOST:PORT", o.broker));
    }
  }
  auto version = parse_version(o.protocol);
  if (!version || (o.protocol != "2.0.0" && o.protocol != "2.1.0"))
    return fail(fmt::format("--protocol {}: expected 2.0.0 or 2.1.0", o.protocol));
  if (o.pickers != "sim" && o.pickers != "master")
    return fail(fmt::format("--pickers {}: expected sim or master", o.pickers));
  if (!(o.speed > 0) || !(o.velocity > 0) || !(o.state_interval > 0) || !(o.pick_time >= 0))
    return fail("--speed, --velocity and --state-interval must be > 0, --pick-time >= 0");
  if (!(o.visualization_interval >= 0) || !std::isfinite(o.visualization_interval))
    return fail(fmt::format("--visualization-interval {}: expected seconds >= 0 (0: off)",
                            o.visualization_interval));
  if (o.network_threads < 0 || o.network_threads > 64)
    return fail(
        fmt::format("--network-threads {}: expected 0 (automatic) to 64", o.network_threads));

  // --scenario / --set: every vehicle starts on the induction station.
  const bool with_scenario = !o.scenario_file.empty() || !o.sets.empty();
  std::optional<Waypoint> scenario_pose;
  int scenario_robots = 0;
  if (with_scenario) {
    if (!o.start_file.empty()) return fail("--start and --scenario/--set exclude each other");
    auto scenario = sim::resolve_scenario(o.scenario_file, o.sets);
    if (!scenario)
      return fail(o.scenario_file.empty() ? scenario.error().message
                                          : fmt::format("--scenario {}: {}", o.scenario_file,
                                                        scenario.error().message));
    auto pose = scenario_start(*scenario);
    if (!pose)
      return fail(fmt::format("--scenario {}: {}",
                              o.scenario_file.empty() ? "(default)" : o.scenario_file,
                              pose.error().message));
    scenario_pose = *pose;
    scenario_robots = scenario->robots.count;
  }

  // Who the vehicles are.
  BrokerSite site;
  if (!o.credentials.empty()) {
    std::ifstream in(o.credentials);
    if (!in) return fail(fmt::format("--credentials {}: cannot read", o.credentials));
    std::stringstream ss;
    ss << in.rdbuf();
    auto parsed = parse_credentials_json(ss.str(), o.credentials);
    if (!parsed) return fail(parsed.error().message);
    site = std::move(*parsed);
    if (o.robots > 0) {
      if (static_cast<size_t>(o.robots) > site.vehicles.size())
        return fail(fmt::format("--robots {}: {} has only {} vehicles", o.robots, o.credentials,
                                site.vehicles.size()));
      site.vehicles.resize(static_cast<size_t>(o.robots));
    }
  } else {
    const int robots = o.robots > 0 ? o.robots : scenario_robots;
    if (robots <= 0) return fail("--robots N is required without --credentials or --scenario");
    for (int i = 1; i <= robots; ++i) {
      const std::string serial = fmt::format("{}-{:03}", o.serial_prefix, i);
      site.vehicles.push_back({"", "", serial});
    }
    site.manufacturer = "fleetpick";
  }
  if (!o.manufacturer.empty()) site.manufacturer = o.manufacturer;
  if (auto st = check_topic_level("manufacturer", site.manufacturer); !st)
    return fail(st.error().message);
  std::vector<Waypoint> starts;
  if (!o.start_file.empty()) {
    auto s = load_starts(o.start_file);
    if (!s) return fail(s.error().message);
    starts = std::move(*s);
    if (starts.size() < site.vehicles.size())
      return fail(fmt::format("--start {}: {} positions for {} vehicles", o.start_file,
                              starts.size(), site.vehicles.size()));
  }
  if (scenario_pose) starts.assign(site.vehicles.size(), *scenario_pose);
  std::vector<Fault> drops, kills;
  for (const auto& d : o.drop_robot) {
    auto f = parse_fault("--drop-robot", d, false);
    if (!f) return fail(f.error().message);
    drops.push_back(*f);
  }
  for (const auto& k : o.kill_connection) {
    auto f = parse_fault("--kill-connection", k, true);
    if (!f) return fail(f.error().message);
    kills.push_back(*f);
  }

  // Signals arrive on a signalfd, blocked before any thread starts.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  const int sfd = ::signalfd(-1, &mask, SFD_CLOEXEC);

  raise_fd_limit(site.vehicles.size());
  const int threads =
      o.network_threads > 0
          ? o.network_threads
          : static_cast<int>(std::clamp<size_t>((site.vehicles.size() + 249) / 250, 1, 4));
  auto pool = MqttPool::create(threads);
  if (!pool) return fail(pool.error().message);

  const Factsheet factsheet_template = make_factsheet(o);
  const auto t0 = Clock::now();
  const auto sim_now = [&] {
    const double ms =
        std::chrono::duration<double, std::milli>(Clock::now() - t0).count() * o.speed;
    return Millis{static_cast<int64_t>(ms)};
  };
  std::vector<std::unique_ptr<Vehicle>> vehicles;
  for (size_t i = 0; i < site.vehicles.size(); ++i) {
    auto v = std::make_unique<Vehicle>();
    v->serial = site.vehicles[i].serial_number;
    if (auto st = check_topic_level("serial number", v->serial); !st)
      return fail(st.error().message);
    v->prefix = fmt::format("{}/{}/{}/{}/", site.interface_name, site.major_version,
                            site.manufacturer, v->serial);
    VehicleConfig c;
    c.manufacturer = site.manufacturer;
    c.serial_number = v->serial;
    c.map_id = o.map_id;
    c.speed = o.velocity;
    if (!starts.empty()) c.start = starts[i];
    v->sim = std::make_unique<VehicleSim>(c);
    v->stamp = std::make_unique<HeaderStamper>(site.manufacturer, v->serial, *version,
                                               system_wall_clock());
    v->rng = Rng(o.seed, StreamKind::kRobot, i);
    for (const auto& g : o.garbage_publisher) v->garbage |= g == v->serial;
    vehicles.push_back(std::move(v));
  }
  Counters n;
  for (size_t i = 0; i < vehicles.size(); ++i) {
    Vehicle* v = vehicles[i].get();
    MqttOptions mo;
    mo.host = host;
    mo.port = port;
    mo.client_id = "agv-sim-" + v->serial;
    mo.username = site.vehicles[i].username;
    mo.password = site.vehicles[i].password;
    Connection will{v->stamp->next(Topic::kConnection), ConnectionState::kConnectionBroken};
    mo.will = MqttWill{v->prefix + "connection", to_json(will).dump(), 1, true};
    Vehicle* raw = v;
    auto client = (*pool)->add(
        mo,
        [raw](MqttMessage m) {
          const auto at = std::chrono::system_clock::now();
          std::lock_guard lock(raw->mu);
          raw->inbox.push_back({std::move(m), at});
        },
        [raw] { raw->announce = true; });
    if (!client) return fail(client.error().message);
    v->client = std::move(*client);
    (void)v->client->subscribe(v->prefix + "order", 0);
    (void)v->client->subscribe(v->prefix + "instantActions", 0);
  }

  const auto publish = [&n](Vehicle& v, Topic t, const nlohmann::json& j) {
    const Delivery d = delivery_for(t);
    if (v.client->publish(v.prefix + std::string(to_string(t)), j.dump(), d.qos, d.retain))
      ++n.out;
    else
      ++n.publish_failed;
  };
  // Receipt minus the header's timestamp: the master's publish to our
  // receipt, through the broker (same machine clock).
  const auto record_latency = [&n](const Header& h, std::chrono::system_clock::time_point at) {
    const auto sent = parse_iso8601_utc(h.timestamp);
    if (!sent) {
      ++n.bad_timestamps;
      return;
    }
    n.latency.add(std::chrono::duration_cast<std::chrono::microseconds>(at - *sent));
  };
  const auto log = [&o](const Vehicle& v, const std::string& what) {
    if (o.verbose) std::cout << fmt::format("agv-sim: {} {}\n", v.serial, what) << std::flush;
  };

  bool announced_all = false;
  const auto interval =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.state_interval));
  const auto visualization_interval = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o.visualization_interval));
  int exit_signal = 0;
  while (true) {
    const Millis now = sim_now();
    if (o.duration > 0 && to_seconds(now) / o.speed >= o.duration) break;
    const auto wall = Clock::now();
    // Faults on the sim clock.
    for (const auto& f : drops) {
      for (auto& v : vehicles) {
        if (v->serial == f.serial && !v->dropped && to_seconds(now) >= f.at) {
          v->dropped = true;
          std::cout << fmt::format("agv-sim: {} dropped (silent) at {:.1f} s\n", v->serial,
                                   to_seconds(now))
                    << std::flush;
        }
      }
    }
    for (auto& f : kills) {
      for (auto& v : vehicles) {
        if (v->serial == f.serial && !v->killed && f.at >= 0 && to_seconds(now) >= f.at) {
          v->client->abort_connection();
          v->killed = true;
          v->revive_at = f.down >= 0 ? now + from_seconds(f.down) : Millis{-1};
          f.at = -1;  // once
          std::cout << fmt::format("agv-sim: {} connection killed at {:.1f} s\n", v->serial,
                                   to_seconds(now))
                    << std::flush;
        }
        if (v->serial == f.serial && v->killed && v->revive_at.count() >= 0 &&
            now >= v->revive_at) {
          v->killed = false;
          v->revive_at = Millis{-1};
          (void)v->client->reconnect();
          std::cout << fmt::format("agv-sim: {} reconnecting at {:.1f} s\n", v->serial,
                                   to_seconds(now))
                    << std::flush;
        }
      }
    }

    size_t online = 0;
    for (auto& vp : vehicles) {
      Vehicle& v = *vp;
      online += v.client->connected() ? 1 : 0;
      std::deque<Received> inbox;
      {
        std::lock_guard lock(v.mu);
        inbox.swap(v.inbox);
      }
      if (v.dropped || v.killed) continue;
      if (v.announce.exchange(false)) {
        publish(v, Topic::kConnection,
                to_json(Connection{v.stamp->next(Topic::kConnection), ConnectionState::kOnline}));
        Factsheet f = factsheet_template;
        f.header = v.stamp->next(Topic::kFactsheet);
        publish(v, Topic::kFactsheet, to_json(f));
        v.next_state = wall;  // and a state right away
        log(v, "online");
      }
      for (const auto& r : inbox) {
        const MqttMessage& m = r.message;
        ++n.in;
        if (m.topic == v.prefix + "order") {
          auto order = parse_order(m.payload);
          if (!order) {
            ++n.bad_in;
            v.sim->add_error({"validationError", {}, order.error().message, ErrorLevel::kWarning});
            continue;
          }
          record_latency(order->header, r.at);
          if (v.sim->on_order(*order, now)) {
            ++n.orders;
            log(v, fmt::format("order {}/{} accepted", order->order_id, order->order_update_id));
          } else {
            ++n.rejected;
            log(v, fmt::format("order {}/{} rejected", order->order_id, order->order_update_id));
          }
        } else if (m.topic == v.prefix + "instantActions") {
          auto ia = parse_instant_actions(m.payload);
          if (!ia) {
            ++n.bad_in;
            v.sim->add_error({"validationError", {}, ia.error().message, ErrorLevel::kWarning});
            continue;
          }
          record_latency(ia->header, r.at);
          for (const auto& a : ia->actions) log(v, "instant action " + a.action_type);
          v.sim->on_instant_actions(*ia, now);
        }
      }
      v.sim->advance(now);
      if (o.pickers == "sim") {
        const auto waiting = v.sim->waiting_triggers();
        for (const auto& id : waiting) {
          bool known = false;
          for (const auto& p : v.picks) known |= p.first == id;
          if (!known) {
            // Exponential service time around --pick-time, from this
            // vehicle's own stream.
            const double s = -o.pick_time * std::log(v.rng.uniform_open0());
            v.picks.emplace_back(id, now + from_seconds(s));
            log(v, fmt::format("waitForTrigger {} running, picker in {:.1f} s", id, s));
          }
        }
        for (auto it = v.picks.begin(); it != v.picks.end();) {
          bool still = false;
          for (const auto& id : waiting) still |= id == it->first;
          if (!still) {
            it = v.picks.erase(it);  // canceled or triggered by the master
          } else if (now >= it->second) {
            if (v.sim->trigger(it->first, now)) {
              ++n.triggers;
              log(v, fmt::format("picker confirmed {}", it->first));
            }
            it = v.picks.erase(it);
          } else {
            ++it;
          }
        }
      }
      if (v.sim->take_factsheet_request()) {
        Factsheet f = factsheet_template;
        f.header = v.stamp->next(Topic::kFactsheet);
        publish(v, Topic::kFactsheet, to_json(f));
      }
      const bool changed = v.sim->take_changed();
      const bool requested = v.sim->take_state_request();
      if (v.client->connected() && (changed || requested || wall >= v.next_state)) {
        State s = v.sim->state();
        s.header = v.stamp->next(Topic::kState);
        publish(v, Topic::kState, to_json(s));
        if (v.garbage) {
          // Garbage on its own state topic: bad JSON, a schema violation,
          // and a state naming another vehicle.
          const int kind = static_cast<int>(v.garbage_sent++ % 3);
          std::string junk = "{\"headerId\": 1, \"this is\": not json";
          if (kind == 1) {
            nlohmann::json j = to_json(s);
            j["driving"] = "very fast";
            j.erase("batteryState");
            junk = j.dump();
          } else if (kind == 2) {
            nlohmann::json j = to_json(s);
            j["serialNumber"] = "no-such-vehicle";
            junk = j.dump();
          }
          if (v.client->publish(v.prefix + "state", junk, 0, false)) ++n.out;
        }
        if (wall >= v.next_state) v.next_state = wall + interval;
      }
      if (o.visualization_interval > 0 && v.client->connected() && wall >= v.next_visualization) {
        // Position and velocity only, QoS 0, not retained (spec 6.12).
        const State s = v.sim->state();
        publish(v, Topic::kVisualization,
                to_json(Visualization{v.stamp->next(Topic::kVisualization), s.agv_position,
                                      s.velocity}));
        v.next_visualization = wall + visualization_interval;
      }
    }
    if (!announced_all && online == vehicles.size()) {
      announced_all = true;
      std::cout << fmt::format("agv-sim: {} vehicles online on {}:{}\n", vehicles.size(), host,
                               port)
                << std::flush;
    }
    // Tick at 20 Hz of wall time, woken early by a signal.
    pollfd p{sfd, POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      signalfd_siginfo info{};
      if (::read(sfd, &info, sizeof(info)) == sizeof(info))
        exit_signal = static_cast<int>(info.ssi_signo);
      break;
    }
  }

  // Clean shutdown: OFFLINE (retained) then DISCONNECT, so no will fires.
  for (auto& v : vehicles) {
    if (!v->killed && v->client->connected())
      publish(*v, Topic::kConnection,
              to_json(Connection{v->stamp->next(Topic::kConnection), ConnectionState::kOffline}));
  }
  // All at once: the acknowledgements of 1,000 goodbyes arrive in parallel.
  const auto deadline = Clock::now() + std::chrono::seconds(3);
  const auto left = [&deadline] {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
  };
  for (auto& v : vehicles) (void)v->client->flush(left());
  for (auto& v : vehicles) v->client->begin_disconnect();
  for (auto& v : vehicles) (void)v->client->wait_disconnected(left());
  std::cout << fmt::format(
                   "agv-sim: done: {} vehicles, {} orders accepted, {} rejected, {} picker "
                   "triggers, {} messages in ({} bad), {} out ({} failed)\n",
                   vehicles.size(), n.orders, n.rejected, n.triggers, n.in, n.bad_in, n.out,
                   n.publish_failed)
            << fmt::format("agv-sim: {}{}\n", n.latency.summary("command latency"),
                           n.bad_timestamps > 0
                               ? fmt::format(", {} without a readable timestamp", n.bad_timestamps)
                               : "")
            << std::flush;
  if (sfd >= 0) ::close(sfd);
  if (exit_signal != 0 && o.verbose)
    std::cout << "agv-sim: stopped by signal " << exit_signal << "\n";
  // A broker that is down, mistyped or refusing the credentials leaves the
  // vehicles silent: say so, and fail, rather than report "done".
  const auto never = static_cast<size_t>(std::count_if(
      vehicles.begin(), vehicles.end(), [](const auto& v) { return v->client->connects() == 0; }));
  if (never > 0) {
    std::cerr << fmt::format(
        "agv-sim: error: {} of {} vehicles never connected to the broker {}:{} (is it running, "
        "and are the address and --credentials right?)\n",
        never, vehicles.size(), host, port);
    return 1;
  }
  return 0;
}

}  // namespace

void add_agv_sim_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand("agv-sim",
                                 "Simulated VDA 5050 vehicles on an MQTT broker (docs/vda5050.md)");
  AgvSimOptions& o = agv_sim_options();
  cmd->add_option("--broker", o.broker, "MQTT broker HOST:PORT")->capture_default_str();
  cmd->add_option("--credentials", o.credentials,
                  "credentials.json from `fleetpick vda5050 broker-config` (else anonymous)");
  cmd->add_option("--robots", o.robots, "Number of vehicles (default: all in --credentials)");
  cmd->add_option("--manufacturer", o.manufacturer,
                  "Manufacturer topic level (default: from --credentials)");
  cmd->add_option("--serial-prefix", o.serial_prefix, "Serials PREFIX-NNN without --credentials")
      ->capture_default_str();
  cmd->add_option("--map-id", o.map_id, "mapId the vehicles report")->capture_default_str();
  cmd->add_option("--start", o.start_file,
                  "JSON array of start poses [{nodeId, x, y, theta}], one per vehicle");
  cmd->add_option("--scenario", o.scenario_file,
                  "Scenario YAML: the vehicles start on its induction station (node F<fiducial>), "
                  "one per scenario robot unless --robots");
  cmd->add_option("--set", o.sets, "Override a scenario key (repeatable), as `serve --set`");
  cmd->add_option("--visualization-interval", o.visualization_interval,
                  "Seconds of wall time between visualization messages (0: off)")
      ->capture_default_str();
  cmd->add_option("--network-threads", o.network_threads,
                  "MQTT network threads shared by the vehicles (0: one per 250, at most 4)")
      ->capture_default_str();
  cmd->add_option("--protocol", o.protocol, "VDA 5050 version: 2.1.0 or 2.0.0")
      ->capture_default_str();
  cmd->add_option("--velocity", o.velocity, "Driving speed, m/s")->capture_default_str();
  cmd->add_option("--speed", o.speed, "Simulated seconds per wall second")->capture_default_str();
  cmd->add_option("--state-interval", o.state_interval,
                  "Seconds of wall time between states (plus one on every change)")
      ->capture_default_str();
  cmd->add_option("--pickers", o.pickers,
                  "master: only the master's fleetpick.trigger instant action ends a "
                  "waitForTrigger (serve's pickers confirm); sim: the vehicle's own simulated "
                  "pickers do (a robot with its own screen)")
      ->capture_default_str();
  cmd->add_option("--pick-time", o.pick_time, "Mean simulated picker time, seconds (exponential)")
      ->capture_default_str();
  cmd->add_option("--seed", o.seed, "Seed of the pickers' random streams")->capture_default_str();
  cmd->add_option("--duration", o.duration,
                  "Stop after this many wall seconds (0: at SIGINT/SIGTERM)")
      ->capture_default_str();
  cmd->add_option("--drop-robot", o.drop_robot,
                  "SERIAL@SECONDS: the vehicle goes silent (stays connected) at that sim time");
  cmd->add_option("--kill-connection", o.kill_connection,
                  "SERIAL@SECONDS[+DOWN]: cut its connection at that sim time (the broker sends "
                  "its last will); back after DOWN sim seconds if given");
  cmd->add_option("--garbage-publisher", o.garbage_publisher,
                  "SERIAL: that vehicle also publishes garbage on its state topic");
  cmd->add_flag("--verbose", o.verbose, "Print every vehicle event");
  cmd->callback([&o, &exit_code] { exit_code.value = run_agv_sim(o); });
}

}  // namespace fleetpick::cli
