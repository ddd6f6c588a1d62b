// Many MQTT clients on a few network threads, for `fleetpick agv-sim` at
// fleet scale (1,000 vehicles on one machine). MqttClient (mqtt_client.h)
// runs one libmosquitto thread per client (mosquitto_loop_start), and that
// loop is select()-based: libmosquitto refuses a socket numbered at or above
// FD_SETSIZE (1024), and every client holds three descriptors (its socket
// and an internal socket pair), so one process gets about 340 clients and
// the rest never leave CONNECT (measured: 339 of 1,000 online). Here each
// network thread poll()s the sockets of its share of the clients and drives
// them with mosquitto_loop_read / _write / _misc, so neither the descriptor
// numbers nor the thread count grow a limit.
//
//   auto pool = MqttPool::create(threads);
//   auto c = pool->add(options, on_message, on_connect);   // connects in the background
//   c->subscribe(filter, qos);  c->publish(topic, payload, qos, retain);
//
// A client behaves like MqttClient for what agv-sim uses: subscriptions
// remembered and renewed on every (re)connect, then on_connect; a lost
// connection retried with exponential backoff (options.backoff_min doubling
// to backoff_max); flush(), a clean disconnect() (DISCONNECT, no will),
// abort_connection() (the broker sends the will) and reconnect() (a fresh
// libmosquitto handle, as MqttClient does). Callbacks run on the client's
// network thread: they must be quick and thread safe. Every client must be
// destroyed before its pool.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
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

  Status subscribe(const std::string& filter, int qos);
  Status publish(const std::string& topic, const std::string& payload, int qos, bool retain);
  bool connected() const { return connected_.load(); }
  bool wait_connected(std::chrono::milliseconds timeout);
  // Until every QoS 1/2 publish so far is acknowledged (or the connection is gone).
  bool flush(std::chrono::milliseconds timeout);
  // flush(), begin_disconnect(), wait_disconnected() (2 s each at most).
  void disconnect();
  // DISCONNECT without waiting, so many clients can say goodbye at once.
  void begin_disconnect();
  bool wait_disconnected(std::chrono::milliseconds timeout);
  void abort_connection();
  Status reconnect();

 private:
  friend class MqttPool;
  struct Worker;
  PooledMqttClient(MqttOptions options, MqttClient::OnMessage on_message,
                   MqttClient::OnConnect on_connect, Worker* worker);
  Status configure();  // callbacks, threaded mode, credentials, will, TLS
  Status connect_async();
  // On the network thread, under io_mu_: after a read/write error or when
  // reconnecting is due.
  void service(short revents, std::chrono::steady_clock::time_point now);

  static void on_connect_cb(struct mosquitto*, void* self, int rc);
  static void on_disconnect_cb(struct mosquitto*, void* self, int rc);
  static void on_publish_cb(struct mosquitto*, void* self, int mid);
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
  std::chrono::milliseconds backoff_{0};

  std::atomic<bool> connected_{false};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::pair<std::string, int>> subscriptions_;
  std::vector<int> unacked_;  // mids of QoS > 0 publishes not yet acknowledged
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
