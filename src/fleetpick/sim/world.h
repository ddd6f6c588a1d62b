// The simulated world around the controller, steppable: robots drive and
// stations serve on the event clock, and (PickerMode::kSimulated) pickers
// walk and pick with drawn service times; the world reports what happens to
// the controller (controller/controller.h), carries out its commands, and
// keeps the books (visits, orders, time series, state times). It decides
// nothing.
//
// simulate() (simulator.h) is create + advance_to(shift) + finish. The live
// server (`fleetpick serve`) steps the same world on the wall clock with
// advance_to(), feeds it orders and people's picks with submit(), and reads
// the controller, the books and the WorldView between steps.
//
// Time: now() only goes forward. advance_to(t) handles every internal event
// at or before t that is also before the horizon, then stands at t. Events
// the world schedules while handling a submit() at now() (a zero-time lane,
// a timer at now) are handled by the next advance_to(now() or later).
//
// Patrol (pickers.patrol, docs/model.md "Patrol"): idle simulated pickers
// walk their beat's look points and the world reports each one reached to
// the controller as PickerSeen, which directs the picker as when it becomes
// free; between look points the controller places it at the last one and
// picker_position() interpolates the leg. Patrol time books as idle.
//
// Warm-up: with the scenario's warm_up > 0 the world records its running
// totals as they stand at warm_up (SimResult::at_warm_up), once it has
// handled every event before it, whatever the steps; the KPIs subtract them.
//
// Charging (charging.enabled, simulated robots only; docs/model.md
// "Charging"): the world keeps each robot's battery and decides charging
// itself, so the controller is unchanged. A DriveTo to induction below the
// threshold becomes a drive to a charger, a charge (state kCharging) and a
// drive on to that induction site, reported as one RobotArrived there. A
// robot arriving at a stop below the critical level is reported
// RobotOutOfService instead of arrived, charged, and reported
// RobotBackInService at the charger.
//
// Staffed stations (induction.staff / packing.staff > 0, simulated pickers
// and robots only; docs/model.md "Staffed stations"): the world decides the
// staff's duty itself, so the controller is unchanged. A staff member the
// station needs is reported PickerLoggedOut (at once if free, else as its
// stop is served), walked back and serves (picker state kStation); with
// nobody left for it there it is reported PickerLoggedIn at the station.
//
// External pickers (PickerMode::kExternal): people log in, arrive and
// confirm through submit(); the world does not walk them or time their
// service. Its picker answers (WorldView) are then the estimates of
// controller/picker_estimator.h: a walk goes from the last site the picker
// was known at towards the site it was sent to, at the configured walking
// speed, ending there; a service takes ControllerConfig::mean_stop_service
// per line from when picking started (floored at 0 remaining). A served
// visit's service_end is the time its last line was confirmed or reported
// short (or StopServed). With pickers.position_knowledge: estimated the
// simulated pickers still move exactly, but the answers (the public ones
// too) are the same estimates.
//
// External robots (RobotMode::kExternal): a real fleet (live/robot_adapter.h)
// drives them. The world does not move robots or serve stations: every robot
// command (DriveTo, LeaveStop, QueueForInduction, Park, LoadOrderSet, and the
// RobotTakenOut notice) is booked, then handed to the robot sink, in order;
// the robots' reports come back through submit() (RobotAtInduction,
// InductionDone, RobotArrived, RobotUnloaded, RobotLeft, RobotOutOfService,
// RobotBackInService) and are booked as the simulated ones are (visits,
// dwell, skips, state times: a drive from DriveTo to RobotArrived, a station
// from QueueForInduction or arrival at packing to what follows; time out of
// service counts as idle; a dwell cut short by it is no visit). Where a robot
// is: the robot locator's answer (its last reported position); without one,
// or when it has none, an estimate along the drive at robots.speed_mps.
// Controller timers and pickers stay the world's.
//
// Books (unless WorldOptions::stream_records): books().orders holds one
// record per order the world accounts for:
// the scenario's orders (index = OrderId; generated orders are drawn and
// booked at their release, CSV and saturation orders at create()), or, with scenario_orders =
// false, one per submitted OrderReceived in submission order (ids may be sparse and out of order;
// the world maps them). A cancelled order keeps its record, marked cancelled; its lines not yet
// picked leave the line and unit totals (those picked, of an order a robot out of service held,
// stay ordered and picked), and it leaves the robot that held it.
//
// Observer: every event is passed to it just before the controller handles
// it (also one submit() passes that the controller then refuses: submit()
// returns that Error), and every command just before the world applies it,
// in order, each with its time. A command's own consequences (the events it
// causes) follow it.
//
// Lifetime: the Scenario and SiteModel passed to create() must outlive the
// World. Single-threaded: the caller serialises every call.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "fleetpick/controller/controller.h"
#include "fleetpick/controller/protocol.h"
#include "fleetpick/controller/world_view.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/sim/simulator.h"
#include "fleetpick/site/site_model.h"

namespace fleetpick::sim {

// kExternal: people using the picker API drive the pickers through submit().
enum class PickerMode { kSimulated, kExternal };
// kExternal: a real fleet drives the robots (set_robot_sink, submit()).
enum class RobotMode { kSimulated, kExternal };

struct WorldOptions {
  uint32_t replication = 0;  // as simulate()'s
  PickerMode pickers = PickerMode::kSimulated;
  RobotMode robots = RobotMode::kSimulated;
  // false: no generated, CSV or saturation orders; only submit(OrderReceived).
  bool scenario_orders = true;
  // The books end here (nullopt: the scenario's shift). A live server may
  // pass a large value: the time series grow as time passes.
  std::optional<Millis> horizon;
  // Time every Controller::handle call (steady clock, ns) into
  // decision_nanos(): the controller's own decision latency, for benchmarks
  // and the live server's metrics. Off: no clock is read.
  bool time_decisions = false;
  // The controller forgets each order once it is packed (Controller::forget),
  // so that its tables hold only the open orders: a long run's memory stays
  // flat. Off: controller().order() still answers for packed orders (tests;
  // the live site, which forgets them once the store has them). Taken only
  // with scenario_orders (whose book indices are the controller's ids).
  bool forget_packed_orders = false;
  // Non-null: visit and order records go to this sink as they become final,
  // in file order (sim/records.h), and the books keep only the few still
  // open; finish() returns SimResult::stats instead of the records. It must
  // outlive the World. REQUIRES scenario_orders and simulated robots; such a
  // world takes no OrderCancelled or OrderChanged (a record it passed on
  // could not change), and books().visits and .orders stay empty.
  RecordSink* stream_records = nullptr;
};

class World final : public controller::WorldView {
 public:
  // Validates the controller configuration, loads the scenario's orders
  // (scenario_orders), and brings the robots (parked at induction) and, for
  // kSimulated, the pickers (spread over the pick faces) on shift at 0.
  static Result<std::unique_ptr<World>> create(const Scenario& scenario, const SiteModel& site,
                                               WorldOptions options, ProgressFn progress = {});
  ~World() override;
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  Millis now() const;
  Millis horizon() const;
  // Submitted orders (scenario_orders false) neither packed nor cancelled
  // whose due is before `at`: the live site's late orders. O(log n + the
  // count), from an index, not the books. 0 for a world of scenario orders
  // (their late orders are the books' KPIs, metrics.h).
  int64_t open_orders_past_due(Millis at) const;
  // The next internal event, if it is before the horizon (nullopt: none).
  std::optional<Millis> next_event_time() const;
  // Handles, in time order, every internal event at or before t (and before
  // the horizon), then now() = t. REQUIRES t >= now(). An Error if the
  // controller refused an event (a bug); the world then stays failed.
  Status advance_to(Millis t);
  // An external event at now(): OrderReceived (a live order, booked like a
  // released order with release = now()), OrderCancelled, OrderChanged; for
  // PickerMode::kExternal also PickerLoggedIn, PickerLoggedOut, PickerSeen,
  // PickerArrived, LineConfirmed, LineShort, StopServed, PickerZoneChanged; for
  // RobotMode::kExternal the robot reports listed above. The controller's
  // refusal (or an event this world does not take) comes back as the Error,
  // with nothing changed. The commands are applied before it returns.
  Status submit(const controller::Event& event);

  // A supervisor's pause of a simulated robot (RobotMode::kSimulated; the
  // live server's dashboard). Paused while driving, it stops where it is and
  // drives on, on resume, for the rest of the drive (its arrival moves by the
  // paused time). Paused anywhere else, it goes on with what it does there
  // (a pick, an induction, a charge) but starts no drive until resumed; the
  // drive it was sent on starts then. The controller is not told: to it the
  // robot is slow. The time books as the state it was paused in. An Error,
  // with nothing changed: external robots (their fleet pauses them), a robot
  // id out of range, or a robot driving under traffic.model: zones (its
  // place in the aisle queues would be wrong; pause it when it stops).
  // Pausing a paused robot (resuming a running one) changes nothing.
  Status set_robot_paused(RobotId robot, bool paused);
  bool robot_paused(RobotId robot) const;

  // A staffed station's simulated picker on station duty (docs/model.md
  // "Staffed stations"): recalled and walking to its station (arrived false)
  // or there, serving a robot or waiting for one. The controller has it
  // logged out meanwhile, so this is the only way to tell such a picker from
  // one off shift. nullopt: on pick duty, an external picker, an unknown id.
  struct StationDuty {
    std::string_view station;  // the station's name in the layout
    bool arrived = false;
    bool serving = false;  // serving a robot now
  };
  std::optional<StationDuty> picker_station_duty(PickerId picker) const;
  // charging.enabled, simulated robots: the robot is bound for a charger,
  // queued at one or charging (docs/model.md "Charging"). False otherwise,
  // and for an unknown id.
  bool robot_charging(RobotId robot) const;

  const controller::Controller& controller() const;
  // Controller::forget and Controller::pass_over: what a server that runs
  // for months does with the orders it has finished (and the ids of those
  // it never admitted), once the store has them.
  Status forget_order(OrderId order);
  Status pass_over_order(OrderId order);
  // The supervisor's live change of the dwell policy
  // (Controller::set_policy; its Error, and then nothing changed).
  Status set_dwell_policy(const DwellPolicyDef& policy);
  using Observer =
      std::function<void(Millis, const controller::Event*, const controller::Command*)>;
  void set_observer(Observer observer);
  // RobotMode::kExternal: where robot commands go, each after the observer
  // saw it and the world booked it. It must not call back into the world.
  using RobotSink = std::function<void(Millis, const controller::Command&)>;
  void set_robot_sink(RobotSink sink);
  // RobotMode::kExternal: the last reported position of a robot (nullopt:
  // none yet); answers the WorldView's robot_position. Cheap; no call back.
  using RobotLocator = std::function<std::optional<Point2>(RobotId, Millis)>;
  void set_robot_locator(RobotLocator locator);

  // The accounting so far. Before finish(): horizon() is the configured
  // horizon, open dwells and state times since the last change are not yet
  // counted, and under orders.saturation every pool order has a record.
  const SimResult& books() const;
  // With WorldOptions::time_decisions: the wall time of each
  // Controller::handle call so far, in ns, in call order (else empty).
  const std::vector<uint32_t>& decision_nanos() const;
  // Closes the books at min(now(), horizon()) (it does not advance: a caller
  // wanting the full horizon calls advance_to(horizon()) first) and returns
  // them, with result.horizon that time. The world is done: every later call
  // but now()/books() is an Error or a no-op.
  Result<SimResult> finish();

  // WorldView: exact for robots and simulated pickers, estimates for
  // external pickers. Callable between steps with now().
  Point2 robot_position(RobotId robot, Millis now) const override;
  Point2 picker_position(PickerId picker, Millis now) const override;
  double picker_distance_to(PickerId picker, SiteId site, Millis now) const override;
  Millis picker_time_to_arrival(PickerId picker, Millis now) const override;
  Millis picker_service_remaining(PickerId picker, Millis now) const override;
  double order_rate_per_hour(Millis now) const override;

  class Impl;

 private:
  explicit World(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace fleetpick::sim
