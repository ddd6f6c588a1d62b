// Every kind of message our codec produces validates against the official
// VDA 5050 2.1.0 JSON schemas (ajv through validate.mjs), both as built and
// as captured off a real broker; and the validator itself fails on a bad
// message (so a broken harness cannot pass).
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "fleetpick/vda5050/codec.h"
#include "fleetpick/vda5050/mqtt_client.h"
#include "fleetpick/vda5050/order_builder.h"
#include "fleetpick/vda5050/topics.h"
#include "vda5050/broker.h"
#include "vda5050/samples.h"
#include "vda5050/validator.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;

using testing::make_stop;

std::string topic(Topic t) { return topic_string({"uagv", "v2", "acme", "amr-1", t}); }

// One of each kind, with optional fields both set and unset.
std::vector<MqttMessage> every_kind() {
  std::vector<MqttMessage> out;
  const auto add = [&out](Topic t, const nlohmann::json& j) {
    out.push_back({topic(t), j.dump(), 0, false});
  };
  HeaderStamper h("acme", "amr-1", ProtocolVersion::kV2_1_0, system_wall_clock());
  Order o = testing::sample_order();
  o.header = h.next(Topic::kOrder);
  add(Topic::kOrder, to_json(o));
  std::vector<Stop> rest = {make_stop("F41", 6, 4, 0, true, "pick-L2", "")};
  Order u = build_update(o, rest).value();
  u.header = h.next(Topic::kOrder);
  add(Topic::kOrder, to_json(u));
  InstantActions ia;
  ia.header = h.next(Topic::kInstantActions);
  ia.actions = {cancel_order("c1"),
                trigger_action("t1", "pick-L1"),
                simple_instant("startPause", "p1"),
                simple_instant("stopPause", "p2"),
                simple_instant("stateRequest", "s1"),
                simple_instant("factsheetRequest", "f1")};
  add(Topic::kInstantActions, to_json(ia));
  State s = testing::sample_state();
  s.header = h.next(Topic::kState);
  add(Topic::kState, to_json(s));
  State bare;  // no order, no optional fields
  bare.header = h.next(Topic::kState);
  bare.errors = {{"driveFault", {{"nodeId", "F12"}}, "motor", ErrorLevel::kFatal}};
  add(Topic::kState, to_json(bare));
  for (ConnectionState cs :
       {ConnectionState::kOnline, ConnectionState::kOffline, ConnectionState::kConnectionBroken})
    add(Topic::kConnection, to_json(Connection{h.next(Topic::kConnection), cs}));
  add(Topic::kVisualization,
      to_json(Visualization{h.next(Topic::kVisualization),
                            AgvPosition{1, 2, 0.5, "site-a", true, {}}, Velocity{0.5, 0, 0}}));
  Factsheet f = testing::sample_factsheet();
  f.header = h.next(Topic::kFactsheet);
  add(Topic::kFactsheet, to_json(f));
  return out;
}

TEST(Schema, EveryKindWeProduceIsValid) {
  const auto scratch = testing::make_temp_dir("fleetpick-schema");
  const auto v = testing::validate_messages(every_kind(), scratch);
  EXPECT_EQ(v.exit_code, 0) << v.output;
  EXPECT_NE(v.output.find("validated 10 messages, 0 violations"), std::string::npos) << v.output;
  std::filesystem::remove_all(scratch);
}

TEST(Schema, TheValidatorCatchesAViolation) {
  const auto scratch = testing::make_temp_dir("fleetpick-schema");
  auto msgs = every_kind();
  nlohmann::json bad = nlohmann::json::parse(msgs[3].payload);  // the full state
  bad["actionStates"][0]["actionStatus"] = "DONE";
  bad.erase("safetyState");
  msgs = {{msgs[3].topic, bad.dump(), 0, false}};
  const auto v = testing::validate_messages(msgs, scratch);
  EXPECT_EQ(v.exit_code, 1) << v.output;
  EXPECT_NE(v.output.find("/actionStates/0/actionStatus"), std::string::npos) << v.output;
  EXPECT_NE(v.output.find("safetyState"), std::string::npos) << v.output;
  std::filesystem::remove_all(scratch);
}

TEST(Schema, MessagesCapturedOffTheBrokerAreValid) {
  auto broker = testing::TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  MqttOptions o;
  o.port = (*broker)->port();
  o.client_id = "capture";
  auto capture = MqttClient::create(o);
  o.client_id = "sender";
  auto sender = MqttClient::create(o);
  ASSERT_TRUE(capture.ok() && sender.ok());
  ASSERT_TRUE((*capture)->subscribe("uagv/#", 1));
  ASSERT_TRUE((*capture)->wait_subscribed(5s));
  ASSERT_TRUE((*sender)->wait_connects(1, 5s));
  // The retained ones (connection, factsheet) also reach a late subscriber;
  // here every message is sent with the spec's delivery and captured live.
  const auto msgs = every_kind();
  for (const auto& m : msgs) {
    const auto kind = parse_topic(m.topic);
    ASSERT_TRUE(kind.ok());
    const Delivery d = delivery_for(kind->topic);
    // QoS 1 for all here, so the capture is complete on loopback.
    ASSERT_TRUE((*sender)->publish(m.topic, m.payload, 1, d.retain));
  }
  std::vector<MqttMessage> got;
  while (got.size() < msgs.size()) {
    auto m = (*capture)->pop(5s);
    if (!m) break;
    got.push_back(*m);
  }
  ASSERT_EQ(got.size(), msgs.size());
  const auto v = testing::validate_messages(got, (*broker)->dir());
  EXPECT_EQ(v.exit_code, 0) << v.output;
}

}  // namespace
}  // namespace fleetpick::vda5050
