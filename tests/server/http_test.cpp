// The HTTP layer in-process over loopback, against the recording test
// double (fake_site_service.h): routing, problem+json for every error class
// with the field named by JSON pointer, validation before any service call,
// replies, metrics, the OpenAPI route and the event stream.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "fake_site_service.h"
#include "fleetpick/server/openapi.h"
#include "loopback.h"

namespace fleetpick::server::testing {
namespace {

using nlohmann::json;

constexpr const char* kOrder =
    R"({"external_id":"SO-1","priority":2,"due":"2025-06-01T17:00:00+02:00",)"
    R"("lines":[{"sku":"SKU-1","quantity":2},{"sku":"SKU-2","quantity":1,"function":"pick"}]})";

httplib::Headers key(const std::string& k) { return {{"Idempotency-Key", k}}; }

// Every error reply is problem+json with the RFC 9457 members.
void expect_problem(const HttpReply& r, int status, const std::string& slug) {
  EXPECT_EQ(r.status, status) << r.body;
  EXPECT_EQ(r.header("Content-Type"), "application/problem+json") << r.body;
  const json p = r.json();
  ASSERT_TRUE(p.is_object()) << r.body;
  EXPECT_EQ(p.value("type", ""), "urn:fleetpick:problem:" + slug) << r.body;
  EXPECT_EQ(p.value("status", 0), status);
  EXPECT_FALSE(p.value("title", "").empty());
  EXPECT_FALSE(p.value("detail", "").empty());
  EXPECT_TRUE(p.contains("instance"));
}

class HttpTest : public ::testing::Test {
 protected:
  RecordingSiteService site;
  LoopbackServer server{site};

  void TearDown() override {
    // Whatever a test did, the server answered only statuses its routes
    // document.
    EXPECT_EQ(server.server().undeclared_responses(), 0u);
  }
};

TEST_F(HttpTest, SubmitCreatesThenResubmissionCreatesNothing) {
  const HttpReply first =
      server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k-1"));
  ASSERT_EQ(first.status, 201) << first.body;
  EXPECT_EQ(first.json()["created"], true);
  EXPECT_EQ(first.json()["external_id"], "SO-1");
  EXPECT_EQ(first.header("Location"), "/v1/orders/0");

  const HttpReply again =
      server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k-1"));
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(again.json()["created"], false);
  EXPECT_EQ(again.json()["order_id"], first.json()["order_id"]);

  // The same key for another order is a conflict, not a replay.
  const HttpReply reused =
      server.request("POST", "/v1/orders", Tokens::kWms,
                     R"({"external_id":"SO-9","lines":[{"sku":"SKU-1","quantity":1}]})",
                     "application/json", key("k-1"));
  expect_problem(reused, 409, "conflict");

  const HttpReply order = server.request("GET", "/v1/orders/0", Tokens::kViewer);
  ASSERT_EQ(order.status, 200) << order.body;
  const json o = order.json();
  EXPECT_EQ(o["state"], "queued");
  EXPECT_EQ(o["priority"], 2);
  EXPECT_EQ(o["due"], "2025-06-01T15:00:00.000Z");  // the offset applied
  ASSERT_EQ(o["lines"].size(), 2u);
  EXPECT_EQ(o["lines"][0]["sku"], "SKU-1");
  EXPECT_EQ(o["lines"][0]["state"], "queued");
  EXPECT_TRUE(o["lines"][0]["short_reason"].is_null());
  EXPECT_TRUE(o["robot_id"].is_null());

  const auto calls = site.calls();
  ASSERT_GE(calls.size(), 2u);
  EXPECT_EQ(calls[0], "submit_orders key=k-1 orders=1 caller=wms-main");
}

TEST_F(HttpTest, BatchIsOneCallAndNamesOrdersByIndex) {
  const std::string batch = R"({"orders":[)" + std::string(kOrder) +
                            R"(,{"external_id":"SO-2","lines":[{"sku":"SKU-3","quantity":5}]}]})";
  const HttpReply r = server.request("POST", "/v1/order-batches", Tokens::kWms, batch,
                                     "application/json", key("b-1"));
  ASSERT_EQ(r.status, 201) << r.body;
  ASSERT_EQ(r.json()["orders"].size(), 2u);
  EXPECT_EQ(r.json()["orders"][1]["external_id"], "SO-2");
  EXPECT_EQ(site.calls().front(), "submit_orders key=b-1 orders=2 caller=wms-main");

  const std::string bad =
      R"({"orders":[{"external_id":"SO-3","lines":[{"sku":"SKU-1","quantity":1}]},)"
      R"({"external_id":"SO-4","lines":[{"sku":"SKU-9","quantity":1}]}]})";
  const HttpReply unknown = server.request("POST", "/v1/order-batches", Tokens::kWms, bad,
                                           "application/json", key("b-2"));
  expect_problem(unknown, 422, "unknown-sku");
  EXPECT_EQ(unknown.json()["pointer"], "/orders/1/lines/0/sku");
  EXPECT_FALSE(unknown.json()["expected"].get<std::string>().empty());
  // All or nothing: the good first order of the refused batch is not there.
  EXPECT_EQ(server.request("GET", "/v1/orders/2", Tokens::kWms).status, 404);
}

TEST_F(HttpTest, BadBodiesNameEveryFieldByPointerAndCallNothing) {
  const std::string body =
      R"({"external_id":5,"priorty":1,"lines":[{"quantity":"2"},{"sku":"SKU-1","quantity":0,"function":"fly"}]})";
  const HttpReply r =
      server.request("POST", "/v1/orders", Tokens::kWms, body, "application/json", key("k"));
  expect_problem(r, 400, "invalid-request");
  const json p = r.json();
  std::set<std::string> pointers;
  for (const auto& e : p["errors"]) {
    pointers.insert(e["pointer"].get<std::string>());
    EXPECT_FALSE(e["expected"].get<std::string>().empty()) << e.dump();
    EXPECT_NE(e["detail"].get<std::string>().find(e["pointer"].get<std::string>()),
              std::string::npos);
  }
  EXPECT_EQ(pointers,
            (std::set<std::string>{"/external_id", "/priorty", "/lines/0/sku", "/lines/0/quantity",
                                   "/lines/1/quantity", "/lines/1/function"}));
  EXPECT_EQ(p["pointer"], p["errors"][0]["pointer"]);
  EXPECT_TRUE(site.calls().empty()) << "validation must finish before the service is called";
}

TEST_F(HttpTest, BatchPointersAndDuplicateExternalIds) {
  const std::string body =
      R"({"orders":[{"external_id":"A","lines":[{"sku":"SKU-1","quantity":1}]},)"
      R"({"external_id":"A","lines":[{"sku":"SKU-1","quantity":-1}]}]})";
  const HttpReply r =
      server.request("POST", "/v1/order-batches", Tokens::kWms, body, "application/json", key("k"));
  expect_problem(r, 400, "invalid-request");
  const json p = r.json();  // kept: the loop below reads into it
  std::set<std::string> pointers;
  for (const auto& e : p["errors"]) pointers.insert(e["pointer"].get<std::string>());
  EXPECT_EQ(pointers,
            (std::set<std::string>{"/orders/1/lines/0/quantity", "/orders/1/external_id"}));
  EXPECT_TRUE(site.calls().empty());
}

TEST_F(HttpTest, MalformedJsonNamesTheByte) {
  const HttpReply r = server.request("POST", "/v1/orders", Tokens::kWms, R"({"external_id": )",
                                     "application/json", key("k"));
  expect_problem(r, 400, "malformed-json");
  EXPECT_EQ(r.json()["pointer"], "");
  EXPECT_NE(r.json()["detail"].get<std::string>().find("byte"), std::string::npos) << r.body;
  EXPECT_TRUE(site.calls().empty());
}

// Was a 500: nlohmann's out_of_range escaped parse_json_body.
TEST_F(HttpTest, ANumberTooLargeForJsonIsMalformedJsonNotAServerError) {
  const HttpReply r = server.request(
      "POST", "/v1/orders", Tokens::kWms,
      R"({"external_id":"SO-1","lines":[{"sku":"SKU-1","quantity":1E6744073709551615}]})",
      "application/json", key("k"));
  expect_problem(r, 400, "malformed-json");
  EXPECT_TRUE(site.calls().empty());
}

TEST_F(HttpTest, WrongTopLevelTypeAndEmptyBody) {
  const HttpReply array =
      server.request("POST", "/v1/orders", Tokens::kWms, "[1,2]", "application/json", key("k"));
  expect_problem(array, 400, "invalid-request");
  EXPECT_EQ(array.json()["pointer"], "");
  EXPECT_NE(array.json()["detail"].get<std::string>().find("expected an object"),
            std::string::npos);

  const HttpReply empty =
      server.request("POST", "/v1/orders", Tokens::kWms, "", "application/json", key("k"));
  expect_problem(empty, 400, "invalid-request");
  EXPECT_TRUE(site.calls().empty());
}

TEST_F(HttpTest, MissingIdempotencyKeyIsAHeaderParameterError) {
  const HttpReply r = server.request("POST", "/v1/orders", Tokens::kWms, kOrder);
  expect_problem(r, 400, "invalid-request");
  EXPECT_EQ(r.json()["parameter"], "Idempotency-Key");
  EXPECT_EQ(r.json()["in"], "header");
  EXPECT_FALSE(r.json().contains("pointer"));
  EXPECT_TRUE(site.calls().empty());
}

// Two credentials on one request (a client bug, or a proxy adding its
// own): which one speaks is unknown, so neither does (the first was once
// used silently).
TEST_F(HttpTest, AnAuthorizationHeaderGivenTwiceIsRefused) {
  const httplib::Headers second = {{"Authorization", std::string("Bearer ") + Tokens::kViewer}};
  const HttpReply r =
      server.request("GET", "/v1/orders", Tokens::kWms, "", "application/json", second);
  expect_problem(r, 401, "unauthorized");
  EXPECT_NE(r.json()["detail"].get<std::string>().find("given 2 times; expected once"),
            std::string::npos)
      << r.body;
  EXPECT_NE(r.header("WWW-Authenticate").find("invalid_request"), std::string::npos);
  EXPECT_EQ(server.request("GET", "/v1/orders", Tokens::kWms).status, 200);
}

// Two keys on one submission (one route and the batch): which is meant is
// unknown, so nothing is submitted.
TEST_F(HttpTest, AnIdempotencyKeyGivenTwiceIsAHeaderParameterError) {
  const httplib::Headers twice = {{"Idempotency-Key", "a"}, {"Idempotency-Key", "b"}};
  for (const auto& [path, body] :
       {std::pair<std::string, std::string>{"/v1/orders", kOrder},
        {"/v1/order-batches", std::string("{\"orders\":[") + kOrder + "]}"}}) {
    SCOPED_TRACE(path);
    const HttpReply r = server.request("POST", path, Tokens::kWms, body, "application/json", twice);
    expect_problem(r, 400, "invalid-request");
    EXPECT_EQ(r.json()["parameter"], "Idempotency-Key");
    EXPECT_EQ(r.json()["in"], "header");
    EXPECT_NE(r.json()["detail"].get<std::string>().find("given 2 times; expected once"),
              std::string::npos)
        << r.body;
  }
  EXPECT_TRUE(site.calls().empty());
  // One key is still fine.
  EXPECT_EQ(server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("a"))
                .status,
            201);
}

TEST_F(HttpTest, BadPathAndQueryParametersAreNamed) {
  const HttpReply path = server.request("GET", "/v1/orders/abc", Tokens::kWms);
  expect_problem(path, 400, "invalid-request");
  EXPECT_EQ(path.json()["parameter"], "order_id");
  EXPECT_EQ(path.json()["in"], "path");

  const HttpReply big = server.request("GET", "/v1/robots/4294967296", Tokens::kWms);
  expect_problem(big, 400, "invalid-request");

  const HttpReply query = server.request("GET", "/v1/visits?limit=0&robot=x", Tokens::kViewer);
  expect_problem(query, 400, "invalid-request");
  EXPECT_EQ(query.json()["parameter"], "limit");
  EXPECT_EQ(query.json()["in"], "query");
  ASSERT_EQ(query.json()["errors"].size(), 2u);
  EXPECT_EQ(query.json()["errors"][1]["parameter"], "robot");

  const HttpReply types = server.request("GET", "/v1/events?types=skip,nonsense", Tokens::kViewer);
  expect_problem(types, 400, "invalid-request");
  EXPECT_EQ(types.json()["parameter"], "types");
  EXPECT_TRUE(site.calls().empty());
}

// A concrete path for a route's template: each {name} as 0.
std::string concrete(const std::string& path_template) {
  std::string path;
  for (size_t i = 0; i < path_template.size(); ++i) {
    if (path_template[i] == '{') {
      path += '0';
      i = path_template.find('}', i);
    } else {
      path += path_template[i];
    }
  }
  return path;
}

TEST_F(HttpTest, EveryRouteRefusesAQueryParameterItDoesNotTakeAndNamesIt) {
  ASSERT_GE(HttpServer::routes().size(), 20u);
  for (const RouteSpec& route : HttpServer::routes()) {
    if (route.any_query) continue;  // the screens: PagesTakeAnyQuery
    // Admin may call every route; no body, so a body check would name none.
    const std::string path = concrete(route.path) + "?verbose=1";
    const std::string where = route.method + " " + path;
    const HttpReply r = server.request(route.method, path, Tokens::kAdmin);
    expect_problem(r, 400, "invalid-request");
    const json p = r.json();
    ASSERT_TRUE(p.is_object()) << where;
    EXPECT_EQ(p["parameter"], "verbose") << where << ": " << r.body;
    EXPECT_EQ(p["in"], "query") << where;
    ASSERT_EQ(p["errors"].size(), 1u) << where;
    EXPECT_EQ(p["errors"][0]["parameter"], "verbose") << where;
    EXPECT_EQ(p["errors"][0]["in"], "query") << where;
    const std::string detail = p["detail"].get<std::string>();
    EXPECT_EQ(
        detail.rfind(
            "query parameter verbose: unknown; " + route.method + " " + route.path + " takes ", 0),
        0u)
        << where << ": " << detail;
    // What the route does take is in the detail and in expected.
    if (route.query.empty()) {
      EXPECT_TRUE(detail.ends_with(" takes no query parameters")) << where << ": " << detail;
      EXPECT_EQ(p["expected"], "no query parameters") << where;
    }
    for (const std::string& name : route.query) {
      EXPECT_NE(detail.find(name), std::string::npos) << where << ": " << detail;
      EXPECT_NE(p["expected"].get<std::string>().find(name), std::string::npos) << where;
    }
  }
  EXPECT_TRUE(site.calls().empty()) << "refused before the service is called";
}

// A bookmark with a campaign tag, or a kiosk's own parameter, still opens
// the screen; only the two HTML pages are so lenient.
TEST_F(HttpTest, PagesTakeAnyQuery) {
  size_t pages = 0;
  for (const RouteSpec& route : HttpServer::routes()) {
    if (!route.any_query) continue;
    ++pages;
    const HttpReply r =
        server.request("GET", route.path + "?utm_source=mail&utm_source=x", nullptr);
    EXPECT_EQ(r.status, 200) << route.path << ": " << r.body;
    EXPECT_EQ(std::find(route.statuses.begin(), route.statuses.end(), 400), route.statuses.end())
        << route.path;
  }
  EXPECT_EQ(pages, 2u);
}

TEST_F(HttpTest, EveryUnknownParameterIsNamedAndAuthenticationStillComesFirst) {
  const HttpReply r =
      server.request("GET", "/v1/visits?robot=0&zone=1&limit=5&Limit=3", Tokens::kViewer);
  expect_problem(r, 400, "invalid-request");
  const json p = r.json();
  std::vector<std::string> named;
  for (const json& e : p["errors"]) named.push_back(e["parameter"].get<std::string>());
  EXPECT_EQ(named, (std::vector<std::string>{"Limit", "zone"}));
  EXPECT_NE(p["detail"].get<std::string>().find("(and 1 more in errors)"), std::string::npos)
      << r.body;

  const HttpReply types =
      server.request("GET", "/v1/events?types=skip&types=fleet", Tokens::kViewer);
  expect_problem(types, 400, "invalid-request");
  EXPECT_EQ(types.json()["parameter"], "types");

  // Who may not call the route learns that, not which parameters it takes.
  expect_problem(server.request("GET", "/v1/orders?stat=queued", nullptr), 401, "unauthorized");
  expect_problem(server.request("POST", "/v1/robots/0/pause?now=1", Tokens::kViewer), 403,
                 "forbidden");
  EXPECT_TRUE(site.calls().empty());
}

TEST_F(HttpTest, TheParametersARouteTakesStillWork) {
  // Each route's own parameters, all at once, as before.
  const HttpReply visits = server.request("GET", "/v1/visits?limit=2&robot=0", Tokens::kViewer);
  EXPECT_EQ(visits.status, 200) << visits.body;
  const HttpReply orders =
      server.request("GET", "/v1/orders?after=0&limit=1&state=queued", Tokens::kViewer);
  EXPECT_EQ(orders.status, 200) << orders.body;
  // An empty query, or empty pieces of one, name no parameter.
  for (const char* path : {"/v1/kpis?", "/v1/kpis?&", "/healthz?&&"}) {
    const HttpReply r = server.request("GET", path, Tokens::kViewer);
    EXPECT_EQ(r.status, 200) << path << ": " << r.body;
  }
}

TEST_F(HttpTest, UnsupportedMediaType) {
  const HttpReply r =
      server.request("POST", "/v1/orders", Tokens::kWms, "external_id=1", "text/plain", key("k"));
  expect_problem(r, 415, "unsupported-media-type");
  EXPECT_NE(r.json()["detail"].get<std::string>().find("application/json"), std::string::npos);
  // A parameter or a +json suffix is fine.
  EXPECT_EQ(server
                .request("POST", "/v1/orders", Tokens::kWms, kOrder,
                         "application/json; charset=utf-8", key("k2"))
                .status,
            201);
}

TEST_F(HttpTest, NotFoundAndMethodNotAllowed) {
  const HttpReply unknown = server.request("GET", "/v1/nothing-here", Tokens::kWms);
  expect_problem(unknown, 404, "not-found");
  const HttpReply order = server.request("GET", "/v1/orders/77", Tokens::kWms);
  expect_problem(order, 404, "not-found");
  EXPECT_EQ(order.json()["detail"], "no order 77");
  const HttpReply method = server.request("DELETE", "/v1/orders/1", Tokens::kWms);
  expect_problem(method, 405, "method-not-allowed");
  EXPECT_EQ(method.header("Allow"), "GET, PATCH");
}

// Five orders: 1 and 3 on a robot, 4 cancelled, 0 and 2 queued.
class ListOrdersTest : public HttpTest {
 protected:
  void SetUp() override {
    std::string batch = R"({"orders":[)";
    for (int i = 0; i < 5; ++i) {
      batch +=
          fmt::format(R"({}{{"external_id":"SO-{}","lines":[{{"sku":"SKU-1","quantity":1}}]}})",
                      i == 0 ? "" : ",", i);
    }
    batch += "]}";
    ASSERT_EQ(
        server
            .request("POST", "/v1/order-batches", Tokens::kWms, batch, "application/json", key("b"))
            .status,
        201);
    site.mark_assigned(OrderId{1});
    site.mark_assigned(OrderId{3});
    ASSERT_EQ(server.request("POST", "/v1/orders/4/cancel", Tokens::kWms).status, 200);
    site.clear_calls();
  }
  // The ids of a page; each entry must be what GET /v1/orders/{id} gives.
  std::vector<int> ids(const json& page) {
    std::vector<int> out;
    for (const json& o : page["orders"]) {
      out.push_back(o["order_id"].get<int>());
      const HttpReply one =
          server.request("GET", fmt::format("/v1/orders/{}", out.back()), Tokens::kViewer);
      EXPECT_EQ(o, one.json()) << o.dump();
    }
    return out;
  }
};

TEST_F(ListOrdersTest, PagesFollowIdsAndNextAfterIsNullAtTheEnd) {
  const HttpReply all = server.request("GET", "/v1/orders", Tokens::kViewer);
  ASSERT_EQ(all.status, 200) << all.body;
  EXPECT_EQ(ids(all.json()), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(all.json()["next_after"].is_null());
  EXPECT_EQ(site.calls().front(),
            "list_orders after=- limit=100 state=- external_id=- changed_after=-");

  std::vector<int> paged;
  std::string path = "/v1/orders?limit=2";
  std::vector<json> cursors;
  for (int page = 0; page < 5; ++page) {
    const HttpReply r = server.request("GET", path, Tokens::kPicker);
    ASSERT_EQ(r.status, 200) << r.body;
    const std::vector<int> got = ids(r.json());
    EXPECT_LE(got.size(), 2u);
    paged.insert(paged.end(), got.begin(), got.end());
    cursors.push_back(r.json()["next_after"]);
    if (r.json()["next_after"].is_null()) break;
    EXPECT_EQ(r.json()["next_after"], got.back());
    path = fmt::format("/v1/orders?limit=2&after={}", r.json()["next_after"].get<int>());
  }
  EXPECT_EQ(paged, (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(cursors, (std::vector<json>{1, 3, nullptr}));
  EXPECT_EQ(site.calls().back(), "order 4");  // ids() asked for each entry
}

TEST_F(ListOrdersTest, AStateFilterKeepsIdOrderAndAfterPastTheEndIsEmpty) {
  const auto get = [&](const std::string& path) {
    const HttpReply r = server.request("GET", path, Tokens::kWms);
    EXPECT_EQ(r.status, 200) << path << ": " << r.body;
    return r.json();
  };
  EXPECT_EQ(ids(get("/v1/orders?state=assigned")), (std::vector<int>{1, 3}));
  EXPECT_EQ(ids(get("/v1/orders?state=queued")), (std::vector<int>{0, 2}));
  EXPECT_EQ(ids(get("/v1/orders?state=queued&after=0")), (std::vector<int>{2}));
  EXPECT_EQ(ids(get("/v1/orders?state=cancelled")), (std::vector<int>{4}));
  const json assigned_page = get("/v1/orders?state=assigned&limit=1");
  EXPECT_EQ(ids(assigned_page), (std::vector<int>{1}));
  EXPECT_EQ(assigned_page["next_after"], 1);
  for (const std::string path : {"/v1/orders?state=packed", "/v1/orders?after=4",
                                 "/v1/orders?after=4294967295", "/v1/orders?state=picking"}) {
    const json page = get(path);
    EXPECT_TRUE(page["orders"].is_array() && page["orders"].empty()) << path << page.dump();
    EXPECT_TRUE(page["next_after"].is_null()) << path;
  }
}

// A WMS that lost an acknowledgement finds its order by its own number.
TEST_F(ListOrdersTest, AnExternalIdListsThatOrderAloneAndNoneIsAnEmptyPage) {
  const auto get = [&](const std::string& path) {
    const HttpReply r = server.request("GET", path, Tokens::kWms);
    EXPECT_EQ(r.status, 200) << path << ": " << r.body;
    return r.json();
  };
  const json one = get("/v1/orders?external_id=SO-3");
  EXPECT_EQ(ids(one), (std::vector<int>{3}));
  EXPECT_EQ(one["orders"][0]["external_id"], "SO-3");
  EXPECT_TRUE(one["next_after"].is_null());
  EXPECT_EQ(site.calls().front(),
            "list_orders after=- limit=100 state=- external_id=SO-3 changed_after=-");
  // Percent-decoded as every value; with the other filters it must pass them too.
  EXPECT_EQ(ids(get("/v1/orders?external_id=SO%2D3&state=assigned")), (std::vector<int>{3}));
  for (const std::string path :
       {"/v1/orders?external_id=SO-99", "/v1/orders?external_id=so-3",
        "/v1/orders?external_id=SO-3&state=queued", "/v1/orders?external_id=SO-3&after=3"}) {
    const json page = get(path);
    EXPECT_TRUE(page["orders"].is_array() && page["orders"].empty()) << path << page.dump();
    EXPECT_TRUE(page["next_after"].is_null()) << path;
  }
}

// What the route passes on and answers; the feed itself is the store's and
// the live site's (ChangeFeed.*, LiveList.*).
TEST_F(ListOrdersTest, TheChangeFeedIsAskedWithItsRevisionAndAnswersItsNextOne) {
  const HttpReply r = server.request("GET", "/v1/orders?changed_after=0&limit=500", Tokens::kWms);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(site.calls().front(),
            "list_orders after=- limit=500 state=- external_id=- changed_after=0");
  EXPECT_EQ(r.json()["next_changed_after"], 5);
  EXPECT_TRUE(r.json()["next_after"].is_null());
  const HttpReply listing = server.request("GET", "/v1/orders", Tokens::kWms);
  ASSERT_EQ(listing.status, 200) << listing.body;
  EXPECT_FALSE(listing.json().contains("next_changed_after")) << listing.body;
}

TEST_F(ListOrdersTest, AMisspeltParameterIsRefusedNotAListOfEveryOrder) {
  const HttpReply r = server.request("GET", "/v1/orders?stat=assigned&limit=500", Tokens::kWms);
  expect_problem(r, 400, "invalid-request");
  const json p = r.json();
  EXPECT_EQ(p["parameter"], "stat");
  EXPECT_EQ(p["in"], "query");
  EXPECT_EQ(p["detail"],
            "query parameter stat: unknown; GET /v1/orders takes after, changed_after, "
            "external_id, limit, state");
  EXPECT_EQ(p["expected"], "one of: after, changed_after, external_id, limit, state");
  ASSERT_EQ(p["errors"].size(), 1u) << r.body;  // limit is one it takes
  EXPECT_TRUE(site.calls().empty());
}

TEST_F(ListOrdersTest, ARepeatedParameterIsRefusedNotTakenByItsFirstValue) {
  for (const std::string query :
       {"limit=1&limit=2", "state=queued&state=assigned", "after=0&limit=2&after=0"}) {
    const HttpReply r = server.request("GET", "/v1/orders?" + query, Tokens::kWms);
    expect_problem(r, 400, "invalid-request");
    const std::string name = query.substr(0, query.find('='));
    EXPECT_EQ(r.json()["parameter"], name) << query;
    EXPECT_EQ(r.json()["in"], "query") << query;
    EXPECT_EQ(r.json()["detail"],
              fmt::format("query parameter {}: given 2 times; expected once", name))
        << query;
  }
  EXPECT_TRUE(site.calls().empty());
}

TEST_F(ListOrdersTest, ParameterNamesArePercentDecodedAndCaseSensitive) {
  const HttpReply decoded = server.request("GET", "/v1/orders?st%61te=queued", Tokens::kWms);
  ASSERT_EQ(decoded.status, 200) << decoded.body;
  EXPECT_EQ(ids(decoded.json()), (std::vector<int>{0, 2}));
  const HttpReply upper = server.request("GET", "/v1/orders?State=queued", Tokens::kWms);
  expect_problem(upper, 400, "invalid-request");
  EXPECT_EQ(upper.json()["parameter"], "State");
  // A name that is not UTF-8 is still named, as U+FFFD, in valid JSON.
  const HttpReply bytes = server.request("GET", "/v1/orders?%FF=1", Tokens::kWms);
  expect_problem(bytes, 400, "invalid-request");
  EXPECT_EQ(bytes.json()["parameter"], "\xEF\xBF\xBD");
  // Nor is a value without a name taken for some parameter.
  const HttpReply nameless = server.request("GET", "/v1/orders?=queued", Tokens::kWms);
  expect_problem(nameless, 400, "invalid-request");
  EXPECT_EQ(nameless.json()["parameter"], "");
}

TEST_F(ListOrdersTest, BadParametersAreNamedWithWhatWasExpectedAndCallNothing) {
  struct Case {
    std::string query, parameter, detail;
  };
  const std::vector<Case> cases = {
      {"state=shipped", "state",
       "query parameter state: expected one of: queued, assigned, picking, picked, packed, "
       "cancelled, got 'shipped'"},
      {"state=", "state", "got ''"},
      {"state=Queued", "state", "got 'Queued'"},
      {"after=-1", "after",
       "query parameter after: expected a non-negative integer id below 2^32, got '-1'"},
      {"after=abc", "after", "got 'abc'"},
      {"after=", "after", "got ''"},
      {"after=4294967296", "after", "got '4294967296'"},
      {"after=1.5", "after", "got '1.5'"},
      {"limit=0", "limit", "query parameter limit: expected an integer in 1..500, got '0'"},
      {"limit=501", "limit", "got '501'"},
      {"limit=-3", "limit", "got '-3'"},
      {"limit=ten", "limit", "got 'ten'"},
      {"limit=", "limit", "got ''"},
      {"external_id=", "external_id",
       "query parameter external_id: expected a string of 1..100 characters without control "
       "characters or leading or trailing spaces, got an empty string"},
      {"external_id=" + std::string(101, 'x'), "external_id", "got 101 characters"},
      {"external_id=SO%0A1", "external_id", "got a control character"},
      {"external_id=X%C2%85Y", "external_id", "got a control character"},  // C1 NEL
      {"external_id=%20SO-1%20", "external_id", "got ' SO-1 ' (spaces around it)"},
      {"changed_after=-1", "changed_after",
       "query parameter changed_after: expected a revision: an integer >= 0 (a page's "
       "next_changed_after), got '-1'"},
      {"changed_after=x", "changed_after", "got 'x'"},
      {"changed_after=", "changed_after", "got ''"},
      {"changed_after=9223372036854775808", "changed_after", "got '9223372036854775808'"},
      {"changed_after=3&after=1", "changed_after",
       "query parameter changed_after: expected changed_after alone, or after and external_id "
       "without it, got it with after"},
      {"changed_after=3&external_id=SO-1", "changed_after", "got it with external_id"},
  };
  for (const Case& c : cases) {
    const HttpReply r = server.request("GET", "/v1/orders?" + c.query, Tokens::kWms);
    expect_problem(r, 400, "invalid-request");
    EXPECT_EQ(r.json()["parameter"], c.parameter) << c.query;
    EXPECT_EQ(r.json()["in"], "query") << c.query;
    EXPECT_NE(r.json()["detail"].get<std::string>().find(c.detail), std::string::npos)
        << c.query << ": " << r.body;
    EXPECT_FALSE(r.json()["expected"].get<std::string>().empty()) << c.query;
  }
  // Every bad parameter at once, each named.
  const HttpReply all = server.request("GET", "/v1/orders?state=x&after=-1&limit=0", Tokens::kWms);
  expect_problem(all, 400, "invalid-request");
  std::vector<std::string> named;
  const json problem = all.json();
  for (const json& e : problem["errors"]) named.push_back(e["parameter"].get<std::string>());
  EXPECT_EQ(named, (std::vector<std::string>{"after", "limit", "state"}));
  EXPECT_TRUE(site.calls().empty()) << "validation must finish before the service is called";
}

TEST_F(ListOrdersTest, AnyRoleMayListNoTokenMayNotAndAnUnavailableSiteIs503) {
  for (const char* token : {Tokens::kWms, Tokens::kPicker, Tokens::kViewer, Tokens::kAdmin})
    EXPECT_EQ(server.request("GET", "/v1/orders", token).status, 200) << token;
  expect_problem(server.request("GET", "/v1/orders", nullptr), 401, "unauthorized");
  site.fail_next({ErrorKind::kUnavailable, "", "the order store is not reachable", ""});
  expect_problem(server.request("GET", "/v1/orders", Tokens::kViewer), 503, "unavailable");
  const HttpReply method = server.request("DELETE", "/v1/orders", Tokens::kWms);
  expect_problem(method, 405, "method-not-allowed");
  EXPECT_EQ(method.header("Allow"), "POST, GET");
}

TEST_F(HttpTest, ConflictOnCancelOfAStartedOrder) {
  ASSERT_EQ(server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k"))
                .status,
            201);
  site.mark_assigned(OrderId{0});
  const HttpReply r = server.request("POST", "/v1/orders/0/cancel", Tokens::kWms);
  expect_problem(r, 409, "conflict");
  EXPECT_NE(r.json()["detail"].get<std::string>().find("assigned"), std::string::npos);
  EXPECT_EQ(server.request("GET", "/v1/orders/0", Tokens::kWms).json()["state"], "assigned");
}

// RFC 9112 6.3: a request with neither Content-Length nor
// Transfer-Encoding has no body. A POST without a body (curl -X POST sends
// neither) is routed like one with Content-Length: 0, not refused as an
// unreadable body.
TEST_F(HttpTest, APostWithNoBodyHeadersHasAnEmptyBody) {
  ASSERT_EQ(server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k"))
                .status,
            201);
  const auto post = [&](const std::string& path) {
    return server.raw("POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " +
                      Tokens::kWms + "\r\nConnection: close\r\n\r\n");
  };
  const std::string cancelled = post("/v1/orders/0/cancel");
  EXPECT_EQ(cancelled.rfind("HTTP/1.1 200", 0), 0u) << cancelled;
  EXPECT_NE(cancelled.find("\"cancelled\""), std::string::npos) << cancelled;
  const std::string missing = post("/v1/orders/8/cancel");
  EXPECT_EQ(missing.rfind("HTTP/1.1 404", 0), 0u) << missing;
  const std::string bad_id = post("/v1/orders/x/cancel");
  EXPECT_EQ(bad_id.rfind("HTTP/1.1 400", 0), 0u) << bad_id;
  EXPECT_EQ(bad_id.find("could not be read"), std::string::npos) << bad_id;
}

// A route that reads no body refuses one, naming the route, rather than
// dropping what the client meant by it; no body, whitespace, and `{}` (some
// clients send it with every POST) are let through.
TEST_F(HttpTest, ARouteThatReadsNoBodyRefusesOne) {
  ASSERT_EQ(server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k"))
                .status,
            201);
  for (const char* body : {R"({"reason":"customer called"})", "[]", "null", "not json"}) {
    SCOPED_TRACE(body);
    const HttpReply r = server.request("POST", "/v1/orders/0/cancel", Tokens::kWms, body);
    expect_problem(r, 400, "invalid-request");
    EXPECT_EQ(r.json()["pointer"], "");
    EXPECT_EQ(r.json()["errors"][0]["detail"],
              "POST /v1/orders/{order_id}/cancel takes no body: nothing in it would be read");
    EXPECT_EQ(r.json()["errors"][0]["expected"], "no body, or {}");
  }
  EXPECT_EQ(server.request("GET", "/v1/orders/0", Tokens::kWms).json()["state"], "queued")
      << "a refused cancel cancels nothing";
  const HttpReply pause =
      server.request("POST", "/v1/robots/0/pause", Tokens::kAdmin, R"({"reason":"blocked aisle"})");
  expect_problem(pause, 400, "invalid-request");
  const HttpReply empty_object = server.request("POST", "/v1/orders/0/cancel", Tokens::kWms, "{}");
  ASSERT_EQ(empty_object.status, 200) << empty_object.body;
  EXPECT_EQ(empty_object.json()["state"], "cancelled");
  // Reaches the route: cancelled already.
  expect_problem(server.request("POST", "/v1/orders/0/cancel", Tokens::kWms, " \r\n"), 409,
                 "conflict");
}

TEST_F(HttpTest, CancelAndUpdate) {
  ASSERT_EQ(server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k"))
                .status,
            201);
  const HttpReply patch =
      server.request("PATCH", "/v1/orders/0", Tokens::kWms, R"({"priority":9,"due":null})");
  ASSERT_EQ(patch.status, 200) << patch.body;
  EXPECT_EQ(patch.json()["priority"], 9);
  EXPECT_TRUE(patch.json()["due"].is_null());
  const HttpReply nothing = server.request("PATCH", "/v1/orders/0", Tokens::kWms, "{}");
  expect_problem(nothing, 400, "invalid-request");
  const HttpReply badtime =
      server.request("PATCH", "/v1/orders/0", Tokens::kWms, R"({"due":"2025-02-30T10:00:00Z"})");
  expect_problem(badtime, 400, "invalid-request");
  EXPECT_EQ(badtime.json()["pointer"], "/due");

  const HttpReply cancel = server.request("POST", "/v1/orders/0/cancel", Tokens::kWms);
  ASSERT_EQ(cancel.status, 200) << cancel.body;
  EXPECT_EQ(cancel.json()["state"], "cancelled");
  expect_problem(server.request("PATCH", "/v1/orders/0", Tokens::kWms, R"({"priority":1})"), 409,
                 "conflict");
}

TEST_F(HttpTest, PickerFlowThroughTheDouble) {
  ASSERT_EQ(server.request("POST", "/v1/orders", Tokens::kWms, kOrder, "application/json", key("k"))
                .status,
            201);
  expect_problem(server.request("GET", "/v1/pickers/0/task", Tokens::kPicker), 409, "conflict");
  const HttpReply login = server.request("POST", "/v1/pickers/0/session", Tokens::kPicker, "");
  ASSERT_EQ(login.status, 201) << login.body;
  EXPECT_TRUE(login.json()["zone"].is_null());
  expect_problem(server.request("POST", "/v1/pickers/0/session", Tokens::kPicker, R"({"zone":1})"),
                 409, "conflict");
  const HttpReply badzone =
      server.request("POST", "/v1/pickers/1/session", Tokens::kPicker, R"({"zone":7})");
  expect_problem(badzone, 400, "invalid-request");
  EXPECT_EQ(badzone.json()["pointer"], "/zone");

  const HttpReply task = server.request("GET", "/v1/pickers/0/task", Tokens::kPicker);
  ASSERT_EQ(task.status, 200) << task.body;
  const json t = task.json();
  ASSERT_EQ(t["status"], "task");
  EXPECT_EQ(t["task"]["robot_label"], "R1");
  EXPECT_EQ(t["task"]["location"]["aisle"], 1);
  EXPECT_EQ(t["task"]["location"]["side"], "left");
  const json line = t["task"]["lines"][0];
  EXPECT_EQ(line["bin"], "L01001A");

  // A wrong SKU is refused, naming the field and what was expected.
  const json wrong = {
      {"line_id", line["line_id"]}, {"bin", "L01001A"}, {"sku", "SKU-2"}, {"quantity", 2}};
  const HttpReply refused =
      server.request("POST", "/v1/pickers/0/picks", Tokens::kPicker, wrong.dump());
  expect_problem(refused, 422, "mismatch");
  EXPECT_EQ(refused.json()["pointer"], "/sku");
  EXPECT_EQ(refused.json()["expected"], "SKU-1");
  const json wrong_bin = {
      {"line_id", line["line_id"]}, {"bin", "L09009A"}, {"sku", "SKU-1"}, {"quantity", 2}};
  EXPECT_EQ(server.request("POST", "/v1/pickers/0/picks", Tokens::kPicker, wrong_bin.dump())
                .json()["pointer"],
            "/bin");
  const json unknown = {
      {"line_id", line["line_id"]}, {"bin", "L01001A"}, {"sku", "SKU-404"}, {"quantity", 2}};
  expect_problem(server.request("POST", "/v1/pickers/0/picks", Tokens::kPicker, unknown.dump()),
                 422, "unknown-sku");

  const json right = {
      {"line_id", line["line_id"]}, {"bin", "L01001A"}, {"sku", "SKU-1"}, {"quantity", 2}};
  const HttpReply ok = server.request("POST", "/v1/pickers/0/picks", Tokens::kPicker, right.dump());
  ASSERT_EQ(ok.status, 200) << ok.body;
  EXPECT_EQ(ok.json()["line_state"], "picked");
  expect_problem(server.request("POST", "/v1/pickers/0/picks", Tokens::kPicker, right.dump()), 409,
                 "conflict");

  const json next = server.request("GET", "/v1/pickers/0/task", Tokens::kPicker).json();
  ASSERT_EQ(next["status"], "task");
  const json short_pick = {{"line_id", next["task"]["lines"][0]["line_id"]},
                           {"reason", "bin empty"}};
  const HttpReply shorted =
      server.request("POST", "/v1/pickers/0/shorts", Tokens::kPicker, short_pick.dump());
  ASSERT_EQ(shorted.status, 200) << shorted.body;
  EXPECT_EQ(shorted.json()["line_state"], "short");
  EXPECT_EQ(shorted.json()["order_state"], "picked");

  const json none = server.request("GET", "/v1/pickers/0/task", Tokens::kPicker).json();
  EXPECT_EQ(none["status"], "none");
  EXPECT_EQ(none["waiting"][0]["robot_label"], "R2");
  const json order = server.request("GET", "/v1/orders/0", Tokens::kWms).json();
  EXPECT_EQ(order["lines"][1]["state"], "short");
  EXPECT_EQ(order["lines"][1]["short_reason"], "bin empty");

  EXPECT_EQ(server.request("DELETE", "/v1/pickers/0/session", Tokens::kPicker).status, 204);
  expect_problem(server.request("DELETE", "/v1/pickers/0/session", Tokens::kPicker), 409,
                 "conflict");
}

TEST_F(HttpTest, ReadRoutes) {
  const json site_info = server.request("GET", "/v1/site", Tokens::kViewer).json();
  EXPECT_EQ(site_info["name"], "test-double");
  EXPECT_EQ(site_info["now"], "2025-06-01T08:00:00.000Z");
  const json robots = server.request("GET", "/v1/robots", Tokens::kPicker).json();
  ASSERT_EQ(robots["robots"].size(), 2u);
  EXPECT_EQ(robots["robots"][0]["state"], "waiting");
  EXPECT_EQ(robots["robots"][0]["dwell_started_at"], "2025-06-01T07:59:48.000Z");
  EXPECT_EQ(robots["robots"][0]["current_stop"]["fiducial"], 1001);
  EXPECT_EQ(server.request("GET", "/v1/robots/1", Tokens::kWms).json()["label"], "R2");
  const json pickers = server.request("GET", "/v1/pickers", Tokens::kViewer).json();
  EXPECT_EQ(pickers["pickers"][0]["position"]["source"], "last_pick");
  EXPECT_EQ(pickers["pickers"][0]["heading_to"], 0);
  EXPECT_EQ(server.request("GET", "/v1/pickers/1", Tokens::kViewer).json()["state"], "logged_out");
  const json visits = server.request("GET", "/v1/visits?limit=2", Tokens::kViewer).json();
  EXPECT_EQ(visits["visits"].size(), 2u);
  EXPECT_EQ(visits["visits"][0]["dwell_ms"], 12000);
  expect_problem(server.request("GET", "/v1/visits?robot=9", Tokens::kViewer), 404, "not-found");
  const json kpis = server.request("GET", "/v1/kpis", Tokens::kViewer).json();
  EXPECT_EQ(kpis["dwell_p95_ms"], 61000);
  EXPECT_EQ(kpis["window_ms"], 900000);
  EXPECT_DOUBLE_EQ(kpis["units_per_hour"].get<double>(), 420.5);
  const json history = server.request("GET", "/v1/kpis/history", Tokens::kViewer).json();
  EXPECT_EQ(history["interval_ms"], 5000);
  ASSERT_EQ(history["points"].size(), 2u);
  EXPECT_EQ(history["points"][1], kpis);
  EXPECT_DOUBLE_EQ(history["points"][0]["units_per_hour"].get<double>(), 400);
  EXPECT_EQ(server.request("GET", "/v1/settings/dwell", Tokens::kViewer).json()["rule"], "ratio");
}

TEST_F(HttpTest, MeNamesTheTokenAndThePickerItIsBoundTo) {
  const json shared = server.request("GET", "/v1/me", Tokens::kPicker).json();
  EXPECT_EQ(shared["name"], "picker-tablet");
  EXPECT_EQ(shared["role"], "picker");
  EXPECT_TRUE(shared["picker"].is_null()) << shared;
  const json bound = server.request("GET", "/v1/me", Tokens::kBoundPicker).json();
  EXPECT_EQ(bound["name"], "tablet-2");
  EXPECT_EQ(bound["role"], "picker");
  EXPECT_EQ(bound["picker"], (json{{"picker_id", 1}, {"label", "P2"}}));
  EXPECT_EQ(server.request("GET", "/v1/me", Tokens::kAdmin).json()["role"], "admin");
  expect_problem(server.request("GET", "/v1/me", nullptr), 401, "unauthorized");
  // Bound to a picker the site lacks: an error, never the null of a token
  // that may act for anyone.
  const HttpReply stale = server.request("GET", "/v1/me", Tokens::kBoundToNobody);
  expect_problem(stale, 500, "internal");
}

TEST_F(HttpTest, AdminRoutes) {
  const HttpReply pause = server.request("POST", "/v1/robots/1/pause", Tokens::kAdmin);
  ASSERT_EQ(pause.status, 200) << pause.body;
  EXPECT_EQ(pause.json()["state"], "paused");
  EXPECT_EQ(server.request("POST", "/v1/robots/1/resume", Tokens::kAdmin).json()["paused"], false);
  expect_problem(server.request("POST", "/v1/robots/5/pause", Tokens::kAdmin), 404, "not-found");
  const HttpReply zone =
      server.request("PUT", "/v1/pickers/1/zone", Tokens::kAdmin, R"({"zone":1})");
  ASSERT_EQ(zone.status, 200) << zone.body;
  EXPECT_EQ(zone.json()["zone"], 1);
  expect_problem(server.request("PUT", "/v1/pickers/1/zone", Tokens::kAdmin, "{}"), 400,
                 "invalid-request");
  const HttpReply dwell = server.request("PATCH", "/v1/settings/dwell", Tokens::kAdmin,
                                         R"({"max_dwell_ms":60000,"rule":"population"})");
  ASSERT_EQ(dwell.status, 200) << dwell.body;
  EXPECT_EQ(dwell.json()["max_dwell_ms"], 60000);
  EXPECT_EQ(dwell.json()["rule"], "population");
  const HttpReply bad = server.request("PATCH", "/v1/settings/dwell", Tokens::kAdmin,
                                       R"({"max_dwell_ms":10,"rule":"coin_flip"})");
  expect_problem(bad, 400, "invalid-request");
  ASSERT_EQ(bad.json()["errors"].size(), 2u);
  EXPECT_EQ(bad.json()["errors"][1]["pointer"], "/rule");
  EXPECT_NE(bad.json()["errors"][1]["expected"].get<std::string>().find("expected_gain"),
            std::string::npos);
}

TEST_F(HttpTest, ServiceErrorsMapToStatuses) {
  site.fail_next({ErrorKind::kUnavailable, "", "the order store is not reachable", ""});
  expect_problem(server.request("GET", "/v1/orders/0", Tokens::kWms), 503, "unavailable");
  site.fail_next({ErrorKind::kInternal, "", "secret internal detail", ""});
  const HttpReply internal = server.request("GET", "/v1/orders/0", Tokens::kWms);
  expect_problem(internal, 500, "internal");
  EXPECT_EQ(internal.body.find("secret internal detail"), std::string::npos);
  site.fail_next({ErrorKind::kForbidden, "", "line 4 is picker 1's task", ""});
  expect_problem(server.request("POST", "/v1/pickers/0/shorts", Tokens::kPicker,
                                R"({"line_id":4,"reason":"x"})"),
                 403, "forbidden");
}

TEST_F(HttpTest, HealthAndOpenApiArePublic) {
  const HttpReply health = server.request("GET", "/healthz", nullptr);
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(health.json()["status"], "ok");
  site.set_health({false, "store: disk full"});
  const HttpReply sick = server.request("GET", "/healthz", nullptr);
  expect_problem(sick, 503, "unavailable");
  EXPECT_NE(sick.body.find("disk full"), std::string::npos);

  const HttpReply doc = server.request("GET", "/v1/openapi.yaml", nullptr);
  EXPECT_EQ(doc.status, 200);
  EXPECT_EQ(doc.header("Content-Type"), "application/yaml");
  EXPECT_EQ(doc.body, std::string(openapi_document()));
}

TEST_F(HttpTest, MetricsCountRoutesByTemplateAndShowServiceGauges) {
  site.set_extra_gauges(
      {{"bad name!", "skipped", {}, 1}, {"fleetpick_things_total", "Things", {}, 4}});
  for (int i = 0; i < 3; ++i) server.request("GET", "/v1/orders/9", Tokens::kWms);
  server.request("GET", "/v1/nothing", Tokens::kWms);
  const HttpReply r = server.request("GET", "/metrics", Tokens::kViewer);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type").rfind("text/plain; version=0.0.4", 0), 0u);
  EXPECT_NE(
      r.body.find(
          R"(fleetpick_http_requests_total{method="GET",route="/v1/orders/{order_id}",status="404"} 3)"),
      std::string::npos)
      << r.body;
  EXPECT_NE(
      r.body.find(
          R"(fleetpick_http_request_duration_seconds_count{method="GET",route="/v1/orders/{order_id}"} 3)"),
      std::string::npos);
  EXPECT_NE(r.body.find(R"(le="+Inf"} 3)"), std::string::npos);
  EXPECT_NE(r.body.find(R"(route="unmatched")"), std::string::npos);
  EXPECT_NE(r.body.find("fleetpick_site_robots{state=\"waiting\"} 1"), std::string::npos);
  EXPECT_EQ(r.body.find("# TYPE fleetpick_site_robots gauge"),
            r.body.rfind("# TYPE fleetpick_site_robots gauge"));
  EXPECT_EQ(r.body.find("bad name!"), std::string::npos);
  // A service's _total is a counter, as Prometheus's rate() expects.
  EXPECT_NE(r.body.find("# TYPE fleetpick_things_total counter\nfleetpick_things_total 4\n"),
            std::string::npos)
      << r.body;
  EXPECT_NE(r.body.find("fleetpick_http_event_streams 0"), std::string::npos);
}

TEST(HttpUndeclared, AStatusTheRouteDoesNotDocumentBecomesA500AndIsCounted) {
  RecordingSiteService site;
  LoopbackServer server(site);
  // getOrder documents no 422: a mismatch from the service is a bug there.
  site.fail_next({ErrorKind::kMismatch, "/sku", "nonsense", "x"});
  const HttpReply r = server.request("GET", "/v1/orders/0", Tokens::kWms);
  expect_problem(r, 500, "internal");
  EXPECT_EQ(server.server().undeclared_responses(), 1u);
}

TEST(HttpLimits, OversizeBodyIsProblemJson413) {
  RecordingSiteService site;
  HttpLimits limits;
  limits.max_body_bytes = 2048;
  LoopbackServer server(site, limits);
  const std::string big = R"({"external_id":")" + std::string(3000, 'x') + R"(","lines":[]})";
  const HttpReply r =
      server.request("POST", "/v1/orders", Tokens::kWms, big, "application/json", key("k"));
  expect_problem(r, 413, "payload-too-large");
  EXPECT_NE(r.json()["detail"].get<std::string>().find("2048"), std::string::npos);
  EXPECT_TRUE(site.calls().empty());

  // Chunked transfer encoding is held to the same limit.
  httplib::Client c = server.client();
  const auto chunked = c.Post(
      "/v1/orders",
      {{"Authorization", std::string("Bearer ") + Tokens::kWms}, {"Idempotency-Key", "k"}},
      [&](size_t offset, httplib::DataSink& sink) {
        if (offset < big.size()) {
          sink.write(big.data() + offset, std::min<size_t>(512, big.size() - offset));
        } else {
          sink.done();
        }
        return true;
      },
      "application/json");
  ASSERT_TRUE(chunked);
  EXPECT_EQ(chunked->status, 413);
  EXPECT_EQ(chunked->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(server.server().undeclared_responses(), 0u);
}

TEST(HttpLimits, ValidateNamesTheLimit) {
  HttpLimits limits;
  limits.max_event_streams = limits.worker_threads;
  const Status st = validate(limits);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("max_event_streams"), std::string::npos);
  RecordingSiteService site;
  auto logger = std::make_shared<spdlog::logger>("t", std::make_shared<CapturingSink>());
  HttpServer server(site, Tokens::config(), limits, *logger);
  const Status bound = server.bind("127.0.0.1", 0);
  ASSERT_FALSE(bound.ok());
  EXPECT_NE(bound.error().message.find("max_event_streams"), std::string::npos);
}

TEST(HttpServerLifecycle, StopBeforeRunAndBindErrors) {
  RecordingSiteService site;
  auto logger = std::make_shared<spdlog::logger>("t", std::make_shared<CapturingSink>());
  HttpServer a(site, Tokens::config(), {}, *logger);
  ASSERT_TRUE(a.bind("127.0.0.1", 0).ok());
  EXPECT_GT(a.port(), 0);
  EXPECT_EQ(a.url(), "http://127.0.0.1:" + std::to_string(a.port()));
  HttpServer b(site, Tokens::config(), {}, *logger);
  const Status taken = b.bind("127.0.0.1", a.port());
  ASSERT_FALSE(taken.ok());
  EXPECT_NE(taken.error().message.find(std::to_string(a.port())), std::string::npos);
  // stop() before run(): run() then returns at once instead of serving.
  a.stop();
  EXPECT_TRUE(a.run().ok());
}

// ------------------------------------------------------------ events --

// Reads an event stream on its own thread; the test waits on what arrived.
class StreamReader {
 public:
  StreamReader(int port, std::string path, const char* token, httplib::Headers headers = {}) {
    headers.emplace("Authorization", std::string("Bearer ") + token);
    headers.emplace("Accept-Encoding", "gzip, deflate");
    thread_ = std::thread([this, port, path = std::move(path), headers = std::move(headers)] {
      httplib::Client c("127.0.0.1", port);
      c.set_read_timeout(std::chrono::seconds(20));
      const auto r = c.Get(
          path, headers,
          [&](const httplib::Response& response) {
            std::lock_guard lock(mu_);
            status_ = response.status;
            content_type_ = response.get_header_value("Content-Type");
            cv_.notify_all();
            return true;
          },
          [&](const char* data, size_t n) {
            std::lock_guard lock(mu_);
            if (disconnect_) return false;  // the client hangs up
            text_.append(data, n);
            cv_.notify_all();
            return true;
          });
      std::lock_guard lock(mu_);
      ended_ = true;
      if (r && status_ == 0) status_ = r->status;
      if (r && text_.empty()) text_ = r->body;
      cv_.notify_all();
    });
  }
  // Hangs up first, so that a test that failed half way ends (at the next
  // heartbeat) rather than waiting on a server that still streams.
  ~StreamReader() {
    disconnect();
    thread_.join();
  }

  // True once the text contains `needle`, false after the deadline.
  bool wait_for(const std::string& needle,
                std::chrono::milliseconds deadline = std::chrono::seconds(10)) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, deadline, [&] { return text_.find(needle) != std::string::npos; });
  }
  bool wait_ended(std::chrono::milliseconds deadline = std::chrono::seconds(10)) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, deadline, [&] { return ended_; });
  }
  std::string text() {
    std::lock_guard lock(mu_);
    return text_;
  }
  // Hangs up at the next chunk (a heartbeat at the latest) and keeps none
  // of it.
  void disconnect() {
    std::lock_guard lock(mu_);
    disconnect_ = true;
  }
  int status() {
    std::lock_guard lock(mu_);
    return status_;
  }
  std::string content_type() {
    std::lock_guard lock(mu_);
    return content_type_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::string text_, content_type_;
  int status_ = 0;
  bool ended_ = false;
  bool disconnect_ = false;
  std::thread thread_;
};

TEST(HttpEvents, StreamsEventsInOrderAndEndsOnStop) {
  RecordingSiteService site;
  LoopbackServer server(site);
  StreamReader reader(server.port(), "/v1/events?types=skip,pick_confirmed", Tokens::kViewer);
  ASSERT_TRUE(reader.wait_for(": stream open")) << reader.text();
  EXPECT_EQ(reader.status(), 200);
  EXPECT_EQ(reader.content_type(), "text/event-stream");
  EXPECT_EQ(server.server().open_event_streams(), 1);

  site.hub().publish(Millis{1}, EventKind::kRobotState, R"({"filtered":"out"})");
  site.hub().publish(Millis{2}, EventKind::kSkip, R"({"robot_id":1})");
  site.hub().publish(Millis{3}, EventKind::kPickConfirmed, "{\"line_id\":2,\n\"sku\":\"A\"}");
  ASSERT_TRUE(reader.wait_for("id: 3\n")) << reader.text();
  const std::string text = reader.text();
  EXPECT_NE(text.find("id: 2\nevent: skip\ndata: {\"robot_id\":1}\n\n"), std::string::npos) << text;
  EXPECT_NE(
      text.find("id: 3\nevent: pick_confirmed\ndata: {\"line_id\":2,\ndata: \"sku\":\"A\"}\n\n"),
      std::string::npos)
      << text;
  EXPECT_EQ(text.find("filtered"), std::string::npos);
  EXPECT_LT(text.find("id: 2"), text.find("id: 3"));

  server.stop();
  EXPECT_TRUE(reader.wait_ended());
  EXPECT_EQ(site.hub().subscribers(), 0u);
}

TEST(HttpEvents, StreamSlotsAreLimitedWith503) {
  RecordingSiteService site;
  HttpLimits limits;
  limits.worker_threads = 4;
  limits.max_event_streams = 1;
  LoopbackServer server(site, limits);
  StreamReader reader(server.port(), "/v1/events", Tokens::kViewer);
  ASSERT_TRUE(reader.wait_for(": stream open"));
  const HttpReply second = server.request("GET", "/v1/events", Tokens::kViewer);
  expect_problem(second, 503, "unavailable");
  EXPECT_EQ(second.header("Retry-After"), "5");
  // Requests are still served while the stream holds its thread.
  EXPECT_EQ(server.request("GET", "/v1/kpis", Tokens::kViewer).status, 200);
  server.stop();
  EXPECT_TRUE(reader.wait_ended());
  EXPECT_EQ(server.server().undeclared_responses(), 0u);
}

// A client that leaves an idle stream (closes its socket, no request of any
// kind) frees its slot soon, long before the next heartbeat would find it
// gone: with a few slots, reloading dashboards would otherwise lock every
// viewer out for up to a heartbeat.
TEST(HttpEvents, AClientThatLeavesAQuietStreamFreesItsSlotBeforeTheHeartbeat) {
  RecordingSiteService site;
  HttpLimits limits;
  limits.worker_threads = 4;
  limits.max_event_streams = 1;
  limits.event_heartbeat = Millis{600'000};
  LoopbackServer server(site, limits);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(server.port()));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  const std::string request = std::string("GET /v1/events HTTP/1.1\r\nHost: 127.0.0.1\r\n") +
                              "Authorization: Bearer " + Tokens::kViewer + "\r\n\r\n";
  ASSERT_EQ(::send(fd, request.data(), request.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(request.size()));
  timeval timeout{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  std::string got;
  char buffer[1024];
  while (got.find(": stream open") == std::string::npos) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    ASSERT_GT(n, 0) << got;
    got.append(buffer, static_cast<size_t>(n));
  }
  ASSERT_EQ(server.server().open_event_streams(), 1);
  expect_problem(server.request("GET", "/v1/events", Tokens::kViewer), 503, "unavailable");
  ::close(fd);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (server.server().open_event_streams() > 0) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the slot is still taken";
    std::this_thread::yield();
  }
  StreamReader next(server.port(), "/v1/events", Tokens::kViewer);
  EXPECT_TRUE(next.wait_for(": stream open")) << next.text();
  EXPECT_EQ(next.status(), 200);
  server.stop();
  EXPECT_TRUE(next.wait_ended());
}

TEST(HttpEvents, HeartbeatWhenQuiet) {
  RecordingSiteService site;
  HttpLimits limits;
  limits.event_heartbeat = Millis{20};
  LoopbackServer server(site, limits);
  StreamReader reader(server.port(), "/v1/events", Tokens::kViewer);
  EXPECT_TRUE(reader.wait_for(": keep-alive\n\n")) << reader.text();
  server.stop();
  EXPECT_TRUE(reader.wait_ended());
}

// The ids in an SSE text, in order (its "id: N" lines).
std::vector<uint64_t> ids_in(const std::string& text) {
  std::vector<uint64_t> ids;
  size_t at = 0;
  while (at < text.size()) {
    const size_t nl = text.find('\n', at);
    const std::string line = text.substr(at, nl == std::string::npos ? nl : nl - at);
    if (line.rfind("id: ", 0) == 0) ids.push_back(std::stoull(line.substr(4)));
    if (nl == std::string::npos) break;
    at = nl + 1;
  }
  return ids;
}

// A client reads, hangs up, misses some events, reconnects with the SSE
// Last-Event-ID header and gets exactly the events it missed, then live ones.
TEST(HttpEvents, AReconnectWithLastEventIdGetsExactlyTheMissedEvents) {
  RecordingSiteService site;
  HttpLimits limits;
  limits.event_heartbeat = Millis{20};  // so that a hung-up client is noticed soon
  LoopbackServer server(site, limits);
  {
    StreamReader first(server.port(), "/v1/events", Tokens::kViewer);
    ASSERT_TRUE(first.wait_for(": stream open")) << first.text();
    for (int i = 1; i <= 3; ++i) site.hub().publish(Millis{i}, EventKind::kSkip, "{}");
    ASSERT_TRUE(first.wait_for("id: 3\n")) << first.text();
    first.disconnect();
    EXPECT_TRUE(first.wait_ended());
    EXPECT_EQ(ids_in(first.text()), (std::vector<uint64_t>{1, 2, 3}));
  }
  // Published while it was away.
  site.hub().publish(Millis{4}, EventKind::kOrderState, R"({"order_id":7,"to":"packed"})");
  site.hub().publish(Millis{5}, EventKind::kRobotState, "{}");
  site.hub().publish(Millis{6}, EventKind::kSkip, "{}");

  StreamReader again(server.port(), "/v1/events", Tokens::kViewer, {{"Last-Event-ID", "3"}});
  ASSERT_TRUE(again.wait_for("id: 6\n")) << again.text();
  site.hub().publish(Millis{7}, EventKind::kSkip, "{}");
  ASSERT_TRUE(again.wait_for("id: 7\n")) << again.text();
  const std::string text = again.text();
  EXPECT_EQ(ids_in(text), (std::vector<uint64_t>{4, 5, 6, 7})) << text;
  EXPECT_NE(text.find("id: 4\nevent: order_state\ndata: {\"order_id\":7,\"to\":\"packed\"}\n\n"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("dropped"), std::string::npos) << text;
  EXPECT_NE(site.calls().back().find("resume_after=3"), std::string::npos) << site.calls().back();

  // The query parameter, for clients that cannot set headers; the filter
  // applies to the replay.
  StreamReader by_query(server.port(), "/v1/events?types=skip&last_event_id=1", Tokens::kViewer);
  ASSERT_TRUE(by_query.wait_for("id: 7\n")) << by_query.text();
  EXPECT_EQ(ids_in(by_query.text()), (std::vector<uint64_t>{2, 3, 6, 7})) << by_query.text();

  // Both, agreeing.
  StreamReader both(server.port(), "/v1/events?last_event_id=6", Tokens::kViewer,
                    {{"Last-Event-ID", "6"}});
  ASSERT_TRUE(both.wait_for("id: 7\n")) << both.text();
  EXPECT_EQ(ids_in(both.text()), (std::vector<uint64_t>{7}));

  server.stop();
  EXPECT_TRUE(again.wait_ended());
  EXPECT_TRUE(by_query.wait_ended());
  EXPECT_TRUE(both.wait_ended());
  EXPECT_EQ(server.server().undeclared_responses(), 0u);
}

// An id this server never gave (it restarted, so seqs began again at 1):
// the client is told at once, with this server's latest id as the notice's
// own, and gets live events after it.
TEST(HttpEvents, AnUnknownOrExpiredIdIsSaidWithAReason) {
  RecordingSiteService site;  // a replay window of 16 events
  LoopbackServer server(site);
  site.hub().publish(Millis{1}, EventKind::kSkip, "{}");
  site.hub().publish(Millis{2}, EventKind::kSkip, "{}");
  StreamReader ahead(server.port(), "/v1/events", Tokens::kViewer, {{"Last-Event-ID", "9000"}});
  ASSERT_TRUE(ahead.wait_for("reason")) << ahead.text();
  EXPECT_NE(ahead.text().find(
                "id: 2\nevent: dropped\ndata: {\"dropped\":0,\"reason\":\"unknown_id\"}\n\n"),
            std::string::npos)
      << ahead.text();
  site.hub().publish(Millis{3}, EventKind::kSkip, "{}");
  ASSERT_TRUE(ahead.wait_for("id: 3\nevent: skip\n")) << ahead.text();
  EXPECT_EQ(ids_in(ahead.text()), (std::vector<uint64_t>{2, 3}));  // the notice's, then 3

  for (int i = 4; i <= 30; ++i) site.hub().publish(Millis{i}, EventKind::kSkip, "{}");
  const EventHub::Window window = site.hub().window();
  ASSERT_GT(window.first, 3u);
  StreamReader behind(server.port(), "/v1/events", Tokens::kViewer, {{"Last-Event-ID", "1"}});
  ASSERT_TRUE(behind.wait_for("id: 30\n")) << behind.text();
  EXPECT_NE(behind.text().find(fmt::format(
                "id: {}\nevent: dropped\ndata: {{\"dropped\":{},\"reason\":\"expired\"}}\n\n",
                window.first - 1, window.first - 2)),
            std::string::npos)
      << behind.text();
  server.stop();
  EXPECT_TRUE(ahead.wait_ended());
  EXPECT_TRUE(behind.wait_ended());
}

TEST_F(HttpTest, ABadLastEventIdIs400NamingTheHeaderOrParameter) {
  struct Case {
    std::string path;
    httplib::Headers headers;
    std::string in, parameter;
  };
  const std::vector<Case> cases = {
      {"/v1/events", {{"Last-Event-ID", "abc"}}, "header", "Last-Event-ID"},
      {"/v1/events", {{"Last-Event-ID", "-1"}}, "header", "Last-Event-ID"},
      {"/v1/events", {{"Last-Event-ID", "18446744073709551616"}}, "header", "Last-Event-ID"},
      {"/v1/events?last_event_id=1.5", {}, "query", "last_event_id"},
      {"/v1/events?last_event_id=%2B5", {}, "query", "last_event_id"},
      {"/v1/events?last_event_id=5", {{"Last-Event-ID", "6"}}, "query", "last_event_id"},
  };
  for (const Case& c : cases) {
    const HttpReply r = server.request("GET", c.path, Tokens::kViewer, "", "", c.headers);
    expect_problem(r, 400, "invalid-request");
    EXPECT_EQ(r.json()["in"], c.in) << c.path << " " << r.body;
    EXPECT_EQ(r.json()["parameter"], c.parameter) << c.path << " " << r.body;
    EXPECT_NE(r.json()["detail"].get<std::string>().find("expected"), std::string::npos) << r.body;
  }
  // Both the filter and the id wrong: both named.
  const HttpReply two =
      server.request("GET", "/v1/events?types=nope&last_event_id=x", Tokens::kViewer);
  expect_problem(two, 400, "invalid-request");
  EXPECT_EQ(two.json()["errors"].size(), 2u) << two.body;
  EXPECT_TRUE(site.calls().empty());  // refused before subscribing
}

}  // namespace
}  // namespace fleetpick::server::testing
