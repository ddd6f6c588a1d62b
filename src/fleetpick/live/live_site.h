// The live site: `fleetpick serve`'s runtime. It joins the one controller
// (controller/), a world that carries out its commands (sim::World: simulated
// robots, and simulated pickers or people using the picker API), the durable
// order store (store/) and the event stream, on the site clock (site_clock.h),
// and offers all of it to the HTTP layer as a server::SiteService.
//
// Threads: the world and the controller are single-threaded, so one mutex
// guards both. The site's own thread (start()) advances the world to the
// site clock, sleeping until the next world event is due or something wakes
// it; every API call takes the mutex, first advances the world to the site
// clock itself (so that nobody sees a stale site), then acts. Store writes
// for what happened (assignments, picks, packing) are queued to the store's
// group commit without waiting; order intake waits for durability before it
// touches the controller, so a 201 always means committed.
//
// Recovery: start() loads every acknowledged order not packed or cancelled
// from the store. Simulated robots do not survive a restart (they start at
// induction again), so an order that was on a robot goes back to the queue
// with its picked and short lines kept (docs/server.md, "Recovery").
//
// Robots: simulated by the world (the default), or a real fleet behind a
// RobotAdapter (LiveOptions::adapter; robot_adapter.h): the world then runs
// sim::RobotMode::kExternal, robot commands go to adapter->apply(), and the
// site's thread polls the adapter whenever it wakes (the adapter's notify,
// its next_report_time(), or anything else) and submits what it reports;
// robots it lists out_of_service() become RobotOutOfService, whose re-queued
// orders are written to the store as unassigned (assigned again when another
// robot takes them). Pausing a robot is forwarded to the adapter.
//
// Line ids: the API's LineId is the controller's, valid for the life of one
// server process; after a restart, the open lines of recovered orders get new
// ids. Orders finished before the restart are answered from the store.
#pragma once

#include <spdlog/spdlog.h>

#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "fleetpick/core/chunked_table.h"
#include "fleetpick/live/robot_adapter.h"
#include "fleetpick/live/site_clock.h"
#include "fleetpick/server/decisions.h"
#include "fleetpick/server/event_hub.h"
#include "fleetpick/server/log.h"
#include "fleetpick/server/site_service.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/sim/simulator.h"
#include "fleetpick/sim/world.h"
#include "fleetpick/site/site_model.h"
#include "fleetpick/store/order_store.h"

namespace fleetpick::live {

struct LiveOptions {
  double speed = 1.0;  // site clock rate (SiteClock)
  sim::PickerMode pickers = sim::PickerMode::kSimulated;
  // Feed the scenario's own order stream (Poisson or CSV) through the same
  // intake as API orders (store first, then the controller), so that a new
  // user sees a living site with no WMS attached. Off: only API orders.
  bool demo_orders = true;
  // Stop by itself once the site clock reaches this (nullopt: run until
  // stop()).
  std::optional<Millis> duration;
  // A snapshot event (KPIs, robots, pickers) at this wall-clock interval.
  Millis snapshot_interval{500};
  server::EventHubLimits hub;
  // How often a thread of the site's hands the orders finished since to
  // retire_finished() (wall time; at least 1 s).
  Millis retire_interval{10'000};
  // A real fleet (nullptr: the world simulates the robots). Its
  // robot_count() must be the scenario's robots.count.
  std::unique_ptr<RobotAdapter> adapter;
};

class LiveSite final : public server::SiteService {
 public:
  // `scenario` and `site` must outlive the LiveSite. Errors name the
  // scenario key or store problem.
  static Result<std::unique_ptr<LiveSite>> create(const sim::Scenario& scenario,
                                                  const SiteModel& site,
                                                  std::unique_ptr<store::OrderStore> store,
                                                  LiveOptions options, spdlog::logger& logger);
  ~LiveSite() override;

  // Recovers unfinished orders from the store, then starts the site's
  // thread (and the demo order feed). Returns the number of orders recovered.
  Result<size_t> start();
  // Stops the threads and flushes the store. Idempotent.
  void stop();
  // Blocks until options.duration is reached (true) or stop() is called
  // (false).
  bool wait_until_done();
  // The world's books so far, closed at the current site time: what
  // `fleetpick simulate` writes, for the same output files. REQUIRES:
  // stop() was called.
  Result<sim::SimResult> finish();

  // Forgets the orders finished (packed, or cancelled with no unit left in
  // a totes) since the last call, once the store has made what finished
  // them durable (it flushes first, without the site's lock): the
  // controller's records and the site's own (due, release and receive
  // times, line addresses) are freed, and their views come from the store,
  // as for orders finished before a restart, with the same content but no
  // line ids. So the memory these hold follows the open orders, not the
  // history. A thread of the site's calls it every retire_interval; returns the
  // orders forgotten. A cancelled order whose units are still in a robot's
  // totes waits for the unload; one the store does not have finished (a
  // write it lost) stays in memory, as its view would otherwise go back.
  size_t retire_finished();

  server::EventHub& hub() { return hub_; }
  const SiteClock& clock() const { return clock_; }

  // ---- SiteService ----
  server::SiteInfo site() override;
  server::Health health() override;
  server::ServiceResult<server::SubmitReply> submit_orders(const server::SubmitOrders& request,
                                                           const server::Caller& caller) override;
  server::ServiceResult<server::OrderView> order(OrderId id) override;
  server::ServiceResult<server::OrderPage> list_orders(const server::OrderQuery& query) override;
  server::ServiceResult<server::OrderView> cancel_order(OrderId id,
                                                        const server::Caller& caller) override;
  server::ServiceResult<server::OrderView> update_order(OrderId id,
                                                        const server::OrderUpdate& update,
                                                        const server::Caller& caller) override;
  server::ServiceResult<server::PickerSession> log_in(const server::LogIn& request,
                                                      const server::Caller& caller) override;
  server::ServiceResult<server::Done> log_out(PickerId picker,
                                              const server::Caller& caller) override;
  server::ServiceResult<server::NextTask> next_task(PickerId picker,
                                                    const server::Caller& caller) override;
  server::ServiceResult<server::PickReceipt> confirm_pick(const server::PickConfirmation& pick,
                                                          const server::Caller& caller) override;
  server::ServiceResult<server::PickReceipt> report_short(const server::ShortReport& report,
                                                          const server::Caller& caller) override;
  std::vector<server::RobotView> robots() override;
  server::ServiceResult<server::RobotView> robot(RobotId id) override;
  std::vector<server::PickerView> pickers() override;
  server::ServiceResult<server::PickerView> picker(PickerId id) override;
  server::ServiceResult<std::vector<server::VisitView>> visits(
      const server::VisitQuery& query) override;
  server::Kpis kpis() override;
  server::KpiHistory kpi_history() override;
  server::ServiceResult<server::RobotView> set_robot_paused(RobotId id, bool paused,
                                                            const server::Caller& caller) override;
  server::ServiceResult<server::PickerView> set_picker_zone(PickerId id, std::optional<ZoneId> zone,
                                                            const server::Caller& caller) override;
  server::DwellSettings dwell_settings() override;
  server::ServiceResult<server::DwellSettings> update_dwell_settings(
      const server::DwellSettingsPatch& patch, const server::Caller& caller) override;
  server::ServiceResult<std::unique_ptr<server::EventSubscription>> subscribe(
      const server::EventFilter& filter, std::optional<uint64_t> resume_after) override;
  std::vector<server::Gauge> gauges() override;

 private:
  LiveSite(const sim::Scenario& scenario, const SiteModel& site,
           std::unique_ptr<store::OrderStore> store, LiveOptions options, SiteClock clock,
           spdlog::logger& logger);

  // Where a controller line comes from in the store: (order, submitted index).
  struct StoreLine {
    OrderId order;
    uint32_t index = 0;
  };

  // REQUIRES: mu_ held.
  void catch_up();  // advance the world to the site clock
  void observe(Millis at, const controller::Event* event, const controller::Command* command);
  // Hands an acknowledged order to the world; `for_robot`: that robot's
  // alone (a restart: units of it are in the robot's totes).
  Status admit(const store::StoredOrder& order, std::optional<RobotId> for_robot = std::nullopt);
  // admit() now, or hold it until its release time (NewOrder::release_at).
  Status hold_or_admit(const store::StoredOrder& order,
                       std::optional<RobotId> for_robot = std::nullopt);
  // Admits every held order released at or before `until`, each at its
  // release time.
  void release_held(Millis until);
  server::OrderView order_view(const store::StoredOrder& stored) const;
  // The controller's view of an order it holds with all its lines (not a
  // partly served recovered order: order_view() merges those with the
  // store), without the reasons of short lines; nullopt otherwise.
  std::optional<server::OrderView> controller_view(OrderId id) const;
  server::RobotView robot_view(RobotId id) const;
  // The state the API shows robot `id` in, whose controller state is
  // `controller_state` and whose vehicle reports `vehicle`, and whether it is
  // paused: robot_view's, and the robots gauge's.
  struct ShownState {
    server::RobotState state = server::RobotState::kIdle;
    bool paused = false;
  };
  ShownState shown_state(RobotId id, controller::RobotState controller_state,
                         const std::optional<server::VehicleLink>& vehicle) const;
  server::PickerView picker_view(PickerId id) const;
  server::Location location_of(SiteId site) const;
  server::Kpis kpis_locked() const;
  std::optional<server::PickTask> task_of(PickerId picker) const;
  // The last live change of the dwell settings (PATCH /v1/settings/dwell),
  // from the store's audit log, applied over the scenario's: a restart keeps
  // what the supervisor set. An Error if the store fails or the world
  // refuses the settings.
  Status restore_dwell_settings();
  static constexpr std::string_view kDwellSettingsAction = "update_dwell_settings";
  // Every log-in, log-out and zone change of a person is audited with who
  // is logged in after it (JSON detail, "logged_in": picker index and zone):
  // a restart logs them in again from the newest such entry, so the tablets
  // carry on rather than every picker having to log in again. An Error only
  // if the store fails; an entry this version cannot read, or pickers the
  // site no longer has, are logged and left out.
  Status restore_picker_sessions();
  // Every pause and resume is audited with the robots paused after it (JSON
  // detail, "paused": labels): a restart pauses them again, so a robot the
  // supervisor stopped stays stopped. A robot its fleet cannot pause at the
  // start (a vehicle not online yet) is logged and left running; an Error
  // only if the store fails.
  Status restore_robot_pauses();
  std::string robot_pauses_detail() const;
  static constexpr std::string_view kPauseAction = "pause_robot";
  static constexpr std::string_view kResumeAction = "resume_robot";
  static constexpr std::string_view kLogInAction = "picker_log_in";
  static constexpr std::string_view kLogOutAction = "picker_log_out";
  static constexpr std::string_view kPickerZoneAction = "set_picker_zone";
  // The audit detail of a session change (REQUIRES: mu_ held).
  std::string picker_sessions_detail(std::optional<ZoneId> zone) const;
  // The answer to a confirmed or short line: its order's state and what is
  // left of the picker's stop (`task`: the stop's task before the line).
  server::PickReceipt receipt_for(const controller::Task& task, LineId line, OrderId order,
                                  server::LineState state) const;
  server::ServiceResult<controller::Task> current_task(PickerId picker, LineId line) const;
  // A picker's answer is sent once what the pick wrote is durable, as an
  // order's 201 is: the units are in a tote, and a crash must not send
  // someone to pick them again. Unlocks `lock` (mu_) to wait for the
  // store's group commit; the 503 if the store fails, naming the line.
  server::ServiceResult<server::PickReceipt> durable(server::PickReceipt receipt,
                                                     std::unique_lock<std::mutex>& lock);
  // A picker token bound to one picker (Caller::picker) may act only for
  // it: the 403 for any other picker of the site, else nothing.
  std::optional<server::ServiceError> refuse_other_picker(const server::Caller& caller,
                                                          PickerId picker) const;
  void persist(store::OrderEvent event);
  // Submits what the adapter reported (REQUIRES: mu_ held, an adapter).
  void pump_adapter();

  void site_thread();
  void demo_feed_thread();
  void retire_thread();  // retire_finished() every retire_interval

  const sim::Scenario& scenario_;
  const SiteModel& site_;
  std::unique_ptr<store::OrderStore> store_;
  LiveOptions options_;
  SiteClock clock_;
  spdlog::logger& logger_;
  server::EventHub hub_;
  server::DecisionRecorder recorder_;

  mutable std::mutex mu_;
  std::condition_variable wake_;
  std::unique_ptr<sim::World> world_;
  bool stopping_ = false, done_ = false, finished_ = false;
  std::vector<std::string> robot_labels_, picker_labels_;
  // Each robot's state in the last snapshot, for its robot_state events.
  std::vector<server::RobotState> snapshot_robot_states_;
  // GET /v1/kpis/history: a snapshot's KPIs every kKpiSampleInterval of site
  // time, the last hour of them (720 at most).
  std::deque<server::Kpis> kpi_history_;
  Millis next_kpi_sample_{0};
  std::vector<std::string> site_bay_;  // per site: the first bin's bay, "" if none
  std::vector<int> site_bay_number_;
  // Per controller LineId: its store address (released when its order is
  // retired).
  ChunkedTable<StoreLine, 12> store_line_;
  // Orders finished since the last retire_finished(), to be forgotten.
  std::vector<OrderId> to_forget_;
  // An order the controller never had (cancelled while held, packed at a
  // restart with nothing left): its own records go now.
  void pass_over(OrderId order);
  // The site's own records of an order it holds no more (REQUIRES: mu_
  // held): its receive, release and due times, its line map, its shorts
  // before the start.
  void drop_order_records(OrderId order);
  // Its store address while its order is held (REQUIRES: mu_ held).
  const StoreLine* store_line_of(LineId line) const;
  uint64_t orders_retired_ = 0;
  // Per order: the controller LineId of each submitted line, if the
  // controller has it (recovered orders only have their open lines).
  std::unordered_map<uint32_t, std::vector<std::optional<LineId>>> controller_lines_;
  // Lines reported short, and the units they lacked.
  struct ShortCount {
    int lines = 0;
    int64_t units = 0;
  };
  static ShortCount short_count(const store::StoredOrder& order);
  static ShortCount short_count(const controller::OrderView& order);
  // Per recovered order with lines short before the start (the controller
  // has only its open lines): what its packed event adds to the
  // controller's count.
  std::unordered_map<uint32_t, ShortCount> short_before_start_;
  // The count of an order being packed or cancelled (REQUIRES: mu_ held):
  // the controller's view's, plus its lines short before the start, whose
  // entry it drops.
  ShortCount finished_short_count(const controller::OrderView& order);
  // Acknowledged orders waiting for their release time: by site time (then
  // submission order), and by id (a cancel erases it here only).
  std::multimap<Millis, OrderId> held_by_time_;
  std::unordered_map<uint32_t, store::StoredOrder> held_;
  // The release time (epoch ms) of every admitted order that had one: the
  // controller does not keep it, and the order's view shows it throughout.
  std::unordered_map<uint32_t, Millis> release_at_;
  // The due time (epoch ms) of every admitted order that has one, as the
  // WMS gave it: the controller's is clamped to the site's start.
  std::unordered_map<uint32_t, Millis> due_;
  // Orders a restart left assigned in the store to the robot that holds
  // units of them: that robot's next order set takes them again, with no
  // new OrderAssigned (the store has it), and a further restart still finds
  // their robot.
  std::unordered_set<uint32_t> assigned_in_store_;
  // The external ids of cancelled orders a restart found units of on a
  // robot (the controller does not know those orders), for the audit entry
  // of their unload.
  std::unordered_map<uint32_t, std::string> cancelled_aboard_ids_;
  // When the store received each order (epoch ms), by dense order id: the
  // controller's own time is its admission (a held order's release, or the
  // server's start for a recovered one), not what the WMS was told.
  ChunkedTable<Millis, 12> received_at_;
  std::vector<bool> people_logged_in_;
  std::vector<std::optional<ZoneId>> people_zone_;
  std::vector<bool> robot_paused_;  // by an operator, through the adapter
  // The world's visits by robot (indices into books().visits, ascending),
  // up to visits_indexed_: GET /v1/visits?robot= reads its page from here,
  // not from a scan of every visit (REQUIRES: mu_ held).
  std::vector<std::vector<uint32_t>> visits_of_robot_;
  size_t visits_indexed_ = 0;
  uint64_t refused_events_ = 0;
  Status world_failure_;

  std::thread site_thread_, demo_thread_, retire_thread_;
  std::condition_variable retire_wake_;  // stop()
};

}  // namespace fleetpick::live
