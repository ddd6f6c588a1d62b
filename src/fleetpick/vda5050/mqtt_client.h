// A small MQTT client over libmosquitto's C API, for the master control and
// for each simulated vehicle (one client = one MQTT connection).
//
//   auto c = MqttClient::create(options, on_message);   // connects in the background
//   c->subscribe("uagv/v2/+/+/state", 0);               // remembered across reconnects
//   c->publish(topic, payload, qos, retain);
//
// The network runs on a thread of the client's own: a one-thread MqttPool
// (mqtt_pool.h) that poll()s the socket, not libmosquitto's
// mosquitto_loop_start, whose select() refuses a descriptor numbered at or
// above 1024 (a server holding many HTTP clients and files could then never
// reach the broker). A lost connection is retried with exponential backoff
// (backoff_min after a connection that came up, doubling per failed attempt
// up to backoff_max); on every (re)connect the client subscribes again to
// every filter it was given and then calls on_connect, where a vehicle
// republishes its ONLINE connection message (a restarted broker without
// persistence has lost the retained one). The callbacks run on the network
// thread: they must be quick and thread safe, and must not call
// disconnect / abort_connection / reconnect; without an on_message
// callback, messages go to a queue read by pop(). Every method is thread
// safe.
//
// mosquitto_lib_init runs once per process (std::call_once); it is never
// cleaned up, since clients may live until exit.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "fleetpick/core/result.h"

namespace fleetpick::vda5050 {

struct MqttMessage {
  std::string topic;
  std::string payload;
  int qos = 0;
  bool retained = false;
};

struct MqttWill {
  std::string topic;
  std::string payload;
  int qos = 1;
  bool retain = true;
};

struct MqttOptions {
  std::string host = "127.0.0.1";
  int port = 1883;
  std::string client_id;  // REQUIRED, unique per broker
  std::string username;   // empty: anonymous
  std::string password;
  std::optional<MqttWill> will;
  int keepalive_seconds = 10;
  std::chrono::milliseconds backoff_min{100};
  std::chrono::milliseconds backoff_max{5'000};
  // TLS: a CA file turns it on (the broker's `listener 8883` with certfile /
  // keyfile, docs/vda5050.md).
  std::string tls_ca_file;
};

class MqttPool;
class PooledMqttClient;

class MqttClient {
 public:
  using OnMessage = std::function<void(MqttMessage)>;
  using OnConnect = std::function<void()>;

  // Starts connecting; an Error for bad options or if libmosquitto refuses
  // (the broker being down is not an error: it is retried).
  static Result<std::unique_ptr<MqttClient>> create(MqttOptions options, OnMessage on_message = {},
                                                    OnConnect on_connect = {});
  ~MqttClient();  // disconnect() then end the network thread
  MqttClient(const MqttClient&) = delete;
  MqttClient& operator=(const MqttClient&) = delete;

  // Subscribes now if connected, and again after every reconnect.
  Status subscribe(const std::string& filter, int qos);
  // An Error if not connected or libmosquitto did not take the message.
  Status publish(const std::string& topic, const std::string& payload, int qos, bool retain);

  // Waits until the broker has acknowledged every QoS 1/2 message published
  // so far (before a clean disconnect: the goodbye must not be lost).
  bool flush(std::chrono::milliseconds timeout);

  bool connected() const;
  // Waits until connected (true) or the timeout (false).
  bool wait_connected(std::chrono::milliseconds timeout);
  // Waits until connected and every subscription is acknowledged (SUBACK):
  // from then on, messages published on the filters reach this client.
  bool wait_subscribed(std::chrono::milliseconds timeout);
  // Waits until at least n successful connects have happened.
  bool wait_connects(uint64_t n, std::chrono::milliseconds timeout);
  uint64_t connects() const;
  // The message queue (only without an OnMessage callback).
  std::optional<MqttMessage> pop(std::chrono::milliseconds timeout);

  // A clean shutdown: waits (up to 2 s) for QoS 1 publishes to be
  // acknowledged, DISCONNECT (the broker drops the will), then waits (up to
  // 2 s) until libmosquitto has closed the socket: no callback runs after.
  void disconnect();
  // A crash as the broker sees it: the socket is shut without DISCONNECT, so
  // the broker publishes the will; waits (up to 2 s) until the network
  // thread has seen the loss, and the client then stays down until
  // reconnect(). For fault injection.
  void abort_connection();
  // After disconnect() or abort_connection(): connect again.
  Status reconnect();

  const MqttOptions& options() const;

 private:
  MqttClient() = default;
  // Declared in this order so the client is destroyed before its pool.
  std::unique_ptr<MqttPool> pool_;  // one network thread, this client's alone
  std::unique_ptr<PooledMqttClient> client_;
};

}  // namespace fleetpick::vda5050
