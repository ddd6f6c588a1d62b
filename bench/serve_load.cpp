// Load on a real `fleetpick serve` over loopback, our own generator:
//   1. durable intake: 16 connections submit orders back to back (closed
//      loop) for a few seconds; orders/s and latency percentiles;
//   2. API latency at a fixed rate: 1,000 requests/s (open loop, a mix of
//      reads and order submissions) for a few seconds; latency is measured
//      from when each request was due, so a stall is not hidden
//      (coordinated omission).
// Usage: serve_load FLEETPICK_BIN [seconds]. Prints one line per phase.
// Loopback only; bounded in time; it stops the server itself.
#include <fcntl.h>
#include <fmt/format.h>
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

const std::string kToken = "bench-token-0123456789abcdef";

struct Latencies {
  std::mutex mu;
  std::vector<double> ms;
  void add(double v) {
    std::lock_guard lock(mu);
    ms.push_back(v);
  }
  std::string summary() {
    std::lock_guard lock(mu);
    if (ms.empty()) return "no samples";
    std::sort(ms.begin(), ms.end());
    auto q = [&](double p) {
      return ms[std::min(ms.size() - 1, static_cast<size_t>(p * ms.size()))];
    };
    return fmt::format("p50 {:.2f} ms, p99 {:.2f} ms, max {:.2f} ms ({} requests)", q(0.5), q(0.99),
                       ms.back(), ms.size());
  }
};

std::string order_body(const std::string& id) {
  return json{
      {"external_id", id},
      {"lines", {{{"sku", "SKU000001"}, {"quantity", 1}}, {{"sku", "SKU000002"}, {"quantity", 2}}}}}
      .dump();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: serve_load FLEETPICK_BIN [seconds]\n");
    return 2;
  }
  const int seconds = argc > 2 ? std::max(1, std::atoi(argv[2])) : 5;
  const std::string state = (std::filesystem::temp_directory_path() /
                             ("fleetpick-serve-load-" + std::to_string(getpid())))
                                .string();
  std::filesystem::remove_all(state);
  int out[2];
  if (pipe(out) != 0) return 1;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    setenv("FLEETPICK_TOKENS", ("bench:admin:" + kToken).c_str(), 1);
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, STDERR_FILENO);
    execl(argv[1], argv[1], "serve", "--port", "0", "--orders", "api", "--state-dir", state.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  // The ready line names the port.
  std::string text;
  char buf[256];
  // Hand-parsed: GCC 12's std::regex trips -Wmaybe-uninitialized under ASan.
  constexpr std::string_view kReady = "listening on http://127.0.0.1:";
  while (text.find(kReady) == std::string::npos ||
         text.find('\n', text.find(kReady)) == std::string::npos) {
    const ssize_t n = read(out[0], buf, sizeof buf);
    if (n <= 0) {
      std::fprintf(stderr, "serve exited before it was ready\n");
      return 1;
    }
    text.append(buf, static_cast<size_t>(n));
  }
  const int port = std::stoi(text.substr(text.find(kReady) + kReady.size()));
  const httplib::Headers auth{{"Authorization", "Bearer " + kToken}};

  // 1. Durable intake, closed loop.
  {
    constexpr int kConnections = 16;
    Latencies lat;
    std::atomic<int64_t> created{0};
    const auto end = Clock::now() + std::chrono::seconds(seconds);
    std::vector<std::thread> threads;
    for (int t = 0; t < kConnections; ++t)
      threads.emplace_back([&, t] {
        httplib::Client c("127.0.0.1", port);
        c.set_keep_alive(true);
        c.set_tcp_nodelay(true);
        for (int i = 0; Clock::now() < end; ++i) {
          const std::string id = fmt::format("L-{}-{}", t, i);
          httplib::Headers h = auth;
          h.emplace("Idempotency-Key", id);
          const auto t0 = Clock::now();
          auto res = c.Post("/v1/orders", h, order_body(id), "application/json");
          lat.add(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          if (res && res->status == 201) ++created;
        }
      });
    for (auto& t : threads) t.join();
    std::printf("serve_load intake: %.0f durable orders/s over %d connections; %s\n",
                static_cast<double>(created) / seconds, kConnections, lat.summary().c_str());
  }
  // 1b. Durable intake in batches (how a WMS releases a wave): one
  // transaction per batch, all or nothing.
  {
    constexpr int kConnections = 4, kBatch = 100;
    Latencies lat;
    std::atomic<int64_t> created{0};
    const auto end = Clock::now() + std::chrono::seconds(seconds);
    std::vector<std::thread> threads;
    for (int t = 0; t < kConnections; ++t)
      threads.emplace_back([&, t] {
        httplib::Client c("127.0.0.1", port);
        c.set_keep_alive(true);
        c.set_tcp_nodelay(true);
        for (int i = 0; Clock::now() < end; ++i) {
          json orders = json::array();
          for (int k = 0; k < kBatch; ++k)
            orders.push_back(json::parse(order_body(fmt::format("B-{}-{}-{}", t, i, k))));
          httplib::Headers h = auth;
          h.emplace("Idempotency-Key", fmt::format("B-{}-{}", t, i));
          const std::string body = json{{"orders", std::move(orders)}}.dump();
          const auto t0 = Clock::now();
          auto res = c.Post("/v1/order-batches", h, body, "application/json");
          lat.add(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          if (res && res->status == 201) created += kBatch;
        }
      });
    for (auto& t : threads) t.join();
    std::printf(
        "serve_load batch intake: %.0f durable orders/s in batches of %d over %d connections; per "
        "batch %s\n",
        static_cast<double>(created) / seconds, kBatch, kConnections, lat.summary().c_str());
  }
  // 2. Fixed rate, open loop.
  {
    constexpr int kRate = 1000, kConnections = 8;
    Latencies lat;
    std::atomic<int64_t> failed{0};
    const auto start = Clock::now() + std::chrono::milliseconds(100);
    const int per_thread = kRate * seconds / kConnections;
    std::vector<std::thread> threads;
    for (int t = 0; t < kConnections; ++t)
      threads.emplace_back([&, t] {
        httplib::Client c("127.0.0.1", port);
        c.set_keep_alive(true);
        c.set_tcp_nodelay(true);
        for (int i = 0; i < per_thread; ++i) {
          // Request i of thread t is due at start + (i * connections + t) / rate.
          const auto due =
              start + std::chrono::microseconds((static_cast<int64_t>(i) * kConnections + t) *
                                                1'000'000 / kRate);
          std::this_thread::sleep_until(due);
          auto send = [&]() -> httplib::Result {
            switch (i % 4) {
              case 0:
                return c.Get("/v1/kpis", auth);
              case 1:
                return c.Get("/v1/robots/0", auth);
              case 2:
                return c.Get("/v1/orders/0", auth);
              default: {
                const std::string id = fmt::format("R-{}-{}", t, i);
                httplib::Headers h = auth;
                h.emplace("Idempotency-Key", id);
                return c.Post("/v1/orders", h, order_body(id), "application/json");
              }
            }
          };
          auto res = send();
          lat.add(std::chrono::duration<double, std::milli>(Clock::now() - due).count());
          if (!res || res->status >= 300) ++failed;
        }
      });
    for (auto& t : threads) t.join();
    std::printf("serve_load at %d requests/s (1/4 order submissions): %s; %lld failed\n", kRate,
                lat.summary().c_str(), static_cast<long long>(failed.load()));
  }
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  std::filesystem::remove_all(state);
  return 0;
}
