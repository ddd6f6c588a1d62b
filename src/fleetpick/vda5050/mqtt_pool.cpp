#include "fleetpick/vda5050/mqtt_pool.h"

#include <fmt/format.h>
#include <mosquitto.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <utility>

namespace fleetpick::vda5050 {

namespace {
void init_library_once() {
  static std::once_flag once;
  std::call_once(once, [] { mosquitto_lib_init(); });
}
std::string mosq_error(int rc) { return mosquitto_strerror(rc); }
using SteadyClock = std::chrono::steady_clock;

Status apply_login_will_tls(struct mosquitto* mosq, const MqttOptions& o) {
  if (!o.username.empty()) {
    const int rc = mosquitto_username_pw_set(mosq, o.username.c_str(),
                                             o.password.empty() ? nullptr : o.password.c_str());
    if (rc != MOSQ_ERR_SUCCESS) return Error{"mqtt: username: " + mosq_error(rc)};
  }
  if (o.will) {
    const int rc =
        mosquitto_will_set(mosq, o.will->topic.c_str(), static_cast<int>(o.will->payload.size()),
                           o.will->payload.data(), o.will->qos, o.will->retain);
    if (rc != MOSQ_ERR_SUCCESS) return Error{"mqtt: last will: " + mosq_error(rc)};
  }
  if (!o.tls_ca_file.empty()) {
    const int rc =
        mosquitto_tls_set(mosq, o.tls_ca_file.c_str(), nullptr, nullptr, nullptr, nullptr);
    if (rc != MOSQ_ERR_SUCCESS)
      return Error{fmt::format("mqtt: TLS CA file {}: {}", o.tls_ca_file, mosq_error(rc))};
  }
  return Status::Ok();
}
}  // namespace

// One network thread: polls its clients' sockets and an eventfd that wakes
// it when there is something to write (a publish from another thread) or
// the client list changed.
struct PooledMqttClient::Worker {
  std::mutex mu;
  std::vector<PooledMqttClient*> clients;  // under mu
  int wake_fd = -1;
  std::atomic<bool> wake_pending{false};
  std::atomic<bool> running{true};
  std::thread thread;
  // A client leaving waits until no snapshot that held it is in use.
  uint64_t snapshots = 0;  // under mu: snapshots taken
  uint64_t finished = 0;   // under mu: the last snapshot whose iteration ended
  std::condition_variable finished_cv;

  void wake() {
    // One eventfd write per loop iteration at most: a burst of publishes
    // from the command's tick costs one wake-up, not one each.
    if (!wake_pending.exchange(true)) {
      const uint64_t one = 1;
      (void)!::write(wake_fd, &one, sizeof(one));
    }
  }

  void run() {
    std::vector<PooledMqttClient*> list;
    std::vector<pollfd> fds;
    std::vector<PooledMqttClient*> owners;
    auto last_misc = SteadyClock::now();
    while (running.load()) {
      uint64_t snapshot = 0;
      {
        std::lock_guard lock(mu);
        list = clients;
        snapshot = ++snapshots;
      }
      // Cleared before the sockets are looked at: a publish after this point
      // writes the eventfd again, one before it shows in want_write.
      wake_pending.store(false);
      fds.assign(1, pollfd{wake_fd, POLLIN, 0});
      owners.assign(1, nullptr);
      bool reconnect_due = false;
      const auto now = SteadyClock::now();
      for (PooledMqttClient* c : list) {
        std::lock_guard io(c->io_mu_);
        const int sock = mosquitto_socket(c->mosq_);
        if (sock >= 0) {
          short ev = POLLIN;
          if (mosquitto_want_write(c->mosq_)) ev |= POLLOUT;
          fds.push_back(pollfd{sock, ev, 0});
          owners.push_back(c);
        } else if (c->want_connected_) {
          reconnect_due |= now >= c->next_try_;
        }
      }
      // Keepalive pings and reconnects are checked at least every 100 ms.
      const int n = reconnect_due ? 0 : ::poll(fds.data(), fds.size(), 100);
      if (n > 0 && (fds[0].revents & POLLIN) != 0) {
        uint64_t v = 0;
        (void)!::read(wake_fd, &v, sizeof(v));
      }
      const auto after = SteadyClock::now();
      for (size_t i = 1; n > 0 && i < fds.size(); ++i) {
        if (fds[i].revents != 0) {
          std::lock_guard io(owners[i]->io_mu_);
          owners[i]->service(fds[i].revents, after);
        }
      }
      const bool misc = after - last_misc >= std::chrono::milliseconds(100);
      if (misc || reconnect_due) {
        if (misc) last_misc = after;
        for (PooledMqttClient* c : list) {
          std::lock_guard io(c->io_mu_);
          c->service(0, after);
        }
      }
      {
        std::lock_guard lock(mu);
        finished = snapshot;
      }
      finished_cv.notify_all();
    }
    std::lock_guard lock(mu);
    finished = ~uint64_t{0};
    finished_cv.notify_all();
  }
};

PooledMqttClient::PooledMqttClient(MqttOptions options, MqttClient::OnMessage on_message,
                                   MqttClient::OnConnect on_connect, Worker* worker)
    : options_(std::move(options)),
      on_message_(std::move(on_message)),
      on_connect_(std::move(on_connect)),
      worker_(worker) {}

Status PooledMqttClient::configure() {
  mosquitto_threaded_set(mosq_, true);  // our threads drive it, not loop_start
  mosquitto_connect_callback_set(mosq_, &PooledMqttClient::on_connect_cb);
  mosquitto_disconnect_callback_set(mosq_, &PooledMqttClient::on_disconnect_cb);
  mosquitto_message_callback_set(mosq_, &PooledMqttClient::on_message_cb);
  mosquitto_publish_callback_set(mosq_, &PooledMqttClient::on_publish_cb);
  mosquitto_subscribe_callback_set(mosq_, &PooledMqttClient::on_subscribe_cb);
  return apply_login_will_tls(mosq_, options_);
}

// Under io_mu_.
Status PooledMqttClient::connect_async() {
  want_connected_ = true;
  const int rc = mosquitto_connect_async(mosq_, options_.host.c_str(), options_.port,
                                         options_.keepalive_seconds);
  if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_ERRNO)
    return Error{
        fmt::format("mqtt: connect to {}:{}: {}", options_.host, options_.port, mosq_error(rc))};
  if (rc == MOSQ_ERR_ERRNO) schedule_retry(SteadyClock::now());  // refused now (broker down)
  return Status::Ok();
}

void PooledMqttClient::schedule_retry(SteadyClock::time_point now) {
  // backoff_ is 0 after a connection that came up (on_connect), so a lost
  // one is retried after backoff_min; a failed attempt, whether refused at
  // once or after the socket was open (a remote broker down, a refused
  // CONNACK), doubles it.
  const auto lowest = std::max(options_.backoff_min, std::chrono::milliseconds(1));
  backoff_ = std::max(lowest, std::min(options_.backoff_max, backoff_ * 2));
  next_try_ = now + backoff_;
}

void PooledMqttClient::service(short revents, SteadyClock::time_point now) {
  if (mosquitto_socket(mosq_) >= 0) {
    int rc = MOSQ_ERR_SUCCESS;
    if ((revents & (POLLIN | POLLERR | POLLHUP)) != 0) rc = mosquitto_loop_read(mosq_, 1);
    if (rc == MOSQ_ERR_SUCCESS && (revents & POLLOUT) != 0 && mosquitto_socket(mosq_) >= 0)
      rc = mosquitto_loop_write(mosq_, 1);
    if (mosquitto_socket(mosq_) >= 0) (void)mosquitto_loop_misc(mosq_);
    if (rc == MOSQ_ERR_SUCCESS || mosquitto_socket(mosq_) >= 0) return;
    // Lost: libmosquitto has closed the socket (and called on_disconnect).
    connected_ = false;
    cv_.notify_all();
    schedule_retry(now);
    return;
  }
  if (!want_connected_ || now < next_try_) return;
  const int rc = mosquitto_reconnect_async(mosq_);
  if (rc == MOSQ_ERR_SUCCESS && mosquitto_socket(mosq_) >= 0) return;
  schedule_retry(now);
}

PooledMqttClient::~PooledMqttClient() {
  disconnect();
  {
    // The network thread may still hold this client in the snapshot it is
    // working on: wait until that iteration has ended.
    std::unique_lock lock(worker_->mu);
    std::erase(worker_->clients, this);
    const uint64_t seen = worker_->snapshots;
    worker_->wake();
    worker_->finished_cv.wait(lock, [this, seen] { return worker_->finished >= seen; });
  }
  {
    std::lock_guard io(io_mu_);
    if (mosq_ != nullptr) mosquitto_destroy(mosq_);
    mosq_ = nullptr;
  }
}

void PooledMqttClient::on_connect_cb(struct mosquitto*, void* self, int rc) {
  auto* c = static_cast<PooledMqttClient*>(self);
  if (rc != 0) return;  // refused: the connection closes and is retried
  // Under mu_ with subscribe(): a filter added concurrently is either in
  // this loop or sees connected_ and subscribes itself.
  {
    std::lock_guard lock(c->mu_);
    c->connected_ = true;
    c->unacked_subscriptions_.clear();  // a new session
    for (const auto& [filter, qos] : c->subscriptions_) {
      int mid = 0;
      if (mosquitto_subscribe(c->mosq_, &mid, filter.c_str(), qos) == MOSQ_ERR_SUCCESS)
        c->unacked_subscriptions_.push_back(mid);
    }
  }
  c->backoff_ = std::chrono::milliseconds(0);  // on the network thread, under io_mu_
  if (c->on_connect_) c->on_connect_();
  {
    // Counted after on_connect, so a waiter sees what it published
    // (a vehicle's ONLINE) already queued.
    std::lock_guard lock(c->mu_);
    ++c->connects_;
  }
  c->cv_.notify_all();
  c->worker_->wake();  // the SUBSCRIBEs are queued
}

void PooledMqttClient::on_disconnect_cb(struct mosquitto*, void* self, int) {
  auto* c = static_cast<PooledMqttClient*>(self);
  c->connected_ = false;
  c->cv_.notify_all();
}

void PooledMqttClient::on_message_cb(struct mosquitto*, void* self,
                                     const struct mosquitto_message* m) {
  auto* c = static_cast<PooledMqttClient*>(self);
  MqttMessage msg;
  msg.topic = m->topic != nullptr ? m->topic : "";
  if (m->payload != nullptr && m->payloadlen > 0)
    msg.payload.assign(static_cast<const char*>(m->payload), static_cast<size_t>(m->payloadlen));
  msg.qos = m->qos;
  msg.retained = m->retain;
  if (c->on_message_) {
    c->on_message_(std::move(msg));
    return;
  }
  {
    std::lock_guard lock(c->mu_);
    c->queue_.push_back(std::move(msg));
  }
  c->cv_.notify_all();
}

void PooledMqttClient::on_subscribe_cb(struct mosquitto*, void* self, int mid, int, const int*) {
  auto* c = static_cast<PooledMqttClient*>(self);
  {
    std::lock_guard lock(c->mu_);
    std::erase(c->unacked_subscriptions_, mid);
  }
  c->cv_.notify_all();
}

void PooledMqttClient::on_publish_cb(struct mosquitto*, void* self, int mid) {
  auto* c = static_cast<PooledMqttClient*>(self);
  {
    std::lock_guard lock(c->mu_);
    std::erase(c->unacked_, mid);
  }
  c->cv_.notify_all();
}

Status PooledMqttClient::subscribe(const std::string& filter, int qos) {
  std::lock_guard lock(mu_);
  subscriptions_.emplace_back(filter, qos);
  if (!connected_) return Status::Ok();  // on_connect subscribes
  int mid = 0;
  // Under mu_, so the SUBACK cannot come before the mid is recorded.
  const int rc = mosquitto_subscribe(mosq_, &mid, filter.c_str(), qos);
  if (rc == MOSQ_ERR_SUCCESS) unacked_subscriptions_.push_back(mid);
  worker_->wake();
  if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_NO_CONN)
    return Error{fmt::format("mqtt: subscribe {}: {}", filter, mosq_error(rc))};
  return Status::Ok();
}

Status PooledMqttClient::publish(const std::string& topic, const std::string& payload, int qos,
                                 bool retain) {
  if (!connected_) return Error{fmt::format("mqtt: publish {}: not connected", topic)};
  int mid = 0;
  int rc = 0;
  {
    // Under mu_, so the acknowledgement cannot come before the mid is recorded.
    std::lock_guard lock(mu_);
    rc = mosquitto_publish(mosq_, &mid, topic.c_str(), static_cast<int>(payload.size()),
                           payload.data(), qos, retain);
    if (rc == MOSQ_ERR_SUCCESS && qos > 0) unacked_.push_back(mid);
  }
  worker_->wake();
  if (rc != MOSQ_ERR_SUCCESS)
    return Error{fmt::format("mqtt: publish {}: {}", topic, mosq_error(rc))};
  return Status::Ok();
}

bool PooledMqttClient::wait_connected(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this] { return connected_.load(); });
}

bool PooledMqttClient::wait_subscribed(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout,
                      [this] { return connected_.load() && unacked_subscriptions_.empty(); });
}

bool PooledMqttClient::wait_connects(uint64_t n, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this, n] { return connects_ >= n; });
}

uint64_t PooledMqttClient::connects() const {
  std::lock_guard lock(mu_);
  return connects_;
}

std::optional<MqttMessage> PooledMqttClient::pop(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  if (!cv_.wait_for(lock, timeout, [this] { return !queue_.empty(); })) return std::nullopt;
  MqttMessage m = std::move(queue_.front());
  queue_.pop_front();
  return m;
}

bool PooledMqttClient::flush(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this] { return unacked_.empty() || !connected_.load(); }) &&
         unacked_.empty();
}

void PooledMqttClient::disconnect() {
  // As MqttClient::stop: the QoS 1 goodbye first, then DISCONNECT.
  if (connected_.load()) (void)flush(std::chrono::seconds(2));
  begin_disconnect();
  (void)wait_disconnected(std::chrono::seconds(2));
}

void PooledMqttClient::begin_disconnect() {
  std::lock_guard io(io_mu_);
  if (!want_connected_) return;
  want_connected_ = false;
  // The network thread writes the DISCONNECT; libmosquitto then closes the
  // socket and calls on_disconnect. Without a connection it closes a
  // half-open attempt.
  (void)mosquitto_disconnect(mosq_);
  worker_->wake();
}

bool PooledMqttClient::wait_disconnected(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this] { return !connected_.load(); });
}

void PooledMqttClient::abort_connection() {
  std::lock_guard io(io_mu_);
  want_connected_ = false;
  const int fd = mosquitto_socket(mosq_);
  // The broker sees the TCP connection end without DISCONNECT and sends the
  // will; the network thread then reads the error and closes the socket.
  if (fd >= 0) ::shutdown(fd, SHUT_RDWR);
  worker_->wake();
}

Status PooledMqttClient::reconnect() {
  std::lock_guard io(io_mu_);
  if (want_connected_) return Status::Ok();
  // A fresh handle, as MqttClient::reconnect (an old one that was aborted
  // sometimes closed its next connection without DISCONNECT).
  if (mosquitto_reinitialise(mosq_, options_.client_id.c_str(), true, this) != MOSQ_ERR_SUCCESS)
    return Error{"mqtt: mosquitto_reinitialise failed"};
  connected_ = false;
  backoff_ = std::chrono::milliseconds(0);
  {
    std::lock_guard lock(mu_);
    unacked_.clear();  // the old session's
    unacked_subscriptions_.clear();
  }
  if (const Status st = configure(); !st) return st;
  const Status st = connect_async();
  worker_->wake();
  return st;
}

Result<std::unique_ptr<MqttPool>> MqttPool::create(int threads) {
  init_library_once();
  std::unique_ptr<MqttPool> pool(new MqttPool);
  for (int i = 0; i < std::max(1, threads); ++i) {
    auto w = std::make_unique<PooledMqttClient::Worker>();
    w->wake_fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (w->wake_fd < 0) return Error{"mqtt: eventfd failed"};
    PooledMqttClient::Worker* raw = w.get();
    w->thread = std::thread([raw] { raw->run(); });
    pool->workers_.push_back(std::move(w));
  }
  return pool;
}

MqttPool::~MqttPool() {
  for (auto& w : workers_) {
    w->running = false;
    w->wake_pending = false;
    w->wake();
  }
  for (auto& w : workers_) {
    if (w->thread.joinable()) w->thread.join();
    ::close(w->wake_fd);
  }
}

Result<std::unique_ptr<PooledMqttClient>> MqttPool::add(MqttOptions options,
                                                        MqttClient::OnMessage on_message,
                                                        MqttClient::OnConnect on_connect) {
  if (options.client_id.empty()) return Error{"mqtt: client id is required"};
  if (options.port <= 0 || options.port > 65535)
    return Error{fmt::format("mqtt: port {} is not in 1..65535", options.port)};
  PooledMqttClient::Worker* w = workers_[next_++ % workers_.size()].get();
  std::unique_ptr<PooledMqttClient> c(
      new PooledMqttClient(std::move(options), std::move(on_message), std::move(on_connect), w));
  c->mosq_ = mosquitto_new(c->options_.client_id.c_str(), true, c.get());
  if (c->mosq_ == nullptr) return Error{"mqtt: mosquitto_new failed (out of memory?)"};
  if (const Status st = c->configure(); !st) return st.error();
  {
    std::lock_guard io(c->io_mu_);
    if (const Status st = c->connect_async(); !st) return st.error();
  }
  {
    std::lock_guard lock(w->mu);
    w->clients.push_back(c.get());
  }
  w->wake();
  return c;
}

}  // namespace fleetpick::vda5050
