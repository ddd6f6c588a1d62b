// Structured log lines and the runtime's decision recorder: one log line
// and one event per decision, from the same values.
#include "fleetpick/server/log.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "fleetpick/server/decisions.h"
#include "loopback.h"

namespace fleetpick::server {
namespace {

TEST(LogLine, QuotesOnlyWhatNeedsIt) {
  const std::string line = LogLine("request")
                               .kv("route", "/v1/orders/{order_id}")
                               .kv("reason", "max dwell \"reached\"")
                               .kv("empty", "")
                               .kv("eq", "a=b")
                               .kv("nl", "a\nb")
                               .kv("n", int64_t{-3})
                               .kv("x", 0.25)
                               .kv("ok", true)
                               .str();
  EXPECT_EQ(line,
            "event=request route=/v1/orders/{order_id} reason=\"max dwell \\\"reached\\\"\" "
            "empty=\"\" eq=\"a=b\" nl=\"a\\nb\" n=-3 x=0.25 ok=true");
}

TEST(DecisionRecorder, OneLineAndOneEventPerDecision) {
  auto sink = std::make_shared<testing::CapturingSink>();
  spdlog::logger logger("decisions", sink);
  apply_log_format(logger);
  logger.set_level(spdlog::level::info);
  EventHub hub;
  auto sub = hub.subscribe();
  ASSERT_TRUE(sub.ok());
  DecisionRecorder recorder(logger, hub);

  SkipDecision skip;
  skip.at = Millis{1'748'764'800'000};
  skip.robot = RobotId{3};
  skip.robot_label = "R4";
  skip.from.fiducial = FiducialId{101};
  skip.to.fiducial = FiducialId{205};
  skip.dwell = Millis{91'000};
  skip.max_dwell = Millis{90'000};
  skip.reason = "max dwell reached, no picker en route";
  skip.candidates = {{FiducialId{205}, 0.75}, {FiducialId{300}, 0.5}};
  recorder.record(skip);
  recorder.record(PickConfirmed{skip.at, PickerId{1}, RobotId{3}, LineId{9}, OrderId{2}, "SKU-1", 2,
                                Millis{4000}});
  recorder.record(
      RobotStateChanged{skip.at, RobotId{3}, "R4", RobotState::kWaiting, RobotState::kDriving});

  const auto lines = sink->lines();
  ASSERT_EQ(lines.size(), 2u) << "robot state changes log at debug";
  EXPECT_NE(
      lines[0].find(" info event=skip at=2025-06-01T08:00:00.000Z robot=3 label=R4 from=101 to=205 "
                    "dwell_ms=91000 max_dwell_ms=90000 rule=ratio "
                    "reason=\"max dwell reached, no picker en route\" scores=205:0.75,300:0.5"),
      std::string::npos)
      << lines[0];
  EXPECT_NE(lines[1].find("event=pick_confirmed"), std::string::npos);
  EXPECT_EQ(lines[0].rfind("20", 0), 0u) << "lines start with the UTC time";

  auto e = sub.value()->next(Millis{0});
  ASSERT_EQ(e.status, EventSubscription::Status::kEvent);
  EXPECT_EQ(e.delivery.event.kind, EventKind::kSkip);
  const auto data = nlohmann::json::parse(e.delivery.event.data);
  EXPECT_EQ(data["robot_label"], "R4");
  EXPECT_EQ(data["to"]["fiducial"], 205);
  EXPECT_EQ(data["candidates"][1]["score"], 0.5);
  EXPECT_EQ(data["at"], "2025-06-01T08:00:00.000Z");
  EXPECT_EQ(sub.value()->next(Millis{0}).delivery.event.kind, EventKind::kPickConfirmed);
  const auto state = sub.value()->next(Millis{0});
  EXPECT_EQ(state.delivery.event.kind, EventKind::kRobotState);
  EXPECT_EQ(nlohmann::json::parse(state.delivery.event.data)["to"], "driving");
}

}  // namespace
}  // namespace fleetpick::server
