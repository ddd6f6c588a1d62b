// What every OrderStore backend shares, so that SQLite and PostgreSQL cannot
// drift apart: the options of the write path, the validation of requests, the
// submission fingerprint, the texts of states and functions, the refusal
// messages of the state machine, list_orders' query rules, and the assembly
// of StoredOrders from the joined order/line rows every backend reads.
//
// Contract:
// - Pure functions of their arguments (no I/O); the messages are the store's
//   public error texts (tests and the HTTP API quote them), so a backend must
//   use these rather than its own.
// - assemble_orders() expects rows in the column order of kOrderColumns, by
//   order id then line number; an order without lines is kept (no line rows).
#pragma once

#include <fmt/format.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fleetpick/core/time.h"
#include "fleetpick/store/order_store.h"

namespace fleetpick::store {

// The options of every store's write path (SqliteOptions and PostgresOptions
// add their database's own).
struct StoreOptions {
  size_t max_group_requests = 512;  // requests per transaction
  size_t max_queue = 8192;          // requests waiting for the committer
  Millis enqueue_timeout{2000};     // how long a caller waits for queue space
  size_t reader_connections = 4;
  // Limits of a submission (the HTTP body limit is the server's).
  size_t max_orders_per_submission = 1000;
  size_t max_lines_per_order = 1000;
  size_t max_text_bytes = 256;  // idempotency key, external id, sku

  // A group that fails as a whole (the database failed: an I/O error, a
  // lock held past busy_timeout, a lost connection) fails its callers who
  // wait, but its Ack::kQueued requests were answered "queued" and their
  // callers acted on it (a server that has packed the order): they go back
  // to the head of the queue and are tried again after a pause (50 ms,
  // doubling up to 2 s) until they commit, or fail as before once this long
  // has passed since their first failure, or the store closes. A COMMIT
  // whose answer was lost (the connection broke during it) may have
  // committed: every group writes its number in the store (the commit
  // marker), and the next group reads it back before it applies the
  // writes again, so a write that did commit is never applied twice.
  Millis background_retry_for{60'000};
  // Failures of Ack::kQueued requests (and SQLite's checkpoints), called on
  // the committer thread: it must not wait for the store (log, count, return).
  // A failure that will be retried is reported too, saying so.
  std::function<void(const StoreError&)> on_background_error;
  // Tests only: called on the committer thread inside each group's
  // transaction, before COMMIT; an error fails the whole group as a failed
  // commit would.
  std::function<StoreStatus(size_t group_requests)> before_commit_for_testing;
  // Tests only: called before each group's BEGIN; an error fails the group
  // as a BEGIN on a lost connection would.
  std::function<StoreStatus()> before_begin_for_testing;
  // Tests only: called as each group's COMMIT is sent; an error fails the
  // group as a COMMIT lost before it reached the database would (nothing
  // committed, the outcome unknown to the store).
  std::function<StoreStatus(size_t group_requests)> commit_lost_for_testing;
  // Tests only: called after each group's COMMIT succeeded; an error fails
  // the group as a COMMIT whose answer was lost would (it did commit).
  std::function<StoreStatus(size_t group_requests)> after_commit_for_testing;
};

StoreError invalid(std::string message);
StoreError no_such_order(OrderId id);
StoreError no_such_external_id(std::string_view external_id);

// A line's function is stored as orders/order.h's to_string(LineFunction)
// and read back with parse_line_function.
std::optional<OrderState> parse_order_state(std::string_view text);
std::optional<LineState> parse_line_state(std::string_view text);

// kInvalidArgument naming the field, or ok.
StoreStatus validate(const Submission& s, const StoreOptions& o);
StoreStatus validate(const std::vector<OrderEvent>& events);

// SHA-256 of the submitted content, so that a replay with the same key can be
// told apart from a different batch reusing it.
std::string fingerprint(const Submission& s);

// ---- Refusals ---------------------------------------------------------------

// An idempotency key's earlier use, as stored.
struct StoredKey {
  std::string fingerprint;
  Millis received_at{0};
  int64_t first_order_id = 0;  // its orders have consecutive ids
  int64_t order_count = 0;
};
StoreError key_reused(const Submission& s, const StoredKey& earlier);
StoreError external_id_taken(size_t index, std::string_view external_id, int64_t owner);
StoreError no_ids_left(std::string_view store_name);

// What an order and a line were when a guarded step changed nothing.
struct OrderFacts {
  std::string state;
  std::optional<int64_t> robot;
};
struct LineFacts {
  std::string state;
  int64_t quantity = 0;
  int64_t picked_quantity = 0;
};

// The database half of the state machine: each step is one guarded statement
// (its WHERE clause is the step's precondition) and, when it changed nothing,
// the facts that explain why. apply_event() holds the other half.
class EventWriter {
 public:
  virtual ~EventWriter() = default;
  // true: the step was applied (an AuditEntry always is); false: its
  // precondition did not hold. Errors are kIo.
  virtual StoreResult<bool> apply_guarded(const OrderEvent& event) = 0;
  virtual StoreResult<std::optional<OrderFacts>> order_facts(OrderId id) = 0;
  virtual StoreResult<std::optional<LineFacts>> line_facts(OrderId id, uint32_t line) = 0;
  // The open lines' numbers, "0, 1".
  virtual StoreResult<std::string> open_lines(OrderId id) = 0;
};

// Applies one event, or says why the store refuses it (kNotFound, kConflict).
StoreStatus apply_event(EventWriter& writer, const OrderEvent& event);
// Applies the events in order; a refusal names the event and that none was
// recorded (the caller rolls the request back).
StoreStatus apply_events(EventWriter& writer, const std::vector<OrderEvent>& events);

// ---- Reads ------------------------------------------------------------------

// kInvalidArgument naming "limit" or "changed_after", or the query's states
// once each, in enum order (empty: every state).
StoreResult<std::vector<OrderState>> list_states(const OrderListQuery& query);

// Adds one "state, count" row to counts; unknown states are ignored.
void add_count(OrderCounts& counts, std::string_view state, int64_t n);

// The columns every backend's order query selects, in this order.
enum OrderColumn : int {
  kColId,
  kColExternalId,
  kColKey,
  kColPriority,
  kColDue,
  kColReceivedAt,
  kColState,
  kColRobot,
  kColAssignedAt,
  kColFinishedAt,
  kColLineNo,
  kColSku,
  kColQuantity,
  kColFunction,
  kColLineState,
  kColPicked,
  kColPicker,
  kColPickedAt,
  kColShortAt,
  kColShortReason,
  kColReleaseAt,
  kColRevision,
};

// Builds the orders from rows by order id and line number. Row must offer
// int64(c), optional_int64(c) and text(c) (text of NULL: empty); next(rows)
// gives the next row or nullptr, and an error from the cursor ends the read.
template <typename Row, typename Next>
StoreResult<std::vector<StoredOrder>> assemble_orders(std::string_view store_name, Next&& next) {
  std::vector<StoredOrder> orders;
  while (const Row* row = next()) {
    const Row& q = *row;
    const auto id = static_cast<uint32_t>(q.int64(kColId));
    if (orders.empty() || orders.back().id.value != id) {
      StoredOrder o;
      o.id = OrderId{id};
      o.external_id = q.text(kColExternalId);
      o.idempotency_key = q.text(kColKey);
      o.priority = static_cast<int>(q.int64(kColPriority));
      if (auto due = q.optional_int64(kColDue)) o.due = Millis{*due};
      if (auto release = q.optional_int64(kColReleaseAt)) o.release_at = Millis{*release};
      o.received_at = Millis{q.int64(kColReceivedAt)};
      const std::string state = q.text(kColState);
      auto parsed = parse_order_state(state);
      if (!parsed) {
        return StoreError{StoreErrc::kIo,
                          fmt::format("order store {}: order {} has the unknown state '{}'",
                                      store_name, id, state)};
      }
      o.state = *parsed;
      if (auto robot = q.optional_int64(kColRobot))
        o.robot = RobotId{static_cast<uint32_t>(*robot)};
      if (auto at = q.optional_int64(kColAssignedAt)) o.assigned_at = Millis{*at};
      if (auto at = q.optional_int64(kColFinishedAt)) o.finished_at = Millis{*at};
      o.revision = q.int64(kColRevision);
      orders.push_back(std::move(o));
    }
    if (!q.optional_int64(kColLineNo)) continue;  // no lines (never stored so)
    StoredLine line;
    line.line.sku = q.text(kColSku);
    line.line.quantity = q.int64(kColQuantity);
    const std::string function = q.text(kColFunction);
    const std::string state = q.text(kColLineState);
    auto f = parse_line_function(function);
    auto ls = parse_line_state(state);
    if (!f || !ls) {
      return StoreError{StoreErrc::kIo,
                        fmt::format("order store {}: order {} line {} has the unknown function "
                                    "'{}' or state '{}'",
                                    store_name, id, q.int64(kColLineNo), function, state)};
    }
    line.line.function = *f;
    line.state = *ls;
    line.picked_quantity = q.int64(kColPicked);
    if (auto p = q.optional_int64(kColPicker)) line.picker = PickerId{static_cast<uint32_t>(*p)};
    if (auto at = q.optional_int64(kColPickedAt)) line.picked_at = Millis{*at};
    if (auto at = q.optional_int64(kColShortAt)) line.short_at = Millis{*at};
    line.short_reason = q.text(kColShortReason);
    orders.back().lines.push_back(std::move(line));
  }
  return orders;
}

}  // namespace fleetpick::store
