// The JSON forms: RFC 3339 timestamps both ways, JSON pointers, and request
// parsing that reports every bad member by pointer.
#include "fleetpick/server/json_io.h"

#include <gtest/gtest.h>

#include <set>
#include <tuple>

namespace fleetpick::server {
namespace {

using nlohmann::json;

std::set<std::string> pointers(const std::vector<FieldError>& errors) {
  std::set<std::string> out;
  for (const auto& e : errors) out.insert(e.name);
  return out;
}

TEST(Timestamp, ParsesOffsetsAndFractions) {
  EXPECT_EQ(parse_timestamp("1970-01-01T00:00:00Z")->count(), 0);
  EXPECT_EQ(parse_timestamp("2025-06-01T08:00:00Z")->count(), 1'748'764'800'000);
  EXPECT_EQ(parse_timestamp("2025-06-01T10:00:00+02:00")->count(), 1'748'764'800'000);
  EXPECT_EQ(parse_timestamp("2025-06-01T07:30:00-00:30")->count(), 1'748'764'800'000);
  EXPECT_EQ(parse_timestamp("2025-06-01t08:00:00.5z")->count(), 1'748'764'800'500);
  EXPECT_EQ(parse_timestamp("2025-06-01T08:00:00.123999Z")->count(), 1'748'764'800'123);
  EXPECT_EQ(parse_timestamp("2024-02-29T00:00:00Z")->count(), 1'709'164'800'000);
}

TEST(Timestamp, RefusesWhatIsNotRfc3339) {
  for (const char* bad : {"", "2025-06-01", "2025-06-01T08:00:00", "2025-06-01 08:00:00Z",
                          "2025-13-01T00:00:00Z", "2025-02-29T00:00:00Z", "2025-04-31T00:00:00Z",
                          "2025-06-01T24:00:00Z", "2025-06-01T08:60:00Z", "2025-06-01T08:00:60Z",
                          "1969-12-31T23:59:59Z", "2025-06-01T08:00:00.Z", "2025-06-01T08:00:00+2",
                          "2025-06-01T08:00:00Zjunk", "1748764800000"}) {
    const auto t = parse_timestamp(bad);
    ASSERT_FALSE(t.ok()) << bad;
    EXPECT_NE(t.error().message.find("RFC 3339"), std::string::npos) << t.error().message;
  }
}

// Found by fuzz_api_requests: the year range was checked on the local date,
// so an offset moved an accepted instant to 1969 (or 10000) in UTC, which
// format_timestamp writes and parse_timestamp then refuses.
TEST(Timestamp, TheRangeHoldsForTheInstantInUtc) {
  for (const char* outside : {"1970-01-01T00:00:00+00:01", "1970-01-01T00:00:00+14:00",
                              "9999-12-31T23:59:59-00:01", "9999-12-31T12:00:00-23:59"}) {
    const auto t = parse_timestamp(outside);
    ASSERT_FALSE(t.ok()) << outside << " -> " << t->count();
    EXPECT_NE(t.error().message.find("1970-01-01T00:00:00Z to 9999-12-31T23:59:59.999Z"),
              std::string::npos)
        << t.error().message;
  }
  for (const char* edge : {"1970-01-01T00:01:00+00:01", "1970-01-01T00:00:00-14:00",
                           "9999-12-31T23:59:59.999Z", "9999-12-31T23:59:59.999+00:01"}) {
    const auto t = parse_timestamp(edge);
    ASSERT_TRUE(t.ok()) << edge << ": " << t.error().message;
    const auto again = parse_timestamp(format_timestamp(*t));
    ASSERT_TRUE(again.ok()) << format_timestamp(*t) << ": " << again.error().message;
    EXPECT_EQ(again->count(), t->count()) << edge;
  }
}

TEST(Timestamp, FormatsUtcWithMillisAndRoundTrips) {
  EXPECT_EQ(format_timestamp(Millis{0}), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(format_timestamp(Millis{1'748'764'800'123}), "2025-06-01T08:00:00.123Z");
  EXPECT_EQ(format_timestamp(Millis{-1}), "1969-12-31T23:59:59.999Z");
  for (int64_t t : {int64_t{0}, int64_t{951'782'400'000}, int64_t{4'102'444'799'999},
                    int64_t{1'709'164'800'001}}) {
    EXPECT_EQ(parse_timestamp(format_timestamp(Millis{t}))->count(), t) << t;
  }
}

TEST(JsonPointer, EscapesTildeAndSlash) {
  EXPECT_EQ(pointer_escape("a/b~c"), "a~1b~0c");
  EXPECT_EQ(pointer_escape("plain"), "plain");
}

TEST(ParseOrder, DefaultsAndAllMembers) {
  const auto order = parse_order(json::parse(
      R"({"external_id":"SO-1","lines":[{"sku":"A","quantity":3,"function":"place"},{"sku":"B","quantity":1}]})"));
  ASSERT_TRUE(order.ok());
  EXPECT_EQ(order.value().priority, 0);
  EXPECT_FALSE(order.value().due);
  EXPECT_EQ(order.value().lines[0].function, LineFunction::kPlace);
  EXPECT_EQ(order.value().lines[1].function, LineFunction::kPick);
}

TEST(ParseOrder, ReportsEveryProblem) {
  const auto order = parse_order(json::parse(
      R"({"external_id":"","due":"tomorrow","priority":1.5,"lines":[{"sku":"A\u0001","quantity":100001},7],"x/y":1})"));
  ASSERT_FALSE(order.ok());
  EXPECT_EQ(pointers(order.errors()),
            (std::set<std::string>{"/external_id", "/due", "/priority", "/lines/0/sku",
                                   "/lines/0/quantity", "/lines/1", "/x~1y"}));
  for (const auto& e : order.errors()) {
    EXPECT_EQ(e.in, ParamIn::kBody);
    EXPECT_EQ(e.message.rfind(e.name + ": ", 0), 0u) << e.message;
    EXPECT_FALSE(e.expected.empty()) << e.message;
  }
}

// Identifiers are compared byte for byte: a padded external id would be a
// second order, so it is refused, as a C1 control character is; a short's
// reason is free text and may end in a space.
TEST(ParseOrder, AnIdentifierWithSpacesAroundItOrAC1ControlIsRefused) {
  for (const char* bad : {" SO-1", "SO-1 ", "X\u0085Y"}) {
    SCOPED_TRACE(bad);
    const auto order = parse_order(
        json{{"external_id", bad}, {"lines", json::array({{{"sku", "A"}, {"quantity", 1}}})}});
    ASSERT_FALSE(order.ok());
    EXPECT_EQ(order.errors().at(0).name, "/external_id");
    EXPECT_NE(order.errors()[0].expected.find("without control characters or leading or trailing"),
              std::string::npos);
  }
  const auto sku = parse_order(
      json{{"external_id", "SO-1"}, {"lines", json::array({{{"sku", "A "}, {"quantity", 1}}})}});
  ASSERT_FALSE(sku.ok());
  EXPECT_EQ(sku.errors().at(0).name, "/lines/0/sku");
  EXPECT_NE(sku.errors()[0].message.find("got 'A ' (spaces around it)"), std::string::npos);
  EXPECT_TRUE(parse_order(json{{"external_id", "SO 1"},
                               {"lines", json::array({{{"sku", "A"}, {"quantity", 1}}})}})
                  .ok())
      << "a space inside is fine";
  const auto reason = parse_short(
      json{{"line_id", 3}, {"picked_quantity", 0}, {"reason", "damaged "}}, PickerId{0});
  EXPECT_TRUE(reason.ok());
}

// JSON Schema's integer: 3.0 and 3e0 are 3; 2.5 is not an integer.
TEST(ParseOrder, AnIntegralNumberWrittenWithADecimalPointIsAnInteger) {
  const auto order = parse_order(json::parse(
      R"({"external_id":"SO-1","priority":2.0,"lines":[{"sku":"A","quantity":3.0},{"sku":"B","quantity":1e1}]})"));
  ASSERT_TRUE(order.ok());
  EXPECT_EQ(order.value().priority, 2);
  EXPECT_EQ(order.value().lines.at(0).quantity, 3);
  EXPECT_EQ(order.value().lines.at(1).quantity, 10);
  for (const char* bad : {"2.5", "1e300", "0.0", "-1.0"}) {
    SCOPED_TRACE(bad);
    const auto refused = parse_order(json::parse(
        std::string(R"({"external_id":"SO-1","lines":[{"sku":"A","quantity":)") + bad + "}]}"));
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.errors().at(0).name, "/lines/0/quantity");
  }
}

TEST(ParseOrder, LimitsOnLinesAndBatches) {
  json lines = json::array();
  for (size_t i = 0; i <= kMaxLinesPerOrder; ++i) lines.push_back({{"sku", "A"}, {"quantity", 1}});
  const auto many = parse_order({{"external_id", "X"}, {"lines", lines}});
  ASSERT_FALSE(many.ok());
  EXPECT_EQ(many.errors()[0].name, "/lines");
  EXPECT_NE(many.errors()[0].message.find("got 1001 lines"), std::string::npos);
  const auto empty = parse_order_batch(json::parse(R"({"orders":[]})"));
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.errors()[0].name, "/orders");
}

TEST(ParseOrder, CapsTheNumberOfErrors) {
  json lines = json::array();
  for (int i = 0; i < 200; ++i) lines.push_back({{"sku", 1}, {"quantity", 0}});
  const auto order = parse_order({{"external_id", "X"}, {"lines", lines}});
  ASSERT_FALSE(order.ok());
  EXPECT_EQ(order.errors().size(), kMaxFieldErrors);
}

TEST(ParseRequests, PickShortZoneAndDwell) {
  const auto pick = parse_pick(
      json::parse(R"({"line_id":4,"bin":"L01001A","sku":"A","quantity":2})"), PickerId{3});
  ASSERT_TRUE(pick.ok());
  EXPECT_EQ(pick.value().picker, PickerId{3});
  EXPECT_EQ(pick.value().line, LineId{4});
  const auto bad_pick =
      parse_pick(json::parse(R"({"line_id":-1,"bin":"","quantity":0})"), PickerId{0});
  ASSERT_FALSE(bad_pick.ok());
  EXPECT_EQ(pointers(bad_pick.errors()),
            (std::set<std::string>{"/line_id", "/bin", "/sku", "/quantity"}));

  const auto short_pick =
      parse_short(json::parse(R"({"line_id":1,"reason":"empty bin"})"), PickerId{0});
  ASSERT_TRUE(short_pick.ok());
  EXPECT_EQ(short_pick.value().picked_quantity, 0);

  EXPECT_FALSE(parse_login(json::object()).value().has_value());
  EXPECT_EQ(parse_login(json::parse(R"({"zone":2})")).value()->value, 2u);
  EXPECT_FALSE(parse_zone_change(json::object()).ok());
  EXPECT_FALSE(parse_zone_change(json::parse(R"({"zone":null})")).value().has_value());

  const auto dwell = parse_dwell_patch(json::parse(R"({"skipping_enabled":false,"rule":"ratio"})"));
  ASSERT_TRUE(dwell.ok());
  EXPECT_EQ(*dwell.value().rule, NextItemRule::kPickerRobotRatio);
  EXPECT_FALSE(parse_dwell_patch(json::parse(R"({"skipping_enabled":"no"})")).ok());
}

TEST(ParseParams, IdsQueriesAndTheIdempotencyKey) {
  EXPECT_EQ(parse_id_param("42", ParamIn::kPath, "order_id").value(), 42u);
  EXPECT_EQ(parse_id_param("4294967295", ParamIn::kPath, "order_id").value(), 4294967295u);
  for (const char* bad : {"", "-1", "4294967296", "1x", " 1", "+1"}) {
    const auto id = parse_id_param(bad, ParamIn::kPath, "order_id");
    ASSERT_FALSE(id.ok()) << bad;
    EXPECT_EQ(id.errors()[0].in, ParamIn::kPath);
    EXPECT_EQ(id.errors()[0].name, "order_id");
  }
  EXPECT_EQ(parse_visit_query(std::nullopt, std::nullopt).value().limit, 100u);
  EXPECT_EQ(parse_visit_query(std::string("1000"), std::string("2")).value().robot, RobotId{2});
  EXPECT_FALSE(parse_visit_query(std::string("1001"), std::nullopt).ok());

  const auto filter = parse_event_types(std::string("skip,snapshot"));
  ASSERT_TRUE(filter.ok());
  EXPECT_TRUE(filter.value().accepts(EventKind::kSkip));
  EXPECT_FALSE(filter.value().accepts(EventKind::kRobotState));
  EXPECT_TRUE(parse_event_types(std::nullopt).value().accepts(EventKind::kRobotState));
  EXPECT_FALSE(parse_event_types(std::string("")).ok());

  EXPECT_EQ(parse_idempotency_key(std::string("abc-123")).value(), "abc-123");
  EXPECT_FALSE(parse_idempotency_key(std::nullopt).ok());
  EXPECT_FALSE(parse_idempotency_key(std::string("has space")).ok());
  EXPECT_FALSE(parse_idempotency_key(std::string(201, 'k')).ok());
}

TEST(ParseParams, LastEventIdFromTheHeaderOrTheQuery) {
  using Id = std::optional<uint64_t>;
  EXPECT_EQ(parse_last_event_id(std::nullopt, std::nullopt).value(), Id{});
  EXPECT_EQ(parse_last_event_id(std::string("42"), std::nullopt).value(), Id{42});
  EXPECT_EQ(parse_last_event_id(std::nullopt, std::string("0")).value(), Id{0});
  EXPECT_EQ(parse_last_event_id(std::string("18446744073709551615"), std::string("")).value(),
            Id{UINT64_MAX});
  EXPECT_EQ(parse_last_event_id(std::string("7"), std::string("7")).value(), Id{7});
  // Empty is no id, as in the SSE standard.
  EXPECT_EQ(parse_last_event_id(std::string(""), std::string("")).value(), Id{});

  const auto bad = parse_last_event_id(std::string(" 1"), std::string("0x1"));
  ASSERT_FALSE(bad.ok());
  ASSERT_EQ(bad.errors().size(), 2u);
  EXPECT_EQ(bad.errors()[0].in, ParamIn::kHeader);
  EXPECT_EQ(bad.errors()[0].name, "Last-Event-ID");
  EXPECT_NE(bad.errors()[0].message.find("got ' 1'"), std::string::npos) << bad.errors()[0].message;
  EXPECT_EQ(bad.errors()[1].in, ParamIn::kQuery);
  EXPECT_EQ(bad.errors()[1].name, "last_event_id");
  const auto differ = parse_last_event_id(std::string("7"), std::string("8"));
  ASSERT_FALSE(differ.ok());
  EXPECT_NE(differ.errors()[0].message.find("disagrees with header Last-Event-ID"),
            std::string::npos);
}

TEST(ParseJson, NamesTheByte) {
  const auto r = parse_json_body("{\"a\": [1, 2,, 3]}");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("(byte 13)"), std::string::npos) << r.error().message;
  EXPECT_TRUE(parse_json_body("{}").ok());
}

TEST(ParseJson, ARepeatedMemberIsAnErrorNamingItsPointer) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"external_id": "SO-17", "external_id": "SO-17b"})", "/external_id"},
      {R"({"orders": [{"lines": [{"sku": "x", "quantity": 1}, {"sku": "y", "sku": "z"}]}]})",
       "/orders/0/lines/1/sku"},
      {R"([[1, 2], 3, {"k": 1, "k": 2}])", "/2/k"},
      {R"({"a/b~": 1, "a/b~": 2})", "/a~1b~0"},
      {R"({"a": {"deep": [{}, {"x": null, "x": null}]}})", "/a/deep/1/x"},
  };
  for (const auto& [body, pointer] : cases) {
    const auto r = parse_json_body(body);
    ASSERT_FALSE(r.ok()) << body;
    EXPECT_EQ(r.error().message,
              "the body repeats the member " + pointer + ": each member may appear once");
  }
  // The same name in different objects is no repeat, and the document is
  // exactly what the plain parser makes of it.
  const std::string fine =
      R"({"a": {"x": 1}, "b": {"x": [1, {"x": 2}, [3, {"x": 4}]]}, "x": "last", "e": {}, "f": []})";
  const auto r = parse_json_body(fine);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value(), json::parse(fine));
}

// Found by fuzz_api_requests: a number beyond every JSON number type made
// nlohmann throw out_of_range (not parse_error) out of parse_json_body.
TEST(ParseJson, ANumberTooLargeIsAnErrorWithAShortMessage) {
  for (const std::string& body : {std::string("{\"quantity\": 1E6744073709551615}"),
                                  "[" + std::string(5000, '9') + "E99999999999999999999]"}) {
    const auto r = parse_json_body(body);
    ASSERT_FALSE(r.ok()) << body.substr(0, 40);
    EXPECT_NE(r.error().message.find("not valid JSON"), std::string::npos) << r.error().message;
    EXPECT_LT(r.error().message.size(), 300u) << r.error().message;
  }
}

TEST(OrderJson, CountsTheShortLinesAndTheUnitsTheyLacked) {
  OrderView order;
  order.state = OrderState::kPacked;
  for (const auto& [state, quantity, picked] :
       {std::tuple{LineState::kPacked, 3, 3}, std::tuple{LineState::kShort, 5, 2},
        std::tuple{LineState::kShort, 1, 0}}) {
    OrderLineView& line = order.lines.emplace_back();
    line.sku = "S";
    line.state = state;
    line.quantity = quantity;
    line.picked_quantity = picked;
  }
  const json j = to_json(order);
  EXPECT_EQ(j["lines_short"], 2);
  EXPECT_EQ(j["units_short"], 4);
  order.lines.resize(1);
  EXPECT_EQ(to_json(order)["lines_short"], 0);
  EXPECT_EQ(to_json(order)["units_short"], 0);
}

// A cancelled order's lines never picked read "cancelled", not "queued"
// (work to come); one picked before the cancel stays picked.
TEST(OrderJson, ACancelledOrdersUnpickedLinesAreCancelled) {
  OrderView order;
  order.state = OrderState::kCancelled;
  for (const LineState state :
       {LineState::kQueued, LineState::kAssigned, LineState::kPicked, LineState::kShort}) {
    OrderLineView& line = order.lines.emplace_back();
    line.sku = "S";
    line.state = state;
    line.quantity = 1;
  }
  const json j = to_json(order);
  EXPECT_EQ(j["lines"][0]["state"], "cancelled");
  EXPECT_EQ(j["lines"][1]["state"], "cancelled");
  EXPECT_EQ(j["lines"][2]["state"], "picked");
  EXPECT_EQ(j["lines"][3]["state"], "short");
  order.state = OrderState::kQueued;
  EXPECT_EQ(to_json(order)["lines"][0]["state"], "queued");
}

TEST(DumpJson, NeverThrowsOnBadUtf8) { EXPECT_EQ(dump_json(json("a\xff")), "\"a\xEF\xBF\xBD\""); }

}  // namespace
}  // namespace fleetpick::server
