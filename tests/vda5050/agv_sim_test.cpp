// `fleetpick vda5050 broker-config` and `fleetpick agv-sim` as processes
// against a mosquitto started here with the generated configuration
// (password_file, acl_file), driven by a small master written with the
// vda5050 library:
//   - the ACL refuses a vehicle publishing on another vehicle's topic;
//   - a vehicle completes an order with a waitForTrigger (simulated picker),
//     the next leg released by an order update;
//   - a skip as the protocol sequence: cancelOrder, the state that confirms
//     it, a new order; the master triggers the picks (--pickers master);
//   - --kill-connection fires the last will, the vehicle comes back;
//   - a garbage publisher's messages are rejected, its valid states still
//     tracked;
//   - every message on the wire, both directions, validates against the
//     official 2.1.0 schemas.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "fleetpick/vda5050/broker_config.h"
#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/mqtt_client.h"
#include "fleetpick/vda5050/order_builder.h"
#include "fleetpick/vda5050/state_tracker.h"
#include "fleetpick/vda5050/topics.h"
#include "vda5050/broker.h"
#include "vda5050/child_process.h"
#include "vda5050/samples.h"
#include "vda5050/validator.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;
using testing::make_stop;
using testing::TestBroker;

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A site: broker-config output in a temp dir and mosquitto running it.
struct Site {
  std::filesystem::path dir;
  BrokerSite creds;
  std::unique_ptr<TestBroker> broker;
  std::string config_output;

  static std::unique_ptr<Site> make(int robots) {
    auto s = std::make_unique<Site>();
    s->dir = testing::make_temp_dir("fleetpick-site");
    for (int attempt = 0; attempt < 5 && !s->broker; ++attempt) {
      const int port = testing::free_loopback_port();
      auto p = ChildProcess::start(
          FLEETPICK_BIN,
          {"vda5050", "broker-config", "--robots", std::to_string(robots), "--manufacturer", "acme",
           "--out", s->dir.string(), "--bind", "127.0.0.1", "--port", std::to_string(port)});
      if (!p.ok()) return nullptr;
      const int status = (*p)->wait_exit(30s);
      s->config_output = (*p)->output();
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return nullptr;
      auto b = TestBroker::start_with_conf(s->dir / "mosquitto.conf", port);
      if (b.ok()) s->broker = std::move(*b);
    }
    if (!s->broker) return nullptr;
    auto c = parse_credentials_json(read_text(s->dir / "credentials.json"), "credentials.json");
    if (!c.ok()) return nullptr;
    s->creds = *c;
    return s;
  }
  ~Site() {
    broker.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  MqttOptions options(const std::string& id, const Credential& c) const {
    MqttOptions o;
    o.port = broker->port();
    o.client_id = id;
    o.username = c.username;
    o.password = c.password;
    return o;
  }
};

// The test's master control: every received message kept; waits by
// condition with a deadline.
class Master {
 public:
  explicit Master(const Site& site) {
    auto c = MqttClient::create(site.options("master", site.creds.master),
                                [this](MqttMessage m) { on_message(std::move(m)); });
    if (c.ok()) client_ = std::move(*c);
  }
  bool ok() const { return client_ != nullptr; }
  MqttClient& client() { return *client_; }

  void subscribe_all() {
    for (Topic t : {Topic::kState, Topic::kConnection, Topic::kFactsheet})
      (void)client_->subscribe(topic_filter(t, "acme"), delivery_for(t).qos);
  }

  // Sends with the spec's delivery and keeps a copy for validation.
  bool send(const std::string& serial, Topic t, nlohmann::json j) {
    const std::string topic = topic_string({"uagv", "v2", "acme", serial, t});
    std::lock_guard lock(mu_);
    Header h = stamp(serial).next(t);
    j["headerId"] = h.header_id;
    j["timestamp"] = h.timestamp;
    j["version"] = h.version;
    j["manufacturer"] = h.manufacturer;
    j["serialNumber"] = h.serial_number;
    sent_.push_back({topic, j.dump(), 0, false});
    return client_->publish(topic, j.dump(), delivery_for(t).qos, delivery_for(t).retain).ok();
  }
  bool send_order(const std::string& serial, const Order& o) {
    tracker(serial).expect_order(o.order_id, o.order_update_id);
    return send(serial, Topic::kOrder, to_json(o));
  }
  bool send_instant(const std::string& serial, std::vector<Action> actions) {
    InstantActions ia;
    ia.actions = std::move(actions);
    return send(serial, Topic::kInstantActions, to_json(ia));
  }

  // Waits until pred() (called under the lock) holds.
  template <typename Pred>
  bool wait(Pred pred, std::chrono::milliseconds timeout = 30s) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return pred(); });
  }

  // All under mu_ (call from wait predicates or with lock()).
  StateTracker& tracker(const std::string& serial) { return trackers_[serial]; }
  std::vector<TrackerEvent>& events(const std::string& serial) { return events_[serial]; }
  std::vector<std::string>& connection(const std::string& serial) { return connection_[serial]; }
  size_t factsheets(const std::string& serial) { return factsheets_[serial]; }
  size_t rejected() const { return rejected_; }
  std::unique_lock<std::mutex> lock() { return std::unique_lock(mu_); }

  bool action_is(const std::string& serial, const std::string& id, ActionStatus status) {
    const auto& last = trackers_[serial].last();
    if (!last) return false;
    for (const auto& a : last->action_states) {
      if (a.action_id == id) return a.action_status == status;
    }
    return false;
  }
  bool at_node(const std::string& serial, const std::string& node) {
    const auto& last = trackers_[serial].last();
    return last && last->last_node_id == node;
  }

  std::vector<MqttMessage> wire() {
    std::lock_guard lock(mu_);
    std::vector<MqttMessage> all = received_valid_;
    all.insert(all.end(), sent_.begin(), sent_.end());
    return all;
  }

 private:
  HeaderStamper& stamp(const std::string& serial) {
    auto it = stampers_.find(serial);
    if (it == stampers_.end())
      it = stampers_
               .emplace(serial, HeaderStamper("acme", serial, ProtocolVersion::kV2_1_0,
                                              system_wall_clock()))
               .first;
    return it->second;
  }

  void on_message(MqttMessage m) {
    std::lock_guard lock(mu_);
    auto addr = parse_topic(m.topic);
    if (!addr.ok()) {
      ++rejected_;
      return;
    }
    const std::string serial = addr->serial_number;
    bool valid = false;
    if (addr->topic == Topic::kState) {
      auto s = parse_state(m.payload);
      // The header must name the vehicle of the topic.
      if (s.ok() && s->header.serial_number == serial && s->header.manufacturer == "acme") {
        auto ev = trackers_[serial].fold(*s);
        events_[serial].insert(events_[serial].end(), ev.begin(), ev.end());
        valid = true;
      }
    } else if (addr->topic == Topic::kConnection) {
      auto c = parse_connection(m.payload);
      if (c.ok()) {
        connection_[serial].push_back(std::string(to_string(c->connection_state)));
        if (c->connection_state == ConnectionState::kOnline) trackers_[serial].resync();
        valid = true;
      }
    } else if (addr->topic == Topic::kFactsheet) {
      valid = parse_factsheet(m.payload).ok();
      if (valid) ++factsheets_[serial];
    }
    if (valid) {
      received_valid_.push_back(std::move(m));
    } else {
      ++rejected_;
    }
    cv_.notify_all();
  }

  std::unique_ptr<MqttClient> client_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, StateTracker> trackers_;
  std::map<std::string, std::vector<TrackerEvent>> events_;
  std::map<std::string, std::vector<std::string>> connection_;
  std::map<std::string, size_t> factsheets_;
  std::map<std::string, HeaderStamper> stampers_;
  std::vector<MqttMessage> received_valid_, sent_;
  size_t rejected_ = 0;
};

void write_starts(const std::filesystem::path& file, int n) {
  nlohmann::json j = nlohmann::json::array();
  for (int i = 0; i < n; ++i)
    j.push_back({{"nodeId", fmt::format("P{}", i + 1)}, {"x", 0.0}, {"y", 2.0 * i}});
  std::ofstream(file) << j.dump();
}

// P<i> (0, 2(i-1)) -> F12 (3, y) pick -> F40 (3, y+1) pick -> F41 (5, y+1).
OrderSpec spec_for(int i, const std::string& order_id) {
  const double y = 2.0 * (i - 1);
  OrderSpec s;
  s.order_id = order_id;
  s.map_id = "site";
  s.start.node_id = fmt::format("P{}", i);
  s.start.y = y;
  s.stops = {make_stop("F12", 3, y, 0, true, order_id + "-L1", "line L1"),
             make_stop("F40", 3, y + 1, 0, true, order_id + "-L2", "line L2"),
             make_stop("F41", 5, y + 1, 0, false, "", "induction")};
  return s;
}

TEST(BrokerConfig, WritesSecretsPrivatelyAndTheAclRefusesForeignTopics) {
  auto site = Site::make(3);
  ASSERT_TRUE(site) << "broker-config or mosquitto failed";
  EXPECT_NE(site->config_output.find("3 vehicles amr-001..amr-003"), std::string::npos)
      << site->config_output;
  for (const char* secret : {"password_file", "credentials.json"}) {
    struct stat st {};
    ASSERT_EQ(::stat((site->dir / secret).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u) << secret;
  }
  ASSERT_EQ(site->creds.vehicles.size(), 3u);

  Master master(*site);
  ASSERT_TRUE(master.ok());
  master.subscribe_all();
  ASSERT_TRUE(master.client().wait_subscribed(10s)) << "master could not log in";

  auto v2 = MqttClient::create(site->options("v2", site->creds.vehicles[1]));
  ASSERT_TRUE(v2.ok());
  ASSERT_TRUE((*v2)->wait_connects(1, 10s)) << "amr-002 could not log in";
  // amr-002 poses as amr-001 first, then publishes on its own topic; QoS 0
  // on one connection keeps the order, so once its own arrives the spoof
  // would have arrived before it.
  const State spoof = testing::sample_state();
  nlohmann::json j = to_json(spoof);
  j["serialNumber"] = "amr-001";
  j["manufacturer"] = "acme";
  bool own_arrived = false;
  for (int i = 0; i < 50 && !own_arrived; ++i) {
    j["headerId"] = 100 + i;
    j["serialNumber"] = "amr-001";
    ASSERT_TRUE((*v2)->publish("uagv/v2/acme/amr-001/state", j.dump(), 0, false));
    j["serialNumber"] = "amr-002";
    ASSERT_TRUE((*v2)->publish("uagv/v2/acme/amr-002/state", j.dump(), 0, false));
    own_arrived = master.wait([&] { return master.tracker("amr-002").last().has_value(); }, 200ms);
  }
  ASSERT_TRUE(own_arrived) << "amr-002's own state never reached the master";
  auto lock = master.lock();
  EXPECT_FALSE(master.tracker("amr-001").last().has_value())
      << "the ACL let amr-002 publish on amr-001's state topic";
  lock.unlock();

  // A wrong password and an anonymous client never get in.
  Credential wrong = site->creds.vehicles[0];
  wrong.password = "not-the-password";
  auto bad = MqttClient::create(site->options("bad", wrong));
  auto anon = MqttClient::create(site->options("anon", Credential{}));
  ASSERT_TRUE(bad.ok() && anon.ok());
  EXPECT_FALSE((*bad)->wait_connected(1500ms));
  EXPECT_FALSE((*anon)->wait_connected(100ms));
}

// A broker nobody listens on: the vehicles never connect, and agv-sim says
// so and fails instead of reporting "done" with nothing sent.
TEST(AgvSim, ABrokerItNeverReachesIsAnErrorNamingIt) {
  auto b = TestBroker::start();
  ASSERT_TRUE(b.ok()) << b.error().message;
  const int port = (*b)->port();
  (*b)->stop(SIGTERM);  // the port is free now: connections are refused
  auto sim = ChildProcess::start(
      FLEETPICK_BIN, {"agv-sim", "--broker", "127.0.0.1:" + std::to_string(port), "--robots", "2",
                      "--duration", "1"});
  ASSERT_TRUE(sim.ok());
  const int status = (*sim)->wait_exit(30s);
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 1) << (*sim)->output();
  EXPECT_NE((*sim)->output().find("agv-sim: error: 2 of 2 vehicles never connected to the broker "
                                  "127.0.0.1:" +
                                  std::to_string(port)),
            std::string::npos)
      << (*sim)->output();
}

TEST(AgvSim, CompletesAnOrderWithWaitForTriggerAndSurvivesFaults) {
  auto site = Site::make(3);
  ASSERT_TRUE(site);
  Master master(*site);
  ASSERT_TRUE(master.ok());
  master.subscribe_all();
  ASSERT_TRUE(master.client().wait_subscribed(10s));
  write_starts(site->dir / "starts.json", 3);
  auto sim =
      ChildProcess::start(FLEETPICK_BIN, {"agv-sim",
                                          "--broker",
                                          "127.0.0.1:" + std::to_string(site->broker->port()),
                                          "--credentials",
                                          (site->dir / "credentials.json").string(),
                                          "--start",
                                          (site->dir / "starts.json").string(),
                                          "--speed",
                                          "10",
                                          "--velocity",
                                          "1.5",
                                          "--pick-time",
                                          "2",
                                          "--pickers",
                                          "sim",  // the vehicle's own pickers trigger
                                          "--state-interval",
                                          "0.2",
                                          "--map-id",
                                          "site",
                                          "--kill-connection",
                                          "amr-002@5+10",
                                          "--garbage-publisher",
                                          "amr-003",
                                          "--verbose"});
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE((*sim)->wait_for_output("agv-sim: 3 vehicles online", 20s)) << (*sim)->output();

  // ONLINE (retained) and a factsheet from each, and a first state.
  ASSERT_TRUE(master.wait([&] {
    for (const char* s : {"amr-001", "amr-002", "amr-003"}) {
      if (master.connection(s).empty() || master.connection(s).front() != "ONLINE") return false;
      if (master.factsheets(s) == 0 || !master.tracker(s).last()) return false;
    }
    return true;
  })) << (*sim)->output();

  // amr-001: the order, base up to the first pick.
  Order order = build_order(spec_for(1, "S1")).value();
  ASSERT_TRUE(master.send_order("amr-001", order));
  ASSERT_TRUE(master.wait([&] {
    for (const auto& e : master.events("amr-001")) {
      if (const auto* a = std::get_if<OrderAccepted>(&e); a && a->order_id == "S1") return true;
    }
    return false;
  })) << (*sim)->output();
  // The simulated picker confirms S1-L1; the vehicle stays on F12 (the
  // decision point) until the master releases the next leg.
  ASSERT_TRUE(master.wait([&] {
    return master.at_node("amr-001", "F12") &&
           master.action_is("amr-001", "S1-L1", ActionStatus::kFinished);
  })) << (*sim)->output();
  {
    auto lock = master.lock();
    EXPECT_FALSE(master.tracker("amr-001").last()->driving);
  }
  const OrderSpec s1 = spec_for(1, "S1");
  Order update =
      build_update(order, std::vector<Stop>(s1.stops.begin() + 1, s1.stops.end())).value();
  ASSERT_TRUE(master.send_order("amr-001", update));
  ASSERT_TRUE(master.wait([&] {
    return master.action_is("amr-001", "S1-L2", ActionStatus::kFinished);
  })) << (*sim)->output();
  order = update;
  update = build_update(order, {make_stop("F41", 5, 1, 0, false, "", "induction")}).value();
  ASSERT_TRUE(master.send_order("amr-001", update));
  ASSERT_TRUE(master.wait([&] { return master.at_node("amr-001", "F41"); })) << (*sim)->output();
  {
    auto lock = master.lock();
    std::vector<std::string> reached;
    for (const auto& e : master.events("amr-001")) {
      if (const auto* n = std::get_if<NodeReached>(&e); n && n->order_id == "S1")
        reached.push_back(n->node_id);
    }
    EXPECT_EQ(reached, (std::vector<std::string>{"P1", "F12", "F40", "F41"}));
  }

  // amr-002's connection was cut at sim 5 s: the will, then back at 15 s.
  ASSERT_TRUE(master.wait([&] {
    const auto& c = master.connection("amr-002");
    return std::find(c.begin(), c.end(), "CONNECTIONBROKEN") != c.end() && c.back() == "ONLINE";
  })) << (*sim)->output();

  // amr-003's garbage is rejected; its real states still come through.
  ASSERT_TRUE(master.wait([&] {
    return master.rejected() >= 3 && master.tracker("amr-003").folded() >= 3;
  })) << (*sim)->output();

  (*sim)->terminate();
  EXPECT_NE((*sim)->output().find("agv-sim: done: 3 vehicles"), std::string::npos)
      << (*sim)->output();
  // The clean shutdown sends OFFLINE, not the will.
  ASSERT_TRUE(master.wait([&] { return master.connection("amr-001").back() == "OFFLINE"; }, 10s));

  const auto v = testing::validate_messages(master.wire(), site->dir);
  EXPECT_EQ(v.exit_code, 0) << v.output;
  std::printf("%s", v.output.c_str());
}

TEST(AgvSim, ASkipIsCancelThenANewOrderAndTheMasterTriggers) {
  auto site = Site::make(1);
  ASSERT_TRUE(site);
  Master master(*site);
  ASSERT_TRUE(master.ok());
  master.subscribe_all();
  ASSERT_TRUE(master.client().wait_subscribed(10s));
  write_starts(site->dir / "starts.json", 1);
  auto sim = ChildProcess::start(
      FLEETPICK_BIN, {"agv-sim", "--broker", "127.0.0.1:" + std::to_string(site->broker->port()),
                      "--credentials", (site->dir / "credentials.json").string(), "--start",
                      (site->dir / "starts.json").string(), "--speed", "10", "--velocity", "1.5",
                      "--pickers", "master", "--state-interval", "0.2", "--verbose"});
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE((*sim)->wait_for_output("agv-sim: 1 vehicles online", 20s)) << (*sim)->output();
  ASSERT_TRUE(master.wait([&] { return master.tracker("amr-001").last().has_value(); }));

  const Order order = build_order(spec_for(1, "S2")).value();
  ASSERT_TRUE(master.send_order("amr-001", order));
  // The vehicle waits at F12; no picker comes (the dwell timer runs out):
  // skip. 1) cancelOrder.
  ASSERT_TRUE(master.wait([&] {
    return master.action_is("amr-001", "S2-L1", ActionStatus::kRunning);
  })) << (*sim)->output();
  ASSERT_TRUE(master.send_instant("amr-001", {cancel_order("cancel-S2")}));
  // 2) The state that confirms it: cancelOrder FINISHED, the wait FAILED,
  // no nodes left.
  ASSERT_TRUE(master.wait([&] {
    const auto& last = master.tracker("amr-001").last();
    return master.action_is("amr-001", "cancel-S2", ActionStatus::kFinished) &&
           master.action_is("amr-001", "S2-L1", ActionStatus::kFailed) && last &&
           last->node_states.empty();
  })) << (*sim)->output();
  // 3) A new order from where it stands, the skipped line last.
  OrderSpec next;
  next.order_id = "S2.1";
  next.map_id = "site";
  next.start = {"F12", 3, 0, 0};
  next.stops = {make_stop("F40", 3, 1, 0, true, "S2.1-L2", ""),
                make_stop("F12", 3, 0, 0, true, "S2.1-L1", "skipped line L1, again")};
  const Order again = build_order(next).value();
  ASSERT_TRUE(master.send_order("amr-001", again));
  // The master is the picker here: it triggers each wait when it runs.
  ASSERT_TRUE(master.wait([&] {
    return master.action_is("amr-001", "S2.1-L2", ActionStatus::kRunning);
  })) << (*sim)->output();
  ASSERT_TRUE(master.send_instant("amr-001", {trigger_action("t-1", "S2.1-L2")}));
  ASSERT_TRUE(
      master.wait([&] { return master.action_is("amr-001", "S2.1-L2", ActionStatus::kFinished); }));
  Order release =
      build_update(again, {make_stop("F12", 3, 0, 0, true, "S2.1-L1", "skipped line L1, again")})
          .value();
  ASSERT_TRUE(master.send_order("amr-001", release));
  ASSERT_TRUE(master.wait([&] {
    return master.action_is("amr-001", "S2.1-L1", ActionStatus::kRunning);
  })) << (*sim)->output();
  ASSERT_TRUE(master.send_instant("amr-001", {trigger_action("t-2", "S2.1-L1")}));
  ASSERT_TRUE(
      master.wait([&] { return master.action_is("amr-001", "S2.1-L1", ActionStatus::kFinished); }));
  {
    auto lock = master.lock();
    bool accepted = false;
    for (const auto& e : master.events("amr-001")) {
      if (const auto* a = std::get_if<OrderAccepted>(&e); a && a->order_id == "S2.1")
        accepted = true;
    }
    EXPECT_TRUE(accepted);
  }
  (*sim)->terminate();
  const auto v = testing::validate_messages(master.wire(), site->dir);
  EXPECT_EQ(v.exit_code, 0) << v.output;
}

}  // namespace
}  // namespace fleetpick::vda5050
