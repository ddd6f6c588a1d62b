// MqttClient against a real mosquitto (tests/vda5050/broker.h): publish and
// subscribe, QoS/retain, the last will, surviving a broker restart
// (reconnect with backoff, resubscribe), and a socket numbered past
// select()'s FD_SETSIZE (a server holding many descriptors).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "fleetpick/vda5050/mqtt_client.h"
#include "vda5050/broker.h"

namespace fleetpick::vda5050 {
namespace {

using namespace std::chrono_literals;
using testing::TestBroker;

MqttOptions options_for(const TestBroker& b, const std::string& id) {
  MqttOptions o;
  o.port = b.port();
  o.client_id = id;
  o.keepalive_seconds = 5;
  return o;
}

// The next message on `topic`, skipping others, within the deadline.
std::optional<MqttMessage> next_on(MqttClient& c, const std::string& topic,
                                   std::chrono::milliseconds timeout = 5s) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    auto m = c.pop(std::chrono::duration_cast<std::chrono::milliseconds>(
        until - std::chrono::steady_clock::now()));
    if (m && m->topic == topic) return m;
  }
  return std::nullopt;
}

TEST(Mqtt, PublishSubscribeAndRetain) {
  auto broker = TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  auto sub = MqttClient::create(options_for(**broker, "sub"));
  auto pub = MqttClient::create(options_for(**broker, "pub"));
  ASSERT_TRUE(sub.ok() && pub.ok());
  ASSERT_TRUE((*sub)->subscribe("uagv/v2/+/+/state", 0));
  ASSERT_TRUE((*sub)->wait_connected(5s));
  ASSERT_TRUE((*pub)->wait_connected(5s));
  // The subscription is in place once a probe published after it arrives.
  std::optional<MqttMessage> m;
  for (int i = 0; i < 50 && !m; ++i) {
    ASSERT_TRUE((*pub)->publish("uagv/v2/acme/a1/state", "hello", 0, false));
    m = next_on(**sub, "uagv/v2/acme/a1/state", 100ms);
  }
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->payload, "hello");
  EXPECT_FALSE(m->retained);

  // Retained QoS 1: a later subscriber gets it, flagged retained.
  ASSERT_TRUE((*pub)->publish("uagv/v2/acme/a1/connection", "online", 1, true));
  // Acknowledged, so stored as retained: a subscriber that came earlier
  // would get it live, unflagged.
  ASSERT_TRUE((*pub)->flush(5s));
  auto late = MqttClient::create(options_for(**broker, "late"));
  ASSERT_TRUE(late.ok());
  ASSERT_TRUE((*late)->subscribe("uagv/v2/acme/+/connection", 1));
  auto r = next_on(**late, "uagv/v2/acme/a1/connection");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->payload, "online");
  EXPECT_TRUE(r->retained);
  EXPECT_EQ(r->qos, 1);
}

TEST(Mqtt, LastWillOnAbortButNotOnCleanDisconnect) {
  auto broker = TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  auto watcher = MqttClient::create(options_for(**broker, "watcher"));
  ASSERT_TRUE(watcher.ok());
  ASSERT_TRUE((*watcher)->subscribe("uagv/v2/acme/+/connection", 1));
  ASSERT_TRUE((*watcher)->wait_subscribed(5s));

  MqttOptions o = options_for(**broker, "vehicle-1");
  o.will = MqttWill{"uagv/v2/acme/v1/connection", "BROKEN", 1, true};
  auto v = MqttClient::create(o);
  ASSERT_TRUE(v.ok());
  ASSERT_TRUE((*v)->wait_connected(5s));
  ASSERT_TRUE((*v)->publish("uagv/v2/acme/v1/connection", "ONLINE", 1, true));
  auto online = next_on(**watcher, "uagv/v2/acme/v1/connection");
  ASSERT_TRUE(online.has_value());
  EXPECT_EQ(online->payload, "ONLINE");

  (*v)->abort_connection();
  auto will = next_on(**watcher, "uagv/v2/acme/v1/connection");
  ASSERT_TRUE(will.has_value()) << "no last will after the connection was cut";
  EXPECT_EQ(will->payload, "BROKEN");

  // It comes back; a clean disconnect then sends no will.
  ASSERT_TRUE((*v)->reconnect());
  ASSERT_TRUE((*v)->wait_connects(2, 5s));
  ASSERT_TRUE((*v)->publish("uagv/v2/acme/v1/connection", "OFFLINE", 1, true));
  auto offline = next_on(**watcher, "uagv/v2/acme/v1/connection");
  ASSERT_TRUE(offline.has_value());
  EXPECT_EQ(offline->payload, "OFFLINE");
  (*v)->disconnect();
  const auto after = next_on(**watcher, "uagv/v2/acme/v1/connection", 500ms);
  EXPECT_FALSE(after.has_value()) << "after a clean disconnect: " << after->payload << "\n"
                                  << (*broker)->log();
}

TEST(Mqtt, SurvivesABrokerRestart) {
  auto broker = TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  auto sub = MqttClient::create(options_for(**broker, "sub"));
  auto pub = MqttClient::create(options_for(**broker, "pub"));
  ASSERT_TRUE(sub.ok() && pub.ok());
  ASSERT_TRUE((*sub)->subscribe("t/#", 0));
  ASSERT_TRUE((*sub)->wait_connects(1, 5s));
  ASSERT_TRUE((*pub)->wait_connects(1, 5s));

  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE((*broker)->restart());
  // Both reconnect by themselves (backoff from 1 s) and the subscriber
  // resubscribes: a message published after that arrives.
  ASSERT_TRUE((*sub)->wait_connects(2, 15s));
  ASSERT_TRUE((*pub)->wait_connects(2, 15s));
  std::optional<MqttMessage> m;
  for (int i = 0; i < 50 && !m; ++i) {
    (void)(*pub)->publish("t/x", "after", 0, false);
    m = next_on(**sub, "t/x", 100ms);
  }
  ASSERT_TRUE(m.has_value()) << "no message after the restart: not resubscribed?";
  const auto took =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0);
  std::printf("reconnected and resubscribed %lld ms after the broker restart\n",
              static_cast<long long>(took.count()));
}

// Descriptors on /dev/null holding every number below `below`, so the next
// one the process opens is numbered `below` or more; closed on destruction,
// and the soft RLIMIT_NOFILE restored.
class DescriptorFiller {
 public:
  DescriptorFiller() { (void)::getrlimit(RLIMIT_NOFILE, &saved_); }
  ~DescriptorFiller() {
    for (int fd : fds_) ::close(fd);
    if (raised_) (void)::setrlimit(RLIMIT_NOFILE, &saved_);
  }
  DescriptorFiller(const DescriptorFiller&) = delete;
  DescriptorFiller& operator=(const DescriptorFiller&) = delete;

  rlim_t hard_limit() const { return saved_.rlim_max; }
  bool raise_soft_limit() {
    rlimit r = saved_;
    r.rlim_cur = r.rlim_max;
    raised_ = ::setrlimit(RLIMIT_NOFILE, &r) == 0;
    return raised_;
  }
  // False if open() failed first (errno says why).
  bool fill_below(int below) {
    while (true) {
      const int fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
      if (fd < 0) return false;
      fds_.push_back(fd);
      // open() takes the lowest free number: with this one taken, every
      // number up to it is.
      if (fd >= below - 1) return true;
    }
  }
  size_t count() const { return fds_.size(); }

 private:
  rlimit saved_{};
  bool raised_ = false;
  std::vector<int> fds_;
};

TEST(Mqtt, WorksWithItsSocketsPastDescriptor1024) {
  constexpr int kSelectLimit = 1024;  // FD_SETSIZE
  DescriptorFiller filler;
  if (filler.hard_limit() != RLIM_INFINITY && filler.hard_limit() < 1100)
    GTEST_SKIP() << "RLIMIT_NOFILE hard limit " << filler.hard_limit()
                 << " < 1100: cannot open descriptors past 1024";
  ASSERT_TRUE(filler.raise_soft_limit()) << std::strerror(errno);
  // The broker first: its process must not start with our descriptors.
  auto broker = TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  ASSERT_TRUE(filler.fill_below(kSelectLimit)) << std::strerror(errno);
  {
    const int probe = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    ASSERT_GE(probe, kSelectLimit) << "the client's descriptors would be below 1024";
    ::close(probe);
  }

  // Everything the client opens now (socket, libmosquitto's socket pair,
  // its wake-up descriptor) is numbered 1024 or more.
  auto c = MqttClient::create(options_for(**broker, "past-1024"));
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_TRUE((*c)->subscribe("fd/echo", 1));
  ASSERT_TRUE((*c)->wait_connected(10s)) << "never connected with descriptors past 1024";
  ASSERT_TRUE((*c)->wait_subscribed(10s));
  ASSERT_TRUE((*c)->publish("fd/echo", "round trip", 1, false));
  const auto m = next_on(**c, "fd/echo");
  ASSERT_TRUE(m.has_value()) << "own publish did not come back through the broker";
  EXPECT_EQ(m->payload, "round trip");
  EXPECT_EQ(m->qos, 1);
  EXPECT_TRUE((*c)->flush(5s));
  std::printf("connected and round-tripped with %zu extra descriptors open\n", filler.count());
  c->reset();  // disconnects before the descriptors are closed
}

TEST(Mqtt, RefusesBadOptions) {
  EXPECT_FALSE(MqttClient::create(MqttOptions{}).ok());  // no client id
  MqttOptions o;
  o.client_id = "x";
  o.port = 70000;
  EXPECT_FALSE(MqttClient::create(o).ok());
}

}  // namespace
}  // namespace fleetpick::vda5050
