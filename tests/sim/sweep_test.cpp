// Sweeps and sizing (sim/sweep.h, sim/sizing.h): grid parsing and
// expansion, the tidy CSV, thread independence, the best point, target and
// cost parsing, and the size search on a small, short scenario.
#include "fleetpick/sim/sweep.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <set>

#include "fleetpick/core/csv.h"
#include "fleetpick/report/html_report.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/sim/sizing.h"

namespace fleetpick::sim {
namespace {

using ::testing::HasSubstr;

const std::string kSmall = std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/small-site.yaml";
const std::vector<std::string> kShort = {"shift=30min"};

TEST(ParseGrid, SplitsValuesOutsideBrackets) {
  auto a = parse_grid("pickers.count=2,4, 6");
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->key, "pickers.count");
  EXPECT_EQ(a->values, (std::vector<std::string>{"2", "4", "6"}));
  auto d = parse_grid("pickers.pick_time_per_line={fixed: 5},{lognormal: [6, 3]}");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->values, (std::vector<std::string>{"{fixed: 5}", "{lognormal: [6, 3]}"}));
}

TEST(ParseGrid, ARangeStandsForEveryStepUpToItsEnd) {
  const auto values = [](const std::string& spec) {
    auto a = parse_grid(spec);
    EXPECT_TRUE(a) << a.error().message;
    return a ? a->values : std::vector<std::string>{};
  };
  EXPECT_EQ(values("robots.count=10..30:10"), (std::vector<std::string>{"10", "20", "30"}));
  EXPECT_EQ(values("robots.count=10..35:10"), (std::vector<std::string>{"10", "20", "30"}));
  EXPECT_EQ(values("robots.count=4,10..20:10,50"),
            (std::vector<std::string>{"4", "10", "20", "50"}));
  EXPECT_EQ(values("robots.speed=0.5..1.5:0.25"),
            (std::vector<std::string>{"0.5", "0.75", "1", "1.25", "1.5"}));
  EXPECT_EQ(values("policy.max_dwell=30s..90s:30s"),
            (std::vector<std::string>{"30s", "60s", "90s"}));
  EXPECT_EQ(values("robots.count=7..7:1"), (std::vector<std::string>{"7"}));
  // Not ranges: read as written (a relative path has dots too).
  EXPECT_EQ(values("orders.csv=../a.csv,../b.csv"),
            (std::vector<std::string>{"../a.csv", "../b.csv"}));
}

TEST(ParseGrid, ABadRangeIsNamedWithWhatIsWrong) {
  for (const auto& [spec, why] : std::vector<std::pair<std::string, std::string>>{
           {"robots.count=10..30:0", "the step is 0"},
           {"robots.count=30..10:5", "it ends below its start"},
           {"policy.max_dwell=30s..2min:15s", "the units differ ('s', 'min', 's')"},
           {"robots.count=1..5000:1", "it has more than 1000 values"},
           {"robots.count=1..3:1,2", "value '2' is given twice"},
           {"robots.count=-5..5:1", "'-5' is not a plain number"},
           {"robots.count=1..3.:1", "'3.' is not a plain number"},
           {"robots.speed=.5..1:0.5", "'.5' is not a plain number"},
           {"robots.count=1..3:0.0000001", "'0.0000001' is not a plain number"},
           // Scaled to 6 decimals this would overflow int64.
           {"robots.count=9999999999999..9999999999999:0.000001",
            "'9999999999999' is not a plain number"}}) {
    auto a = parse_grid(spec);
    ASSERT_FALSE(a) << spec;
    EXPECT_NE(a.error().message.find("--grid " + spec), std::string::npos) << a.error().message;
    EXPECT_NE(a.error().message.find(why), std::string::npos) << a.error().message;
  }
}

TEST(ParseGrid, RejectsMalformedSpecsNamingThem) {
  for (const std::string bad :
       {"pickers.count", "=1,2", "no.such.key=1,2", "pickers.count=1,,2", "pickers.count=1,1"}) {
    auto a = parse_grid(bad);
    ASSERT_FALSE(a) << bad;
    EXPECT_NE(a.error().message.find("--grid " + bad), std::string::npos) << a.error().message;
  }
  EXPECT_NE(parse_grid("no.such.key=1").error().message.find("unknown scenario key 'no.such.key'"),
            std::string::npos);
}

TEST(ExpandGrid, CartesianRowMajorWithCanonicalValues) {
  auto a = parse_grid("pickers.count=2,3");
  auto b = parse_grid("policy.max_dwell=30s,1min,90");
  ASSERT_TRUE(a && b);
  auto points = expand_grid(kSmall, kShort, {*a, *b});
  ASSERT_TRUE(points) << points.error().message;
  ASSERT_EQ(points->size(), 6u);
  EXPECT_EQ((*points)[0].values, (std::vector<std::string>{"2", "30s"}));
  EXPECT_EQ((*points)[1].values, (std::vector<std::string>{"2", "1min"}));
  EXPECT_EQ((*points)[2].values, (std::vector<std::string>{"2", "90s"}));
  EXPECT_EQ((*points)[3].values, (std::vector<std::string>{"3", "30s"}));
  EXPECT_EQ((*points)[5].scenario.pickers.count, 3);
  EXPECT_EQ((*points)[5].scenario.policy.max_dwell, Millis{90'000});
  EXPECT_EQ((*points)[4].scenario.shift, Millis{30 * 60'000});  // --set applies at every point
  ASSERT_TRUE((*points)[1].numeric[1]);
  EXPECT_DOUBLE_EQ(*(*points)[1].numeric[1], 60.0);
}

TEST(ExpandGrid, BadValueIsReportedBeforeAnyRunNamingKeyAndValue) {
  auto a = parse_grid("pickers.count=2,lots");
  ASSERT_TRUE(a);
  auto points = expand_grid(kSmall, kShort, {*a});
  ASSERT_FALSE(points);
  EXPECT_NE(points.error().message.find("--grid pickers.count: value 'lots'"), std::string::npos)
      << points.error().message;
  auto r = parse_grid("robots.count=0,5");
  auto bad_range = expand_grid(kSmall, kShort, {*r});
  ASSERT_FALSE(bad_range);
  EXPECT_NE(bad_range.error().message.find("robots.count"), std::string::npos)
      << bad_range.error().message;
  auto twice = expand_grid(kSmall, kShort, {*a, *a});
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().message.find("swept twice"), std::string::npos);
}

// The grid would override the --set at every point without a word.
TEST(ExpandGrid, AKeyBothSetAndSweptIsRefused) {
  auto a = parse_grid("pickers.count=2,3");
  ASSERT_TRUE(a);
  auto points = expand_grid(kSmall, {"shift=30min", "pickers.count=4"}, {*a});
  ASSERT_FALSE(points);
  EXPECT_EQ(points.error().message,
            "--grid pickers.count: also given as --set pickers.count=4; the grid sets the key at "
            "every point, so drop the --set");
  EXPECT_TRUE(expand_grid(kSmall, {"shift=30min", "robots.count=4"}, {*a}));
}

TEST(Objective, ParsesDirectionAndListsValidKpis) {
  auto o = parse_objective("dwell_mean_s");
  ASSERT_TRUE(o);
  EXPECT_FALSE(o->maximize);  // lower is better
  auto m = parse_objective("dwell_mean_s:max");
  ASSERT_TRUE(m);
  EXPECT_TRUE(m->maximize);
  auto bad = parse_objective("speed");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("units_per_hour"), std::string::npos);
  EXPECT_FALSE(parse_objective("units_per_hour:up"));
}

TEST(IsLayoutKey, ByPrefix) {
  EXPECT_TRUE(is_layout_key("layout.generate.aisles"));
  EXPECT_FALSE(is_layout_key("pickers.count"));
}

SweepResult small_sweep(int threads) {
  auto a = parse_grid("pickers.count=2,4");
  auto b = parse_grid("layout.generate.aisles=4,6");
  auto points = expand_grid(kSmall, kShort, {*a, *b});
  EXPECT_TRUE(points) << points.error().message;
  auto r = run_sweep({*a, *b}, *points, 3, threads, *parse_objective("units_per_hour"));
  EXPECT_TRUE(r) << r.error().message;
  return *r;
}

TEST(RunSweep, TidyCsvAndOneSitePerLayout) {
  const SweepResult r = small_sweep(2);
  EXPECT_EQ(r.site_builds, 2u);  // aisles is a layout key; pickers.count is not
  const std::string csv = sweep_csv(r);
  auto table = parse_csv(csv, "sweep.csv");
  ASSERT_TRUE(table) << table.error().message;
  const auto& defs = kpi_definitions();
  ASSERT_EQ(table->header.size(), 3 + defs.size());
  EXPECT_EQ(table->header[0], "pickers.count");
  EXPECT_EQ(table->header[1], "layout.generate.aisles");
  EXPECT_EQ(table->header[2], "replication");
  EXPECT_EQ(table->header[3], defs[0].key);
  ASSERT_EQ(table->rows.size(), 4u * 3u);
  std::set<std::string> combos;
  for (const auto& row : table->rows)
    combos.insert(row.fields[0] + "/" + row.fields[1] + "/" + row.fields[2]);
  EXPECT_EQ(combos.size(), 12u);
  // The CSV rows are the replications the statistics were computed from.
  const size_t u = kpi_index("units_per_hour");
  double sum = 0;
  for (int rep = 0; rep < 3; ++rep)
    sum += *table->number(table->rows[static_cast<size_t>(rep)], 3 + u);
  EXPECT_NEAR(sum / 3, r.results[0].kpis[u].mean, 1e-6 * std::max(1.0, sum));
}

// Seeds are up to 2^63 - 1: two that a double cannot tell apart stay two
// in the CSV, in the report data's grid numbers and in its scenario block.
TEST(RunSweep, LargeIntegersAreWrittenExactly) {
  auto seeds = parse_grid("seed=9007199254740992,9007199254740993");
  ASSERT_TRUE(seeds);
  auto points = expand_grid(kSmall, {"shift=5min"}, {*seeds});
  ASSERT_TRUE(points) << points.error().message;
  auto r = run_sweep({*seeds}, *points, 1, 1, *parse_objective("units_per_hour"));
  ASSERT_TRUE(r) << r.error().message;
  auto table = parse_csv(sweep_csv(*r), "sweep.csv");
  ASSERT_TRUE(table) << table.error().message;
  ASSERT_EQ(table->rows.size(), 2u);
  EXPECT_EQ(table->rows[0].fields[0], "9007199254740992");
  EXPECT_EQ(table->rows[1].fields[0], "9007199254740993");
  const auto data = report::sweep_report_data(r->points[1].scenario, *r);
  EXPECT_EQ(data["points"][1]["numeric"]["seed"].dump(), "9007199254740993");
  EXPECT_EQ(data["axes"][0]["numeric"].dump(), "[9007199254740992,9007199254740993]");
  EXPECT_EQ(data["scenario"]["seed"].dump(), "9007199254740993");
  EXPECT_TRUE(data["scenario"]["robots"]["count"].is_number_integer());
}

TEST(RunSweep, ByteIdenticalAtAnyThreadCount) {
  const SweepResult one = small_sweep(1);
  const SweepResult two = small_sweep(2);
  EXPECT_EQ(sweep_csv(one), sweep_csv(two));
  Scenario base = one.points[0].scenario;
  EXPECT_EQ(report::sweep_report_data(base, one).dump(),
            report::sweep_report_data(base, two).dump());
}

TEST(RunSweep, ReportDataValidatesAndNamesTheBestPoint) {
  const SweepResult r = small_sweep(2);
  const auto data = report::sweep_report_data(r.points[0].scenario, r);
  auto st = validate_report_data(nlohmann::json::parse(data.dump()), "sweep");
  EXPECT_TRUE(st) << st.error().message;
  EXPECT_EQ(data["kind"], "sweep");
  ASSERT_EQ(data["points"].size(), 4u);
  EXPECT_EQ(data["axes"][0]["key"], "pickers.count");
  EXPECT_EQ(data["points"][0]["kpis"]["units_per_hour"]["n"], 3);
  const size_t u = kpi_index("units_per_hour");
  for (size_t i = 0; i < r.results.size(); ++i)
    EXPECT_LE(r.results[i].kpis[u].mean, r.results[r.best.point].kpis[u].mean);
  // A broken reference is caught.
  auto broken = nlohmann::json::parse(data.dump());
  broken["best"]["point"] = 99;
  auto bad = validate_report_data(broken, "sweep");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("best.point"), std::string::npos);
}

// A replication that kept up with its demand, with KPI k at v.
Kpis kpis_with(size_t k, double v, bool kept_up = true) {
  Kpis out;
  out.values.assign(kpi_definitions().size(), 0.0);
  out.values[kpi_index("keeps_up")] = kept_up ? 1.0 : 0.0;
  // Every dwell and cycle time measured something (KpiDef::sample).
  for (const char* sample : {"visits", "orders_completed", "returns", "units"})
    out.values[kpi_index(sample)] = 1.0;
  out.values[k] = v;
  return out;
}

SweepPointResult point_of(size_t k, std::vector<double> values, size_t runs_behind = 0) {
  SweepPointResult p;
  for (double v : values)
    p.replications.push_back(kpis_with(k, v, p.replications.size() >= runs_behind));
  for (size_t i = 0; i < kpi_definitions().size(); ++i) {
    std::vector<double> col;
    for (const auto& r : p.replications) col.push_back(r.values[i]);
    p.kpis.push_back(mean_ci(col));
  }
  return p;
}

TEST(BestPoint, PairedDifferenceDecidesSignificance) {
  const size_t u = kpi_index("units_per_hour");
  const Objective max{u, true};
  // Noisy across replications but consistently 1 apart: paired, significant.
  auto paired =
      best_point({point_of(u, {100, 200, 300, 400}), point_of(u, {101, 201, 301, 401.5})}, max);
  EXPECT_EQ(paired.point, 1u);
  EXPECT_EQ(paired.runner_up, 0u);
  EXPECT_TRUE(paired.significant);
  EXPECT_GT(paired.diff.mean, 0);
  // Differences of changing sign: not significant.
  auto mixed = best_point({point_of(u, {100, 200, 300}), point_of(u, {110, 190, 305})}, max);
  EXPECT_FALSE(mixed.significant);
  // Minimising picks the lower mean.
  auto min = best_point({point_of(u, {5, 6}), point_of(u, {1, 2})}, Objective{u, false});
  EXPECT_EQ(min.point, 1u);
}

// A point that falls behind its demand in any replication loses to one
// that keeps up, whatever its objective; among those behind, the objective
// decides; and the table marks them.
TEST(BestPoint, OnlyAPointThatKeepsUpInEveryRunIsBest) {
  const size_t u = kpi_index("units_per_hour");
  const Objective max{u, true};
  auto best = best_point({point_of(u, {500, 510}, /*runs_behind=*/1), point_of(u, {100, 110}),
                          point_of(u, {900, 910}, /*runs_behind=*/2)},
                         max);
  EXPECT_EQ(best.point, 1u);
  auto none = best_point({point_of(u, {500, 510}, 1), point_of(u, {900, 910}, 2)}, max);
  EXPECT_EQ(none.point, 1u);

  SweepResult sweep;
  sweep.axes = {GridAxis{"robots.count", {"1", "2"}}};
  sweep.points.resize(2);
  sweep.points[0].values = {"1"};
  sweep.points[1].values = {"2"};
  sweep.results = {point_of(u, {900, 910}, 1), point_of(u, {100, 110})};
  sweep.replications = 2;
  sweep.objective = max;
  sweep.best = best_point(sweep.results, max);
  const std::string table = sweep_table(sweep);
  EXPECT_NE(table.find("robots.count=1"), std::string::npos);
  EXPECT_NE(table.find("falls behind its demand in 50 % of runs"), std::string::npos) << table;
  EXPECT_NE(table.find("1 of 2 points fall behind"), std::string::npos) << table;
  EXPECT_NE(table.find("best: robots.count=2"), std::string::npos) << table;
  EXPECT_NE(table.find("; the runner-up falls behind its demand"), std::string::npos) << table;
  // One replication: no interval, no test of significance.
  sweep.results = {point_of(u, {900}), point_of(u, {100})};
  sweep.replications = 1;
  sweep.best = best_point(sweep.results, max);
  const std::string single = sweep_table(sweep);
  EXPECT_EQ(single.find("±"), std::string::npos) << single;
  EXPECT_NE(single.find("(one run: no test of significance)"), std::string::npos) << single;
}

// Nor is a point whose chargers cannot keep its fleet charged in some
// replication (charger_load > 1): it loses to one that keeps it charged,
// and the table marks it.
TEST(BestPoint, APointWhoseChargersCannotKeepUpIsNotBest) {
  const size_t u = kpi_index("units_per_hour");
  const Objective max{u, true};
  SweepPointResult draining = point_of(u, {900, 910});
  draining.replications[1].values[kpi_index("charger_load")] = 1.2;
  SweepPointResult at_the_limit = point_of(u, {100, 110});
  for (Kpis& k : at_the_limit.replications) k.values[kpi_index("charger_load")] = 1.0;
  EXPECT_EQ(best_point({draining, at_the_limit}, max).point, 1u) << "a load of 1 lasts";

  SweepResult sweep;
  sweep.axes = {GridAxis{"robots.count", {"9", "3"}}};
  sweep.points.resize(2);
  sweep.points[0].values = {"9"};
  sweep.points[1].values = {"3"};
  sweep.results = {draining, at_the_limit};
  sweep.replications = 2;
  sweep.objective = max;
  sweep.best = best_point(sweep.results, max);
  const std::string table = sweep_table(sweep);
  EXPECT_NE(table.find("its chargers cannot keep the fleet charged in 50 % of runs"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("1 of 2 points drain their batteries faster"), std::string::npos) << table;
  EXPECT_NE(table.find("best: robots.count=3"), std::string::npos) << table;
  EXPECT_NE(table.find("; the runner-up's chargers cannot keep its fleet charged"),
            std::string::npos)
      << table;
}

// A dwell over no visit is 0, which would beat every real dwell: such a
// point is no answer.
TEST(BestPoint, APointWhoseObjectiveHadNothingToMeasureIsNotBest) {
  const size_t dwell = kpi_index("dwell_mean_s");
  const Objective min{dwell, false};
  SweepPointResult idle = point_of(dwell, {0, 5});
  idle.replications[0].values[kpi_index("visits")] = 0;
  const SweepPointResult busy = point_of(dwell, {30, 32});
  EXPECT_EQ(best_point({idle, busy}, min).point, 1u);
  EXPECT_EQ(best_point({point_of(dwell, {0, 5}), busy}, min).point, 0u) << "measured: it wins";

  SweepResult sweep;
  sweep.axes = {GridAxis{"pickers.count", {"0", "3"}}};
  sweep.points.resize(2);
  sweep.points[0].values = {"0"};
  sweep.points[1].values = {"3"};
  sweep.results = {idle, busy};
  sweep.replications = 2;
  sweep.objective = min;
  sweep.best = best_point(sweep.results, min);
  const std::string table = sweep_table(sweep);
  EXPECT_NE(table.find("nothing to measure (visits 0) in 50 % of runs"), std::string::npos)
      << table;
  EXPECT_NE(table.find("best: pickers.count=3"), std::string::npos) << table;
}

TEST(Targets, ParseUnitsAndRejectUnknownKpis) {
  auto t = parse_target("units_per_hour>=3000");
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_TRUE(t->at_least);
  EXPECT_DOUBLE_EQ(t->threshold, 3000);
  auto c = parse_target("order_cycle_p95_s<=10min");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_FALSE(c->at_least);
  EXPECT_DOUBLE_EQ(c->threshold, 600);
  auto spaced = parse_target(" units_per_hour >= 3000 ");
  ASSERT_TRUE(spaced) << spaced.error().message;
  EXPECT_DOUBLE_EQ(spaced->threshold, 3000);
  EXPECT_EQ(kpi_definitions()[spaced->kpi].key, "units_per_hour");
  auto bad = parse_target("speed>=3");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("unknown KPI 'speed'"), std::string::npos);
  EXPECT_NE(bad.error().message.find("units_per_hour"), std::string::npos);
  EXPECT_FALSE(parse_target("units_per_hour=3000"));
  EXPECT_FALSE(parse_target("units_per_hour>=lots"));
  EXPECT_FALSE(parse_target("order_cycle_p95_s<=soon"));
}

// A mix that keeps up makes what is ordered: a rate target above it is
// above the demand, and more robots would not help (size said "no mix
// meets the targets", which reads as "buy more than the range").
TEST(DemandCapHint, ARateTargetAboveWhatAKeptUpMixMakesIsNamed) {
  const std::vector<Target> targets = {*parse_target("units_per_hour>=1300")};
  MixEvaluation behind;
  behind.robots = 2;
  behind.pickers = 1;
  behind.runs = 3;
  behind.runs_behind = 3;
  behind.checks = {TargetCheck{MeanCi{700, 10}, 690, 0, false}};
  EXPECT_EQ(demand_cap_hint({behind}, targets), "") << "a mix behind its demand says nothing";
  MixEvaluation kept = behind;
  kept.robots = 32;
  kept.pickers = 6;
  kept.runs_behind = 0;
  kept.checks = {TargetCheck{MeanCi{1190, 8}, 1184, 0, false}};
  EXPECT_EQ(demand_cap_hint({behind, kept}, targets),
            "; robots 32, pickers 6 keep up with the demand in every run and make units_per_hour "
            "1190, below the target 1300: a site that keeps up makes what is ordered, so no "
            "fleet reaches more. Raise orders.rate_per_hour (or size under orders.saturation: "
            "true) to size for a higher rate");
  const std::vector<Target> dwell = {*parse_target("dwell_mean_s<=10")};
  EXPECT_EQ(demand_cap_hint({kept}, dwell), "") << "not a rate target";
}

// A load just above 1 fails; rounded to 2 decimals it read "1.00".
TEST(FormatMix, AChargerLoadJustAboveOneReadsAsAboveIt) {
  MixEvaluation m;
  m.runs = 3;
  m.runs_draining = 1;
  m.charger_load_max = 1.004;
  EXPECT_THAT(format_mix(m, {}), HasSubstr("in 1 of 3 runs (charger load up to 1.004)"));
  m.charger_load_max = 1.5;
  EXPECT_THAT(format_mix(m, {}), HasSubstr("(charger load up to 1.50)"));
}

// A target no run can meet (or every run meets) is a slip in the flag.
TEST(Targets, ValuesOutsideTheKpisRangeAreRefused) {
  auto share = parse_target("robot_utilisation>=150");
  ASSERT_FALSE(share);
  EXPECT_EQ(share.error().message,
            "--target robot_utilisation>=150: robot_utilisation is a share: expected a number in "
            "0..1 (or a percentage such as 80%), got '150'");
  auto percent = parse_target("picker_utilisation>=80%");
  ASSERT_TRUE(percent) << percent.error().message;
  EXPECT_DOUBLE_EQ(percent->threshold, 0.8);
  EXPECT_DOUBLE_EQ(parse_target("keeps_up>=0.9")->threshold, 0.9);
  EXPECT_FALSE(parse_target("keeps_up>=101%"));
  // Charger load past 1 is a fleet the chargers cannot keep up with.
  EXPECT_DOUBLE_EQ(parse_target("charger_load<=1.5")->threshold, 1.5);
  auto negative = parse_target("units_per_hour>=-5");
  ASSERT_FALSE(negative);
  EXPECT_THAT(negative.error().message, HasSubstr("expected a number >= 0"));
}

TEST(Targets, OneSidedBound) {
  const size_t u = kpi_index("units_per_hour");
  Target t{u, true, 100, "units_per_hour>=100"};
  // mean 102, sd 1, n 4: lower bound 102 - 2.353 * 0.5 = 100.82.
  std::vector<Kpis> reps = {kpis_with(u, 101), kpis_with(u, 103), kpis_with(u, 101.5),
                            kpis_with(u, 102.5)};
  auto checks = check_targets({t}, reps);
  ASSERT_EQ(checks.size(), 1u);
  EXPECT_TRUE(checks[0].pass);
  EXPECT_LT(checks[0].bound, 102);
  t.threshold = 101.5;  // above the lower bound although below the mean
  EXPECT_FALSE(check_targets({t}, reps)[0].pass);
}

TEST(Costs, ParseAndReject) {
  Costs c;
  ASSERT_TRUE(parse_cost("robot_hour=12.5", c));
  ASSERT_TRUE(parse_cost("picker_hour=30", c));
  EXPECT_DOUBLE_EQ(c.robot_hour, 12.5);
  EXPECT_DOUBLE_EQ(c.picker_hour, 30);
  EXPECT_FALSE(parse_cost("truck_hour=3", c));
  EXPECT_FALSE(parse_cost("robot_hour=-1", c));
  EXPECT_FALSE(parse_cost("robot_hour", c));
  auto r = parse_count_range("3..9", "--robots", 1);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->lo, 3);
  EXPECT_EQ(r->hi, 9);
  EXPECT_FALSE(parse_count_range("9..3", "--robots", 1));
  EXPECT_FALSE(parse_count_range("0..3", "--robots", 1));
}

struct SizingFixture : ::testing::Test {
  void SetUp() override {
    auto s = resolve_scenario(kSmall, kShort);
    ASSERT_TRUE(s) << s.error().message;
    scenario = *s;
    auto built = SiteModel::build(scenario, 2);
    ASSERT_TRUE(built) << built.error().message;
    site = std::move(built).value();
  }
  Scenario scenario;
  std::unique_ptr<SiteModel> site;
};

TEST_F(SizingFixture, FindsTheCheapestPassingMixWithFewerRunsThanTheGrid) {
  SizingRequest req;
  // Half of what the scenario's own fleet achieves: reachable.
  auto own = run_replications({scenario}, *site, {0, 1, 2}, 2);
  ASSERT_TRUE(own);
  const size_t u = kpi_index("units_per_hour");
  double mean = 0;
  for (const auto& k : (*own)[0]) mean += k.values[u] / 3;
  req.targets = {Target{u, true, 0.5 * mean, "units_per_hour>=half"}};
  req.costs = {10, 30};
  req.robots = {1, 16};
  req.pickers = {1, 6};
  req.replications = 3;
  req.threads = 2;
  auto r = size_fleet(scenario, *site, req);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->best);
  EXPECT_TRUE(r->best->pass);
  ASSERT_TRUE(r->confirmation);
  EXPECT_LT(r->steps.size(), 16u * 6u / 2);
  // Every passing step costs at least the answer: it is the cheapest seen.
  for (const auto& s : r->steps) {
    if (s.pass) {
      EXPECT_GE(s.cost_per_hour, r->best->cost_per_hour);
    }
  }
  // The binary search has tried one robot fewer at the chosen picker count,
  // and it failed.
  if (r->best->robots > req.robots.lo) {
    bool tried = false;
    for (const auto& s : r->steps) {
      if (s.pickers == r->best->pickers && s.robots == r->best->robots - 1) {
        tried = true;
        EXPECT_FALSE(s.pass);
      }
    }
    EXPECT_TRUE(tried);
  }
  EXPECT_EQ(r->runs, (r->steps.size() + 1) * 3);
}

// A target every mix meets (one unit an hour): the answer is still the
// cheapest mix that keeps up with the demand in every run, and a smaller one
// that met the target failed for falling behind alone. Allowed to fall
// behind, the smallest mix wins.
// A request for `target` at unit costs over the given counts.
SizingRequest unit_cost_request(const std::string& target, CountRange robots, CountRange pickers,
                                int replications) {
  SizingRequest req;
  req.targets = {*parse_target(target)};
  req.costs = {1, 1};
  req.robots = robots;
  req.pickers = pickers;
  req.replications = replications;
  return req;
}

// With no picker no order is packed, so its cycle time is 0 "measured"
// over nothing: that mix must not meet a cycle-time target (it once was
// the cheapest answer).
TEST_F(SizingFixture, AMixThatPacksNoOrderMeetsNoCycleTimeTarget) {
  scenario.shift = Millis{3600 * 1000};
  scenario.orders.stream.orders_per_hour = 10;
  SizingRequest req = unit_cost_request("order_cycle_p95_s<=10min", {1, 4}, {0, 3}, 3);
  req.costs = {8, 30};
  auto r = size_fleet(scenario, *site, req);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->best);
  EXPECT_GE(r->best->pickers, 1);
  int without_pickers = 0;
  for (const MixEvaluation& m : r->steps) {
    if (m.pickers > 0) continue;
    ++without_pickers;
    EXPECT_EQ(m.checks.at(0).runs_unmeasured, m.runs);
    EXPECT_FALSE(m.pass);
    EXPECT_NE(format_mix(m, req.targets).find("nothing to measure (orders_completed 0) in 3 runs"),
              std::string::npos)
        << format_mix(m, req.targets);
  }
  EXPECT_GT(without_pickers, 0) << "the search never tried 0 pickers";
}

TEST_F(SizingFixture, AMixThatFallsBehindItsDemandFails) {
  SizingRequest req = unit_cost_request("units_per_hour>=1", {1, 16}, {1, 6}, 2);
  auto r = size_fleet(scenario, *site, req);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->best);
  EXPECT_EQ(r->best->runs_behind, 0);
  bool failed_for_falling_behind = false;
  for (const MixEvaluation& m : r->steps) {
    EXPECT_EQ(m.pass, m.runs_behind == 0 && m.checks[0].pass) << format_mix(m, req.targets);
    if (m.checks[0].pass && m.runs_behind > 0) {
      failed_for_falling_behind = true;
      EXPECT_NE(format_mix(m, req.targets).find("falls behind its demand in"), std::string::npos);
    }
  }
  EXPECT_TRUE(failed_for_falling_behind);
  EXPECT_GT(r->best->robots + r->best->pickers, 2);

  req.allow_falling_behind = true;
  auto allowed = size_fleet(scenario, *site, req);
  ASSERT_TRUE(allowed) << allowed.error().message;
  ASSERT_TRUE(allowed->best);
  EXPECT_EQ(allowed->best->robots, 1);
  EXPECT_EQ(allowed->best->pickers, 1);
}

// One charger at 30 %/h: fleets above a few robots drain faster than it gives
// back. Robots are cheap and pickers dear, so the cheapest mix that meets
// the target and keeps up has many robots and one picker, and its charger
// cannot keep up. Such a mix fails, and the answer takes a picker more and
// fewer robots; allowed to drain, the cheaper mix wins again.
TEST_F(SizingFixture, AMixWhoseChargersCannotKeepItsFleetChargedFails) {
  scenario.charging.enabled = true;
  scenario.layout.generate.chargers = 1;
  scenario.charging.rate_per_hour = 30;
  auto built = SiteModel::build(scenario, 2);
  ASSERT_TRUE(built) << built.error().message;
  site = std::move(built).value();
  SizingRequest req = unit_cost_request("units_per_hour>=150", {1, 16}, {1, 6}, 2);
  req.costs = {1, 10};
  auto r = size_fleet(scenario, *site, req);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->best);
  EXPECT_EQ(r->best->runs_draining, 0);
  EXPECT_LE(r->best->charger_load_max, 1.0);
  bool failed_for_draining = false;
  for (const MixEvaluation& m : r->steps) {
    EXPECT_EQ(m.pass, m.meets_rest && m.runs_draining == 0) << format_mix(m, req.targets);
    EXPECT_EQ(m.runs_draining > 0, m.charger_load_max > 1.0) << format_mix(m, req.targets);
    if (m.meets_rest && m.runs_draining > 0) {
      failed_for_draining = true;
      EXPECT_NE(format_mix(m, req.targets).find("its chargers cannot keep the fleet charged in"),
                std::string::npos);
    }
  }
  EXPECT_TRUE(failed_for_draining);

  req.allow_draining_batteries = true;
  auto allowed = size_fleet(scenario, *site, req);
  ASSERT_TRUE(allowed) << allowed.error().message;
  ASSERT_TRUE(allowed->best);
  EXPECT_LT(allowed->best->cost_per_hour, r->best->cost_per_hour);
  EXPECT_GT(allowed->best->runs_draining, 0) << "the cheaper mix is one that drains";
  EXPECT_GT(allowed->best->robots, r->best->robots);

  // A target on the charger load is checked with the charging: the largest
  // mix fails it, and the search still finds the mixes that meet it.
  req.allow_draining_batteries = false;
  req.targets.push_back(*parse_target("charger_load<=0.95"));
  auto headroom = size_fleet(scenario, *site, req);
  ASSERT_TRUE(headroom) << headroom.error().message;
  ASSERT_FALSE(headroom->steps.empty());
  const MixEvaluation& top = headroom->steps.front();
  EXPECT_TRUE(top.meets_rest) << format_mix(top, req.targets);
  EXPECT_FALSE(top.checks[1].pass) << format_mix(top, req.targets);
  ASSERT_TRUE(headroom->best) << "the charger_load target stopped the search";
  EXPECT_TRUE(headroom->best->checks[1].pass);
  EXPECT_LE(headroom->best->checks[1].bound, 0.95);
  EXPECT_GE(headroom->best->cost_per_hour, r->best->cost_per_hour);
}

// The chargers sized too: each count's answer is size_fleet's on a site with
// that many chargers, the cheapest total wins, and the walk stops once the
// chargers alone (with the cheapest mix) cost as much as the best.
TEST_F(SizingFixture, SizingTheChargersTooPicksTheCheapestTotal) {
  scenario.charging.enabled = true;
  scenario.charging.rate_per_hour = 30;
  SizingRequest req = unit_cost_request("units_per_hour>=150", {1, 16}, {1, 6}, 2);
  req.costs = {1, 10, 2};
  auto r = size_fleet_and_chargers(scenario, req, {1, 8}, 2);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->best);
  ASSERT_GE(r->counts.size(), 2u);
  ASSERT_LT(r->counts.size(), 8u) << "this case stops early";
  EXPECT_NE(r->stopped.find("not searched"), std::string::npos) << r->stopped;
  // Every count sized on its own: the walk's counts agree, and no count it
  // left out is cheaper than its answer.
  double cheapest = std::numeric_limits<double>::infinity();
  size_t runs = 0;
  for (int chargers = 1; chargers <= 8; ++chargers) {
    Scenario s = scenario;
    s.layout.generate.chargers = chargers;
    auto built = SiteModel::build(s, 2);
    ASSERT_TRUE(built) << built.error().message;
    auto alone = size_fleet(s, **built, req);
    ASSERT_TRUE(alone) << alone.error().message;
    if (alone->best) cheapest = std::min(cheapest, alone->best->cost_per_hour + 2.0 * chargers);
    const size_t i = static_cast<size_t>(chargers - 1);
    if (i >= r->counts.size()) continue;
    const ChargerCount& c = r->counts[i];
    EXPECT_EQ(c.chargers, chargers);
    runs += c.result.runs;
    ASSERT_EQ(alone->best.has_value(), c.result.best.has_value()) << chargers;
    if (!c.result.best) continue;
    EXPECT_EQ(alone->best->robots, c.result.best->robots) << chargers;
    EXPECT_EQ(alone->best->pickers, c.result.best->pickers) << chargers;
    EXPECT_DOUBLE_EQ(*c.total_cost_per_hour, c.result.best->cost_per_hour + 2.0 * chargers);
  }
  EXPECT_EQ(r->runs, runs);
  EXPECT_DOUBLE_EQ(*r->counts[*r->best].total_cost_per_hour, cheapest)
      << "a count the walk left out is cheaper";
  EXPECT_EQ(r->counts[*r->best].result.best->runs_draining, 0);

  // More chargers than the layout takes end the walk with what was found.
  req.costs.charger_hour = 0;
  auto crowded = size_fleet_and_chargers(scenario, req, {1, 400}, 2);
  ASSERT_TRUE(crowded) << crowded.error().message;
  ASSERT_TRUE(crowded->best);
  EXPECT_LT(crowded->counts.size(), 400u);
  EXPECT_NE(crowded->stopped.find("the layout does not take"), std::string::npos)
      << crowded->stopped;

  Scenario no_charging = scenario;
  no_charging.charging.enabled = false;
  auto refused = size_fleet_and_chargers(no_charging, req, {1, 2}, 2);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("expected charging.enabled"), std::string::npos);
}

TEST_F(SizingFixture, ImpossibleTargetGivesNoMix) {
  const SizingRequest req = unit_cost_request("units_per_hour>=1000000", {1, 8}, {1, 4}, 2);
  auto r = size_fleet(scenario, *site, req);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(r->best);
  EXPECT_FALSE(r->confirmation);
  EXPECT_EQ(r->steps.size(), 1u);  // the largest mix fails: nothing smaller is tried
}

}  // namespace
}  // namespace fleetpick::sim
