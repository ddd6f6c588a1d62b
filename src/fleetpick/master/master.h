// The VDA 5050 master control: `fleetpick serve --robots vda5050`. It is the
// live::RobotAdapter (live/robot_adapter.h) of a fleet of real AMRs, or of
// `fleetpick agv-sim`, behind an MQTT broker. docs/vda5050.md has the
// mapping; in short:
//
//   controller command            what the vehicle gets
//   QueueForInduction             nothing (RobotAtInduction at once: lanes are
//                                 the induction station's own business)
//   LoadOrderSet                  nothing; InductionDone after the scenario's
//                                 induction time (the totes are loaded by
//                                 people); the next DriveTo starts a new order
//   DriveTo (a pick stop)         an order (update) released up to that node,
//                                 with its waitForTrigger; the rest of the
//                                 robot's stops and packing as horizon
//   DriveTo after a served stop   fleetpick.trigger for the running wait, then
//                                 the update that releases the next leg
//   LeaveStop (the skip)          cancelOrder; the DriveTo that follows waits
//                                 for the state confirming it, then a new order
//                                 (orderId .1, .2, ...) from the robot's node
//   DriveTo packing / induction   an update without horizon
//   Park                          nothing
//   pause()                       startPause / stopPause
//
// Reports: RobotArrived when the state's lastNodeId / lastNodeSequenceId
// reach the target node of the order sent; RobotUnloaded the scenario's
// packing time after arriving at packing; RobotLeft when the wait of a stop
// the robot dwells at fails without our cancel (someone aborted it on the
// robot).
//
// Faults. A robot is out of service (out_of_service()) from the start until
// it is connected and has sent a state; when its connection turns OFFLINE or
// CONNECTIONBROKEN (its last will); when no state came for state_timeout
// (wall time); and while it reports an error of level FATAL. It comes back
// (RobotBackInService at the node it reports) with its next state once the
// cause is gone; an order it still holds is cancelled before the next one.
// It is out as well while its state puts it on another map than
// MasterOptions::map_id, and while its factsheet lists no waitForTrigger.
// A vehicle that refuses our orders (an orderError, ...) comes back at
// once the first time, then after 2 s, 4 s, ... up to 5 min for each
// refusal in a row, until it takes one.
// While the master's own broker connection is down nobody is timed out; on
// reconnect the client resubscribes and the retained connection messages
// resynchronise every robot.
//
// Bad messages (malformed JSON, a schema violation, a header naming another
// vehicle than its topic, an unknown robot or node) are counted per reason
// (bad_messages()), logged with the robot and the reason (the first ten per
// robot and reason, then every hundredth) and ignored.
//
// Threads: libmosquitto's network thread only queues received messages and
// calls notify (when the queue turns non-empty); everything else runs in
// the adapter's members, under the site's lock (robot_adapter.h). Nothing
// blocks there: publishing is libmosquitto's queue.
#pragma once

#include <spdlog/logger.h>

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "fleetpick/core/distribution.h"
#include "fleetpick/core/rng.h"
#include "fleetpick/live/robot_adapter.h"
#include "fleetpick/site/site_model.h"
#include "fleetpick/vda5050/messages.h"
#include "fleetpick/vda5050/mqtt_client.h"
#include "fleetpick/vda5050/order_builder.h"
#include "fleetpick/vda5050/state_tracker.h"
#include "fleetpick/vda5050/topics.h"

namespace fleetpick::master {

struct MasterOptions {
  vda5050::MqttOptions mqtt;  // client_id defaults to "fleetpick-master"
  std::string interface_name = "uagv";
  std::string major_version = "v2";
  std::string manufacturer = "fleetpick";
  // Robot k of the scenario is serials[k] (the scenario's robots.count).
  std::vector<std::string> serials;
  vda5050::ProtocolVersion protocol = vda5050::ProtocolVersion::kV2_1_0;
  std::string map_id = "site";
  // In every orderId and actionId the master sends ("amr-001-<run>-T3",
  // "amr-001-<run>-c2"), so that the ids of a restarted server never
  // repeat those a vehicle still holds from an earlier run (orderUpdateId
  // is unique per orderId, actionIds are unique). Letters and digits; empty:
  // the start time, in milliseconds since the epoch, in base 36.
  std::string run_id;
  // A message larger than this is a bad message, dropped unread: a state
  // of a real vehicle is a few kB.
  size_t max_message_bytes = 1 << 20;
  double allowed_deviation_xy = 0.5;  // metres
  // Site clock rate (serve --speed): timeouts are wall time, reports are
  // stamped in site time.
  double speed = 1.0;
  std::chrono::milliseconds state_timeout{5'000};
  // A command the vehicle's state does not show taken after this long (wall
  // time) is sent again: QoS 0 loses messages over a broken link.
  std::chrono::milliseconds resend_after{1'000};
  // The broker link down this long (wall time; at start too, since
  // connecting takes a moment) is logged as vda_broker_unreachable, then
  // once a minute while it stays down.
  std::chrono::milliseconds broker_unreachable_after{3'000};
  // Service times of the stations the master times itself (seconds).
  ContinuousDist induction_s = Fixed{15};
  ContinuousDist packing_s = Fixed{15};
  uint64_t seed = 1;
};

// "amr-001", "amr-002", ...: the serials `fleetpick agv-sim --robots N`
// gives its vehicles without --credentials.
std::vector<std::string> default_serials(int robots, const std::string& prefix = "amr");

struct LatencySummary {
  uint64_t count = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
};

class Master final : public live::RobotAdapter {
 public:
  // Connects in the background (a broker that is down is retried). `site`
  // must outlive the master. Errors name the option.
  static Result<std::unique_ptr<Master>> create(const SiteModel& site, MasterOptions options,
                                                spdlog::logger& logger);
  ~Master() override;

  // ---- live::RobotAdapter ----
  int robot_count() const override;
  void apply(Millis now, const controller::Command& command) override;
  std::vector<live::TimedEvent> poll(Millis now) override;
  Point2 robot_position(RobotId robot, Millis now) const override;
  std::vector<RobotId> out_of_service() override;
  Status pause(RobotId robot, bool paused) override;
  void set_notify(std::function<void()> notify) override;
  void set_plan_source(live::PlanSource plan) override { plan_ = std::move(plan); }
  std::optional<Millis> next_report_time() const override;
  std::string_view name() const override { return "vda5050"; }
  std::optional<server::VehicleLink> vehicle_link(RobotId robot) const override;
  std::vector<server::Gauge> metrics() const override;

  // ---- observability ----
  // Bad messages by reason ("malformed state", "unknown robot", ...).
  std::map<std::string, uint64_t> bad_messages() const;
  uint64_t messages_received() const;
  uint64_t messages_sent() const;
  // Commands sent again because the vehicle's state did not show them.
  uint64_t resent() const;
  // Time from a state's arrival at the master to the decision it led to:
  // the report it produced (arrived, left, back) handed to the controller,
  // or the new order published after a cancel it confirmed.
  LatencySummary state_to_decision() const;
  // How long publishing one command took (serialise + libmosquitto's queue).
  LatencySummary command_publish() const;
  // Time from a robot's loss being detected (its will, a timeout, a FATAL
  // error) to the controller re-queueing its lines (RobotTakenOut).
  LatencySummary requeue() const;
  bool broker_connected() const;
  // Waits until the broker link is up and every subscription of the master
  // is acknowledged (SUBACK): from then on, whatever a vehicle publishes
  // reaches the master. False at the timeout.
  bool wait_subscribed(std::chrono::milliseconds timeout);

 private:
  // The broker link's ups and downs, and a link that stays down, logged.
  void log_broker_link(bool connected);
  struct Goal {
    SiteId site;
    controller::Destination destination = controller::Destination::kStop;
    bool sent = false;
    uint32_t target_sequence = 0;  // of its node in the order sent
  };
  struct Report {
    live::TimedEvent event;
    std::optional<std::chrono::steady_clock::time_point> state_at;  // the state it came from
  };
  struct Vehicle {
    std::string serial;
    std::string prefix;  // interface/version/manufacturer/serial/
    vda5050::StateTracker tracker;
    std::unique_ptr<vda5050::HeaderStamper> stamp;
    Rng rng{0};
    bool online = false;
    bool have_state = false;
    bool out = true;  // until connected with a state
    std::string out_reason = "not connected yet";
    bool heard = false;        // a state came, in this run
    bool wrong_map = false;    // its last state's agvPosition is on another map
    bool cannot_wait = false;  // its factsheet lists no waitForTrigger
    int refusals = 0;          // orders refused in a row (orderError, ...)
    std::chrono::steady_clock::time_point back_not_before{};
    bool out_listed = false;    // queued for out_of_service()
    bool out_reported = false;  // out_of_service() returned it: it may come back
    bool order_seen = false;    // its state showed the current order's id
    std::chrono::steady_clock::time_point lost_at{};
    bool lost_timed = false;
    Millis last_heard{0};
    Point2 position;
    std::optional<uint32_t> at_site;  // the last node it reported
    std::string last_node_id;
    bool driving = false, paused = false;
    std::optional<double> battery;
    bool charging = false;
    std::string connection = "not_seen";
    std::vector<vda5050::VehicleError> errors;  // as its last state lists them
    // The order as last sent, and what happens to it.
    std::optional<vda5050::Order> order;
    uint32_t trip = 0, order_serial = 0;
    bool new_order_needed = true;  // next DriveTo: a new orderId
    std::optional<Goal> goal;
    std::string wait_id;  // the waitForTrigger of the stop it is at / driving to
    bool wait_triggered = false;
    std::string cancel_id;       // cancelOrder in flight
    std::string triggered_wait;  // the wait we triggered, until it ends
    std::chrono::steady_clock::time_point order_sent_at{}, cancel_sent_at{}, trigger_sent_at{};
    uint64_t action_counter = 0;
    bool wait_arrived = false;   // at the pick node of wait_id
    std::deque<Report> reports;  // due in time order
    // A cancel confirmed by the state received then: the new order that
    // follows is that state's decision.
    std::optional<std::chrono::steady_clock::time_point> pending_since;
  };
  struct Received {
    vda5050::MqttMessage message;
    std::chrono::steady_clock::time_point at;
  };

  // Whether `order_id` is one this run sent the vehicle (up to its trip).
  bool is_ours(const Vehicle& v, std::string_view order_id) const;
  Master(const SiteModel& site, MasterOptions options, spdlog::logger& logger);
  void on_message(vda5050::MqttMessage message);
  void handle(const Received& received, Millis now);
  void handle_state(RobotId id, const Received& received, Millis now);
  void handle_connection(RobotId id, const vda5050::Connection& connection, Millis now,
                         std::chrono::steady_clock::time_point received_at);
  // still_talking: its session goes on (a FATAL error, a refusal, its map,
  // its factsheet), so its states keep their order; otherwise (a lost
  // connection, silence, an order not ours) it may have restarted, and its
  // next states are taken afresh.
  void take_out(RobotId id, std::string reason, std::chrono::steady_clock::time_point at,
                bool still_talking = false);
  void dispatch(RobotId id, Millis now);
  void resend_lost(Vehicle& v);
  void send_order(Vehicle& v, vda5050::Order order);
  void send_instant(Vehicle& v, vda5050::Action action);
  void report(Vehicle& v, Millis at, controller::Event event,
              std::optional<std::chrono::steady_clock::time_point> state_at = std::nullopt);
  void bad(const std::string& robot, const std::string& reason, const std::string& detail);
  std::string next_action_id(Vehicle& v, char kind);
  std::optional<uint32_t> site_of_node(const std::string& node_id) const;
  uint32_t nearest_site(Point2 at) const;
  vda5050::Waypoint waypoint(uint32_t site) const;
  void published(Vehicle& v, std::chrono::steady_clock::time_point started);
  void arrive(RobotId id, uint32_t site, Millis now,
              std::optional<std::chrono::steady_clock::time_point> state_at);
  Millis site_timeout() const;

  const SiteModel& site_;
  MasterOptions options_;
  spdlog::logger& logger_;
  std::vector<Vehicle> vehicles_;
  std::unordered_map<std::string, uint32_t> robot_of_serial_;
  std::unordered_map<std::string, uint32_t> site_of_node_;
  std::vector<RobotId> went_out_;
  live::PlanSource plan_;
  Millis last_now_{0};
  uint64_t seen_connects_ = 0;
  // The broker link as poll() last saw it, for the log: when it went down
  // (or the master started), and when that was last said.
  bool was_connected_ = false;
  std::chrono::steady_clock::time_point link_down_since_ = std::chrono::steady_clock::now();
  std::optional<std::chrono::steady_clock::time_point> link_down_said_;
  std::unique_ptr<vda5050::MqttClient> client_;

  // Shared with the network thread.
  mutable std::mutex inbox_mu_;
  std::deque<Received> inbox_;
  std::function<void()> notify_;

  // Counters and samples (under the site's lock, as all members).
  mutable std::mutex stats_mu_;  // for the observability getters
  std::map<std::string, uint64_t> bad_;
  std::map<std::pair<std::string, std::string>, uint64_t> bad_per_robot_;
  uint64_t received_ = 0, sent_ = 0, resent_ = 0;
  std::vector<double> state_to_decision_ms_;
  std::vector<double> publish_ms_;
  std::vector<double> requeue_ms_;
};

}  // namespace fleetpick::master
