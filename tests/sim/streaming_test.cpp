// Records streamed as they finish (sim/records.h, WorldOptions::
// stream_records): the reorder buffer on records finishing out of order;
// on every shipped scenario, and with traffic, charging, two stations and a
// warm-up, a streamed run gives the records, files, summary and report of
// the in-memory run byte for byte; the streamed run folder equals the
// written one; and streaming keeps only a few records at a time.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "fleetpick/core/csv.h"
#include "fleetpick/core/safe_file.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/sim/records.h"
#include "fleetpick/sim/run_folder.h"
#include "fleetpick/sim/world.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

namespace fs = std::filesystem;

TEST(ReorderBuffer, PassesEachRecordOnOnceItAndEveryEarlierOneIsFinished) {
  std::vector<std::pair<size_t, int>> out;
  ReorderBuffer<int> buffer([&](size_t i, int&& v) { out.emplace_back(i, v); });
  EXPECT_EQ(buffer.push(10, false), 0u);
  EXPECT_EQ(buffer.push(11, true), 1u);  // finished, but 0 is open
  EXPECT_EQ(buffer.push(12, false), 2u);
  EXPECT_TRUE(out.empty());
  buffer.at(2) = 22;  // an open record still changes
  buffer.finish(2);
  EXPECT_TRUE(out.empty());
  buffer.at(0) = 20;
  buffer.finish(0);  // releases 0, 1, 2 in order
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0], std::make_pair(size_t{0}, 20));
  EXPECT_EQ(out[1], std::make_pair(size_t{1}, 11));
  EXPECT_EQ(out[2], std::make_pair(size_t{2}, 22));
  EXPECT_FALSE(buffer.holds(1));
  // Open ones at the end go as they stand, in order.
  buffer.push(13, false);
  buffer.push(14, true);
  buffer.push(15, false);
  EXPECT_EQ(buffer.buffered(), 3u);
  buffer.flush();
  ASSERT_EQ(out.size(), 6u);
  EXPECT_EQ(out[3].second, 13);
  EXPECT_EQ(out[4].second, 14);
  EXPECT_EQ(out[5].second, 15);
  EXPECT_EQ(buffer.size(), 6u);
  EXPECT_EQ(buffer.buffered(), 0u);
  EXPECT_EQ(buffer.peak_buffered(), 3u);
}

// The in-memory run, and the same run streamed to a CollectRecords sink.
struct TwoRuns {
  std::unique_ptr<SiteModel> site;
  SimResult kept, streamed;
  CollectRecords sink;
};

std::unique_ptr<TwoRuns> run_both(const Scenario& s) {
  auto both = std::make_unique<TwoRuns>();
  auto site = SiteModel::build(s, 2);
  EXPECT_TRUE(site.ok()) << (site.ok() ? "" : site.error().message);
  if (!site) return nullptr;
  both->site = std::move(*site);
  auto kept = simulate(s, *both->site);
  auto streamed = simulate(s, *both->site, 0, nullptr, &both->sink);
  EXPECT_TRUE(kept.ok() && streamed.ok());
  if (!kept || !streamed) return nullptr;
  both->kept = std::move(*kept);
  both->streamed = std::move(*streamed);
  return both;
}

void expect_same_outputs(const Scenario& s, const std::string& label) {
  SCOPED_TRACE(label);
  const auto both = run_both(s);
  ASSERT_TRUE(both);
  const SimResult& kept = both->kept;
  const SimResult& streamed = both->streamed;
  ASSERT_FALSE(kept.visits.empty());
  EXPECT_TRUE(streamed.visits.empty());
  EXPECT_TRUE(streamed.orders.empty());
  ASSERT_TRUE(streamed.stats.has_value());
  EXPECT_FALSE(kept.stats.has_value());
  // The rows the sink got are the in-memory rows, in order.
  SimResult from_sink = streamed;
  from_sink.stats.reset();
  from_sink.visits = both->sink.visits;
  from_sink.orders = both->sink.orders;
  EXPECT_EQ(visits_csv(*both->site, from_sink), visits_csv(*both->site, kept));
  EXPECT_EQ(orders_csv(from_sink), orders_csv(kept));
  // Everything computed from the records: from the stats, identically.
  const auto kept_files = run_files(s, *both->site, kept);
  const auto streamed_files = run_files(s, *both->site, streamed);
  ASSERT_EQ(kept_files.size(), streamed_files.size());
  for (size_t i = 0; i < kept_files.size(); ++i) {
    if (kept_files[i].name == "visits.csv" || kept_files[i].name == "orders.csv") continue;
    EXPECT_EQ(streamed_files[i].content, kept_files[i].content) << kept_files[i].name;
  }
  EXPECT_EQ(report::simulate_report_data(s, *both->site, streamed).dump(),
            report::simulate_report_data(s, *both->site, kept).dump());
  const Status kept_ok = check_invariants(kept);
  const Status streamed_ok = check_invariants(streamed);
  EXPECT_TRUE(kept_ok.ok()) << kept_ok.error().message;
  EXPECT_TRUE(streamed_ok.ok()) << streamed_ok.error().message;
}

TEST(Streaming, EveryShippedScenarioGivesTheInMemoryOutputs) {
  int ran = 0;
  for (const fs::path& file : simtest::shipped_scenario_files()) {
    auto loaded = resolve_scenario(file.string(), {"shift=1800s"});
    ASSERT_TRUE(loaded.ok()) << file << ": " << loaded.error().message;
    Scenario s = *loaded;
    s.warm_up = std::min(s.warm_up, s.shift / 2);
    expect_same_outputs(s, file.filename().string());
    ++ran;
  }
  EXPECT_GE(ran, 5);
}

TEST(Streaming, TrafficChargingTwoStationsAndAWarmUpGiveTheInMemoryOutputs) {
  Scenario s = simtest::small_scenario();
  s.traffic.model = TrafficModel::kZones;
  s.charging.enabled = true;
  s.layout.generate.induction_stations = 2;
  s.layout.generate.packing_stations = 2;
  s.layout.generate.station_spacing_m = 5.0;
  s.warm_up = Millis{900'000};
  s.orders.stream.due_after = Millis{1'200'000};  // late orders, open and packed
  s.output.event_log = true;
  expect_same_outputs(s, "traffic+charging+stations+warm_up");
}

TEST(Streaming, OrdersStillOpenAtTheShiftEndAreWrittenAsTheyStand) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{1'800'000};
  s.orders.stream.orders_per_hour = 900;  // more than 10 robots pack: a backlog
  const auto both = run_both(s);
  ASSERT_TRUE(both);
  const auto& orders = both->sink.orders;
  const auto open =
      std::count_if(orders.begin(), orders.end(), [](const OrderRecord& o) { return !o.packed; });
  const auto inducted_open = std::count_if(
      orders.begin(), orders.end(), [](const OrderRecord& o) { return !o.packed && o.inducted; });
  EXPECT_GT(open, 0);
  EXPECT_GT(inducted_open, 0);  // open on a robot, with an induction time
  EXPECT_EQ(orders.size(), both->kept.orders.size());
  EXPECT_EQ(open, static_cast<long>(both->streamed.stats->orders_open));
  SimResult rows;
  rows.orders = orders;
  EXPECT_EQ(orders_csv(rows), orders_csv(both->kept));
}

TEST(Streaming, KeepsOnlyAFewRecordsAtATime) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{24 * 3'600'000};
  const auto both = run_both(s);
  ASSERT_TRUE(both);
  const size_t records = both->sink.visits.size() + both->sink.orders.size();
  ASSERT_GT(records, 10000u);
  // Orders wait for those released before them; visits never wait here.
  EXPECT_LT(both->streamed.records_buffered_peak, records / 20)
      << both->streamed.records_buffered_peak << " of " << records;
  EXPECT_GT(both->streamed.records_buffered_peak, 0u);
}

class StreamedFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("fleetpick-streaming-" +
             std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

TEST_F(StreamedFolder, EqualsTheWrittenFolderByteForByte) {
  Scenario s = simtest::small_scenario();
  s.output.event_log = true;
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok());
  auto kept = simulate(s, **site);
  ASSERT_TRUE(kept.ok());
  const std::string written = (root_ / "written").string(),
                    streamed_dir = (root_ / "streamed").string();
  ASSERT_TRUE(write_run_files(written, s, **site, *kept, 0).ok());
  auto files = StreamedRunFiles::open(streamed_dir, **site);
  ASSERT_TRUE(files.ok()) << files.error().message;
  auto streamed = simulate(s, **site, 0, nullptr, files->get());
  ASSERT_TRUE(streamed.ok());
  // Before the commit the folder holds no run file, only temporaries.
  for (const auto& entry : fs::directory_iterator(streamed_dir))
    EXPECT_TRUE(parse_temp_name(entry.path().filename().string(), nullptr, nullptr))
        << entry.path();
  const Status st = write_streamed_run_files(**files, s, *streamed, 0);
  ASSERT_TRUE(st.ok()) << st.error().message;
  size_t compared = 0;
  for (const auto& entry : fs::directory_iterator(written)) {
    const std::string name = entry.path().filename().string();
    auto a = read_text_file(entry.path().string());
    auto b = read_text_file((fs::path(streamed_dir) / name).string());
    ASSERT_TRUE(a.ok() && b.ok()) << name;
    EXPECT_EQ(*b, *a) << name;
    ++compared;
  }
  EXPECT_EQ(compared, 6u);  // summary, visits, orders, timeseries, events, manifest
  EXPECT_EQ(std::distance(fs::directory_iterator(streamed_dir), fs::directory_iterator()), 6);
  auto verified = verify_run_folder(streamed_dir);
  EXPECT_TRUE(verified.ok()) << verified.error().message;
}

TEST_F(StreamedFolder, AnAbandonedRunLeavesThePreviousRunUntouched) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{600'000};
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok());
  const std::string dir = (root_ / "run").string();
  ASSERT_TRUE(
      write_run_folder(dir, RunIdentity{"simulate", "x", {}}, {{"visits.csv", "old"}}).ok());
  {
    auto files = StreamedRunFiles::open(dir, **site);
    ASSERT_TRUE(files.ok());
    auto streamed = simulate(s, **site, 0, nullptr, files->get());
    ASSERT_TRUE(streamed.ok());
    // Dropped without a commit (a failed check, an error): temporaries go.
  }
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir))
    names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"manifest.json", "visits.csv"}));
  auto old = read_text_file(dir + "/visits.csv");
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(*old, "old");
  EXPECT_TRUE(verify_run_folder(dir).ok());
}

TEST(Streaming, AStreamingWorldRefusesOrderChanges) {
  const Scenario s = simtest::small_scenario();
  auto site = SiteModel::build(s, 2);
  ASSERT_TRUE(site.ok());
  DiscardRecords sink;
  WorldOptions options;
  options.stream_records = &sink;
  auto world = World::create(s, **site, options);
  ASSERT_TRUE(world.ok());
  const Status st = (*world)->submit(controller::OrderCancelled{OrderId{0}});
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("streaming"), std::string::npos) << st.error().message;
  WorldOptions live = options;
  live.scenario_orders = false;
  auto refused = World::create(s, **site, live);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("streaming records"), std::string::npos);
}

}  // namespace
}  // namespace fleetpick::sim
