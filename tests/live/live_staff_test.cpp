// The serve twin's staffed stations (induction.staff / packing.staff): a
// staff member serving its station shows as at_station with the station's
// name and its exact position, not as logged_out (which is what the
// controller has it as meanwhile); between robots it picks like anyone.
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fleetpick/live/live_site.h"
#include "fleetpick/server/json_io.h"
#include "fleetpick/store/sqlite_store.h"

namespace fleetpick::live {
namespace {

namespace srv = fleetpick::server;
using std::chrono::steady_clock;

TEST(LiveStaff, AStaffMemberAtItsStationShowsAtStationNotLoggedOut) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("fleetpick-live-staff-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  sim::Scenario scenario = sim::default_scenario();
  scenario.layout.generate.aisles = 4;
  scenario.layout.generate.bays_per_side = 6;
  scenario.robots.count = 4;
  scenario.pickers.count = 3;  // 0: induction staff, 1: packing staff, 2: picks only
  scenario.induction.staff = 1;
  scenario.packing.staff = 1;
  auto built = SiteModel::build(scenario, 1);
  ASSERT_TRUE(built.ok()) << built.error().message;
  const std::unique_ptr<SiteModel> model = std::move(built).value();
  auto store = store::open_sqlite_store((dir / "orders.db").string());
  ASSERT_TRUE(store.ok()) << store.error().message;
  spdlog::logger logger{"live-staff-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  LiveOptions options;
  options.speed = 200;
  options.demo_orders = true;  // robots keep coming to both stations
  options.snapshot_interval = Millis{50};
  auto created =
      LiveSite::create(scenario, *model, std::move(store).value(), std::move(options), logger);
  ASSERT_TRUE(created.ok()) << created.error().message;
  const std::unique_ptr<LiveSite> live = std::move(created).value();
  auto subscribed = live->subscribe(srv::EventFilter{});
  ASSERT_TRUE(subscribed.ok());
  const std::unique_ptr<srv::EventSubscription> events = std::move(subscribed).value();
  ASSERT_TRUE(live->start().ok());

  const std::string names[2] = {model->induction_names().at(0), model->packing_names().at(0)};
  bool seen_at_station[2] = {false, false};
  bool seen_on_pick_duty[2] = {false, false};
  const auto deadline = steady_clock::now() + std::chrono::seconds(60);
  while (
      !(seen_at_station[0] && seen_at_station[1] && seen_on_pick_duty[0] && seen_on_pick_duty[1])) {
    ASSERT_LT(steady_clock::now(), deadline)
        << "at station " << seen_at_station[0] << seen_at_station[1] << ", picking "
        << seen_on_pick_duty[0] << seen_on_pick_duty[1];
    events->next(Millis{100});
    const std::vector<srv::PickerView> pickers = live->pickers();
    ASSERT_EQ(pickers.size(), 3u);
    for (size_t p = 0; p < pickers.size(); ++p) {
      const srv::PickerView& view = pickers[p];
      SCOPED_TRACE(srv::to_json(view).dump());
      // Simulated pickers are on shift all along: never shown as logged out.
      EXPECT_NE(view.state, srv::PickerState::kLoggedOut);
      if (view.state != srv::PickerState::kAtStation) {
        EXPECT_FALSE(view.station);
        if (p < 2 && view.state == srv::PickerState::kPicking) seen_on_pick_duty[p] = true;
        continue;
      }
      ASSERT_LT(p, 2u) << "an ordinary picker at a station";
      ASSERT_TRUE(view.station);
      EXPECT_EQ(*view.station, names[p]);
      ASSERT_TRUE(view.position);
      EXPECT_EQ(view.position->source, srv::PositionSource::kExact);
      EXPECT_FALSE(view.heading_to);
      seen_at_station[p] = true;
    }
  }
  const std::string json = srv::to_json(live->pickers().at(2)).dump();
  EXPECT_NE(json.find("\"station\":null"), std::string::npos) << json;
  events->close();
  live->stop();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

}  // namespace
}  // namespace fleetpick::live
