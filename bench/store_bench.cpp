// Durable order intake of the SQLite order store (issue 7: >= 5,000 orders/s).
//
// T threads each submit one order of 3 lines per call and wait for it to be
// durable, as `fleetpick serve`'s HTTP threads do; group commit turns what
// queued up meanwhile into one transaction and one fsync. Reports orders/s
// (wall time of the whole iteration), submit latency percentiles and orders
// per transaction. The database lives under $TMPDIR (default /tmp): it must be
// on the disk under test; on tmpfs fsync costs nothing and the label says so.
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "fleetpick/store/sqlite_store.h"

namespace {

using namespace fleetpick;
using namespace fleetpick::store;

std::string file_system_label(const std::filesystem::path& dir) {
  struct statfs fs {};
  if (::statfs(dir.c_str(), &fs) != 0) return "file system unknown";
  if (fs.f_type == 0x01021994) return "tmpfs: fsync is free, NOT a durability figure";
  if (fs.f_type == 0xEF53) return "ext4";
  if (fs.f_type == 0x58465342) return "xfs";
  if (fs.f_type == 0x9123683E) return "btrfs";
  return fmt::format("file system {:#x}", static_cast<unsigned long>(fs.f_type));
}

// Args: submitting threads, synchronous (1 = FULL, 0 = NORMAL), submits per
// thread and iteration.
void BM_DurableIntake(benchmark::State& state) {
  const auto threads = static_cast<int>(state.range(0));
  const bool full = state.range(1) == 1;
  const auto submits = static_cast<int>(state.range(2));
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("fleetpick-store-bench-{}", ::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  SqliteOptions options;
  options.synchronous = full ? Synchronous::kFull : Synchronous::kNormal;
  auto opened = open_sqlite_store((dir / "orders.db").string(), options);
  if (!opened.ok()) {
    state.SkipWithError(opened.error().message.c_str());
    return;
  }
  OrderStore& store = **opened;

  std::vector<std::vector<double>> latencies_ms(threads);
  double seconds = 0;
  int64_t orders = 0, failures = 0;
  int iteration = 0;
  for (auto _ : state) {
    std::vector<std::thread> pool;
    pool.reserve(threads);
    std::vector<int64_t> failed(threads, 0);
    const auto start = std::chrono::steady_clock::now();
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&, t] {
        for (int i = 0; i < submits; ++i) {
          const std::string id = fmt::format("i{}-t{}-{}", iteration, t, i);
          NewOrder order;
          order.external_id = id;
          order.priority = i % 3;
          for (int l = 0; l < 3; ++l) {
            order.lines.push_back(OrderLine{fmt::format("SKU-{:05}", (i * 7 + l * 13) % 20000),
                                            1 + l, LineFunction::kPick});
          }
          Submission s{id, Millis{1'700'000'000'000 + i}, {std::move(order)}};
          const auto t0 = std::chrono::steady_clock::now();
          auto r = store.submit(std::move(s));
          const auto t1 = std::chrono::steady_clock::now();
          if (!r.ok()) ++failed[t];
          latencies_ms[t].push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        }
      });
    }
    for (auto& th : pool) th.join();
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(elapsed);
    seconds += elapsed;
    for (int t = 0; t < threads; ++t) failures += failed[t];
    orders += static_cast<int64_t>(threads) * submits;
    ++iteration;
  }

  std::vector<double> all;
  for (const auto& v : latencies_ms) all.insert(all.end(), v.begin(), v.end());
  std::sort(all.begin(), all.end());
  auto pct = [&](double p) {
    return all.empty() ? 0.0 : all[std::min(all.size() - 1, static_cast<size_t>(p * all.size()))];
  };
  const StoreStats stats = store.stats();
  state.counters["orders_per_s"] = benchmark::Counter(static_cast<double>(orders) / seconds);
  state.counters["p50_ms"] = pct(0.50);
  state.counters["p99_ms"] = pct(0.99);
  state.counters["max_ms"] = all.empty() ? 0.0 : all.back();
  state.counters["orders_per_txn"] =
      stats.transactions == 0
          ? 0.0
          : static_cast<double>(stats.orders_created) / static_cast<double>(stats.transactions);
  state.counters["failures"] = static_cast<double>(failures);
  state.SetLabel(file_system_label(dir));
  store.close();
  std::filesystem::remove_all(dir);
}

BENCHMARK(BM_DurableIntake)
    ->ArgNames({"threads", "full", "submits"})
    ->Args({8, 1, 1000})
    ->Args({32, 1, 250})
    ->Args({1, 1, 500})
    ->Args({8, 0, 1000})
    ->UseManualTime()
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
