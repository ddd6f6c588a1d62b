// The browser screens' server side (docs/ui.md): the pages at / and /picker
// (public, HTML, revalidated by ETag, locked down by their CSP), the layout
// route, and the compact fleet event the dashboard reads.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "fake_site_service.h"
#include "fleetpick/server/decisions.h"
#include "loopback.h"

namespace fleetpick::server::testing {
namespace {

TEST(Screens, PagesArePublicHtmlWithEtagAndCsp) {
  RecordingSiteService site;
  LoopbackServer server{site};
  for (const char* path : {"/", "/picker"}) {
    const HttpReply page = server.request("GET", path, nullptr);
    ASSERT_EQ(page.status, 200) << path;
    EXPECT_EQ(page.header("Content-Type"), "text/html; charset=utf-8") << path;
    EXPECT_EQ(page.header("Cache-Control"), "no-cache") << path;
    EXPECT_NE(page.body.find("<html"), std::string::npos) << path;
    const std::string etag = page.header("ETag");
    ASSERT_FALSE(etag.empty()) << path;
    EXPECT_EQ(etag.front(), '"');
    const std::string csp = page.header("Content-Security-Policy");
    EXPECT_NE(csp.find("default-src 'none'"), std::string::npos) << csp;
    EXPECT_EQ(page.header("X-Content-Type-Options"), "nosniff");

    const HttpReply again = server.request("GET", path, nullptr, "", "", {{"If-None-Match", etag}});
    EXPECT_EQ(again.status, 304) << path;
    EXPECT_TRUE(again.body.empty());
    const HttpReply stale =
        server.request("GET", path, nullptr, "", "", {{"If-None-Match", "\"other\""}});
    EXPECT_EQ(stale.status, 200) << path;
  }
  EXPECT_NE(server.request("GET", "/", nullptr).body,
            server.request("GET", "/picker", nullptr).body);
  EXPECT_EQ(server.request("GET", "/dashboard", nullptr).status, 404);
  EXPECT_EQ(server.server().undeclared_responses(), 0u);
}

TEST(Screens, LayoutNeedsATokenAndAnswers404WhenUnset) {
  RecordingSiteService site;
  LoopbackServer server{site};
  EXPECT_EQ(server.request("GET", "/v1/layout", nullptr).status, 401);
  EXPECT_EQ(server.request("GET", "/v1/layout", Tokens::kViewer).status, 404);
  EXPECT_EQ(server.server().undeclared_responses(), 0u);
}

TEST(Screens, FleetEventIsTheSnapshotInColumns) {
  SiteSnapshot s;
  s.at = Millis{1'000'000};
  RobotView a;
  a.id = RobotId{0};
  a.state = RobotState::kWaiting;
  a.x = 1.26;
  a.y = -3.04;
  a.dwell_started_at = Millis{990'000};
  a.current_stop = Location{FiducialId{17}, 2, 3, "left", 1.3, -3.0, 0};
  RobotView b;
  b.id = RobotId{1};
  b.state = RobotState::kDriving;
  s.robots = {a, b};
  PickerView p;
  p.id = PickerId{0};
  p.state = PickerState::kWalking;
  p.zone = ZoneId{1};
  p.position = PositionEstimate{5.0, 6.06, PositionSource::kExact, Millis{0}};
  p.heading_to = RobotId{0};
  PickerView q;
  q.id = PickerId{1};
  s.pickers = {p, q};
  const auto j = nlohmann::json::parse(fleet_json(s));
  const auto& r = j["robots"];
  EXPECT_EQ(r["states"][r["state"][0].get<int>()], "waiting");
  EXPECT_EQ(r["states"][r["state"][1].get<int>()], "driving");
  EXPECT_EQ(r["x_dm"], nlohmann::json({13, 0}));
  EXPECT_EQ(r["y_dm"], nlohmann::json({-30, 0}));
  EXPECT_EQ(r["dwell_ms"], nlohmann::json({10'000, -1}));
  EXPECT_EQ(r["stop"], nlohmann::json({17, -1}));
  const auto& k = j["pickers"];
  EXPECT_EQ(k["states"][k["state"][0].get<int>()], "walking");
  EXPECT_EQ(k["states"][k["state"][1].get<int>()], "logged_out");
  EXPECT_EQ(k["x_dm"], nlohmann::json({50, nullptr}));
  EXPECT_EQ(k["y_dm"][0], 61);
  EXPECT_EQ(k["zone"], nlohmann::json({1, -1}));
  EXPECT_EQ(k["heading_to"], nlohmann::json({0, -1}));
  EXPECT_TRUE(j.contains("kpis"));
}

}  // namespace
}  // namespace fleetpick::server::testing
