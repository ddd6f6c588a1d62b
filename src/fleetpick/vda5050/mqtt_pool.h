// MQTT clients driven by poll()ing network threads: for `fleetpick agv-sim`
// at fleet scale (1,000 vehicles on a few threads), and, as a one-thread
// pool of its own, behind every MqttClient (mqtt_client.h). libmosquitto's
// own thread (mosquitto_loop_start) is select()-based: it refuses a socket
// numbered at or above FD_SETSIZE (1024), and every client holds three
// descriptors (its socket and an internal socket pair), so one process got
// about 340 clients and the rest never left CONNECT (measured: 339 of 1,000
// online), and a server holding many descriptors could not reach the broker
// at all. Here each network thread poll()s the sockets of its share of the
// clients and drives them with mosquitto_loop_read / _write / _misc, so
// neither the descriptor numbers nor the thread count grow a limit.
//
//   auto pool = MqttPool::create(threads);
//   auto c = pool->add(options, on_message, on_connect);   // connects in the background
//   c->subscribe(filter, qos);  c->publish(topic, payload, qos, retain);
//
// A client: subscriptions remembered and renewed on every (re)connect (their
// SUBACKs awaited by wait_subscribed), then on_connect, then the connect
// count (wait_connects); a lost connection retried with exponential backoff
// (options.backoff_min after a connection that came up, doubling per failed
// attempt up to backoff_max); publish is an Error while not connected;
// flush(), a clean disconnect() (DISCONNECT, no will), abort_connection()
// (the broker sends the will) and reconnect() (a fresh libmosquitto handle:
// an aborted one sometimes closed its next connection without DISCONNECT).
// Callbacks run on the client's network thread: they must be quick and
// thread safe, and must not call disconnect / abort_connection / reconnect
// (those take the lock the network thread holds). Without an on_message
// callback, messages go to a queue read by pop(). Every client must be
// destroyed before its pool.
//
// mosquitto_lib_init runs once per process (std::call_once); it is never
// cleaned up, since clients may live until exit.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/vda5050/mqtt_client.h"

struct mosquitto;
struct mosquitto_message;

namespace fleetpick::vda5050 {

class MqttPool;

class PooledMqttClient {
 public:
  ~PooledMqttClient();  // disconnect(), then leave the pool
  PooledMqttClient(const PooledMqttClient&) = delete;
  PooledMqttClient& operator=(const PooledMqttClient&) = delete;

  // Subscribes now if connected, and again after every reconnect.
  Status subscribe(const std::string& filter, int qos);
  Status publish(const std::string& topic, const std::string& payload, int qos, bool retain);
  bool connected() const { return connected_.load(); }
  bool wait_connected(std::chrono::milliseconds timeout);
  // Until connected and every subscription is acknowledged (SUBACK).
  bool wait_subscribed(std::chrono::milliseconds timeout);
  // Until at least n connects have completed (on_connect returned).
  bool wait_connects(uint64_t n, std::chrono::milliseconds timeout);
  uint64_t connects() const;
  // The message queue (only without an on_message callback).
  std::optional<MqttMessage> pop(std::chrono::milliseconds timeout);
  // Until every QoS 1/2 publish so far is acknowledged (or the connection is gone).
  bool flush(std::chrono::milliseconds timeout);
  // flush(), begin_disconnect(), wait_disconnected() (2 s each at most).
  void disconnect();
  // DISCONNECT without waiting, so many clients can say goodbye at once.
  void begin_disconnect();
  bool wait_disconnected(std::chrono::milliseconds timeout);
  void abort_connection();
  Status reconnect();

  const MqttOptions& options() const { return options_; }

 private:
  friend class MqttPool;
  struct Worker;
  PooledMqttClient(MqttOptions options, MqttClient::OnMessage on_message,
                   MqttClient::OnConnect on_connect, Worker* worker);
  Status configure();  // callbacks, threaded mode, credentials, will, TLS
  Status connect_async();
  // Under io_mu_: the next attempt after a failed one (see the contract).
  void schedule_retry(std::chrono::steady_clock::time_point now);
  // On the network thread, under io_mu_: after a read/write error or when
  // reconnecting is due.
  void service(short revents, std::chrono::steady_clock::time_point now);

  static void on_connect_cb(struct mosquitto*, void* self, int rc);
  static void on_disconnect_cb(struct mosquitto*, void* self, int rc);
  static void on_publish_cb(struct mosquitto*, void* self, int mid);
  static void on_subscribe_cb(struct mosquitto*, void* self, int mid, int qos_count,
                              const int* granted_qos);
  static void on_message_cb(struct mosquitto*, void* self, const struct mosquitto_message* msg);

  MqttOptions options_;
  MqttClient::OnMessage on_message_;
  MqttClient::OnConnect on_connect_;
  Worker* worker_;
  struct mosquitto* mosq_ = nullptr;

  // io_mu_ serialises libmosquitto calls that touch the socket (the network
  // thread's loop calls, reinitialise, shutdown); publish/subscribe are
  // thread safe in libmosquitto's threaded mode and do not take it.
  std::mutex io_mu_;
  bool want_connected_ = false;  // under io_mu_: reconnect when lost
  std::chrono::steady_clock::time_point next_try_{};
  std::chrono::milliseconds backoff_{0};  // under io_mu_: 0 once connected

  std::atomic<bool> connected_{false};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::pair<std::string, int>> subscriptions_;
  std::vector<int> unacked_;                // mids of QoS > 0 publishes not yet acknowledged
  std::vector<int> unacked_subscriptions_;  // SUBSCRIBE mids without SUBACK
  uint64_t connects_ = 0;
  std::deque<MqttMessage> queue_;  // without on_message_
};

class MqttPool {
 public:
  // `threads` network threads (at least 1).
  static Result<std::unique_ptr<MqttPool>> create(int threads);
  ~MqttPool();
  MqttPool(const MqttPool&) = delete;
  MqttPool& operator=(const MqttPool&) = delete;

  // A client on the next thread (round robin), connecting in the background.
  Result<std::unique_ptr<PooledMqttClient>> add(MqttOptions options,
                                                MqttClient::OnMessage on_message = {},
                                                MqttClient::OnConnect on_connect = {});
  int threads() const { return static_cast<int>(workers_.size()); }

 private:
  MqttPool() = default;
  std::vector<std::unique_ptr<PooledMqttClient::Worker>> workers_;
  size_t next_ = 0;
};

}  // namespace fleetpick::vda5050
