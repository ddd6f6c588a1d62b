// `fleetpick agv-sim --scenario` as a process against mosquitto:
//   - one vehicle per scenario robot (--set robots.count), serials amr-001..,
//     standing on the induction station: its fiducial's node id (F<id>) and
//     pose, as the master control names and places nodes;
//   - an order from that node is accepted, and its edge `length` (the grid
//     route) is what the vehicle reports driving;
//   - --visualization-interval: agvPosition + velocity on `visualization`,
//     headerId counting per topic, valid against the official 2.1.0 schema
//     (ajv, validate.mjs), as is every state it sent;
//   - the end-of-run summary's command latency counts every order and
//     instantActions message;
//   - errors name the option or scenario key.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "fleetpick/sim/scenario.h"
#include "fleetpick/site/site_model.h"
#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/mqtt_client.h"
#include "fleetpick/vda5050/order_builder.h"
#include "fleetpick/vda5050/topics.h"
#include "vda5050/broker.h"
#include "vda5050/child_process.h"
#include "vda5050/validator.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;
using testing::ChildProcess;

const std::string kScenario = FLEETPICK_SOURCE_DIR "/scenarios/small-site.yaml";

// Everything on uagv/#, kept; waits by condition with a deadline.
class Capture {
 public:
  explicit Capture(int port) {
    MqttOptions o;
    o.port = port;
    o.client_id = "capture";
    auto c = MqttClient::create(o, [this](MqttMessage m) {
      std::lock_guard lock(mu_);
      got_.push_back(std::move(m));
      cv_.notify_all();
    });
    if (c.ok()) client_ = std::move(*c);
  }
  bool ready() {
    return client_ && client_->subscribe("uagv/#", 0).ok() && client_->wait_subscribed(10s);
  }
  template <typename Pred>
  bool wait(Pred pred, std::chrono::milliseconds timeout = 20s) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return pred(got_); });
  }
  std::vector<MqttMessage> messages() {
    std::lock_guard lock(mu_);
    return got_;
  }
  MqttClient& client() { return *client_; }

 private:
  std::unique_ptr<MqttClient> client_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<MqttMessage> got_;
};

std::string topic_of(const std::string& serial, Topic t) {
  return topic_string({"uagv", "v2", "fleetpick", serial, t});
}

// The last state of `serial` satisfying pred, if any.
template <typename Pred>
std::optional<State> find_state(const std::vector<MqttMessage>& msgs, const std::string& serial,
                                Pred pred) {
  std::optional<State> found;
  for (const auto& m : msgs) {
    if (m.topic != topic_of(serial, Topic::kState)) continue;
    auto s = parse_state(m.payload);
    if (s.ok() && pred(*s)) found = *s;
  }
  return found;
}

TEST(AgvSimScenario, StartsOnTheInductionStationAndSendsVisualization) {
  // The expected start, from the same scenario and overrides.
  auto scenario = sim::resolve_scenario(kScenario, {"robots.count=3"});
  ASSERT_TRUE(scenario.ok()) << scenario.error().message;
  auto site = SiteModel::build(*scenario, 2);
  ASSERT_TRUE(site.ok()) << site.error().message;
  const size_t induction = (*site)->induction_site();
  const Fiducial& f = (*site)->warehouse().fiducials.all()[induction];
  const std::string start_node = fiducial_node_id(f.id.value);
  // Another site to drive to, whose grid route has corners (the most
  // detour among the sites), and the route's length to it.
  size_t other = induction;
  double detour = 0;
  for (size_t s = 0; s < (*site)->site_count(); ++s) {
    const Pose p = (*site)->warehouse().fiducials.all()[s].pose;
    const double d = (*site)->distance(induction, s) - std::hypot(p.x - f.pose.x, p.y - f.pose.y);
    if (s != induction && d > detour) {
      detour = d;
      other = s;
    }
  }
  ASSERT_NE(other, induction);
  const Fiducial& g = (*site)->warehouse().fiducials.all()[other];
  const double route = (*site)->distance(induction, other);

  auto broker = testing::TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  Capture capture((*broker)->port());
  ASSERT_TRUE(capture.ready());
  auto sim = ChildProcess::start(
      FLEETPICK_BIN,
      {"agv-sim", "--broker", fmt::format("127.0.0.1:{}", (*broker)->port()), "--scenario",
       kScenario, "--set", "robots.count=3", "--pickers", "master", "--velocity", "2", "--speed",
       "5", "--state-interval", "0.2", "--visualization-interval", "0.1"});
  ASSERT_TRUE(sim.ok());
  ASSERT_TRUE((*sim)->wait_for_output("agv-sim: 3 vehicles online", 30s)) << (*sim)->output();

  // Every vehicle reports the induction node and its pose.
  for (const std::string serial : {"amr-001", "amr-002", "amr-003"}) {
    ASSERT_TRUE(capture.wait([&](const std::vector<MqttMessage>& msgs) {
      return find_state(msgs, serial, [](const State&) { return true; }).has_value();
    })) << serial;
    const State s = *find_state(capture.messages(), serial, [](const State&) { return true; });
    EXPECT_EQ(s.last_node_id, start_node) << serial;
    EXPECT_NEAR(s.agv_position->x, f.pose.x, 1e-9) << serial;
    EXPECT_NEAR(s.agv_position->y, f.pose.y, 1e-9) << serial;
    EXPECT_NEAR(s.agv_position->theta, f.pose.yaw(), 1e-9) << serial;
  }
  EXPECT_EQ(find_state(capture.messages(), "amr-004", [](const State&) { return true; }),
            std::nullopt);

  // An order from the induction node, with the grid route's length.
  MqttOptions mo;
  mo.port = (*broker)->port();
  mo.client_id = "master";
  auto master = MqttClient::create(mo);
  ASSERT_TRUE(master.ok());
  ASSERT_TRUE((*master)->wait_connected(10s));
  HeaderStamper stamp("fleetpick", "amr-001", ProtocolVersion::kV2_1_0, system_wall_clock());
  OrderSpec spec;
  spec.order_id = "S1";
  spec.map_id = "site";
  spec.start = {start_node, f.pose.x, f.pose.y, f.pose.yaw()};
  Stop stop;
  stop.at = {fiducial_node_id(g.id.value), g.pose.x, g.pose.y, g.pose.yaw()};
  stop.length = route;
  spec.stops = {stop};
  Order order = build_order(spec).value();
  ASSERT_TRUE(order.edges.size() == 1 && order.edges[0].length.has_value());
  EXPECT_DOUBLE_EQ(*order.edges[0].length, route);
  order.header = stamp.next(Topic::kOrder);
  ASSERT_TRUE(
      (*master)->publish(topic_of("amr-001", Topic::kOrder), to_json(order).dump(), 0, false));
  ASSERT_TRUE(capture.wait(
      [&](const std::vector<MqttMessage>& msgs) {
        return find_state(msgs, "amr-001",
                          [&](const State& s) {
                            return s.order_id == "S1" && s.last_node_id == stop.at.node_id;
                          })
            .has_value();
      },
      30s))
      << (*sim)->output();
  // On the way it counted the route's length, not the straight line (a
  // state every 2 m of sim driving: 0.2 s wall x 5 x 2 m/s).
  double furthest = 0;
  for (const auto& m : capture.messages()) {
    if (m.topic != topic_of("amr-001", Topic::kState)) continue;
    auto s = parse_state(m.payload);
    if (s.ok() && s->order_id == "S1" && s->last_node_id == start_node)
      furthest = std::max(furthest, s->distance_since_last_node.value_or(0));
  }
  const double straight = std::hypot(g.pose.x - f.pose.x, g.pose.y - f.pose.y);
  std::printf("route %s -> %s: %.2f m (straight %.2f m), furthest reported %.2f m\n",
              start_node.c_str(), stop.at.node_id.c_str(), route, straight, furthest);
  ASSERT_GT(route, straight + 0.5) << "pick sites with a cornered route";
  EXPECT_GT(furthest, straight) << "route " << route << " straight " << straight;
  EXPECT_LE(furthest, route + 1e-6);
  InstantActions ia;
  ia.header = stamp.next(Topic::kInstantActions);
  ia.actions = {simple_instant("stateRequest", "s1")};
  ASSERT_TRUE((*master)->publish(topic_of("amr-001", Topic::kInstantActions), to_json(ia).dump(), 0,
                                 false));

  // Visualization: several from each vehicle, headerIds 0, 1, 2, ...
  ASSERT_TRUE(capture.wait([&](const std::vector<MqttMessage>& msgs) {
    int n = 0;
    for (const auto& m : msgs) n += m.topic == topic_of("amr-003", Topic::kVisualization) ? 1 : 0;
    return n >= 3;
  }));
  std::vector<uint32_t> ids;
  for (const auto& m : capture.messages()) {
    if (m.topic != topic_of("amr-002", Topic::kVisualization)) continue;
    EXPECT_FALSE(m.retained);
    auto v = parse_visualization(m.payload);
    ASSERT_TRUE(v.ok()) << v.error().message;
    ASSERT_TRUE(v->agv_position.has_value());
    ASSERT_TRUE(v->velocity.has_value());
    EXPECT_NEAR(v->agv_position->x, f.pose.x, 1e-9);
    ids.push_back(v->header.header_id);
  }
  ASSERT_GE(ids.size(), 2u);
  for (size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(ids[i], i);

  // The summary counts both commands.
  ASSERT_TRUE(capture.wait([&](const std::vector<MqttMessage>& msgs) {
    return find_state(msgs, "amr-001",
                      [](const State& s) {
                        for (const auto& a : s.action_states)
                          if (a.action_id == "s1") return true;
                        return false;
                      })
        .has_value();
  }));
  const int status = (*sim)->terminate();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << (*sim)->output();
  EXPECT_NE((*sim)->output().find("agv-sim: command latency p50 "), std::string::npos)
      << (*sim)->output();
  EXPECT_NE((*sim)->output().find("(n=2)"), std::string::npos) << (*sim)->output();

  // What agv-sim sent (state, visualization, connection, factsheet) is
  // valid against the official schemas.
  std::vector<MqttMessage> sent;
  size_t visualizations = 0;
  for (const auto& m : capture.messages()) {
    auto t = parse_topic(m.topic);
    if (!t.ok() || t->topic == Topic::kOrder || t->topic == Topic::kInstantActions) continue;
    visualizations += t->topic == Topic::kVisualization ? 1 : 0;
    sent.push_back(m);
  }
  EXPECT_GE(visualizations, 9u);
  const auto v = testing::validate_messages(sent, (*broker)->dir());
  EXPECT_EQ(v.exit_code, 0) << v.output;
  EXPECT_NE(v.output.find(fmt::format("validated {} messages, 0 violations", sent.size())),
            std::string::npos)
      << v.output;
}

TEST(AgvSimScenario, ErrorsNameTheOptionOrKey) {
  const auto run = [](std::vector<std::string> args) {
    args.insert(args.begin(), "agv-sim");
    auto p = ChildProcess::start(FLEETPICK_BIN, args);
    if (!p.ok()) return std::pair<int, std::string>{-1, ""};
    const int status = (*p)->wait_exit(30s);
    return std::pair<int, std::string>{WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                                       (*p)->output()};
  };
  const std::pair<std::vector<std::string>, std::string> cases[] = {
      {{"--scenario", "/no/such/scenario.yaml"}, "--scenario /no/such/scenario.yaml"},
      {{"--scenario", kScenario, "--set", "robots.count=many"}, "robots.count"},
      {{"--scenario", kScenario, "--start", "/tmp/starts.json"}, "--start"},
      {{"--robots", "1", "--visualization-interval", "-1"}, "--visualization-interval"},
      {{"--robots", "1", "--network-threads", "99"}, "--network-threads"},
  };
  for (const auto& [args, needle] : cases) {
    const auto [code, out] = run(args);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find(needle), std::string::npos) << needle << " in: " << out;
  }
}

}  // namespace
}  // namespace fleetpick::vda5050
