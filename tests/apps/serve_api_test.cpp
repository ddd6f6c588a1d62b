// The API of the real `fleetpick serve` process over loopback: every route's
// happy path, auth (401/403), the error cases (400, 404, 409, 413, 422),
// idempotent resubmission, the picker flow (a wrong scan refused, a short
// line, the order packed with one short line), and listing orders page by
// page with a state filter, each entry as GET /v1/orders/{id} reads.
//
// Waiting: the tests wait for the site by asking the API again until a
// condition holds or a deadline passes (the site clock runs at --speed 50,
// so robots reach their stops in well under a second); they never sleep.
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "fleetpick/server/json_io.h"
#include "server/serve_process.h"

namespace {

using fleetpick::Millis;
using fleetpick::server::testing::ServeProcess;
using json = nlohmann::json;
namespace fs = std::filesystem;

const std::string kWms = "wms-token-0123456789abcdef";
const std::string kPicker = "picker-token-0123456789abcdef";
const std::string kViewer = "viewer-token-0123456789abcdef";
const std::string kAdmin = "admin-token-0123456789abcdef";

std::string scenario() { return std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/wms-orders.yaml"; }

class ServeApi : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    state_ = fs::temp_directory_path() / ("fleetpick-serve-api-" + std::to_string(::getpid()));
    fs::remove_all(state_);
    ServeProcess::Options options;
    options.env["FLEETPICK_TOKENS"] = "wms:wms:" + kWms + ",picker:picker:" + kPicker +
                                      ",viewer:viewer:" + kViewer + ",admin:admin:" + kAdmin;
    auto server = ServeProcess::start(
        FLEETPICK_BIN,
        {"serve", "--port", "0", "--scenario", scenario(), "--orders", "api", "--pickers", "people",
         "--speed", "50", "--state-dir", state_.string(), "--max-body", "65536"},
        options);
    ASSERT_TRUE(server.ok()) << server.error().message;
    server_ = std::move(server).value().release();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    fs::remove_all(state_);
  }

  static httplib::Client client() {
    httplib::Client c("127.0.0.1", server_->port());
    c.set_read_timeout(10, 0);
    return c;
  }
  static httplib::Headers bearer(const std::string& token) {
    return {{"Authorization", "Bearer " + token}};
  }
  static httplib::Headers submit_headers(const std::string& key) {
    return {{"Authorization", "Bearer " + kWms}, {"Idempotency-Key", key}};
  }
  static json order_body(const std::string& id, std::vector<std::pair<std::string, int>> lines) {
    json l = json::array();
    for (auto& [sku, q] : lines) l.push_back({{"sku", sku}, {"quantity", q}});
    return {{"external_id", id}, {"lines", l}};
  }
  // Asks again until `done` holds for the body of GET path, or the deadline.
  static json poll(const std::string& path, const std::string& token,
                   const std::function<bool(const json&)>& done,
                   std::chrono::seconds deadline = std::chrono::seconds(30)) {
    auto c = client();
    const auto until = std::chrono::steady_clock::now() + deadline;
    json last;
    while (std::chrono::steady_clock::now() < until) {
      auto res = c.Get(path, bearer(token));
      if (res && res->status == 200) {
        last = json::parse(res->body);
        if (done(last)) return last;
      }
    }
    ADD_FAILURE() << "timed out waiting on " << path << "; last: " << last.dump();
    return last;
  }

  static inline fs::path state_;
  static inline ServeProcess* server_ = nullptr;
};

TEST_F(ServeApi, HealthAndDocumentNeedNoToken) {
  auto c = client();
  auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  auto doc = c.Get("/v1/openapi.yaml");
  ASSERT_TRUE(doc);
  EXPECT_EQ(doc->status, 200);
  EXPECT_NE(doc->body.find("openapi: 3.1"), std::string::npos);
}

TEST_F(ServeApi, NoTokenIs401AndWrongRoleIs403) {
  auto c = client();
  auto none = c.Get("/v1/robots");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_NE(none->get_header_value("WWW-Authenticate").find("Bearer"), std::string::npos);
  EXPECT_EQ(none->get_header_value("Content-Type"), "application/problem+json");
  auto bad = c.Get("/v1/robots", bearer("not-a-token-0123456789abcdef"));
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 401);
  auto headers = bearer(kPicker);
  headers.emplace("Idempotency-Key", "role-test");
  auto wrong = c.Post("/v1/orders", headers, order_body("R-1", {{"SKU000370", 1}}).dump(),
                      "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 403);
  auto metrics = c.Get("/metrics", bearer(kViewer));
  ASSERT_TRUE(metrics);
  EXPECT_EQ(metrics->status, 200);
  EXPECT_NE(metrics->body.find("fleetpick_robots"), std::string::npos);
  // The tokens never reach the log.
  const std::string log = server_->stderr_text();
  for (const std::string& t : {kWms, kPicker, kViewer, kAdmin})
    EXPECT_EQ(log.find(t), std::string::npos) << "token in the log";
}

TEST_F(ServeApi, SubmitIsIdempotentAndQueryable) {
  auto c = client();
  const std::string body = order_body("IDEM-1", {{"SKU000370", 1}, {"SKU000149", 2}}).dump();
  auto first = c.Post("/v1/orders", submit_headers("idem-1"), body, "application/json");
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 201) << first->body;
  const json created = json::parse(first->body);
  auto again = c.Post("/v1/orders", submit_headers("idem-1"), body, "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200) << again->body;
  const json replayed = json::parse(again->body);
  EXPECT_EQ(replayed.dump().find("\"created\":true"), std::string::npos);
  EXPECT_NE(created.dump().find("\"created\":true"), std::string::npos);
  // Same key, other orders: a conflict, nothing created.
  auto other = c.Post("/v1/orders", submit_headers("idem-1"),
                      order_body("IDEM-2", {{"SKU000370", 1}}).dump(), "application/json");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 409);
  // Another key, an external id taken: the conflict points at the member,
  // on this route without the batch form's /orders/0.
  auto taken = c.Post("/v1/orders", submit_headers("idem-3"),
                      order_body("IDEM-1", {{"SKU000370", 1}}).dump(), "application/json");
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->status, 409) << taken->body;
  const json problem = json::parse(taken->body);
  EXPECT_EQ(problem["pointer"], "/external_id") << taken->body;
  EXPECT_EQ(problem["detail"].get<std::string>().rfind("external_id: 'IDEM-1' already exists", 0),
            0u)
      << taken->body;
  auto clash = c.Post(
      "/v1/order-batches", submit_headers("idem-4"),
      json{{"orders",
            {order_body("IDEM-5", {{"SKU000370", 1}}), order_body("IDEM-1", {{"SKU000370", 1}})}}}
          .dump(),
      "application/json");
  ASSERT_TRUE(clash);
  EXPECT_EQ(clash->status, 409) << clash->body;
  EXPECT_EQ(json::parse(clash->body)["pointer"], "/orders/1/external_id") << clash->body;
  // The order and its lines.
  const std::string location = first->get_header_value("Location");
  ASSERT_FALSE(location.empty());
  auto got = c.Get(location, bearer(kViewer));
  ASSERT_TRUE(got);
  ASSERT_EQ(got->status, 200);
  const json order = json::parse(got->body);
  EXPECT_EQ(order["external_id"], "IDEM-1");
  EXPECT_EQ(order["lines"].size(), 2u);
  EXPECT_TRUE(order.contains("release_at") && order["release_at"].is_null()) << order.dump();
  // A batch, all or nothing: one unknown SKU refuses the whole batch.
  json batch = {
      {"orders", {order_body("B-1", {{"SKU000370", 1}}), order_body("B-2", {{"NOPE", 1}})}}};
  auto refused =
      c.Post("/v1/order-batches", submit_headers("batch-1"), batch.dump(), "application/json");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 422);
  EXPECT_NE(refused->body.find("/orders/1/lines/0/sku"), std::string::npos) << refused->body;
  batch["orders"][1] = order_body("B-2", {{"SKU000149", 1}});
  auto accepted =
      c.Post("/v1/order-batches", submit_headers("batch-2"), batch.dump(), "application/json");
  ASSERT_TRUE(accepted);
  EXPECT_EQ(accepted->status, 201) << accepted->body;
}

TEST_F(ServeApi, MalformedOversizeUnknownAndMissing) {
  auto c = client();
  auto malformed =
      c.Post("/v1/orders", submit_headers("bad-json"), "{\"external_id\": ", "application/json");
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
  EXPECT_EQ(malformed->get_header_value("Content-Type"), "application/problem+json");
  auto wrong_type = c.Post(
      "/v1/orders", submit_headers("bad-type"),
      json{{"external_id", "T-1"}, {"lines", {{{"sku", "SKU000370"}, {"quantity", "two"}}}}}.dump(),
      "application/json");
  ASSERT_TRUE(wrong_type);
  EXPECT_EQ(wrong_type->status, 400);
  EXPECT_NE(wrong_type->body.find("/lines/0/quantity"), std::string::npos) << wrong_type->body;
  // Every unknown SKU of the order is named in one answer, not only the first.
  auto unknown =
      c.Post("/v1/orders", submit_headers("unknown-sku"),
             order_body("U-1", {{"NO-SUCH-SKU", 1}, {"SKU000370", 1}, {"SKU-00017", 2}}).dump(),
             "application/json");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 422);
  const json problem = json::parse(unknown->body);
  ASSERT_EQ(problem["errors"].size(), 2u) << unknown->body;
  EXPECT_EQ(problem["errors"][0]["pointer"], "/lines/0/sku");
  EXPECT_EQ(problem["errors"][1]["pointer"], "/lines/2/sku");
  EXPECT_NE(problem["errors"][1]["detail"].get<std::string>().find("'SKU-00017'"),
            std::string::npos)
      << unknown->body;
  EXPECT_NE(problem["detail"].get<std::string>().find("(and 1 more in errors)"), std::string::npos)
      << unknown->body;
  auto big =
      c.Post("/v1/orders", submit_headers("big"), std::string(70000, ' '), "application/json");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);
  auto missing = c.Get("/v1/orders/999999", bearer(kViewer));
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  auto no_robot = c.Get("/v1/robots/999", bearer(kViewer));
  ASSERT_TRUE(no_robot);
  EXPECT_EQ(no_robot->status, 404);
}

TEST_F(ServeApi, CancelQueuedOnlyAndChangePriority) {
  auto c = client();
  // No picker is logged in yet in this test's order, so an order the robots
  // take stays on its robot: cancel one at once, while it is queued.
  json batch = json::array();
  auto res = c.Post("/v1/orders", submit_headers("cancel-1"),
                    order_body("C-1", {{"SKU000392", 1}}).dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201);
  const std::string location = res->get_header_value("Location");
  auto patch = c.Patch(location, bearer(kWms), json{{"priority", 5}}.dump(), "application/json");
  ASSERT_TRUE(patch);
  EXPECT_EQ(patch->status, 200) << patch->body;
  EXPECT_EQ(json::parse(patch->body)["priority"], 5);
  auto cancel = c.Post(location + "/cancel", bearer(kWms), "", "application/json");
  ASSERT_TRUE(cancel);
  // A robot may have taken it in the moment between: then 409, else 200.
  ASSERT_TRUE(cancel->status == 200 || cancel->status == 409) << cancel->body;
  if (cancel->status == 200) {
    EXPECT_EQ(json::parse(cancel->body)["state"], "cancelled");
    auto twice = c.Post(location + "/cancel", bearer(kWms), "", "application/json");
    ASSERT_TRUE(twice);
    EXPECT_EQ(twice->status, 409);
  }
  // An order on a robot cannot be cancelled.
  auto taken = c.Post("/v1/orders", submit_headers("cancel-2"),
                      order_body("C-2", {{"SKU000392", 1}}).dump(), "application/json");
  ASSERT_TRUE(taken);
  const std::string taken_at = taken->get_header_value("Location");
  poll(taken_at, kViewer, [](const json& o) { return o["state"] != "queued"; });
  auto refused = c.Post(taken_at + "/cancel", bearer(kWms), "", "application/json");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 409) << refused->body;
}

TEST_F(ServeApi, AHeldOrderStartsAtItsReleaseTimeAndCanBeChangedOrCancelledMeanwhile) {
  auto c = client();
  auto site = c.Get("/v1/site", bearer(kViewer));
  ASSERT_TRUE(site && site->status == 200);
  const auto site_now = [&] {
    auto res = c.Get("/v1/site", bearer(kViewer));
    EXPECT_TRUE(res && res->status == 200);
    return fleetpick::server::parse_timestamp(json::parse(res->body)["now"].get<std::string>())
        .value();
  };
  const Millis now = site_now();
  // --speed 50: two site minutes are 2.4 s; an hour is 72 s.
  const Millis soon = now + Millis{2 * 60 * 1000}, later = now + Millis{3600 * 1000};
  json soon_order = order_body("H-SOON", {{"SKU000149", 1}});
  soon_order["release_at"] = fleetpick::server::format_timestamp(soon);
  json later_order = order_body("H-LATER", {{"SKU000149", 1}});
  later_order["release_at"] = fleetpick::server::format_timestamp(later);
  auto res = c.Post("/v1/order-batches", submit_headers("held-1"),
                    json{{"orders", {soon_order, later_order}}}.dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201) << res->body;
  const json created = json::parse(res->body)["orders"];
  const std::string soon_at = "/v1/orders/" + std::to_string(created[0]["order_id"].get<int>());
  const std::string later_at = "/v1/orders/" + std::to_string(created[1]["order_id"].get<int>());

  // Held: queued, and its changes and its cancel apply (no robot can have
  // taken it meanwhile, so the cancel is certain).
  auto patch = c.Patch(later_at, bearer(kWms), json{{"priority", 7}}.dump(), "application/json");
  ASSERT_TRUE(patch);
  EXPECT_EQ(patch->status, 200) << patch->body;
  EXPECT_EQ(json::parse(patch->body)["priority"], 7);
  // The order shows the release time it is held until; one without shows null.
  EXPECT_EQ(json::parse(patch->body)["release_at"], fleetpick::server::format_timestamp(later));
  auto cancel = c.Post(later_at + "/cancel", bearer(kWms), "", "application/json");
  ASSERT_TRUE(cancel);
  EXPECT_EQ(cancel->status, 200) << cancel->body;
  EXPECT_EQ(json::parse(cancel->body)["state"], "cancelled");
  // Cancelled already: a conflict, as for an order a robot could have taken.
  auto twice = c.Post(later_at + "/cancel", bearer(kWms), "", "application/json");
  ASSERT_TRUE(twice);
  EXPECT_EQ(twice->status, 409) << twice->body;

  // The other one is not given to a robot before its release time, and
  // shows that time once on a robot too (the controller's view).
  const json released =
      poll(soon_at, kViewer, [](const json& o) { return o["state"] != "queued"; });
  EXPECT_GE(site_now(), soon);
  EXPECT_EQ(released["release_at"], fleetpick::server::format_timestamp(soon)) << released.dump();

  json bad = order_body("H-BAD", {{"SKU000149", 1}});
  bad["release_at"] = "tomorrow";
  auto refused = c.Post("/v1/orders", submit_headers("held-bad"), bad.dump(), "application/json");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 400);
  EXPECT_NE(refused->body.find("/release_at"), std::string::npos) << refused->body;
}

TEST_F(ServeApi, SupervisorRoutesAndTheEventStream) {
  auto c = client();
  // The twin's robots pause in the world itself; only admin may ask, and
  // the robot's view shows the pause until it is resumed.
  auto pause = c.Post("/v1/robots/0/pause", bearer(kAdmin), "", "application/json");
  ASSERT_TRUE(pause);
  ASSERT_EQ(pause->status, 200) << pause->body;
  EXPECT_EQ(json::parse(pause->body)["paused"], true) << pause->body;
  EXPECT_EQ(json::parse(pause->body)["state"], "paused") << pause->body;
  auto seen = c.Get("/v1/robots/0", bearer(kViewer));
  ASSERT_TRUE(seen);
  EXPECT_EQ(json::parse(seen->body)["paused"], true) << seen->body;
  auto viewer_pause = c.Post("/v1/robots/0/resume", bearer(kViewer), "", "application/json");
  ASSERT_TRUE(viewer_pause);
  EXPECT_EQ(viewer_pause->status, 403);
  auto resume = c.Post("/v1/robots/0/resume", bearer(kAdmin), "", "application/json");
  ASSERT_TRUE(resume);
  ASSERT_EQ(resume->status, 200) << resume->body;
  EXPECT_EQ(json::parse(resume->body)["paused"], false) << resume->body;
  auto unknown = c.Post("/v1/robots/9999/pause", bearer(kAdmin), "", "application/json");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404) << unknown->body;
  EXPECT_EQ(unknown->get_header_value("Content-Type"), "application/problem+json");

  // Dwell settings: read by anyone, changed live by admin, checked.
  auto before = c.Get("/v1/settings/dwell", bearer(kViewer));
  ASSERT_TRUE(before);
  ASSERT_EQ(before->status, 200) << before->body;
  auto patch = c.Patch("/v1/settings/dwell", bearer(kAdmin), json{{"max_dwell_ms", 45000}}.dump(),
                       "application/json");
  ASSERT_TRUE(patch);
  EXPECT_EQ(patch->status, 200) << patch->body;
  auto after = c.Get("/v1/settings/dwell", bearer(kViewer));
  ASSERT_TRUE(after);
  EXPECT_EQ(json::parse(after->body)["max_dwell_ms"], 45000) << after->body;
  auto too_short = c.Patch("/v1/settings/dwell", bearer(kAdmin), json{{"max_dwell_ms", 5}}.dump(),
                           "application/json");
  ASSERT_TRUE(too_short);
  EXPECT_EQ(too_short->status, 400);
  EXPECT_NE(too_short->body.find("max_dwell_ms"), std::string::npos) << too_short->body;
  auto wms_patch = c.Patch("/v1/settings/dwell", bearer(kWms), json{{"max_dwell_ms", 30000}}.dump(),
                           "application/json");
  ASSERT_TRUE(wms_patch);
  EXPECT_EQ(wms_patch->status, 403);
  EXPECT_EQ(json::parse(c.Get("/v1/settings/dwell", bearer(kViewer))->body)["max_dwell_ms"], 45000);

  // A picker's zone: admin only; a zone the site lacks is 400.
  auto zone = c.Put("/v1/pickers/1/zone", bearer(kAdmin), json{{"zone", nullptr}}.dump(),
                    "application/json");
  ASSERT_TRUE(zone);
  EXPECT_EQ(zone->status, 200) << zone->body;
  auto no_zone =
      c.Put("/v1/pickers/1/zone", bearer(kAdmin), json{{"zone", 999}}.dump(), "application/json");
  ASSERT_TRUE(no_zone);
  EXPECT_EQ(no_zone->status, 400) << no_zone->body;
  auto wms_zone =
      c.Put("/v1/pickers/1/zone", bearer(kWms), json{{"zone", nullptr}}.dump(), "application/json");
  ASSERT_TRUE(wms_zone);
  EXPECT_EQ(wms_zone->status, 403);

  // The event stream: a snapshot arrives (every 500 ms), then we hang up.
  std::string stream;
  auto events =
      c.Get("/v1/events?types=snapshot", bearer(kViewer), [&](const char* data, size_t n) {
        stream.append(data, n);
        return stream.find("event: snapshot") == std::string::npos;
      });
  EXPECT_NE(stream.find("event: snapshot"), std::string::npos) << stream.substr(0, 300);
  EXPECT_EQ(c.Get("/v1/events")->status, 401);
}

// A dashboard opened now draws its sparklines from the last hour: samples
// every 5 s of site time (at --speed 50, 0.1 s), oldest first, each the
// KPIs of its snapshot.
TEST_F(ServeApi, TheKpiHistoryHasASampleEveryFiveSecondsOfSiteTime) {
  auto c = client();
  json history;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    auto res = c.Get("/v1/kpis/history", bearer(kViewer));
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << res->body;
    history = json::parse(res->body);
    if (history["points"].size() >= 3) break;
  }
  EXPECT_EQ(history["interval_ms"], 5000);
  ASSERT_GE(history["points"].size(), 3u) << history.dump();
  Millis last{0};
  for (const json& point : history["points"]) {
    const Millis at = fleetpick::server::parse_timestamp(point["at"].get<std::string>()).value();
    if (last.count() > 0) {
      EXPECT_GE((at - last).count(), 5000) << history.dump();
    }
    last = at;
    EXPECT_EQ(point["window_ms"], 900000);
    EXPECT_TRUE(point.contains("units_per_hour"));
  }
  EXPECT_EQ(c.Get("/v1/kpis/history")->status, 401);
}

TEST_F(ServeApi, PickerFlowWithWrongScanAndShort) {
  auto c = client();
  auto login = c.Post("/v1/pickers/0/session", bearer(kPicker), json{{"zone", nullptr}}.dump(),
                      "application/json");
  ASSERT_TRUE(login);
  ASSERT_EQ(login->status, 201) << login->body;
  auto twice =
      c.Post("/v1/pickers/0/session", bearer(kPicker), json::object().dump(), "application/json");
  ASSERT_TRUE(twice);
  EXPECT_EQ(twice->status, 409);
  auto res =
      c.Post("/v1/orders", submit_headers("flow-1"),
             order_body("FLOW-1", {{"SKU000329", 2}, {"SKU000149", 3}}).dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201);
  const std::string location = res->get_header_value("Location");
  const int64_t order_id = json::parse(res->body)["order_id"];
  int confirmed = 0, shorted = 0, refused = 0;
  bool rezoned = false;
  // Serve every task this picker gets until our order is done: other
  // tests' orders may come first.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < until) {
    auto order = c.Get(location, bearer(kViewer));
    ASSERT_TRUE(order);
    if (json::parse(order->body)["state"] == "packed") break;
    auto task = c.Get("/v1/pickers/0/task", bearer(kPicker));
    ASSERT_TRUE(task);
    ASSERT_EQ(task->status, 200) << task->body;
    const json next = json::parse(task->body);
    if (next["status"] != "task") continue;
    if (!rezoned) {
      // A busy picker's zone may change: it keeps this task (was a 409,
      // "busy: change the zone when it is idle", which a picker that goes
      // from robot to robot seldom is).
      // It was logged in to the whole site (zone null); now zone 0, the one
      // zone of this site.
      auto zone = c.Put("/v1/pickers/0/zone", bearer(kAdmin), json{{"zone", 0}}.dump(),
                        "application/json");
      ASSERT_TRUE(zone);
      EXPECT_EQ(zone->status, 200) << zone->body;
      EXPECT_NE(json::parse(zone->body)["state"], "idle") << zone->body;
      EXPECT_EQ(json::parse(zone->body)["zone"], 0) << zone->body;
      auto same = c.Get("/v1/pickers/0/task", bearer(kPicker));
      ASSERT_TRUE(same);
      EXPECT_EQ(json::parse(same->body)["task"]["robot_id"], next["task"]["robot_id"])
          << same->body;
      rezoned = true;
    }
    for (const json& line : next["task"]["lines"]) {
      const bool ours = line["order_id"] == order_id;
      if (ours && refused == 0) {
        json wrong = {{"line_id", line["line_id"]},
                      {"bin", line["bin"]},
                      {"sku", line["sku"] == "SKU000370" ? "SKU000392" : "SKU000370"},
                      {"quantity", line["quantity"]}};
        auto no = c.Post("/v1/pickers/0/picks", bearer(kPicker), wrong.dump(), "application/json");
        ASSERT_TRUE(no);
        EXPECT_EQ(no->status, 422) << no->body;
        EXPECT_NE(no->body.find("/sku"), std::string::npos) << no->body;
        ++refused;
      }
      if (ours && line["sku"] == "SKU000149") {
        json s = {{"line_id", line["line_id"]}, {"picked_quantity", 1}, {"reason", "bin empty"}};
        auto ok = c.Post("/v1/pickers/0/shorts", bearer(kPicker), s.dump(), "application/json");
        ASSERT_TRUE(ok);
        ASSERT_EQ(ok->status, 200) << ok->body;
        ++shorted;
        continue;
      }
      json pick = {{"line_id", line["line_id"]},
                   {"bin", line["bin"]},
                   {"sku", line["sku"]},
                   {"quantity", line["quantity"]}};
      auto ok = c.Post("/v1/pickers/0/picks", bearer(kPicker), pick.dump(), "application/json");
      ASSERT_TRUE(ok);
      ASSERT_EQ(ok->status, 200) << ok->body;
      if (ours) ++confirmed;
    }
  }
  EXPECT_EQ(refused, 1);
  EXPECT_EQ(confirmed, 1);
  EXPECT_EQ(shorted, 1);
  const json done = poll(location, kViewer, [](const json& o) { return o["state"] == "packed"; });
  ASSERT_EQ(done["lines"].size(), 2u);
  int shorts = 0;
  for (const json& line : done["lines"]) shorts += line["state"] == "short";
  EXPECT_EQ(shorts, 1) << done.dump();
  // Everyone's views.
  for (const std::string path : {"/v1/robots", "/v1/pickers", "/v1/visits", "/v1/kpis", "/v1/site",
                                 "/v1/settings/dwell", "/v1/robots/0", "/v1/pickers/0"}) {
    auto view = c.Get(path, bearer(kViewer));
    ASSERT_TRUE(view) << path;
    EXPECT_EQ(view->status, 200) << path << ": " << view->body;
  }
  auto out = c.Delete("/v1/pickers/0/session", bearer(kPicker));
  ASSERT_TRUE(out);
  EXPECT_TRUE(out->status == 200 || out->status == 204) << out->body;
}

TEST_F(ServeApi, ListOrdersPagesByIdFiltersByStateAndEachEntryIsTheOrdersOwnView) {
  auto c = client();
  const auto get = [&](const std::string& path) {
    auto res = c.Get(path, bearer(kViewer));
    EXPECT_TRUE(res) << path;
    if (!res) return json();
    EXPECT_EQ(res->status, 200) << path << ": " << res->body;
    return json::parse(res->body);
  };
  // Held an hour (72 s at --speed 50): queued, and cancelled for certain,
  // for the whole test, so that a list and a GET must agree exactly.
  auto site = c.Get("/v1/site", bearer(kViewer));
  ASSERT_TRUE(site && site->status == 200);
  const Millis now =
      fleetpick::server::parse_timestamp(json::parse(site->body)["now"].get<std::string>()).value();
  json orders = json::array();
  for (int i = 0; i < 5; ++i) {
    json o = order_body("LIST-" + std::to_string(i), {{"SKU000149", 1 + i}});
    o["release_at"] = fleetpick::server::format_timestamp(now + Millis{3600 * 1000});
    orders.push_back(o);
  }
  auto res = c.Post("/v1/order-batches", submit_headers("list-1"), json{{"orders", orders}}.dump(),
                    "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201) << res->body;
  const json created = json::parse(res->body);
  std::vector<int64_t> ours;
  for (const json& o : created["orders"]) ours.push_back(o["order_id"]);
  for (const int64_t id : {ours[1], ours[3]}) {
    auto cancel = c.Post("/v1/orders/" + std::to_string(id) + "/cancel", bearer(kWms), "",
                         "application/json");
    ASSERT_TRUE(cancel);
    ASSERT_EQ(cancel->status, 200) << cancel->body;
  }
  // From just before ours (nothing is submitted after them meanwhile).
  const std::string from = ours[0] == 0 ? "" : "&after=" + std::to_string(ours[0] - 1);
  const auto page_through = [&](const std::string& query, std::vector<json>* cursors) {
    std::vector<int64_t> ids;
    std::string path = "/v1/orders?" + query + from;
    for (int pages = 0; pages < 10; ++pages) {
      const json page = get(path);
      for (const json& o : page["orders"]) {
        ids.push_back(o["order_id"]);
        EXPECT_EQ(o, get("/v1/orders/" + std::to_string(ids.back()))) << o.dump();
      }
      if (cursors) cursors->push_back(page["next_after"]);
      if (page["next_after"].is_null()) break;
      EXPECT_EQ(page["next_after"], ids.back());
      path = "/v1/orders?" + query + "&after=" + std::to_string(ids.back());
    }
    return ids;
  };
  std::vector<json> cursors;
  EXPECT_EQ(page_through("limit=2", &cursors), ours);
  EXPECT_EQ(cursors, (std::vector<json>{ours[1], ours[3], nullptr}));
  EXPECT_EQ(page_through("state=cancelled", nullptr), (std::vector<int64_t>{ours[1], ours[3]}));
  EXPECT_EQ(page_through("state=queued&limit=1", nullptr),
            (std::vector<int64_t>{ours[0], ours[2], ours[4]}));
  EXPECT_TRUE(page_through("state=packed", nullptr).empty());
  EXPECT_EQ(get("/v1/orders?after=" + std::to_string(ours[4]))["orders"].size(), 0u);
  // By the WMS's own number: that order alone, as GET gives it; a cancelled
  // one under its state only; an unknown number is an empty page.
  for (int i = 0; i < 5; ++i) {
    const json page = get("/v1/orders?external_id=LIST-" + std::to_string(i));
    ASSERT_EQ(page["orders"].size(), 1u) << page.dump();
    EXPECT_EQ(page["orders"][0], get("/v1/orders/" + std::to_string(ours[i])));
    EXPECT_TRUE(page["next_after"].is_null());
  }
  EXPECT_EQ(get("/v1/orders?external_id=LIST-1&state=cancelled")["orders"].size(), 1u);
  EXPECT_EQ(get("/v1/orders?external_id=LIST-1&state=queued")["orders"].size(), 0u);
  EXPECT_EQ(get("/v1/orders?external_id=LIST-99")["orders"].size(), 0u);

  // Every order of the run (other tests' too when they ran first, some of
  // them on robots or packed now):
  // each one once, by ascending id, the ids dense from 0; and with a state,
  // each entry in that state (checked on the view the client gets).
  std::vector<int64_t> all;
  std::string path = "/v1/orders?limit=3";
  for (int pages = 0; pages < 100; ++pages) {
    const json page = get(path);
    for (const json& o : page["orders"]) all.push_back(o["order_id"]);
    if (page["next_after"].is_null()) break;
    path = "/v1/orders?limit=3&after=" + std::to_string(page["next_after"].get<int64_t>());
  }
  ASSERT_FALSE(all.empty());
  for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i], static_cast<int64_t>(i));
  EXPECT_EQ(all.back(), ours.back());
  for (const std::string state :
       {"queued", "assigned", "picking", "picked", "packed", "cancelled"}) {
    const json page = get("/v1/orders?limit=500&state=" + state);
    int64_t last = -1;
    for (const json& o : page["orders"]) {
      EXPECT_EQ(o["state"], state) << o.dump();
      EXPECT_GT(o["order_id"].get<int64_t>(), last);
      last = o["order_id"];
    }
  }

  // Broken queries, each named: a misspelt or repeated parameter too.
  for (const auto& [query, parameter] :
       std::vector<std::pair<std::string, std::string>>{{"state=shipped", "state"},
                                                        {"after=-1", "after"},
                                                        {"after=x", "after"},
                                                        {"limit=0", "limit"},
                                                        {"limit=501", "limit"},
                                                        {"stat=queued", "stat"},
                                                        {"external_id=", "external_id"},
                                                        {"limit=1&limit=1", "limit"}}) {
    auto bad = c.Get("/v1/orders?" + query, bearer(kViewer));
    ASSERT_TRUE(bad);
    EXPECT_EQ(bad->status, 400) << query;
    EXPECT_EQ(bad->get_header_value("Content-Type"), "application/problem+json");
    EXPECT_EQ(json::parse(bad->body)["parameter"], parameter) << bad->body;
  }
  auto none = c.Get("/v1/orders");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
}

// --replay-events bounds the replay window, and /metrics shows it: once
// more events than that are published, the window holds that many, and it
// reaches back over part of the site's time only, in wall seconds.
TEST(ServeReplayWindow, TheWindowIsTheOptionsAndMetricsShowIt) {
  ServeProcess::Options options;
  options.env["FLEETPICK_TOKENS"] = "viewer:viewer:" + kViewer;
  const fs::path state =
      fs::temp_directory_path() / ("fleetpick-serve-replay-" + std::to_string(::getpid()));
  fs::remove_all(state);
  auto server = ServeProcess::start(FLEETPICK_BIN,
                                    {"serve", "--port", "0", "--speed", "50", "--state-dir",
                                     state.string(), "--replay-events", "8"},
                                    options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  httplib::Client c("127.0.0.1", (*server)->port());
  c.set_read_timeout(10, 0);
  const auto gauge = [](const std::string& text, const std::string& name) {
    const size_t at = text.find("\n" + name + " ");
    return at == std::string::npos ? -1.0 : std::stod(text.substr(at + name.size() + 2));
  };
  std::string text;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    auto res = c.Get("/metrics", {{"Authorization", "Bearer " + kViewer}});
    ASSERT_TRUE(res);
    text = res->body;
    if (gauge(text, "fleetpick_events_published_total") > 20) break;
  }
  ASSERT_GT(gauge(text, "fleetpick_events_published_total"), 20) << text;
  EXPECT_EQ(gauge(text, "fleetpick_event_replay_events"), 8) << text;
  EXPECT_GT(gauge(text, "fleetpick_event_replay_bytes"), 8) << text;
  // Wall seconds, of a site clock at --speed 50.
  EXPECT_LE(gauge(text, "fleetpick_event_replay_span_seconds") * 50,
            gauge(text, "fleetpick_site_time_seconds") + 1e-6)
      << text;
  server->reset();
  fs::remove_all(state);
}

}  // namespace
