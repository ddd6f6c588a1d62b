// A small MQTT client over libmosquitto's C API, for the master control and
// for each simulated vehicle (one client = one MQTT connection).
//
//   auto c = MqttClient::create(options, on_message);   // connects in the background
//   c->subscribe("uagv/v2/+/+/state", 0);               // remembered across reconnects
//   c->publish(topic, payload, qos, retain);
//
// The network runs on libmosquitto's own thread (mosquitto_loop_start).
// A lost connection is retried with exponential backoff (backoff_min doubling
// up to backoff_max, libmosquitto's reconnect_delay_set); on every
// (re)connect the client subscribes again to every filter it was given and
// then calls on_connect, where a vehicle republishes its ONLINE connection
// message (a restarted broker without persistence has lost the retained
// one). The receive callback runs on the network thread: it must be quick
// and thread safe; without one, messages go to a queue read by pop().
//
// mosquitto_lib_init runs once per process (std::call_once); it is never
// cleaned up, since clients may live until exit.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/result.h"

struct mosquitto;
struct mosquitto_message;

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

// Credentials, last will and TLS from `options` on a libmosquitto handle
// (both MqttClient and PooledMqttClient set them up this way).
Status apply_login_will_tls(struct mosquitto* mosq, const MqttOptions& options);

class MqttClient {
 public:
  using OnMessage = std::function<void(MqttMessage)>;
  using OnConnect = std::function<void()>;

  // Starts connecting; an Error for bad options or if libmosquitto refuses
  // (the broker being down is not an error: it is retried).
  static Result<std::unique_ptr<MqttClient>> create(MqttOptions options, OnMessage on_message = {},
                                                    OnConnect on_connect = {});
  ~MqttClient();  // disconnect() then join the network thread
  MqttClient(const MqttClient&) = delete;
  MqttClient& operator=(const MqttClient&) = delete;

  // Subscribes now if connected, and again after every reconnect.
  Status subscribe(const std::string& filter, int qos);
  // An Error if libmosquitto did not take the message (e.g. not connected).
  Status publish(const std::string& topic, const std::string& payload, int qos, bool retain);

  // Waits until the broker has acknowledged every QoS 1/2 message published
  // so far (before a clean disconnect: the goodbye must not be lost).
  bool flush(std::chrono::milliseconds timeout);

  bool connected() const { return connected_.load(); }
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
  // acknowledged, DISCONNECT (the broker drops the will), stop the thread.
  void disconnect();
  // A crash as the broker sees it: the socket is shut without DISCONNECT, so
  // the broker publishes the will; the client then stays down until
  // reconnect(). For fault injection.
  void abort_connection();
  // After disconnect() or abort_connection(): connect again.
  Status reconnect();

  const MqttOptions& options() const { return options_; }

 private:
  MqttClient(MqttOptions options, OnMessage on_message, OnConnect on_connect);
  Status configure();  // callbacks, credentials, will, TLS, backoff on mosq_
  Status start();
  void stop();

  static void on_connect_cb(struct mosquitto*, void* self, int rc);
  static void on_disconnect_cb(struct mosquitto*, void* self, int rc);
  static void on_publish_cb(struct mosquitto*, void* self, int mid);
  static void on_subscribe_cb(struct mosquitto*, void* self, int mid, int qos_count,
                              const int* granted_qos);
  static void on_message_cb(struct mosquitto*, void* self, const struct mosquitto_message* msg);

  MqttOptions options_;
  OnMessage on_message_;
  OnConnect on_connect_;
  struct mosquitto* mosq_ = nullptr;
  std::atomic<bool> connected_{false};
  bool running_ = false;  // the network thread is started (guarded by api_mu_)
  std::mutex api_mu_;     // serialises start/stop/reconnect

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::pair<std::string, int>> subscriptions_;
  std::deque<MqttMessage> queue_;
  uint64_t connects_ = 0;
  std::vector<int> unacked_;
  std::vector<int> unacked_subscriptions_;  // SUBSCRIBE mids without SUBACK  // mids of QoS > 0
                                            // publishes not yet acknowledged
};

}  // namespace fleetpick::vda5050
