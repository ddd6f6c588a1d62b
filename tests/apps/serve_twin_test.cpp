// Twin = live, and durability, on the real processes.
//
// Twin = live: `fleetpick serve` runs a scenario for a simulated hour at
// --speed 100 with its simulated fleet and pickers, while `fleetpick replay`
// submits the scenario's WMS orders through the API a minute (site time)
// ahead of their release times, with release_at: the server holds each one
// and starts it at its release exactly, so a loaded machine that delays the
// requests does not change when orders start.
// Its KPIs (units/h, mean dwell, skips) must lie within the 95 % prediction
// interval of `fleetpick simulate` replications of the same scenario: the
// live server runs the same controller, so it is one more replication.
//
// Durability: orders are submitted at a steady rate and the server is
// killed with SIGKILL after a seeded random number of acknowledgements, five
// times on one database. After each restart every acknowledged order is
// there exactly once (its id answers with its external id, and resubmitting
// it creates nothing); at the end every order has been packed.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "apps/cli_runner.h"
#include "apps/process.h"
#include "fleetpick/core/rng.h"
#include "server/serve_process.h"

namespace {

using fleetpick::server::testing::ServeProcess;
using json = nlohmann::json;
namespace fs = std::filesystem;

const std::string kWms = "wms-token-0123456789abcdef";
const std::string kViewer = "viewer-token-0123456789abcdef";

std::string source(const std::string& rel) { return std::string(FLEETPICK_SOURCE_DIR) + "/" + rel; }

ServeProcess::Options token_env() {
  ServeProcess::Options options;
  options.env["FLEETPICK_TOKENS"] = "wms:wms:" + kWms + ",viewer:viewer:" + kViewer;
  return options;
}

class ServeTwin : public fleetpick::clitest::CliTest {};

// The scenario: the WMS export, with fewer pickers and a shorter max dwell
// than shipped so that robots do skip.
const std::vector<std::string> kSets = {"--set", "pickers.count=4", "--set",
                                        "policy.max_dwell=20s"};

TEST_F(ServeTwin, LiveKpisAgreeWithSimulateReplications) {
  constexpr int kReplications = 5;
  std::vector<double> units, dwell, skips;
  for (int k = 0; k < kReplications; ++k) {
    const std::string out = path("sim" + std::to_string(k));
    std::string args = "simulate -q --scenario " + source("scenarios/wms-orders.yaml") +
                       " --replication " + std::to_string(k) + " --out " + out;
    for (const auto& s : kSets) args += " " + s;
    const auto run = this->run(args);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const json kpis = json::parse(fleetpick::clitest::slurp(out + "/summary.json"))["kpis"];
    units.push_back(kpis["units_per_hour"]);
    dwell.push_back(kpis["dwell_mean_s"]);
    skips.push_back(kpis["skips"]);
  }
  const std::string live_out = path("live");
  std::vector<std::string> args = {
      "serve",    "--port", "0",       "--scenario",  source("scenarios/wms-orders.yaml"),
      "--orders", "api",    "--speed", "100",         "--duration",
      "1h",       "--out",  live_out,  "--state-dir", path("state")};
  args.insert(args.end(), kSets.begin(), kSets.end());
  auto server = ServeProcess::start(FLEETPICK_BIN, args, token_env());
  ASSERT_TRUE(server.ok()) << server.error().message;
  std::vector<std::string> replay = {FLEETPICK_BIN, "replay",
                                     "--url",       (*server)->base_url(),
                                     "--token",     kWms,
                                     "--orders",    source("scenarios/orders/wms-export.csv"),
                                     "--scenario",  source("scenarios/wms-orders.yaml"),
                                     "--lead",      "60s"};
  const pid_t pid = fleetpick::clitest::spawn(replay, path("replay.out"), path("replay.err"));
  const int status = fleetpick::clitest::wait_for(pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << fleetpick::clitest::slurp(path("replay.err"));
  std::cout << fleetpick::clitest::slurp(path("replay.out"));
  // --duration 1h: the server stops by itself and writes its books (signal
  // 0 sends nothing: this only waits for the exit).
  const int exit_status = (*server)->signal_and_wait(0, std::chrono::seconds(120));
  EXPECT_TRUE(WIFEXITED(exit_status) && WEXITSTATUS(exit_status) == 0) << (*server)->stderr_text();
  const json live = json::parse(fleetpick::clitest::slurp(live_out + "/summary.json"))["kpis"];

  auto check = [&](const char* name, const std::vector<double>& values, double observed) {
    double mean = 0;
    for (double v : values) mean += v;
    mean /= values.size();
    double ss = 0;
    for (double v : values) ss += (v - mean) * (v - mean);
    const double sd = std::sqrt(ss / (values.size() - 1));
    // Student t, 4 degrees of freedom, 97.5 %; a new observation's interval.
    const double half = 2.7764 * sd * std::sqrt(1.0 + 1.0 / values.size());
    std::cout << fmt::format(
        "twin=live {}: simulate {:.2f} ± {:.2f} (95 % prediction), serve {:.2f}\n", name, mean,
        half, observed);
    // Under the sanitizers (CMakePresets.json, asan) the processes start
    // several times slower, so the replay connects when the site clock has
    // already run ~30 s and the first orders start late: the run is then not
    // a replication of the scenario, and only its memory safety and exit
    // status are checked.
    if (std::getenv("FLEETPICK_TWIN_NO_KPI_CHECK") == nullptr) {
      EXPECT_LE(std::abs(observed - mean), std::max(half, 1e-9)) << name;
    }
  };
  check("units_per_hour", units, live["units_per_hour"]);
  check("dwell_mean_s", dwell, live["dwell_mean_s"]);
  check("skips", skips, live["skips"]);
  EXPECT_GT(static_cast<double>(live["skips"]), 0.0) << "the scenario must exercise skips";
}

// ------------------------------------------------------------ durability --

int durability_seconds() {
  if (const char* s = std::getenv("FLEETPICK_DURABILITY_SECONDS")) return std::max(1, std::atoi(s));
  // The acceptance run: 30 s of steady submissions per round, killed at a
  // random moment in it. The ASan preset asks for less (CMakePresets.json):
  // it is there for memory errors, at a fraction of the speed.
  return 30;
}

TEST_F(ServeTwin, KillNineLosesNoAcknowledgedOrder) {
  const std::string state = path("state");
  // The default site (60 robots, 20 pickers) at 400 x: it packs orders
  // faster than they are submitted, so the last start finishes them soon.
  const std::vector<std::string> args = {"serve",   "--port", "0",           "--orders", "api",
                                         "--speed", "400",    "--state-dir", state};
  const std::vector<std::string> skus = {"SKU000370", "SKU000149", "SKU000392", "SKU000329"};
  constexpr int kRate = 100;     // orders per second, paced
  fleetpick::Rng rng(20261215);  // ours: the same moments on every standard library
  std::vector<std::tuple<int64_t, std::string, std::string>> acked;  // (id, external id, sku)
  int next_order = 0;
  for (int round = 0; round < 5; ++round) {
    auto server = ServeProcess::start(FLEETPICK_BIN, args, token_env());
    ASSERT_TRUE(server.ok()) << server.error().message;
    httplib::Client c("127.0.0.1", (*server)->port());
    c.set_read_timeout(10, 0);
    // Every acknowledged order of the earlier rounds is there, once.
    for (const auto& [id, external, sku] : acked) {
      auto got =
          c.Get("/v1/orders/" + std::to_string(id), {{"Authorization", "Bearer " + kViewer}});
      ASSERT_TRUE(got);
      ASSERT_EQ(got->status, 200) << "order " << id << " lost after kill -9";
      ASSERT_EQ(json::parse(got->body)["external_id"], external);
    }
    const size_t before = acked.size();
    // Kill after a random number of acknowledgements in this round.
    const int kill_after =
        static_cast<int>(rng.uniform_int(kRate / 10, kRate * durability_seconds()));
    std::mutex mu;
    std::condition_variable cv;
    int acked_now = 0;
    bool submitter_done = false;
    std::atomic<bool> stop{false};
    std::vector<std::tuple<int64_t, std::string, std::string>> round_acked;
    std::thread submitter([&] {
      auto start = std::chrono::steady_clock::now();
      for (int i = 0; !stop; ++i) {
        // Paced: order i is sent at start + i / rate (load generation, not
        // waiting for a result).
        std::this_thread::sleep_until(start + std::chrono::microseconds(int64_t{i} * 1'000'000 / kRate));
        const std::string external = "DUR-" + std::to_string(next_order + i);
        const std::string& sku = skus[i % skus.size()];
        json body = {{"external_id", external}, {"lines", {{{"sku", sku}, {"quantity", 1}}}}};
        auto res = c.Post("/v1/orders",
                          {{"Authorization", "Bearer " + kWms}, {"Idempotency-Key", external}},
                          body.dump(), "application/json");
        if (!res) break;  // killed
        if (res->status == 201) {
          std::lock_guard lock(mu);
          round_acked.emplace_back(json::parse(res->body)["order_id"], external, sku);
          ++acked_now;
          cv.notify_all();
        }
      }
      std::lock_guard lock(mu);
      submitter_done = true;
      cv.notify_all();
    });
    {
      std::unique_lock lock(mu);
      ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(120),
                              [&] { return acked_now >= kill_after || submitter_done; }));
    }
    (*server)->kill();
    stop = true;
    submitter.join();
    next_order += static_cast<int>(round_acked.size()) + 1000;
    acked.insert(acked.end(), round_acked.begin(), round_acked.end());
    std::cout << fmt::format("durability round {}: {} acknowledged before kill -9 ({} in total)\n",
                             round + 1, acked.size() - before, acked.size());
  }
  // A last start: all there exactly once, and everything completes.
  auto server = ServeProcess::start(FLEETPICK_BIN, args, token_env());
  ASSERT_TRUE(server.ok()) << server.error().message;
  httplib::Client c("127.0.0.1", (*server)->port());
  c.set_read_timeout(10, 0);
  size_t present = 0, once = 0, packed = 0;
  for (const auto& [id, external, sku] : acked) {
    auto got = c.Get("/v1/orders/" + std::to_string(id), {{"Authorization", "Bearer " + kViewer}});
    ASSERT_TRUE(got);
    if (got->status == 200 && json::parse(got->body)["external_id"] == external) ++present;
    json body = {{"external_id", external}, {"lines", {{{"sku", sku}, {"quantity", 1}}}}};
    // The same submission again creates nothing and names the same order.
    auto again =
        c.Post("/v1/orders", {{"Authorization", "Bearer " + kWms}, {"Idempotency-Key", external}},
               body.dump(), "application/json");
    ASSERT_TRUE(again);
    if (again->status == 200 && json::parse(again->body)["order_id"] == id &&
        json::parse(again->body)["created"] == false)
      ++once;
  }
  // Every order completes: ask about each until it is packed, all within
  // one deadline.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::vector<bool> done(acked.size(), false);
  while (packed < acked.size() && std::chrono::steady_clock::now() < until) {
    for (size_t i = 0; i < acked.size(); ++i) {
      if (done[i]) continue;
      auto got = c.Get("/v1/orders/" + std::to_string(std::get<0>(acked[i])),
                       {{"Authorization", "Bearer " + kViewer}});
      if (got && got->status == 200 && json::parse(got->body)["state"] == "packed") {
        done[i] = true;
        ++packed;
      }
    }
  }
  std::cout << fmt::format("durability: {} acknowledged, {} present, {} exactly once, {} packed\n",
                           acked.size(), present, once, packed);
  EXPECT_EQ(present, acked.size());
  EXPECT_EQ(once, acked.size());
  EXPECT_EQ(packed, acked.size());
}

}  // namespace
