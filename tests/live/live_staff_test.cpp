// What the serve twin shows of itself through the API.
// Staffed stations (induction.staff / packing.staff): a staff member serving
// its station shows as at_station with the station's name and its exact
// position, not as logged_out (which is what the controller has it as
// meanwhile); between robots it picks like anyone.
// Visits: the twin books a served visit as its service starts, with the end
// it drew; the API shows it in progress until then, never a future left_at.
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

// A running twin (simulated robots and pickers, demo orders) on a fresh
// SQLite store, with an event stream to wait on.
class Twin {
 public:
  Twin(const sim::Scenario& scenario, double speed) : scenario_(scenario) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           (std::string("fleetpick-live-") + info->name() + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    auto built = SiteModel::build(scenario_, 1);
    EXPECT_TRUE(built.ok()) << (built.ok() ? "" : built.error().message);
    if (!built.ok()) return;
    model_ = std::move(built).value();
    auto store = store::open_sqlite_store((dir_ / "orders.db").string());
    EXPECT_TRUE(store.ok()) << (store.ok() ? "" : store.error().message);
    if (!store.ok()) return;
    LiveOptions options;
    options.speed = speed;
    options.demo_orders = true;  // robots keep coming
    options.snapshot_interval = Millis{50};
    auto created =
        LiveSite::create(scenario_, *model_, std::move(store).value(), std::move(options), logger_);
    EXPECT_TRUE(created.ok()) << (created.ok() ? "" : created.error().message);
    if (!created.ok()) return;
    live_ = std::move(created).value();
    auto subscribed = live_->subscribe(srv::EventFilter{}, std::nullopt);
    EXPECT_TRUE(subscribed.ok());
    if (subscribed.ok()) events_ = std::move(subscribed).value();
    EXPECT_TRUE(live_->start().ok());
  }
  ~Twin() {
    // The subscription leaves the site's hub: before the site goes.
    events_.reset();
    if (live_) live_->stop();
    live_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  bool ok() const { return live_ && events_; }
  LiveSite& live() { return *live_; }
  const SiteModel& model() const { return *model_; }
  // Until the next event (a snapshot every 50 ms) or 100 ms.
  void next() { events_->next(Millis{100}); }

 private:
  sim::Scenario scenario_;
  std::filesystem::path dir_;
  std::unique_ptr<SiteModel> model_;
  spdlog::logger logger_{"live-twin-test", std::make_shared<spdlog::sinks::null_sink_mt>()};
  std::unique_ptr<LiveSite> live_;
  std::unique_ptr<srv::EventSubscription> events_;
};

sim::Scenario small_twin(int robots, int pickers) {
  sim::Scenario scenario = sim::default_scenario();
  scenario.layout.generate.aisles = 4;
  scenario.layout.generate.bays_per_side = 6;
  scenario.robots.count = robots;
  scenario.pickers.count = pickers;
  return scenario;
}

TEST(LiveStaff, AStaffMemberAtItsStationShowsAtStationNotLoggedOut) {
  sim::Scenario scenario = small_twin(4, 3);  // 0: induction staff, 1: packing, 2: picks only
  scenario.induction.staff = 1;
  scenario.packing.staff = 1;
  Twin twin(scenario, 200);
  ASSERT_TRUE(twin.ok());
  LiveSite* live = &twin.live();
  const SiteModel* model = &twin.model();
  const std::string names[2] = {model->induction_names().at(0), model->packing_names().at(0)};
  bool seen_at_station[2] = {false, false};
  bool seen_on_pick_duty[2] = {false, false};
  const auto deadline = steady_clock::now() + std::chrono::seconds(60);
  while (
      !(seen_at_station[0] && seen_at_station[1] && seen_on_pick_duty[0] && seen_on_pick_duty[1])) {
    ASSERT_LT(steady_clock::now(), deadline)
        << "at station " << seen_at_station[0] << seen_at_station[1] << ", picking "
        << seen_on_pick_duty[0] << seen_on_pick_duty[1];
    twin.next();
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
}

TEST(LiveTwin, AVisitBeingPickedIsInProgressUntilItsServiceEnds) {
  Twin twin(small_twin(6, 3), 50);  // at 50 x a pick lasts a few hundred ms
  ASSERT_TRUE(twin.ok());
  LiveSite* live = &twin.live();
  int in_service = 0, picked = 0;
  const auto deadline = steady_clock::now() + std::chrono::seconds(60);
  while (in_service == 0 || picked == 0) {
    ASSERT_LT(steady_clock::now(), deadline)
        << in_service << " visits seen in service, " << picked << " picked";
    twin.next();
    auto visits = live->visits(srv::VisitQuery{1000, std::nullopt});
    // Asked after the visits: the site's clock at least as far as theirs.
    const Millis now = live->site().now;
    ASSERT_TRUE(visits.ok());
    for (const srv::VisitView& v : visits.value()) {
      SCOPED_TRACE(srv::to_json(v).dump());
      EXPECT_LE(v.arrived_at, now);
      if (v.left_at) {
        EXPECT_LE(*v.left_at, now) << "a visit left in the future";
        EXPECT_NE(v.outcome, srv::VisitOutcome::kInProgress);
        picked += v.outcome == srv::VisitOutcome::kPicked ? 1 : 0;
      } else {
        EXPECT_EQ(v.outcome, srv::VisitOutcome::kInProgress);
        EXPECT_EQ(v.units, 0);
        in_service += v.picker ? 1 : 0;  // a picker there, picking
      }
    }
  }
}

}  // namespace
}  // namespace fleetpick::live
