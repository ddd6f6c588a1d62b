// Robots in aisles (traffic.model: zones, docs/model.md "Traffic"): a robot
// waits at a full one-lane aisle's mouth behind a dwelling robot, for exactly
// the time the hand-worked case predicts; generated one-lane layouts with
// many robots finish every order (no deadlock); runs are deterministic; the
// invariants hold with traffic on every shipped scenario; and with
// traffic.model: none nothing is blocked and the summary has no traffic part.
// Also the per-stop dock and departure times (robots.dock_time,
// robots.departure_time).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>

#include "fleetpick/sim/output.h"
#include "fleetpick/sim/world.h"
#include "sim_test_util.h"

namespace fleetpick::sim {
namespace {

namespace ctl = fleetpick::controller;
namespace fs = std::filesystem;

int64_t blocked_total(const SimResult& r) {
  int64_t sum = 0;
  for (int64_t ms : r.traffic.robot_blocked_ms) sum += ms;
  return sum;
}

int64_t travel_ms(double metres, double speed) {
  return static_cast<int64_t>(std::ceil(metres / speed * 1000.0 - 1e-9));
}

// A generated layout whose aisles are one lane wide.
Scenario one_lane_scenario() {
  Scenario s = simtest::small_scenario();
  s.name = "test-one-lane";
  s.layout.generate.aisle_width_m = 1.6;
  s.traffic.model = TrafficModel::kZones;
  return s;
}

// One-lane aisles, two robots sent to the face where the only picker
// stands (so it serves at once): the second robot waits at the front mouth
// from when both reach it until the first has been served (a fixed 20 s),
// has pulled away (departure) and has driven back out to the mouth.
TEST(Traffic, SecondRobotWaitsExactlyBehindTheDwellingOne) {
  for (const bool zones : {true, false}) {
    Scenario s = one_lane_scenario();
    s.traffic.model = zones ? TrafficModel::kZones : TrafficModel::kNone;
    s.layout.generate.aisles = 3;
    s.layout.generate.bays_per_side = 8;
    s.robots.count = 2;
    s.robots.dock_time = Millis{2'000};
    s.robots.departure_time = Millis{1'000};
    s.pickers.count = 1;
    s.pickers.pick_time_per_line_s = Fixed{20};
    s.pickers.pick_time_per_unit_s = Fixed{0};
    s.induction = StationSection{2, Fixed{0}};
    s.packing = StationSection{2, Fixed{5}};
    s.order_server.totes_per_robot = 1;
    auto site = SiteModel::build(s, 2);
    ASSERT_TRUE(site.ok()) << site.error().message;
    const SiteModel& m = **site;
    WorldOptions options;
    options.scenario_orders = false;
    auto created = World::create(s, m, options);
    ASSERT_TRUE(created.ok()) << created.error().message;
    World& w = **created;
    // The picker stands at the middle face (World::create spreads pickers so).
    std::vector<size_t> faces;
    for (size_t i = 0; i < m.site_count(); ++i)
      if (m.place(i).aisle > 0) faces.push_back(i);
    const size_t face = faces[faces.size() / 2];
    std::string sku;
    const auto& skus = m.warehouse().slotting.skus();
    for (size_t k = 0; k < skus.size() && sku.empty(); ++k)
      if (m.site_of_sku(k) == face) sku = skus[k];
    ASSERT_FALSE(sku.empty());
    for (uint32_t id = 0; id < 2; ++id) {
      Order o;
      o.id = OrderId{id};
      o.external_id = "T" + std::to_string(id);
      o.lines.push_back(OrderLine{sku, 1, LineFunction::kPick});
      ASSERT_TRUE(w.submit(ctl::OrderReceived{o}).ok());
    }
    // Both robots leave induction at 0 for the same face. In the aisle: from
    // the front mouth along the aisle to the face, then the dock.
    size_t zone = 0;
    while (m.warehouse().aisles[zone].number != m.place(face).aisle) ++zone;
    const Rect& corridor = m.warehouse().aisles[zone].corridor;
    const Point2 mouth{(corridor.min_x + corridor.max_x) / 2, corridor.min_y};
    const int64_t in_aisle = travel_ms(m.point(face).y - corridor.min_y, s.robots.speed_mps);
    const int64_t to_face = travel_ms(m.distance(m.induction_site(), face), s.robots.speed_mps);
    const int64_t first_arrival = to_face + 2'000;
    if (zones) {
      // Mid-wait the second robot stands at the mouth.
      ASSERT_TRUE(w.advance_to(Millis{first_arrival + 10'000}).ok());
      int at_mouth = 0;
      for (uint32_t r = 0; r < 2; ++r) {
        const Point2 p = w.robot_position(RobotId{r}, w.now());
        if (std::abs(p.x - mouth.x) < 1e-9 && std::abs(p.y - mouth.y) < 1e-9) ++at_mouth;
      }
      EXPECT_EQ(at_mouth, 1);
    }
    ASSERT_TRUE(w.advance_to(Millis{3'600'000}).ok());
    auto books = w.finish();
    ASSERT_TRUE(books.ok()) << books.error().message;
    const SimResult& r = *books;
    EXPECT_TRUE(check_invariants(r).ok());
    ASSERT_EQ(r.visits.size(), 2u);
    Millis a0 = std::min(r.visits[0].arrival, r.visits[1].arrival);
    Millis a1 = std::max(r.visits[0].arrival, r.visits[1].arrival);
    EXPECT_EQ(a0.count(), first_arrival);
    for (const OrderRecord& o : r.orders) EXPECT_TRUE(o.packed) << o.external_id;
    if (!zones) {
      EXPECT_FALSE(r.traffic.on());
      EXPECT_EQ(blocked_total(r), 0);
      EXPECT_EQ(a1, a0);  // they pass through each other
      continue;
    }
    // Served 20 s, departure 1 s, out to the mouth; the second robot had
    // waited there since the first passed it (in_aisle + dock before a0).
    const int64_t expected = 20'000 + 1'000 + in_aisle + (in_aisle + 2'000);
    EXPECT_EQ(blocked_total(r), expected);
    EXPECT_EQ((a1 - a0).count(), expected);
    EXPECT_EQ(r.traffic.blocks, 1);
    EXPECT_EQ(r.traffic.max_wait_ms, expected);
    ASSERT_EQ(r.traffic.aisle_blocked_ms.size(), 3u);
    EXPECT_EQ(r.traffic.aisle_blocked_ms[zone], expected);
    EXPECT_EQ(r.traffic.aisle_lanes[zone], 1);
    EXPECT_EQ(r.traffic.aisle_entries[zone], 2);
  }
}

// Lanes from the corridor width; one lane holds one robot, more lanes hold
// (lanes - 1) lanes of robots one spacing apart.
TEST(Traffic, LanesAndCapacityFromTheAisle) {
  for (const auto& [width, lanes] :
       std::vector<std::pair<double, int>>{{1.6, 1}, {2.9, 1}, {3.0, 2}, {4.6, 3}}) {
    Scenario s = one_lane_scenario();
    s.layout.generate.aisle_width_m = width;
    s.shift = Millis{60'000};
    const simtest::SimRun run = simtest::run_scenario(s);
    const TrafficBooks& t = run.result.traffic;
    const auto& aisles = run.site->warehouse().aisles;
    ASSERT_EQ(t.aisle_lanes.size(), aisles.size());
    for (size_t a = 0; a < aisles.size(); ++a) {
      EXPECT_EQ(t.aisle_lanes[a], lanes) << width << " m";
      const auto slots = static_cast<int>(std::floor(aisles[a].corridor.height() / 1.5 + 1e-9));
      EXPECT_EQ(t.aisle_capacity[a], lanes == 1 ? 1 : (lanes - 1) * slots) << width << " m";
    }
  }
}

// Generated one-lane aisles, robots queueing behind dwelling robots: blocked
// time > 0 with zones, exactly 0 (and no traffic output) with none.
TEST(Traffic, OneLaneAislesQueueBehindDwellingRobots) {
  Scenario s = simtest::crowded_one_lane_scenario();
  s.shift = Millis{3'600'000};
  const simtest::SimRun on = simtest::run_scenario(s);
  const Status st = check_invariants(on.result);
  EXPECT_TRUE(st.ok()) << st.error().message;
  EXPECT_GT(blocked_total(on.result), 0);
  EXPECT_GT(on.result.traffic.blocks, 0);
  const nlohmann::ordered_json on_json = summary_json(s, on.result, compute_kpis(on.result));
  ASSERT_TRUE(on_json.contains("traffic"));
  EXPECT_GT(on_json["traffic"]["blocked_total_h"].get<double>(), 0.0);
  EXPECT_FALSE(on_json["traffic"]["worst_aisles"].empty());

  s.traffic.model = TrafficModel::kNone;
  const simtest::SimRun off = simtest::run_scenario(s);
  EXPECT_FALSE(off.result.traffic.on());
  EXPECT_EQ(blocked_total(off.result), 0);
  EXPECT_FALSE(summary_json(s, off.result, compute_kpis(off.result)).contains("traffic"));
  // Waiting costs throughput here.
  EXPECT_LT(on.result.units_picked, off.result.units_picked);
}

// Deadlock freedom: a waiting robot holds no aisle, so every robot in an
// aisle can leave. Orders stop after 40 min; by the end of 3 h every one is
// packed and nobody stands at a mouth, whatever the seed and the crowding.
TEST(Traffic, OneLaneLayoutsFinishEveryOrder) {
  for (const uint64_t seed : {1u, 2u, 3u, 4u}) {
    for (const int robots : {12, 40}) {
      Scenario s = one_lane_scenario();
      s.seed = seed;
      s.layout.generate.aisles = 3 + static_cast<int>(seed % 3);
      s.layout.generate.bays_per_side = 10;
      s.shift = Millis{3 * 3'600'000};
      s.robots.count = robots;
      s.pickers.count = 4;
      s.orders.stream.orders_per_hour = 240;
      s.orders.stream.profile = {RatePiece{Millis{0}, 1.0}, RatePiece{Millis{2'400'000}, 0.0}};
      const simtest::SimRun run = simtest::run_scenario(s);
      const SimResult& r = run.result;
      const Status st = check_invariants(r);
      EXPECT_TRUE(st.ok()) << st.error().message;
      ASSERT_FALSE(r.orders.empty());
      size_t open = 0;
      for (const OrderRecord& o : r.orders) open += o.packed ? 0 : 1;
      EXPECT_EQ(open, 0u) << "seed " << seed << ", " << robots << " robots";
      EXPECT_EQ(r.visits_open_at_end, 0);
      if (robots == 40) {
        EXPECT_GT(r.traffic.blocks, 0) << "seed " << seed;
      }
    }
  }
}

TEST(Traffic, SameSeedSameBytes) {
  Scenario s = one_lane_scenario();
  s.shift = Millis{3'600'000};
  s.robots.count = 20;
  s.orders.stream.orders_per_hour = 600;
  const simtest::SimRun a = simtest::run_scenario(s);
  const simtest::SimRun b = simtest::run_scenario(s);
  ASSERT_GT(a.result.traffic.blocks, 0);
  EXPECT_EQ(summary_json(s, a.result, compute_kpis(a.result)).dump(2),
            summary_json(s, b.result, compute_kpis(b.result)).dump(2));
  EXPECT_EQ(visits_csv(*a.site, a.result), visits_csv(*b.site, b.result));
  EXPECT_EQ(orders_csv(a.result), orders_csv(b.result));
}

// Docking and departure add to each pick stop's drive, not to station legs.
TEST(Traffic, DockAndDepartureTimesLengthenStopDrives) {
  Scenario s = simtest::small_scenario();
  s.shift = Millis{3'600'000};
  s.robots.dock_time = s.robots.departure_time = Millis{0};
  const simtest::SimRun base = simtest::run_scenario(s);
  s.robots.dock_time = Millis{3'000};
  s.robots.departure_time = Millis{2'000};
  const simtest::SimRun slow = simtest::run_scenario(s);
  EXPECT_TRUE(check_invariants(slow.result).ok());
  EXPECT_GT(slow.result.robot_state_ms[0], base.result.robot_state_ms[0]);
  // The first visit of the run: the first robot's drive from induction,
  // exactly one dock later.
  ASSERT_FALSE(base.result.visits.empty());
  ASSERT_FALSE(slow.result.visits.empty());
  EXPECT_EQ(slow.result.visits[0].arrival - base.result.visits[0].arrival, Millis{3'000});
}

// Invariants with traffic on, on every shipped scenario (short shifts).
TEST(Traffic, InvariantsHoldOnEveryShippedScenario) {
  int ran = 0;
  for (const fs::path& file : simtest::shipped_scenario_files()) {
    auto loaded = resolve_scenario(file.string(), {"traffic.model=zones", "shift=1800s"});
    ASSERT_TRUE(loaded.ok()) << file << ": " << loaded.error().message;
    Scenario s = *loaded;
    s.warm_up = std::min(s.warm_up, s.shift / 2);
    const simtest::SimRun run = simtest::run_scenario(s);
    const Status st = check_invariants(run.result);
    EXPECT_TRUE(st.ok()) << file << ": " << st.error().message;
    EXPECT_GT(run.result.units_picked, 0) << file;
    ++ran;
  }
  EXPECT_GE(ran, 5);
}

}  // namespace
}  // namespace fleetpick::sim
