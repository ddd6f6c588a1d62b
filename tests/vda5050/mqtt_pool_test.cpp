// Many MQTT clients on a few network threads (vda5050/mqtt_pool.h), against
// a mosquitto started by the test: 400 clients on 2 threads, so the process
// holds well over 1,024 descriptors (libmosquitto's own select() loop stops
// there); every client publishes, receives on its subscription, survives a
// broker restart (reconnect + resubscribe), and abort_connection() fires
// the will while a clean disconnect() does not.
#include "fleetpick/vda5050/mqtt_pool.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "vda5050/broker.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kClients = 400;

size_t open_descriptors() {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

struct Counts {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<int> received = std::vector<int>(kClients, 0);
  std::vector<int> connects = std::vector<int>(kClients, 0);
  template <typename Pred>
  bool wait(Pred pred, std::chrono::milliseconds timeout = 30s) {
    std::unique_lock lock(mu);
    return cv.wait_for(lock, timeout, [&] { return pred(); });
  }
  bool all(const std::vector<int>& v, int at_least) {
    for (int x : v) {
      if (x < at_least) return false;
    }
    return true;
  }
};

// The topics a capture client got.
struct Seen {
  std::mutex mu;
  std::condition_variable cv;
  std::set<std::string> topics;
  void add(const std::string& t) {
    std::lock_guard lock(mu);
    topics.insert(t);
    cv.notify_all();
  }
  template <typename Pred>
  bool wait(Pred pred, std::chrono::milliseconds timeout = 30s) {
    std::unique_lock lock(mu);
    return cv.wait_for(lock, timeout, [&] { return pred(topics); });
  }
};

TEST(MqttPool, FourHundredClientsOnTwoThreadsPastDescriptor1024) {
  rlimit r{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &r), 0);
  if (r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &r), 0);
  }
  if (r.rlim_cur != RLIM_INFINITY && r.rlim_cur < 3 * kClients + 200)
    GTEST_SKIP() << "RLIMIT_NOFILE hard limit " << r.rlim_cur << " is too low";

  auto broker = testing::TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  // The capture has a one-thread pool of its own (as an MqttClient does):
  // once the 400 clients are open, its socket after the restart is numbered
  // past 1024, which libmosquitto's select() loop would refuse.
  auto capture_pool = MqttPool::create(1);
  ASSERT_TRUE(capture_pool.ok());
  Seen seen;
  std::atomic<int> capture_connects{0};
  MqttOptions co;
  co.port = (*broker)->port();
  co.client_id = "capture";
  auto capture = (*capture_pool)
                     ->add(
                         co, [&seen](MqttMessage m) { seen.add(m.topic); },
                         [&capture_connects] { ++capture_connects; });
  ASSERT_TRUE(capture.ok());
  ASSERT_TRUE((*capture)->subscribe("pool/hello/#", 0));
  ASSERT_TRUE((*capture)->subscribe("pool/will/#", 1));
  ASSERT_TRUE((*capture)->wait_connected(10s));

  auto pool = MqttPool::create(2);
  ASSERT_TRUE(pool.ok());
  EXPECT_EQ((*pool)->threads(), 2);
  Counts counts;
  std::vector<std::unique_ptr<PooledMqttClient>> clients;
  for (int i = 0; i < kClients; ++i) {
    MqttOptions o;
    o.port = (*broker)->port();
    o.client_id = fmt::format("pool-{}", i);
    o.will = MqttWill{fmt::format("pool/will/{}", i), "gone", 1, false};
    auto c = (*pool)->add(
        o,
        [&counts, i](MqttMessage) {
          std::lock_guard lock(counts.mu);
          ++counts.received[static_cast<size_t>(i)];
          counts.cv.notify_all();
        },
        [&counts, i] {
          std::lock_guard lock(counts.mu);
          ++counts.connects[static_cast<size_t>(i)];
          counts.cv.notify_all();
        });
    ASSERT_TRUE(c.ok()) << c.error().message;
    ASSERT_TRUE((*c)->subscribe(fmt::format("pool/cmd/{}", i), 0));
    clients.push_back(std::move(*c));
  }
  ASSERT_TRUE(counts.wait([&] { return counts.all(counts.connects, 1); }));
  const size_t fds = open_descriptors();
  EXPECT_GT(fds, 1024u) << "the test should cross select()'s limit";
  std::printf("%d clients connected on %d threads, %zu descriptors open\n", kClients,
              (*pool)->threads(), fds);

  // Every client publishes; every client receives on its subscription. A
  // client may publish once its on_connect ran (connected() is true).
  for (int i = 0; i < kClients; ++i) {
    ASSERT_TRUE(clients[static_cast<size_t>(i)]->connected()) << i;
    ASSERT_TRUE(
        clients[static_cast<size_t>(i)]->publish(fmt::format("pool/hello/{}", i), "hi", 0, false))
        << i;
  }
  // (The capture subscribed before any client connected, in its on_connect;
  // its SUBACK came before the clients' CONNACKs on this broker.)
  ASSERT_TRUE(seen.wait([](const std::set<std::string>& t) { return t.size() >= kClients; }));
  // The SUBACKs: the subscriptions were sent on connect; a command reaching
  // every client shows they are in place.
  for (int i = 0; i < kClients; ++i)
    ASSERT_TRUE((*capture)->publish(fmt::format("pool/cmd/{}", i), "go", 1, false));
  ASSERT_TRUE(counts.wait([&] { return counts.all(counts.received, 1); }));

  // A broker crash: all reconnect and subscribe again.
  ASSERT_TRUE((*broker)->restart());
  ASSERT_TRUE(counts.wait([&] { return counts.all(counts.connects, 2); }, 60s));
  ASSERT_TRUE(counts.wait([&] { return capture_connects.load() >= 2; }, 30s));
  // connects counted in on_connect, which runs after the SUBSCRIBEs were
  // queued, but the SUBACKs may still be on the way: resend until received.
  const auto deadline = Clock::now() + 30s;
  while (!counts.wait([&] { return counts.all(counts.received, 2); }, 200ms) &&
         Clock::now() < deadline) {
    for (int i = 0; i < kClients; ++i) {
      bool need = false;
      {
        std::lock_guard lock(counts.mu);
        need = counts.received[static_cast<size_t>(i)] < 2;
      }
      if (need) (void)(*capture)->publish(fmt::format("pool/cmd/{}", i), "again", 1, false);
    }
  }
  ASSERT_TRUE(counts.wait([&] { return counts.all(counts.received, 2); }, 1s))
      << "not resubscribed after the broker restart?";

  // A clean disconnect sends no will; an aborted connection does.
  clients[1]->disconnect();
  EXPECT_FALSE(clients[1]->connected());
  clients[0]->abort_connection();
  ASSERT_TRUE(seen.wait([](const std::set<std::string>& t) { return t.count("pool/will/0") > 0; }));
  {
    std::lock_guard lock(seen.mu);
    EXPECT_EQ(seen.topics.count("pool/will/1"), 0u);
  }
  // And the aborted one comes back.
  ASSERT_TRUE(clients[0]->reconnect());
  ASSERT_TRUE(counts.wait([&] { return counts.connects[0] >= 3; }));
  ASSERT_TRUE(clients[0]->wait_connected(10s));
  clients.clear();  // clean disconnects, then the pool
  pool->reset();
  capture->reset();
  capture_pool->reset();
}

}  // namespace
}  // namespace fleetpick::vda5050
