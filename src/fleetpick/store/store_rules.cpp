// The DB-independent rules of the order stores (store_rules.h).
#include "fleetpick/store/store_rules.h"

#include <fmt/format.h>

#include <limits>
#include <type_traits>
#include <unordered_set>
#include <variant>

#include "fleetpick/core/sha256.h"
#include "fleetpick/core/time.h"

namespace fleetpick::store {

std::optional<OrderState> parse_order_state(std::string_view text) {
  for (auto s :
       {OrderState::kQueued, OrderState::kAssigned, OrderState::kPacked, OrderState::kCancelled}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

std::optional<LineState> parse_line_state(std::string_view text) {
  for (auto s : {LineState::kOpen, LineState::kPicked, LineState::kShort}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

StoreError invalid(std::string message) {
  return StoreError{StoreErrc::kInvalidArgument, std::move(message)};
}

// The submitted content, so that a replay with the same key can be told
// apart from a different batch reusing it. Length-prefixed: no separator can
// make two batches collide.
std::string fingerprint(const Submission& s) {
  std::string canonical;
  auto text = [&](std::string_view t) {
    canonical += std::to_string(t.size());
    canonical += ':';
    canonical += t;
  };
  auto number = [&](int64_t n) {
    canonical += std::to_string(n);
    canonical += ';';
  };
  number(static_cast<int64_t>(s.orders.size()));
  for (const auto& o : s.orders) {
    text(o.external_id);
    number(o.priority);
    if (o.due) {
      number(o.due->count());
    } else {
      canonical += "-;";
    }
    // Only when given: submissions from before release times keep their
    // fingerprints.
    if (o.release_at) {
      canonical += "r";
      number(o.release_at->count());
    }
    number(static_cast<int64_t>(o.lines.size()));
    for (const auto& l : o.lines) {
      text(l.sku);
      number(l.quantity);
      text(fleetpick::to_string(l.function));
    }
  }
  return sha256_hex(canonical);
}

namespace {

// What is wrong with a text field, or nullopt. The field's name is only
// formatted on failure: validation runs for every order on the hot path.
std::optional<std::string> text_problem(std::string_view value, size_t max_bytes) {
  if (value.empty()) return "expected a non-empty string";
  if (value.size() > max_bytes) {
    return fmt::format("expected at most {} bytes, got {}", max_bytes, value.size());
  }
  return std::nullopt;
}

}  // namespace

StoreStatus validate(const Submission& s, const StoreOptions& o) {
  if (auto p = text_problem(s.idempotency_key, o.max_text_bytes)) {
    return invalid("idempotency_key: " + *p);
  }
  if (s.orders.empty()) return invalid("orders: expected at least one order");
  if (s.orders.size() > o.max_orders_per_submission) {
    return invalid(fmt::format("orders: expected at most {} orders per submission, got {}",
                               o.max_orders_per_submission, s.orders.size()));
  }
  std::unordered_set<std::string_view> seen;
  for (size_t i = 0; i < s.orders.size(); ++i) {
    const NewOrder& order = s.orders[i];
    if (auto p = text_problem(order.external_id, o.max_text_bytes)) {
      return invalid(fmt::format("orders[{}].external_id: {}", i, *p));
    }
    if (!seen.insert(order.external_id).second) {
      return invalid(fmt::format("orders[{}].external_id: '{}' appears twice in this submission", i,
                                 order.external_id));
    }
    if (order.due && order.due->count() < 0) {
      return invalid(
          fmt::format("orders[{}].due: expected a time at or after the Unix epoch, got {} ms", i,
                      order.due->count()));
    }
    if (order.release_at && order.release_at->count() < 0) {
      return invalid(fmt::format(
          "orders[{}].release_at: expected a time at or after the Unix epoch, got {} ms", i,
          order.release_at->count()));
    }
    if (order.lines.empty()) {
      return invalid(fmt::format("orders[{}].lines: expected at least one line", i));
    }
    if (order.lines.size() > o.max_lines_per_order) {
      return invalid(fmt::format("orders[{}].lines: expected at most {} lines, got {}", i,
                                 o.max_lines_per_order, order.lines.size()));
    }
    for (size_t j = 0; j < order.lines.size(); ++j) {
      const OrderLine& line = order.lines[j];
      if (auto p = text_problem(line.sku, o.max_text_bytes)) {
        return invalid(fmt::format("orders[{}].lines[{}].sku: {}", i, j, *p));
      }
      if (line.quantity <= 0) {
        return invalid(
            fmt::format("orders[{}].lines[{}].quantity: expected a positive integer, "
                        "got {}",
                        i, j, line.quantity));
      }
    }
  }
  return {};
}

StoreStatus validate(const std::vector<OrderEvent>& events) {
  if (events.empty()) return invalid("events: expected at least one event");
  for (size_t i = 0; i < events.size(); ++i) {
    if (const auto* p = std::get_if<LinePicked>(&events[i]); p && p->quantity <= 0) {
      return invalid(
          fmt::format("events[{}].quantity: expected a positive integer, got {}", i, p->quantity));
    }
    if (const auto* s = std::get_if<LineShort>(&events[i]); s && s->reason.empty()) {
      return invalid(
          fmt::format("events[{}].reason: expected a non-empty reason for the short pick", i));
    }
    if (const auto* a = std::get_if<AuditEntry>(&events[i])) {
      if (a->actor.empty()) return invalid(fmt::format("events[{}].actor: expected who acted", i));
      if (a->action.empty()) {
        return invalid(fmt::format("events[{}].action: expected what was done", i));
      }
    }
  }
  return {};
}

StoreError no_such_order(OrderId id) {
  return StoreError{StoreErrc::kNotFound, fmt::format("order {}: no such order", id.value)};
}

StoreError no_such_external_id(std::string_view external_id) {
  return StoreError{StoreErrc::kNotFound,
                    fmt::format("external id '{}': no such order", external_id)};
}

StoreError key_reused(const Submission& s, const StoredKey& earlier) {
  return StoreError{
      StoreErrc::kConflict,
      fmt::format("idempotency_key '{}': already used at {} for a different batch of "
                  "orders; a resubmission must repeat the orders exactly, new orders need "
                  "a new key",
                  s.idempotency_key, format_utc_timestamp(earlier.received_at)),
      "the orders first submitted with this key, or a new key"};
}

// The other submission's idempotency key is not named: it is that caller's
// retry token, and the order id is enough to look the order up.
StoreError external_id_taken(size_t index, std::string_view external_id, int64_t owner) {
  StoreError error{StoreErrc::kConflict,
                   fmt::format("orders[{}].external_id: '{}' already exists as order {}; "
                               "nothing of this submission was stored",
                               index, external_id, owner),
                   "an external_id no other order has"};
  error.field = fmt::format("/orders/{}/external_id", index);
  return error;
}

StoreError no_ids_left(std::string_view store_name) {
  return StoreError{StoreErrc::kUnavailable,
                    fmt::format("order store {}: no order ids left (the last is {})", store_name,
                                std::numeric_limits<uint32_t>::max())};
}

namespace {

StoreError order_refusal(EventWriter& w, OrderId id, std::string_view action,
                         std::string_view expected) {
  auto facts = w.order_facts(id);
  if (!facts) return facts.error();
  if (!*facts) return no_such_order(id);
  std::string state = (*facts)->state;
  if ((*facts)->robot && state == "assigned")
    state += fmt::format(" to robot {}", *(*facts)->robot);
  return StoreError{StoreErrc::kConflict, fmt::format("order {} is {}: cannot {} (expected {})",
                                                      id.value, state, action, expected)};
}

StoreError line_refusal(EventWriter& w, OrderId id, uint32_t line, std::string_view action,
                        std::optional<int64_t> adding) {
  auto order = w.order_facts(id);
  if (!order) return order.error();
  if (!*order) return no_such_order(id);
  if ((*order)->state != "assigned") {
    return StoreError{StoreErrc::kConflict,
                      fmt::format("order {} is {}: cannot {} line {} (expected an order on a "
                                  "robot)",
                                  id.value, (*order)->state, action, line)};
  }
  auto facts = w.line_facts(id, line);
  if (!facts) return facts.error();
  if (!*facts) {
    return StoreError{StoreErrc::kNotFound,
                      fmt::format("order {} line {}: no such line", id.value, line)};
  }
  const LineFacts& l = **facts;
  if (l.state != "open") {
    return StoreError{StoreErrc::kConflict, fmt::format("order {} line {} is {}: cannot {} it "
                                                        "(expected an open line)",
                                                        id.value, line, l.state, action)};
  }
  return StoreError{StoreErrc::kConflict,
                    fmt::format("order {} line {}: picking {} more would exceed its quantity {} "
                                "({} already picked)",
                                id.value, line, adding.value_or(0), l.quantity, l.picked_quantity)};
}

StoreError pack_refusal(EventWriter& w, OrderId id) {
  auto facts = w.order_facts(id);
  if (!facts) return facts.error();
  if (!*facts || (*facts)->state != "assigned") {
    return order_refusal(w, id, "pack it", "an order on a robot");
  }
  auto open = w.open_lines(id);
  if (!open) return open.error();
  return StoreError{StoreErrc::kConflict,
                    fmt::format("order {}: cannot pack it, lines {} are still open "
                                "(expected every line picked or short)",
                                id.value, *open)};
}

StoreError unload_refusal(EventWriter& w, OrderId id) {
  auto facts = w.order_facts(id);
  if (!facts) return facts.error();
  if (!*facts) return no_such_order(id);
  if ((*facts)->state == "cancelled")
    return StoreError{StoreErrc::kConflict,
                      fmt::format("order {} is cancelled with no robot holding units of it: "
                                  "nothing to unload (expected a cancelled order with a robot)",
                                  id.value)};
  return order_refusal(w, id, "unload it as cancelled", "a cancelled order with a robot");
}

}  // namespace

StoreStatus apply_event(EventWriter& writer, const OrderEvent& event) {
  auto applied = writer.apply_guarded(event);
  if (!applied) return applied.error();
  if (*applied) return {};
  return std::visit(
      [&](const auto& e) -> StoreStatus {
        using E = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<E, OrderAssigned>) {
          return order_refusal(writer, e.order, fmt::format("assign it to robot {}", e.robot.value),
                               "a queued order");
        } else if constexpr (std::is_same_v<E, OrderUnassigned>) {
          return order_refusal(writer, e.order, "return it to the queue", "an order on a robot");
        } else if constexpr (std::is_same_v<E, LinePicked>) {
          return line_refusal(writer, e.order, e.line, "pick", e.quantity);
        } else if constexpr (std::is_same_v<E, LineShort>) {
          return line_refusal(writer, e.order, e.line, "report short", std::nullopt);
        } else if constexpr (std::is_same_v<E, OrderPacked>) {
          return pack_refusal(writer, e.order);
        } else if constexpr (std::is_same_v<E, OrderCancelled>) {
          return order_refusal(writer, e.order, "cancel it", "an unfinished order");
        } else if constexpr (std::is_same_v<E, CancelledUnitsUnloaded>) {
          return unload_refusal(writer, e.order);
        } else if constexpr (std::is_same_v<E, PriorityChanged>) {
          return order_refusal(writer, e.order, "change its priority", "an unfinished order");
        } else if constexpr (std::is_same_v<E, DueChanged>) {
          return order_refusal(writer, e.order, "change its due time", "an unfinished order");
        } else {
          static_assert(std::is_same_v<E, AuditEntry>);
          return {};  // an insert: applied or an error
        }
      },
      event);
}

StoreStatus apply_events(EventWriter& writer, const std::vector<OrderEvent>& events) {
  for (size_t i = 0; i < events.size(); ++i) {
    if (auto st = apply_event(writer, events[i]); !st) {
      if (events.size() == 1 || st.error().code == StoreErrc::kIo) return st;
      return StoreError{st.error().code, fmt::format("events[{}]: {}; none of the {} events was "
                                                     "recorded",
                                                     i, st.error().message, events.size())};
    }
  }
  return {};
}

StoreResult<std::vector<OrderState>> list_states(const OrderListQuery& query) {
  if (query.limit < 1 || query.limit > kMaxListOrders) {
    return invalid(
        fmt::format("limit: expected 1..{} orders, got {}", kMaxListOrders, query.limit));
  }
  if (query.changed_after && *query.changed_after < 0) {
    return invalid(
        fmt::format("changed_after: expected a revision >= 0, got {}", *query.changed_after));
  }
  if (query.changed_through && (!query.changed_after || *query.changed_through < 0)) {
    return invalid(fmt::format(
        "changed_through: expected a revision >= 0 with changed_after (the end of the feed's "
        "range), got {}{}",
        *query.changed_through, query.changed_after ? "" : " without changed_after"));
  }
  if (query.changed_after && query.after) {
    return invalid(
        "changed_after: expected either it or after, got both (the feed follows "
        "revisions, a listing ids)");
  }
  bool in[4] = {false, false, false, false};
  for (const OrderState s : query.states) in[static_cast<size_t>(s)] = true;
  std::vector<OrderState> states;
  for (const auto s :
       {OrderState::kQueued, OrderState::kAssigned, OrderState::kPacked, OrderState::kCancelled}) {
    if (in[static_cast<size_t>(s)]) states.push_back(s);
  }
  if (states.size() == 4) states.clear();
  return states;
}

void add_count(OrderCounts& counts, std::string_view state, int64_t n) {
  const auto parsed = parse_order_state(state);
  if (!parsed) return;
  switch (*parsed) {
    case OrderState::kQueued:
      counts.queued = n;
      break;
    case OrderState::kAssigned:
      counts.assigned = n;
      break;
    case OrderState::kPacked:
      counts.packed = n;
      break;
    case OrderState::kCancelled:
      counts.cancelled = n;
      break;
  }
}

}  // namespace fleetpick::store
