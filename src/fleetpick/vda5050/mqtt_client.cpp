#include "fleetpick/vda5050/mqtt_client.h"

#include <utility>

#include "fleetpick/vda5050/mqtt_pool.h"

namespace fleetpick::vda5050 {

// One poll loop for every client (mqtt_pool.cpp): an MqttClient is a pooled
// client on a pool of its own, so it has the pool's network thread to itself
// and the pool's reconnect, resubscribe and shutdown behaviour.
Result<std::unique_ptr<MqttClient>> MqttClient::create(MqttOptions options, OnMessage on_message,
                                                       OnConnect on_connect) {
  auto pool = MqttPool::create(1);
  if (!pool) return pool.error();
  auto client = (*pool)->add(std::move(options), std::move(on_message), std::move(on_connect));
  if (!client) return client.error();
  std::unique_ptr<MqttClient> c(new MqttClient);
  c->pool_ = std::move(pool).value();
  c->client_ = std::move(client).value();
  return c;
}

MqttClient::~MqttClient() {
  client_.reset();  // disconnects and leaves the pool, which needs it gone
  pool_.reset();
}

Status MqttClient::subscribe(const std::string& filter, int qos) {
  return client_->subscribe(filter, qos);
}

Status MqttClient::publish(const std::string& topic, const std::string& payload, int qos,
                           bool retain) {
  return client_->publish(topic, payload, qos, retain);
}

bool MqttClient::flush(std::chrono::milliseconds timeout) { return client_->flush(timeout); }
bool MqttClient::connected() const { return client_->connected(); }
bool MqttClient::wait_connected(std::chrono::milliseconds timeout) {
  return client_->wait_connected(timeout);
}
bool MqttClient::wait_subscribed(std::chrono::milliseconds timeout) {
  return client_->wait_subscribed(timeout);
}
bool MqttClient::wait_connects(uint64_t n, std::chrono::milliseconds timeout) {
  return client_->wait_connects(n, timeout);
}
uint64_t MqttClient::connects() const { return client_->connects(); }
std::optional<MqttMessage> MqttClient::pop(std::chrono::milliseconds timeout) {
  return client_->pop(timeout);
}

void MqttClient::disconnect() { client_->disconnect(); }

void MqttClient::abort_connection() {
  client_->abort_connection();
  // The pooled client returns at once (agv-sim cuts many); this one keeps
  // the promise that it is down when the call returns.
  (void)client_->wait_disconnected(std::chrono::seconds(2));
}

Status MqttClient::reconnect() { return client_->reconnect(); }
const MqttOptions& MqttClient::options() const { return client_->options(); }

}  // namespace fleetpick::vda5050
