// The durable order store of `fleetpick serve`: what the WMS submitted, what
// became of every order and line, and who did what (audit log).
//
// Contract:
// - Durability: submit() and record(..., Ack::kDurable) return only once their
//   transaction is committed and synced to stable storage (for SQLite: the WAL
//   fsync'd, synchronous=FULL), so an acknowledged order survives a crash or a
//   power loss. Concurrent writers are group-committed: one committer thread
//   takes everything queued, applies it in one transaction, syncs once and
//   then releases every caller.
// - Atomicity: one submit() or one record() call is all or nothing. A request
//   that is refused (invalid, conflict, unknown order) fails alone; the others
//   in its group commit. A group whose commit fails fails all its callers, and
//   nothing of it is applied.
// - Idempotency: a submission is identified by its idempotency key. Sending the
//   same key with the same orders again returns the first result (same ids,
//   `replayed`), and creates nothing; the same key with different orders, or an
//   external id that an earlier submission already holds, is a kConflict.
// - Order ids are dense (0, 1, 2, ...) in acknowledgement order and never
//   reused, so they double as vector indices in the live controller.
// - Time stamps are integer milliseconds since the Unix epoch (the server maps
//   site time to wall time); never double.
// - Reads see committed data only: a get() after a durable write sees it; one
//   after record(..., Ack::kQueued) may not yet. One read call is one
//   consistent snapshot (a list_orders() page too).
// - Thread safety: every member function may be called from any thread.
//
// The order and line state machines the store enforces (the controller
// decides, the store refuses an impossible step with kConflict):
//   order: queued -> assigned (robot) -> packed; queued -> cancelled;
//          assigned -> queued (unassigned, e.g. its robot is gone on restart);
//          assigned -> cancelled (the controller allows it only while the
//          order's robot is out of service).
//   line:  open -> picked (its whole quantity, possibly over several picks)
//          open -> short; picks and shorts need an assigned order, and an
//          order is packed only when none of its lines is open.
#pragma once

#include <cstddef>
#include <cstdint>
#include <future>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/orders/order.h"

namespace fleetpick::store {

// What went wrong, so that the server can answer with the right HTTP status.
enum class StoreErrc {
  kInvalidArgument,  // the request itself is malformed (400)
  kNotFound,         // no such order or line (404)
  kConflict,         // idempotency key or external id clash, impossible transition (409)
  kUnavailable,      // queue full, store closed, database connection lost; retry later (503)
  kIo,               // the database failed: nothing of the request was applied (the
                     // server answers 503: a retry may succeed)
};
std::string_view to_string(StoreErrc code);

// message names the field, order, key or file, and what was expected.
struct StoreError {
  StoreError() = default;
  StoreError(StoreErrc code_in, std::string message_in, std::string expected_in = "")
      : code(code_in), message(std::move(message_in)), expected(std::move(expected_in)) {}
  StoreErrc code = StoreErrc::kIo;
  std::string message;
  std::string expected;  // what would have been accepted, or "" (an API's problem "expected")
  // The submission's member at fault as a JSON pointer into the batch form
  // ("/orders/1/external_id"), or "" when the error is not one member's.
  std::string field;
};

// Result<T> with an error code (core's Error carries a message only).
template <typename T>
class [[nodiscard]] StoreResult {
 public:
  StoreResult(T value) : data_(std::move(value)) {}           // NOLINT: implicit by design
  StoreResult(StoreError error) : data_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(data_); }
  explicit operator bool() const { return ok(); }

  // REQUIRES: ok().
  T& value() & { return std::get<T>(data_); }
  const T& value() const& { return std::get<T>(data_); }
  T&& value() && { return std::get<T>(std::move(data_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  // REQUIRES: !ok().
  const StoreError& error() const { return std::get<StoreError>(data_); }

 private:
  std::variant<T, StoreError> data_;
};

class [[nodiscard]] StoreStatus {
 public:
  StoreStatus() = default;
  StoreStatus(StoreError error) : error_(std::move(error)), ok_(false) {}  // NOLINT
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const StoreError& error() const { return error_; }

 private:
  StoreError error_;
  bool ok_ = true;
};

// ---- Submission -----------------------------------------------------------

struct NewOrder {
  std::string external_id;    // the WMS's order number; unique in the store
  int priority = 0;           // higher first
  std::optional<Millis> due;  // since the Unix epoch; none = no due time
  // Not before (since the Unix epoch): the order is held, queued, until
  // then; none = at once.
  std::optional<Millis> release_at;
  std::vector<OrderLine> lines;  // at least one; sku non-empty, quantity > 0
};

struct Submission {
  std::string idempotency_key;   // non-empty; chosen by the WMS
  Millis received_at{0};         // since the Unix epoch
  std::vector<NewOrder> orders;  // at least one
};

struct SubmittedOrder {
  OrderId id;
  std::string external_id;
  bool created = false;  // false: it already existed (a replayed submission)
};

struct SubmitResult {
  std::vector<SubmittedOrder> orders;  // in submission order
  bool replayed = false;               // the key was seen before; nothing was created
  Millis received_at{0};               // of the first submission with this key
};

// ---- State changes ----------------------------------------------------------

// Lines are addressed by their index in the order's submitted lines (0-based).
struct OrderAssigned {
  OrderId order;
  RobotId robot;
  Millis at{0};
};
// Back to the queue (e.g. its robot is gone after a restart); picked and short
// lines stay so.
struct OrderUnassigned {
  OrderId order;
  Millis at{0};
};
struct LinePicked {
  OrderId order;
  uint32_t line = 0;
  PickerId picker;
  int64_t quantity = 0;  // > 0; the picks of a line add up to at most its quantity
  Millis at{0};
};
struct LineShort {
  OrderId order;
  uint32_t line = 0;
  std::optional<PickerId> picker;
  std::string reason;  // non-empty
  Millis at{0};
};
struct OrderPacked {
  OrderId order;
  Millis at{0};
};
// Cancelling an order keeps its robot only if a unit of it was picked: the
// units are in that robot's totes until it unloads them.
struct OrderCancelled {
  OrderId order;
  Millis at{0};
};
// The robot of a cancelled order unloaded its units at packing: the order
// has no robot any more. Refused unless it is cancelled and has a robot.
struct CancelledUnitsUnloaded {
  OrderId order;
  Millis at{0};
};
struct PriorityChanged {
  OrderId order;
  int priority = 0;
  Millis at{0};
};
struct DueChanged {
  OrderId order;
  std::optional<Millis> due;
  Millis at{0};
};
// An admin action; recorded in the same call as the change it caused, it
// commits or fails with it.
struct AuditEntry {
  Millis at{0};
  std::string actor;   // who (a token's name, never the token); non-empty
  std::string action;  // what, e.g. "cancel"; non-empty
  std::string target;  // e.g. "order 17"
  std::string detail;  // free text, e.g. the request body
};

using OrderEvent =
    std::variant<OrderAssigned, OrderUnassigned, LinePicked, LineShort, OrderPacked, OrderCancelled,
                 CancelledUnitsUnloaded, PriorityChanged, DueChanged, AuditEntry>;

// kDurable: return once committed and synced, with the request's own outcome.
// kQueued: fire and forget; return once queued (errors: queue full, closed);
// a later failure goes to StoreOptions::on_background_error and the stats.
enum class Ack { kDurable, kQueued };

// ---- Reads ----------------------------------------------------------------

enum class OrderState { kQueued, kAssigned, kPacked, kCancelled };
enum class LineState { kOpen, kPicked, kShort };
std::string_view to_string(OrderState state);
std::string_view to_string(LineState state);

struct StoredLine {
  OrderLine line;  // as submitted
  LineState state = LineState::kOpen;
  int64_t picked_quantity = 0;
  std::optional<PickerId> picker;   // of the last pick or the short report
  std::optional<Millis> picked_at;  // of the last pick
  std::optional<Millis> short_at;
  std::string short_reason;
};

struct StoredOrder {
  OrderId id;
  std::string external_id;
  std::string idempotency_key;
  int priority = 0;
  std::optional<Millis> due;
  std::optional<Millis> release_at;  // NewOrder::release_at
  Millis received_at{0};
  OrderState state = OrderState::kQueued;
  // While assigned; once cancelled, the robot whose totes still hold units
  // of it, until CancelledUnitsUnloaded (none if nothing was picked).
  std::optional<RobotId> robot;
  std::optional<Millis> assigned_at;  // while assigned
  std::optional<Millis> finished_at;  // packed or cancelled
  std::vector<StoredLine> lines;      // in submitted order
  // The number of its last change (submission, state, line, priority, due),
  // unique over the store: each committed change takes the next number, so
  // revisions rise in commit order (list_orders' changed_after).
  int64_t revision = 0;
};

// A page of list_orders(): the orders above `after`, by ascending id; or,
// with changed_after, the orders whose revision is above it, by ascending
// revision (the change feed: an order shows again after each change).
inline constexpr size_t kMaxListOrders = 10'000;
struct OrderListQuery {
  std::optional<OrderId> after;          // ids greater than this; none: from the first order
  size_t limit = 100;                    // at most this many orders; 1..kMaxListOrders
  std::vector<OrderState> states;        // only orders in one of these; empty: every state
  std::optional<int64_t> changed_after;  // >= 0; excludes `after`
  // With changed_after: only revisions up to this one (a bounded range of
  // the revision index; >= 0). None: no bound.
  std::optional<int64_t> changed_through;
};

struct AuditRecord {
  int64_t sequence = 0;  // increasing
  AuditEntry entry;
};

struct OrderCounts {
  int64_t queued = 0, assigned = 0, packed = 0, cancelled = 0;
  int64_t total() const { return queued + assigned + packed + cancelled; }
};

struct StoreStats {
  uint64_t transactions = 0;         // committed groups
  uint64_t failed_transactions = 0;  // groups whose commit failed
  uint64_t requests = 0;             // submit/record calls committed (incl. refused ones)
  uint64_t orders_created = 0;
  uint64_t largest_group = 0;        // requests in the largest group so far
  uint64_t background_failures = 0;  // Ack::kQueued requests that failed
  // Ack::kQueued requests put back in the queue after their group failed
  // (StoreOptions::background_retry_for), once per attempt.
  uint64_t background_retries = 0;
  uint64_t checkpoints = 0;   // WAL checkpoints (writers wait for them)
  Millis checkpoint_time{0};  // spent in them, in total
  Millis longest_checkpoint{0};
  // PostgreSQL's writer connection (SQLite's stay 0): losses found, new
  // connections opened after one, attempts that failed (server still down,
  // the one-writer lock taken by someone else).
  uint64_t connection_losses = 0;
  uint64_t reconnects = 0;
  uint64_t reconnect_failures = 0;
  size_t queue_depth = 0;
};

class OrderStore {
 public:
  virtual ~OrderStore() = default;

  // Queues a submission; the future is ready once it is durable (or refused).
  // Validation errors (kInvalidArgument) are ready at once.
  virtual std::future<StoreResult<SubmitResult>> submit_async(Submission submission) = 0;
  StoreResult<SubmitResult> submit(Submission submission) {
    return submit_async(std::move(submission)).get();
  }

  // Applies the events in order, atomically.
  virtual StoreStatus record(std::vector<OrderEvent> events, Ack ack = Ack::kDurable) = 0;
  StoreStatus record(OrderEvent event, Ack ack = Ack::kDurable) {
    std::vector<OrderEvent> events;
    events.push_back(std::move(event));
    return record(std::move(events), ack);
  }

  // Returns once everything queued before the call is durable.
  virtual StoreStatus flush() = 0;

  virtual StoreResult<StoredOrder> get(OrderId id) = 0;
  virtual StoreResult<StoredOrder> find_order(std::string_view external_id) = 0;
  // Every order queued or assigned, and every cancelled one that still has
  // a robot (units of it in that robot's totes), by id, with each line's
  // state: what a restarted server re-queues, re-syncs with its robot, or
  // has unloaded. Indexed: the cost is that of these orders, not of the
  // history.
  virtual StoreResult<std::vector<StoredOrder>> load_unfinished() = 0;
  // The first query.limit orders with ids above query.after in one of
  // query.states, by ascending id, with their lines; fewer only when no more
  // match. With query.changed_after, those with a revision above it, by
  // ascending revision. kInvalidArgument (naming the field) for a limit
  // outside 1..kMaxListOrders, a negative changed_after, or both cursors.
  // Indexed for every state, for queued-or-assigned, and for no state
  // filter (by revision: for one state and for none); other sets of states
  // scan from the cursor.
  virtual StoreResult<std::vector<StoredOrder>> list_orders(const OrderListQuery& query) = 0;
  // The revision of the newest change (0: no order yet); one lookup of the
  // revision index. Every change at or below it is committed and readable.
  virtual StoreResult<int64_t> latest_revision() = 0;
  // The newest `limit` entries, newest first.
  virtual StoreResult<std::vector<AuditRecord>> audit_log(size_t limit) = 0;
  // The newest entry with this action (nullopt: none): how a restarted
  // server finds the last live change of a setting. One lookup of an index
  // of the log by action.
  virtual StoreResult<std::optional<AuditRecord>> last_audit(std::string_view action) = 0;
  // Scans every order (O(all orders ever)): for tests and occasional checks,
  // not for every metrics scrape.
  virtual StoreResult<OrderCounts> count_orders() = 0;
  virtual StoreStats stats() const = 0;

  // Commits what is queued, stops the threads and closes the database. Later
  // calls fail with kUnavailable. Idempotent; the destructor calls it.
  virtual void close() = 0;
};

}  // namespace fleetpick::store
