// The VDA 5050 master (src/fleetpick/master) in process, against a real
// mosquitto (tests/vda5050/broker.h), with a vehicle the test plays by hand:
// it publishes exactly the connection and state messages a case needs and
// reads what the master sends. Site time is the test's: poll(now) is called
// with chosen times, so timeouts are checked without waiting for them.
//
// Covers what the end-to-end test (tests/vda5050/serve_vda_test.cpp) cannot
// provoke with agv-sim: a FATAL error and its clearing, a silent robot, a
// state naming an unknown robot or node, a foreign order, and the first
// order's shape.
#include "fleetpick/master/master.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <variant>

#include "fleetpick/sim/scenario.h"
#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/order_builder.h"
#include "vda5050/broker.h"

namespace fleetpick::master {
namespace {

namespace ctl = fleetpick::controller;
namespace v5 = fleetpick::vda5050;
using namespace std::chrono_literals;

sim::Scenario small_scenario() {
  sim::Scenario s = sim::default_scenario();
  s.layout.generate.aisles = 4;
  s.layout.generate.bays_per_side = 6;
  s.layout.generate.packing_stations = 2;  // the horizon names the chosen one
  s.robots.count = 2;
  return s;
}

// The master and a hand-played vehicle amr-001 (robot 0).
class MasterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto b = v5::testing::TestBroker::start();
    ASSERT_TRUE(b.ok()) << b.error().message;
    broker_ = std::move(b).value();
    scenario_ = small_scenario();
    auto built = SiteModel::build(scenario_, 1);
    ASSERT_TRUE(built.ok());
    site_ = std::move(built).value();
    MasterOptions o;
    o.mqtt.port = broker_->port();
    o.serials = default_serials(2);
    o.state_timeout = 1'000ms;
    o.resend_after = resend_after_;
    o.run_id = "run1";
    auto m = Master::create(*site_, o, logger_);
    ASSERT_TRUE(m.ok()) << m.error().message;
    master_ = std::move(m).value();
    master_->set_notify([this] {
      std::lock_guard lock(mu_);
      ++notified_;
      cv_.notify_all();
    });
    v5::MqttOptions vo;
    vo.port = broker_->port();
    vo.client_id = "hand-vehicle";
    auto c = v5::MqttClient::create(vo);
    ASSERT_TRUE(c.ok());
    vehicle_ = std::move(c).value();
    ASSERT_TRUE(vehicle_->subscribe("uagv/v2/fleetpick/amr-001/#", 0).ok());
    ASSERT_TRUE(vehicle_->wait_subscribed(10s));
    ASSERT_TRUE(wait_master_subscribed());
  }

  // Until the master's SUBACKs: a vehicle's first message, whatever its
  // topic, then reaches it.
  bool wait_master_subscribed() { return master_->wait_subscribed(10s); }

  // Publishes, waits until the master is notified (it is, when its queue
  // turns non-empty: every deliver ends with a poll that empties it), then
  // polls at site time `now` and returns the reports.
  std::vector<live::TimedEvent> deliver(const std::string& topic, const std::string& payload,
                                        int qos, Millis now, bool retain = false) {
    uint64_t before;
    {
      std::lock_guard lock(mu_);
      before = notified_;
    }
    EXPECT_TRUE(vehicle_->publish(topic, payload, qos, retain).ok());
    EXPECT_TRUE(vehicle_->flush(10s));
    {
      std::unique_lock lock(mu_);
      EXPECT_TRUE(cv_.wait_for(lock, 10s, [&] { return notified_ > before; }))
          << "the master never heard of " << topic;
    }
    return master_->poll(now);
  }
  v5::State state(uint32_t header_id, const std::string& node) {
    v5::State s;
    s.header = stamp_.next(v5::Topic::kState);
    s.header.header_id = header_id;
    s.last_node_id = node;
    const size_t at = site_->induction_site();
    s.agv_position = v5::AgvPosition{site_->point(at).x, site_->point(at).y, 0, "site", true, {}};
    return s;
  }
  std::vector<live::TimedEvent> send_state(const v5::State& s, Millis now,
                                           const std::string& serial = "amr-001") {
    return deliver("uagv/v2/fleetpick/" + serial + "/state", v5::to_json(s).dump(), 0, now);
  }
  std::vector<live::TimedEvent> send_online(Millis now) {
    v5::Connection c;
    c.header = stamp_.next(v5::Topic::kConnection);
    // Retained, as VDA 5050 has vehicles publish it.
    return deliver("uagv/v2/fleetpick/amr-001/connection", v5::to_json(c).dump(), 1, now,
                   /*retain=*/true);
  }
  std::string induction_node() const {
    return v5::fiducial_node_id(site_->fiducial(site_->induction_site()).value);
  }
  template <typename E>
  static int count(const std::vector<live::TimedEvent>& events) {
    int n = 0;
    for (const auto& e : events) n += std::holds_alternative<E>(e.event) ? 1 : 0;
    return n;
  }
  // The next order the vehicle receives (other topics skipped), or none
  // within 10 s of each message.
  std::optional<v5::MqttMessage> next_order() {
    while (auto m = vehicle_->pop(10s))
      if (m->topic.ends_with("/order")) return m;
    return std::nullopt;
  }
  bool listed_out(RobotId robot) {
    for (RobotId r : master_->out_of_service())
      if (r == robot) return true;
    return false;
  }

  std::chrono::milliseconds resend_after_{1'000};
  spdlog::logger logger_{"master-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  std::unique_ptr<v5::testing::TestBroker> broker_;
  sim::Scenario scenario_;
  std::unique_ptr<SiteModel> site_;
  std::unique_ptr<Master> master_;
  std::unique_ptr<v5::MqttClient> vehicle_;
  v5::HeaderStamper stamp_{"fleetpick", "amr-001", v5::ProtocolVersion::kV2_1_0,
                           v5::system_wall_clock()};
  std::mutex mu_;
  std::condition_variable cv_;
  uint64_t notified_ = 0;
};

// The broker link is logged: unreachable from the start (a broker down or
// mistyped is otherwise silent), connected once it is up, lost when it goes.
TEST(MasterBrokerLink, AnUnreachableBrokerIsLoggedAndSoIsItsComingAndGoing) {
  auto b = v5::testing::TestBroker::start();
  ASSERT_TRUE(b.ok()) << b.error().message;
  const std::unique_ptr<v5::testing::TestBroker> broker = std::move(b).value();
  broker->stop(SIGTERM);
  sim::Scenario scenario = small_scenario();
  auto built = SiteModel::build(scenario, 1);
  ASSERT_TRUE(built.ok());
  const auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(100);
  spdlog::logger logger{"master-link-test", sink};
  MasterOptions o;
  o.mqtt.port = broker->port();
  o.serials = default_serials(2);
  o.broker_unreachable_after = 0ms;
  auto m = Master::create(**built, o, logger);
  ASSERT_TRUE(m.ok()) << m.error().message;
  Master& master = **m;
  const auto logged = [&](const std::string& what) {
    for (const std::string& line : sink->last_formatted())
      if (line.find(what) != std::string::npos) return true;
    return false;
  };
  const std::string broker_name = "broker=127.0.0.1:" + std::to_string(broker->port());
  master.poll(Millis{0});
  EXPECT_TRUE(logged("event=vda_broker_unreachable " + broker_name)) << "nothing said";
  EXPECT_FALSE(logged("event=vda_broker_connected"));

  // Waits (bounded, on the master's own link) until it is `up`, then polls.
  const auto wait_link = [&](bool up) {
    std::mutex mu;
    std::condition_variable cv;
    std::unique_lock lock(mu);
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (master.broker_connected() != up && std::chrono::steady_clock::now() < deadline)
      cv.wait_for(lock, 20ms);
    master.poll(Millis{0});
    return master.broker_connected() == up;
  };
  ASSERT_TRUE(broker->restart().ok());
  ASSERT_TRUE(wait_link(true));
  EXPECT_TRUE(logged("event=vda_broker_connected " + broker_name));
  EXPECT_FALSE(logged("event=vda_broker_lost"));
  const auto unreachable_lines = [&] {
    int n = 0;
    for (const std::string& line : sink->last_formatted())
      n += line.find("event=vda_broker_unreachable") != std::string::npos ? 1 : 0;
    return n;
  };
  const int unreachable_before = unreachable_lines();
  broker->stop(SIGKILL);
  ASSERT_TRUE(wait_link(false));
  EXPECT_TRUE(logged("event=vda_broker_lost " + broker_name));
  // Lost after being up: unreachable after the grace again (0 here), not
  // only a minute later, as it once was.
  master.poll(Millis{0});
  EXPECT_GT(unreachable_lines(), unreachable_before);
}

TEST_F(MasterTest, EveryRobotStartsOutAndComesBackWithItsFirstState) {
  EXPECT_EQ(master_->out_of_service().size(), 2u) << "nobody is connected yet";
  (void)master_->poll(Millis{0});
  EXPECT_TRUE(send_online(Millis{50}).empty());
  const auto events = send_state(state(0, induction_node()), Millis{100});
  ASSERT_EQ(count<ctl::RobotBackInService>(events), 1);
  const auto& back = std::get<ctl::RobotBackInService>(events.front().event);
  EXPECT_EQ(back.robot, RobotId{0});
  ASSERT_TRUE(back.site.has_value());
  EXPECT_EQ(back.site->value, site_->induction_site());
  const auto link = master_->vehicle_link(RobotId{0});
  ASSERT_TRUE(link);
  EXPECT_EQ(link->connection, "online");
  EXPECT_TRUE(link->in_service);
  EXPECT_FALSE(master_->vehicle_link(RobotId{1})->in_service);
}

TEST_F(MasterTest, AFatalErrorTakesTheRobotOutUntilItClears) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(0, induction_node()), Millis{100})), 1);
  EXPECT_FALSE(listed_out(RobotId{0}));

  v5::State warn = state(1, induction_node());
  warn.errors.push_back({"lowBattery", {}, "12 %", v5::ErrorLevel::kWarning});
  (void)send_state(warn, Millis{200});
  EXPECT_FALSE(listed_out(RobotId{0})) << "a WARNING does not take it out";
  ASSERT_EQ(master_->vehicle_link(RobotId{0})->warnings.size(), 1u);
  EXPECT_EQ(master_->vehicle_link(RobotId{0})->warnings[0], "lowBattery: 12 %");

  v5::State fatal = state(2, induction_node());
  fatal.errors.push_back({"laserScannerFailure", {}, std::nullopt, v5::ErrorLevel::kFatal});
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(fatal, Millis{300})), 0);
  EXPECT_TRUE(listed_out(RobotId{0}));
  EXPECT_EQ(master_->vehicle_link(RobotId{0})->out_reason, "FATAL error: laserScannerFailure");
  EXPECT_TRUE(master_->vehicle_link(RobotId{0})->last_heard.has_value())
      << "when it was last heard of matters most while it is out";
  // A state older than the FATAL one (reordered) says nothing of now.
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(1, induction_node()), Millis{350})), 0);
  ASSERT_EQ(master_->vehicle_link(RobotId{0})->fatal.size(), 1u);
  // Cleared: back.
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(3, induction_node()), Millis{400})), 1);
}

TEST_F(MasterTest, ASilentRobotIsOutAfterTheTimeoutInSiteTime) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{500});
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(0, induction_node()), Millis{1'000})),
            1);
  (void)master_->poll(Millis{1'900});
  EXPECT_FALSE(listed_out(RobotId{0})) << "0.9 s of silence is within the 1 s timeout";
  ASSERT_TRUE(master_->next_report_time().has_value());
  EXPECT_LE(*master_->next_report_time(), Millis{2'001}) << "the site must wake for the timeout";
  (void)master_->poll(Millis{2'100});
  EXPECT_TRUE(listed_out(RobotId{0}));
  // Talking again brings it back.
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(1, induction_node()), Millis{2'200})),
            1);
}

TEST_F(MasterTest, UnknownRobotsNodesAndBadPayloadsAreCountedAndIgnored) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  EXPECT_TRUE(send_state(state(0, induction_node()), Millis{10}, "amr-777").empty());
  EXPECT_TRUE(send_state(state(0, "F999999"), Millis{20}).empty());
  EXPECT_TRUE(
      deliver("uagv/v2/fleetpick/amr-001/state", "{\"headerId\": 1, not json", 0, Millis{30})
          .empty());
  v5::State foreign = state(2, induction_node());
  foreign.header.serial_number = "amr-002";
  EXPECT_TRUE(send_state(foreign, Millis{40}).empty());
  const auto bad = master_->bad_messages();
  EXPECT_EQ(bad.at("unknown robot"), 1u);
  EXPECT_EQ(bad.at("unknown node"), 1u);
  EXPECT_EQ(bad.at("malformed state"), 1u);
  EXPECT_EQ(bad.at("header names another vehicle"), 1u);
  EXPECT_FALSE(master_->vehicle_link(RobotId{0})->in_service) << "nothing valid came from it";
}

TEST_F(MasterTest, TheFirstDriveIsAnOrderFromTheRobotsNodeWithARouteLengthAndAWait) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(0, induction_node()), Millis{100})), 1);
  // A pick stop some way off.
  const SiteId target{static_cast<uint32_t>(site_->site_count() / 2)};
  ASSERT_NE(target.value, site_->induction_site());
  master_->apply(Millis{100}, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
  master_->apply(Millis{100}, ctl::DriveTo{RobotId{0}, target, ctl::Destination::kStop});
  const std::optional<v5::MqttMessage> got = next_order();
  ASSERT_TRUE(got) << "no order reached the vehicle";
  auto order = v5::parse_order(got->payload);
  ASSERT_TRUE(order.ok()) << order.error().message;
  EXPECT_EQ(order->order_id, "amr-001-run1-T1");
  ASSERT_GE(order->nodes.size(), 2u);
  EXPECT_EQ(order->nodes[0].node_id, induction_node());
  EXPECT_FALSE(order->nodes[0].node_position->theta.has_value())
      << "the start node must not make the vehicle turn first";
  EXPECT_EQ(order->nodes[1].node_id, v5::fiducial_node_id(site_->fiducial(target.value).value));
  ASSERT_EQ(order->nodes[1].actions.size(), 1u);
  EXPECT_EQ(order->nodes[1].actions[0].action_type, "waitForTrigger");
  EXPECT_TRUE(order->nodes[1].released);
  ASSERT_TRUE(order->edges[0].length.has_value());
  EXPECT_DOUBLE_EQ(*order->edges[0].length, site_->distance(site_->induction_site(), target.value));
  // The state showing the robot on the target reports the arrival.
  v5::State there = state(1, order->nodes[1].node_id);
  there.order_id = order->order_id;
  there.last_node_sequence_id = order->nodes[1].sequence_id;
  const auto events = send_state(there, Millis{200});
  ASSERT_EQ(count<ctl::RobotArrived>(events), 1);
  EXPECT_EQ(std::get<ctl::RobotArrived>(events.front().event).site, target);
}

// Ids carry the run, so a restarted server never sends the ids a vehicle
// still holds from the last run; an order id of this run the master never
// sent, or one of an earlier run, is not ours.
TEST_F(MasterTest, OrdersOfAnotherRunOrNeverSentAreNotOurs) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(0, induction_node()), Millis{100})), 1);
  const SiteId target{static_cast<uint32_t>(site_->site_count() / 2)};
  master_->apply(Millis{100}, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
  master_->apply(Millis{100}, ctl::DriveTo{RobotId{0}, target, ctl::Destination::kStop});
  const auto got = next_order();
  ASSERT_TRUE(got);
  const auto order = v5::parse_order(got->payload);
  ASSERT_TRUE(order.ok());
  EXPECT_EQ(order->order_id, "amr-001-run1-T1");
  v5::State taken = state(1, induction_node());
  taken.order_id = order->order_id;
  (void)send_state(taken, Millis{200});
  EXPECT_FALSE(listed_out(RobotId{0}));
  v5::State invented = state(2, induction_node());
  invented.order_id = "amr-001-run1-T99";  // never sent: trip 1 is the last
  (void)send_state(invented, Millis{300});
  EXPECT_TRUE(listed_out(RobotId{0}));
  EXPECT_EQ(master_->bad_messages().at("unknown order"), 1u);
  EXPECT_EQ(master_->vehicle_link(RobotId{0})->out_reason,
            "it reports order 'amr-001-run1-T99', not ours (amr-001-run1-T1)");
}

TEST_F(MasterTest, ARobotOnAnotherMapIsOutUntilItIsOnOurs) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  // Its node is the other map's: not an unknown node of ours.
  v5::State elsewhere = state(0, "X77");
  elsewhere.agv_position->map_id = "othermap";
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(elsewhere, Millis{100})), 0);
  EXPECT_EQ(master_->vehicle_link(RobotId{0})->out_reason, "it reports map 'othermap', not 'site'");
  EXPECT_EQ(master_->bad_messages().count("unknown node"), 0u);
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(1, induction_node()), Millis{200})), 1);
  elsewhere = state(2, induction_node());
  elsewhere.agv_position->map_id = "othermap";
  (void)send_state(elsewhere, Millis{300});
  EXPECT_TRUE(listed_out(RobotId{0})) << "moved to another map while in service";
}

// A pick is a wait for a person: a vehicle without waitForTrigger would
// drive on at once.
TEST_F(MasterTest, AFactsheetWithoutWaitForTriggerKeepsTheRobotOut) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(0, induction_node()), Millis{100})), 1);
  v5::Factsheet sheet;
  sheet.header = stamp_.next(v5::Topic::kFactsheet);
  sheet.agv_actions.push_back({"startPause", {"INSTANT"}, std::nullopt});
  (void)deliver("uagv/v2/fleetpick/amr-001/factsheet", v5::to_json(sheet).dump(), 0, Millis{150});
  EXPECT_TRUE(listed_out(RobotId{0}));
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(1, induction_node()), Millis{200})), 0);
  EXPECT_EQ(master_->vehicle_link(RobotId{0})->out_reason,
            "its factsheet lists no waitForTrigger action: it cannot wait for a picker");
  sheet.header = stamp_.next(v5::Topic::kFactsheet);
  sheet.agv_actions.push_back({"waitForTrigger", {"NODE"}, std::nullopt});
  (void)deliver("uagv/v2/fleetpick/amr-001/factsheet", v5::to_json(sheet).dump(), 0, Millis{250});
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(2, induction_node()), Millis{300})), 1);
}

// Refused once, a robot is back with its next state; refused again in a
// row, it waits (2 s, 4 s, ...) instead of being sent order after order.
TEST_F(MasterTest, ARobotThatRefusesOrdersInARowWaitsLongerEachTime) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  uint32_t header = 0;
  Millis now{100};
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(header++, induction_node()), now)), 1);
  const SiteId target{static_cast<uint32_t>(site_->site_count() / 2)};
  const auto refuse = [&] {
    (void)master_->out_of_service();
    master_->apply(now, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
    master_->apply(now, ctl::DriveTo{RobotId{0}, target, ctl::Destination::kStop});
    const auto got = next_order();
    ASSERT_TRUE(got);
    v5::State refused = state(header++, induction_node());
    // A vehicle refusing an update still names the order (its id alone
    // is no sign that it took one).
    refused.order_id = v5::parse_order(got->payload)->order_id;
    refused.errors.push_back({"orderError", {}, "no route", v5::ErrorLevel::kWarning});
    now += Millis{100};
    (void)send_state(refused, now);
    EXPECT_TRUE(listed_out(RobotId{0}));
  };
  refuse();
  now += Millis{100};
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(header++, induction_node()), now)), 1)
      << "the first refusal: back at once";
  refuse();
  EXPECT_THAT(master_->vehicle_link(RobotId{0})->out_reason,
              ::testing::HasSubstr("(2 refusals in a row: back in 2 s at the earliest)"));
  now += Millis{100};
  EXPECT_EQ(count<ctl::RobotBackInService>(send_state(state(header++, induction_node()), now)), 0)
      << "the second in a row: not within 2 s";
}

TEST_F(MasterTest, AnOversizedMessageIsDroppedAsBad) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  v5::State big = state(0, induction_node());
  big.errors.push_back({std::string(1'100'000, 'x'), {}, std::nullopt, v5::ErrorLevel::kWarning});
  EXPECT_TRUE(send_state(big, Millis{100}).empty());
  EXPECT_EQ(master_->bad_messages().at("oversized message"), 1u);
  EXPECT_FALSE(master_->vehicle_link(RobotId{0})->in_service);
}

// Every command not seen taken is due again at once.
class MasterResendTest : public MasterTest {
 protected:
  void SetUp() override {
    resend_after_ = 0ms;
    MasterTest::SetUp();
  }
};

// A cancel the state lists as running is taken (the vehicle brakes to its
// next node): sending it again made agv-sim list it again and again.
TEST_F(MasterResendTest, ACancelTheStateListsIsNotSentAgain) {
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  uint32_t header = 0;
  ASSERT_EQ(
      count<ctl::RobotBackInService>(send_state(state(header++, induction_node()), Millis{100})),
      1);
  const SiteId target{static_cast<uint32_t>(site_->site_count() / 2)};
  master_->apply(Millis{100}, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
  master_->apply(Millis{100}, ctl::DriveTo{RobotId{0}, target, ctl::Destination::kStop});
  const auto got = next_order();
  ASSERT_TRUE(got);
  const std::string order_id = v5::parse_order(got->payload)->order_id;
  v5::State driving = state(header++, induction_node());
  driving.order_id = order_id;
  driving.driving = true;
  (void)send_state(driving, Millis{200});
  master_->apply(Millis{200}, ctl::LeaveStop{RobotId{0}, target, std::nullopt});
  std::string cancel_id;
  while (auto m = vehicle_->pop(10s)) {
    if (!m->topic.ends_with("/instantActions")) continue;
    const auto actions = v5::parse_instant_actions(m->payload);
    ASSERT_TRUE(actions.ok());
    cancel_id = actions->actions.at(0).action_id;
    break;
  }
  ASSERT_TRUE(cancel_id.starts_with("amr-001-run1-c")) << cancel_id;
  const uint64_t before = master_->resent();
  v5::State braking = state(header++, induction_node());
  braking.order_id = order_id;
  braking.driving = true;
  braking.action_states.push_back({cancel_id, "cancelOrder", v5::ActionStatus::kRunning, {}});
  (void)send_state(braking, Millis{300});
  EXPECT_EQ(master_->resent(), before) << "sent again while the state lists it running";
  v5::State unlisted = state(header++, induction_node());
  unlisted.order_id = order_id;
  unlisted.driving = false;
  (void)send_state(unlisted, Millis{400});
  EXPECT_GT(master_->resent(), before) << "a cancel the state does not list may be lost";
}

// With several packing stations the horizon after the pick stops ends at the
// one the controller chose for the tour (RoutePlan::packing), here the
// layout's second, not at the first.
TEST_F(MasterTest, TheHorizonEndsAtThePackingStationOfTheTour) {
  ASSERT_EQ(site_->packing_sites().size(), 2u);
  const SiteId chosen{static_cast<uint32_t>(site_->packing_sites()[1])};
  ASSERT_NE(chosen.value, site_->packing_site());
  const SiteId first{static_cast<uint32_t>(site_->site_count() / 2)};
  const SiteId second{static_cast<uint32_t>(site_->site_count() / 3)};
  master_->set_plan_source([=](RobotId) { return live::RoutePlan{{first, second}, chosen}; });
  (void)master_->out_of_service();
  (void)master_->poll(Millis{0});
  (void)send_online(Millis{50});
  ASSERT_EQ(count<ctl::RobotBackInService>(send_state(state(0, induction_node()), Millis{100})), 1);
  master_->apply(Millis{100}, ctl::LoadOrderSet{RobotId{0}, {OrderId{0}}});
  master_->apply(Millis{100}, ctl::DriveTo{RobotId{0}, first, ctl::Destination::kStop});
  const std::optional<v5::MqttMessage> got = next_order();
  ASSERT_TRUE(got) << "no order reached the vehicle";
  auto order = v5::parse_order(got->payload);
  ASSERT_TRUE(order.ok()) << order.error().message;
  std::vector<std::string> nodes;
  for (const auto& node : order->nodes) nodes.push_back(node.node_id);
  const auto node_of = [&](SiteId s) {
    return v5::fiducial_node_id(site_->fiducial(s.value).value);
  };
  ASSERT_EQ(nodes.size(), 4u) << "start, two pick stops, packing";
  EXPECT_EQ(nodes[1], node_of(first));
  EXPECT_EQ(nodes[2], node_of(second));
  EXPECT_EQ(nodes[3], node_of(chosen));
}

}  // namespace
}  // namespace fleetpick::master
