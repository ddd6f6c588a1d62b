#include "fleetpick/vda5050/mqtt_client.h"

#include <fmt/format.h>
#include <mosquitto.h>
#include <sys/socket.h>

#include <utility>

namespace fleetpick::vda5050 {

namespace {
void init_library_once() {
  static std::once_flag once;
  std::call_once(once, [] { mosquitto_lib_init(); });
}

std::string mosq_error(int rc) { return mosquitto_strerror(rc); }
}  // namespace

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

Result<std::unique_ptr<MqttClient>> MqttClient::create(MqttOptions options, OnMessage on_message,
                                                       OnConnect on_connect) {
  if (options.client_id.empty()) return Error{"mqtt: client id is required"};
  if (options.port <= 0 || options.port > 65535)
    return Error{fmt::format("mqtt: port {} is not in 1..65535", options.port)};
  std::unique_ptr<MqttClient> c(
      new MqttClient(std::move(options), std::move(on_message), std::move(on_connect)));
  init_library_once();
  c->mosq_ = mosquitto_new(c->options_.client_id.c_str(), true, c.get());
  if (c->mosq_ == nullptr) return Error{"mqtt: mosquitto_new failed (out of memory?)"};
  if (const Status st = c->configure(); !st) return st.error();
  const Status st = c->start();
  if (!st) return st.error();
  return c;
}

Status MqttClient::configure() {
  mosquitto_connect_callback_set(mosq_, &MqttClient::on_connect_cb);
  mosquitto_disconnect_callback_set(mosq_, &MqttClient::on_disconnect_cb);
  mosquitto_message_callback_set(mosq_, &MqttClient::on_message_cb);
  mosquitto_publish_callback_set(mosq_, &MqttClient::on_publish_cb);
  mosquitto_subscribe_callback_set(mosq_, &MqttClient::on_subscribe_cb);
  if (const Status st = apply_login_will_tls(mosq_, options_); !st) return st;
  const MqttOptions& o = options_;
  const auto secs = [](std::chrono::milliseconds ms) {
    return static_cast<unsigned>(std::max<int64_t>(1, (ms.count() + 999) / 1000));
  };
  // libmosquitto's delays are whole seconds; below 1 s it retries after 1 s.
  mosquitto_reconnect_delay_set(mosq_, secs(o.backoff_min), secs(o.backoff_max), true);
  return Status::Ok();
}

MqttClient::MqttClient(MqttOptions options, OnMessage on_message, OnConnect on_connect)
    : options_(std::move(options)),
      on_message_(std::move(on_message)),
      on_connect_(std::move(on_connect)) {}

MqttClient::~MqttClient() {
  disconnect();
  if (mosq_ != nullptr) mosquitto_destroy(mosq_);
}

Status MqttClient::start() {
  std::lock_guard api(api_mu_);
  if (running_) return Status::Ok();
  // connect_async: a broker that is down now is retried by the loop thread.
  const int rc = mosquitto_connect_async(mosq_, options_.host.c_str(), options_.port,
                                         options_.keepalive_seconds);
  if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_ERRNO)
    return Error{
        fmt::format("mqtt: connect to {}:{}: {}", options_.host, options_.port, mosq_error(rc))};
  const int lrc = mosquitto_loop_start(mosq_);
  if (lrc != MOSQ_ERR_SUCCESS) return Error{"mqtt: network thread: " + mosq_error(lrc)};
  running_ = true;
  return Status::Ok();
}

void MqttClient::stop() {
  std::lock_guard api(api_mu_);
  if (!running_) return;
  const bool was_connected = connected_.load();
  // A clean shutdown delivers what was published first: with a QoS 1
  // message still unacknowledged, libmosquitto 2.0.11 sometimes closed the
  // socket without DISCONNECT (about 1 in 4 on loopback), and the broker
  // then sent the last will of a vehicle that had said goodbye.
  if (was_connected) {
    std::unique_lock lock(mu_);
    cv_.wait_for(lock, std::chrono::seconds(2),
                 [this] { return unacked_.empty() || !connected_.load(); });
  }
  mosquitto_disconnect(mosq_);
  // Let the network thread send DISCONNECT before it is stopped.
  if (was_connected) {
    std::unique_lock lock(mu_);
    cv_.wait_for(lock, std::chrono::seconds(2), [this] { return !connected_.load(); });
  }
  mosquitto_loop_stop(mosq_, false);  // the loop ends after a requested disconnect
  running_ = false;
  connected_ = false;
  cv_.notify_all();
}

void MqttClient::disconnect() { stop(); }

void MqttClient::abort_connection() {
  {
    std::lock_guard api(api_mu_);
    if (!running_) return;
    const int fd = mosquitto_socket(mosq_);
    // The broker sees the TCP connection end without DISCONNECT: it sends
    // the will. The DISCONNECT below cannot go out on the shut socket; it
    // only tells the loop not to reconnect.
    if (fd >= 0) ::shutdown(fd, SHUT_RDWR);
  }
  stop();
}

Status MqttClient::reconnect() {
  {
    std::lock_guard api(api_mu_);
    if (running_) return Status::Ok();
    // A fresh handle: after abort_connection() the old one sometimes closed
    // its next connection without DISCONNECT (so the broker sent the will
    // on a clean disconnect); a fresh one does not.
    if (mosquitto_reinitialise(mosq_, options_.client_id.c_str(), true, this) != MOSQ_ERR_SUCCESS)
      return Error{"mqtt: mosquitto_reinitialise failed"};
    if (const Status st = configure(); !st) return st;
    std::lock_guard lock(mu_);
    unacked_.clear();  // the old session's
  }
  return start();
}

void MqttClient::on_connect_cb(struct mosquitto*, void* self, int rc) {
  auto* c = static_cast<MqttClient*>(self);
  if (rc != 0) return;  // refused (e.g. bad credentials): the loop retries
  // Under mu_ with subscribe(): a filter added concurrently is either in
  // this copy or sees connected_ and subscribes itself.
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
  if (c->on_connect_) c->on_connect_();
  {
    std::lock_guard lock(c->mu_);
    ++c->connects_;
  }
  c->cv_.notify_all();
}

void MqttClient::on_disconnect_cb(struct mosquitto*, void* self, int) {
  auto* c = static_cast<MqttClient*>(self);
  c->connected_ = false;
  c->cv_.notify_all();
}

void MqttClient::on_message_cb(struct mosquitto*, void* self, const struct mosquitto_message* m) {
  auto* c = static_cast<MqttClient*>(self);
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

Status MqttClient::subscribe(const std::string& filter, int qos) {
  std::lock_guard lock(mu_);
  subscriptions_.emplace_back(filter, qos);
  if (!connected_) return Status::Ok();  // on_connect subscribes
  int mid = 0;
  const int rc = mosquitto_subscribe(mosq_, &mid, filter.c_str(), qos);
  if (rc == MOSQ_ERR_SUCCESS) unacked_subscriptions_.push_back(mid);
  if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_NO_CONN)
    return Error{fmt::format("mqtt: subscribe {}: {}", filter, mosq_error(rc))};
  return Status::Ok();
}

Status MqttClient::publish(const std::string& topic, const std::string& payload, int qos,
                           bool retain) {
  int mid = 0;
  // Under mu_, so the acknowledgement (on the network thread) cannot come
  // before the mid is recorded.
  std::lock_guard lock(mu_);
  const int rc = mosquitto_publish(mosq_, &mid, topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), qos, retain);
  if (rc == MOSQ_ERR_SUCCESS && qos > 0) unacked_.push_back(mid);
  if (rc != MOSQ_ERR_SUCCESS)
    return Error{fmt::format("mqtt: publish {}: {}", topic, mosq_error(rc))};
  return Status::Ok();
}

void MqttClient::on_publish_cb(struct mosquitto*, void* self, int mid) {
  auto* c = static_cast<MqttClient*>(self);
  {
    std::lock_guard lock(c->mu_);
    std::erase(c->unacked_, mid);
  }
  c->cv_.notify_all();
}

void MqttClient::on_subscribe_cb(struct mosquitto*, void* self, int mid, int, const int*) {
  auto* c = static_cast<MqttClient*>(self);
  {
    std::lock_guard lock(c->mu_);
    std::erase(c->unacked_subscriptions_, mid);
  }
  c->cv_.notify_all();
}

bool MqttClient::wait_subscribed(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout,
                      [this] { return connected_.load() && unacked_subscriptions_.empty(); });
}

bool MqttClient::flush(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this] { return unacked_.empty() || !connected_.load(); }) &&
         unacked_.empty();
}

bool MqttClient::wait_connected(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this] { return connected_.load(); });
}

bool MqttClient::wait_connects(uint64_t n, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [this, n] { return connects_ >= n; });
}

uint64_t MqttClient::connects() const {
  std::lock_guard lock(mu_);
  return connects_;
}

std::optional<MqttMessage> MqttClient::pop(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  if (!cv_.wait_for(lock, timeout, [this] { return !queue_.empty(); })) return std::nullopt;
  MqttMessage m = std::move(queue_.front());
  queue_.pop_front();
  return m;
}

}  // namespace fleetpick::vda5050
