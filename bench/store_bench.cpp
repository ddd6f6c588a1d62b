// Durable order intake and reads of the order stores, SQLite and PostgreSQL
// side by side (issue 7: >= 5,000 orders/s).
//
// Intake: T threads each submit one order of 3 lines per call and wait for it
// to be durable, as `fleetpick serve`'s HTTP threads do; group commit turns
// what queued up meanwhile into one transaction and one fsync (SQLite: of its
// WAL, synchronous=FULL unless the case says NORMAL; PostgreSQL: the server's
// WAL flush, synchronous_commit=on). Reads: T threads each read an order by id
// (or a page of 100 orders) from 2,000 stored ones. Reports ops/s (wall time
// of the whole iteration), latency percentiles per call and, for intake,
// orders per transaction; at the end a table puts each case's figures for the
// two stores next to each other.
//
// Where the data lives:
// - SQLite: under $TMPDIR (default /tmp): it must be on the disk under test;
//   on tmpfs fsync costs nothing and the label says so.
// - PostgreSQL: a fresh database per case on the server FLEETPICK_BENCH_PG
//   names (postgresql://user@host:port, a superuser or a role that may
//   CREATE DATABASE). scripts/bench starts a cluster for it with
//   tests/store/pg_cluster.sh --durable (fsync on) and stops it afterwards.
//   Without it every PostgreSQL case ends with an error saying why
//   (FLEETPICK_BENCH_PG_UNAVAILABLE carries the reason scripts/bench found),
//   and the table says "did not run" with that reason: never a silent pass.
//   The label names the server's version, fsync and its data's file system.
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <sys/vfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <pqxx/pqxx>
#include <random>
#include <string>
#include <string_view>
#include <thread>
#include <variant>
#include <vector>

#include "fleetpick/store/pg_store.h"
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

// ---- The side-by-side table -------------------------------------------------

enum class Backend { kSqlite, kPostgres };

// One cell per case and store, filled in by the benchmark that measured it.
class Table {
 public:
  static Table& instance() {
    static Table table;
    return table;
  }
  void put(const std::string& case_name, Backend b, std::string cell) {
    std::lock_guard lock(mu_);
    if (std::find(cases_.begin(), cases_.end(), case_name) == cases_.end()) {
      cases_.push_back(case_name);
    }
    cells_[{case_name, b}] = std::move(cell);
  }
  void print(std::FILE* out) const {
    std::lock_guard lock(mu_);
    if (cases_.empty()) return;
    size_t w0 = 4, w1 = 6;
    for (const auto& c : cases_) {
      w0 = std::max(w0, c.size());
      w1 = std::max(w1, cell(c, Backend::kSqlite).size());
    }
    fmt::print(out, "\n== store_bench side by side (ops/s over wall time; latency per call)\n");
    fmt::print(out, "{:<{}} | {:<{}} | {}\n", "case", w0, "SQLite", w1, "PostgreSQL");
    fmt::print(out, "{:-<{}}-+-{:-<{}}-+-{:-<{}}\n", "", w0, "", w1, "", 10);
    for (const auto& c : cases_) {
      fmt::print(out, "{:<{}} | {:<{}} | {}\n", c, w0, cell(c, Backend::kSqlite), w1,
                 cell(c, Backend::kPostgres));
    }
    for (const auto& [backend, label] : labels_) {
      fmt::print(out, "{}: {}\n", backend == Backend::kSqlite ? "SQLite" : "PostgreSQL", label);
    }
  }
  void label(Backend b, std::string text) {
    std::lock_guard lock(mu_);
    labels_[b] = std::move(text);
  }

 private:
  std::string cell(const std::string& c, Backend b) const {
    auto it = cells_.find({c, b});
    return it == cells_.end() ? "-" : it->second;
  }
  mutable std::mutex mu_;
  std::vector<std::string> cases_;
  std::map<std::pair<std::string, Backend>, std::string> cells_;
  std::map<Backend, std::string> labels_;
};

// The console output as usual, then the table.
class SideBySideReporter : public benchmark::ConsoleReporter {
 public:
  using benchmark::ConsoleReporter::ConsoleReporter;
  void Finalize() override {
    benchmark::ConsoleReporter::Finalize();
    std::fflush(stdout);
    Table::instance().print(stdout);
  }
};

// ---- The stores ---------------------------------------------------------------

// The PostgreSQL server of the benchmarks, or why there is none.
struct PgServer {
  std::optional<std::string> uri;  // postgresql://user@host:port, no database
  std::string unavailable;         // why not, when !uri
};

const PgServer& pg_server() {
  static const PgServer server = [] {
    PgServer s;
    const char* uri = std::getenv("FLEETPICK_BENCH_PG");
    if (uri && *uri) {
      s.uri = uri;
      return s;
    }
    const char* why = std::getenv("FLEETPICK_BENCH_PG_UNAVAILABLE");
    s.unavailable = fmt::format(
        "the PostgreSQL cases DID NOT RUN: {}",
        why && *why ? why
                    : "FLEETPICK_BENCH_PG is not set (scripts/bench sets it to a cluster it starts "
                      "with tests/store/pg_cluster.sh; or name a server: "
                      "FLEETPICK_BENCH_PG=postgresql://user@host:port)");
    return s;
  }();
  return server;
}

// An open store on a fresh location, removed again when it goes.
class BenchStore {
 public:
  // The store, or an error message for SkipWithError.
  static std::variant<std::unique_ptr<BenchStore>, std::string> open(Backend b, bool full) {
    auto self = std::unique_ptr<BenchStore>(new BenchStore(b));
    if (b == Backend::kSqlite) {
      self->dir_ = std::filesystem::temp_directory_path() /
                   fmt::format("fleetpick-store-bench-{}", ::getpid());
      std::filesystem::remove_all(self->dir_);
      std::filesystem::create_directories(self->dir_);
      SqliteOptions options;
      options.synchronous = full ? Synchronous::kFull : Synchronous::kNormal;
      auto opened = open_sqlite_store((self->dir_ / "orders.db").string(), options);
      if (!opened.ok()) return opened.error().message;
      self->store_ = std::move(*opened);
      self->label_ = file_system_label(self->dir_);
      return self;
    }
    const PgServer& server = pg_server();
    if (!server.uri) return server.unavailable;
    static std::atomic<int> counter{0};
    self->server_ = *server.uri;
    self->db_ = fmt::format("fleetpick_bench_{}_{}", ::getpid(), counter++);
    try {
      pqxx::connection c(self->server_ + "/postgres");
      pqxx::nontransaction tx(c);
      tx.exec("CREATE DATABASE " + self->db_ + " TEMPLATE template0");
      const auto row = tx.exec(
          "SELECT current_setting('server_version'), current_setting('fsync'), "
          "current_setting('synchronous_commit')")[0];
      std::string fs = "data on a file system not seen from here";
      try {
        const std::string data = tx.exec("SELECT current_setting('data_directory')")[0][0].c_str();
        if (std::filesystem::exists(data)) fs = "data on " + file_system_label(data);
      } catch (const std::exception&) {
        // Not a superuser: the data directory is not ours to see.
      }
      self->label_ = fmt::format("PostgreSQL {}, fsync={}, {}, over {}", row[0].c_str(),
                                 row[1].c_str(), fs, redact_postgres_uri(self->server_));
    } catch (const std::exception& e) {
      return fmt::format("the PostgreSQL cases DID NOT RUN: creating database {} on {}: {}",
                         self->db_, redact_postgres_uri(self->server_), e.what());
    }
    auto opened = open_postgres_store(self->server_ + "/" + self->db_);
    if (!opened.ok()) return opened.error().message;
    self->store_ = std::move(*opened);
    return self;
  }
  ~BenchStore() {
    if (store_) store_->close();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
    if (!db_.empty()) {
      try {
        pqxx::connection c(server_ + "/postgres");
        pqxx::nontransaction tx(c);
        tx.exec("DROP DATABASE IF EXISTS " + db_ + " WITH (FORCE)");
      } catch (const std::exception& e) {
        fmt::print(stderr, "store_bench: dropping database {}: {}\n", db_, e.what());
      }
    }
  }
  OrderStore& store() { return *store_; }
  const std::string& label() const { return label_; }

 private:
  explicit BenchStore(Backend) {}
  std::unique_ptr<OrderStore> store_;
  std::filesystem::path dir_;
  std::string server_, db_, label_;
};

NewOrder make_order(const std::string& id, int i) {
  NewOrder order;
  order.external_id = id;
  order.priority = i % 3;
  for (int l = 0; l < 3; ++l) {
    order.lines.push_back(
        OrderLine{fmt::format("SKU-{:05}", (i * 7 + l * 13) % 20000), 1 + l, LineFunction::kPick});
  }
  return order;
}

// ---- Measuring ------------------------------------------------------------------

struct Figures {
  double ops_per_s = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
  int64_t failures = 0;
  std::string first_failure;
};

// Runs op(iteration, thread, i) `ops` times on each of `threads` threads per
// benchmark iteration; op returns an error message or nothing.
template <typename Op>
Figures run_threads(benchmark::State& state, int threads, int ops, Op&& op) {
  std::vector<std::vector<double>> latencies_ms(threads);
  std::vector<std::string> first_failure(threads);
  double seconds = 0;
  int64_t done = 0, failures = 0;
  int iteration = 0;
  for (auto _ : state) {
    std::vector<std::thread> pool;
    pool.reserve(threads);
    std::vector<int64_t> failed(threads, 0);
    const auto start = std::chrono::steady_clock::now();
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&, t] {
        for (int i = 0; i < ops; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          std::optional<std::string> error = op(iteration, t, i);
          const auto t1 = std::chrono::steady_clock::now();
          if (error) {
            if (failed[t]++ == 0 && first_failure[t].empty()) first_failure[t] = *error;
          }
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
    done += static_cast<int64_t>(threads) * ops;
    ++iteration;
  }
  std::vector<double> all;
  for (const auto& v : latencies_ms) all.insert(all.end(), v.begin(), v.end());
  std::sort(all.begin(), all.end());
  auto pct = [&](double p) {
    return all.empty() ? 0.0 : all[std::min(all.size() - 1, static_cast<size_t>(p * all.size()))];
  };
  Figures f;
  f.ops_per_s = seconds > 0 ? static_cast<double>(done) / seconds : 0.0;
  f.p50_ms = pct(0.50);
  f.p99_ms = pct(0.99);
  f.max_ms = all.empty() ? 0.0 : all.back();
  f.failures = failures;
  for (const auto& m : first_failure) {
    if (!m.empty()) {
      f.first_failure = m;
      break;
    }
  }
  return f;
}

std::string grouped(double n) {
  // 12345.6 -> "12 346": the docs' thousands separator.
  const std::string digits = fmt::format("{:.0f}", n);
  std::string out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ' ';
    out += digits[i];
  }
  return out;
}

// 0.0123 -> "12 us", 3.456 -> "3.46 ms" (ASCII: the table is padded by bytes).
std::string duration(double ms) {
  return ms < 1.0 ? fmt::format("{:.0f} us", ms * 1000) : fmt::format("{:.2f} ms", ms);
}

std::string cell(const Figures& f, std::string_view unit, std::optional<double> per_txn) {
  std::string text = fmt::format("{} {}/s, p50 {}, p99 {}", grouped(f.ops_per_s), unit,
                                 duration(f.p50_ms), duration(f.p99_ms));
  if (per_txn) text += fmt::format(", {:.1f}/txn", *per_txn);
  if (f.failures > 0) text += fmt::format(", {} FAILED: {}", f.failures, f.first_failure);
  return text;
}

void skip(benchmark::State& state, const std::string& case_name, Backend b,
          const std::string& why) {
  state.SkipWithError(why.c_str());
  Table::instance().put(case_name, b, "DID NOT RUN (below)");
  Table::instance().label(b, why);
}

std::string intake_case(int threads, bool full) {
  std::string name = threads == 1 ? "intake, 1 submitter"
                                  : fmt::format("intake, {} submitters (group commit)", threads);
  if (!full) name += ", SQLite synchronous=NORMAL";
  return name;
}

// Args: submitting threads, submits per thread and iteration, and for SQLite
// synchronous (1 = FULL, 0 = NORMAL).
void intake(benchmark::State& state, Backend backend) {
  const auto threads = static_cast<int>(state.range(0));
  const auto submits = static_cast<int>(state.range(1));
  const bool full = backend == Backend::kPostgres || state.range(2) == 1;
  const std::string case_name = intake_case(threads, full);
  auto opened = BenchStore::open(backend, full);
  if (auto* why = std::get_if<std::string>(&opened)) return skip(state, case_name, backend, *why);
  auto& bench = *std::get<std::unique_ptr<BenchStore>>(opened);
  OrderStore& store = bench.store();

  const Figures f = run_threads(state, threads, submits, [&](int it, int t, int i) {
    const std::string id = fmt::format("i{}-t{}-{}", it, t, i);
    Submission s{id, Millis{1'700'000'000'000 + i}, {make_order(id, i)}};
    auto r = store.submit(std::move(s));
    return r.ok() ? std::nullopt : std::optional<std::string>(r.error().message);
  });
  const StoreStats stats = store.stats();
  const double per_txn = stats.transactions == 0 ? 0.0
                                                 : static_cast<double>(stats.orders_created) /
                                                       static_cast<double>(stats.transactions);
  state.counters["orders_per_s"] = benchmark::Counter(f.ops_per_s);
  state.counters["p50_ms"] = f.p50_ms;
  state.counters["p99_ms"] = f.p99_ms;
  state.counters["max_ms"] = f.max_ms;
  state.counters["orders_per_txn"] = per_txn;
  state.counters["failures"] = static_cast<double>(f.failures);
  state.SetLabel(bench.label());
  Table::instance().label(backend, bench.label());
  Table::instance().put(case_name, backend, cell(f, "orders", per_txn));
}

void BM_SqliteIntake(benchmark::State& state) { intake(state, Backend::kSqlite); }
void BM_PostgresIntake(benchmark::State& state) { intake(state, Backend::kPostgres); }

// Args: reading threads, reads per thread and iteration, what (0: one order by
// id, 1: a page of 100 orders from a random id).
void reads(benchmark::State& state, Backend backend) {
  constexpr int kOrders = 2000, kPerSubmission = 100;
  const auto threads = static_cast<int>(state.range(0));
  const auto per_thread = static_cast<int>(state.range(1));
  const bool page = state.range(2) == 1;
  const std::string case_name =
      page ? fmt::format("list 100 orders, {} reader{}", threads, threads == 1 ? "" : "s")
           : fmt::format("get an order by id, {} reader{}", threads, threads == 1 ? "" : "s");
  auto opened = BenchStore::open(backend, true);
  if (auto* why = std::get_if<std::string>(&opened)) return skip(state, case_name, backend, *why);
  auto& bench = *std::get<std::unique_ptr<BenchStore>>(opened);
  OrderStore& store = bench.store();
  for (int s = 0; s < kOrders / kPerSubmission; ++s) {
    Submission sub{fmt::format("load-{}", s), Millis{1'700'000'000'000}, {}};
    for (int i = 0; i < kPerSubmission; ++i) {
      sub.orders.push_back(make_order(fmt::format("L{}-{}", s, i), i));
    }
    if (auto r = store.submit(std::move(sub)); !r.ok()) {
      return skip(state, case_name, backend, "loading the orders: " + r.error().message);
    }
  }
  std::vector<std::mt19937> rngs;
  for (int t = 0; t < threads; ++t) rngs.emplace_back(static_cast<uint32_t>(t + 1));

  const Figures f = run_threads(state, threads, per_thread, [&](int, int t, int) {
    const auto id = static_cast<uint32_t>(rngs[t]() % kOrders);
    if (page) {
      OrderListQuery q;
      q.limit = 100;
      if (id > 0) q.after = OrderId{id - 1};
      auto r = store.list_orders(q);
      if (!r.ok()) return std::optional<std::string>(r.error().message);
      if (r->empty()) return std::optional<std::string>("an empty page");
      return std::optional<std::string>();
    }
    auto r = store.get(OrderId{id});
    if (!r.ok()) return std::optional<std::string>(r.error().message);
    if (r->lines.size() != 3) return std::optional<std::string>("an order without its 3 lines");
    return std::optional<std::string>();
  });
  state.counters["reads_per_s"] = benchmark::Counter(f.ops_per_s);
  state.counters["p50_ms"] = f.p50_ms;
  state.counters["p99_ms"] = f.p99_ms;
  state.counters["max_ms"] = f.max_ms;
  state.counters["failures"] = static_cast<double>(f.failures);
  state.SetLabel(bench.label());
  Table::instance().put(case_name, backend, cell(f, "reads", std::nullopt));
}

void BM_SqliteReads(benchmark::State& state) { reads(state, Backend::kSqlite); }
void BM_PostgresReads(benchmark::State& state) { reads(state, Backend::kPostgres); }

// Each case is a few whole runs timed by hand (UseManualTime): the same
// settings for every one, and the same read cases for both stores.
void timed_runs(benchmark::internal::Benchmark* b) {
  b->UseManualTime()->Iterations(3)->Unit(benchmark::kMillisecond);
}
void read_cases(benchmark::internal::Benchmark* b) {
  b->ArgNames({"threads", "reads", "page"})
      ->Args({1, 5000, 0})
      ->Args({4, 2500, 0})
      ->Args({1, 500, 1});
  timed_runs(b);
}

BENCHMARK(BM_SqliteIntake)
    ->ArgNames({"threads", "submits", "full"})
    ->Args({1, 500, 1})
    ->Args({8, 1000, 1})
    ->Args({32, 250, 1})
    ->Args({8, 1000, 0})
    ->Apply(timed_runs);
BENCHMARK(BM_PostgresIntake)
    ->ArgNames({"threads", "submits"})
    ->Args({1, 500})
    ->Args({8, 1000})
    ->Args({32, 250})
    ->Apply(timed_runs);
BENCHMARK(BM_SqliteReads)->Apply(read_cases);
BENCHMARK(BM_PostgresReads)->Apply(read_cases);

}  // namespace

// BENCHMARK_MAIN with a console reporter that ends with the table
// (--benchmark_counters_tabular is honoured; other formats are not offered).
int main(int argc, char** argv) {
  auto options = benchmark::ConsoleReporter::OO_Color;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg.rfind("--benchmark_counters_tabular", 0) == 0 && !arg.ends_with("=false") &&
        !arg.ends_with("=0")) {
      options = static_cast<benchmark::ConsoleReporter::OutputOptions>(
          options | benchmark::ConsoleReporter::OO_Tabular);
    }
  }
  if (!::isatty(STDOUT_FILENO)) {
    options = static_cast<benchmark::ConsoleReporter::OutputOptions>(
        options & ~benchmark::ConsoleReporter::OO_Color);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SideBySideReporter reporter(options);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
