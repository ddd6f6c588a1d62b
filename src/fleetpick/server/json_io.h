// The JSON forms of the API's values; docs/api/openapi.yaml is their
// reference and names every member the same way.
//
// Parsing validates a request body completely before anything acts on it:
// every problem found is reported (up to kMaxFieldErrors), each naming its
// field by JSON pointer (RFC 6901, "/orders/2/lines/0/sku") and what was
// expected. Unknown members are errors too, so that a misspelt "priorty" is
// not silently ignored.
//
// Rendering turns service values into JSON. Timestamps are RFC 3339 strings
// in UTC with milliseconds ("2025-06-01T08:00:00.000Z"); durations are
// integer milliseconds in members named *_ms.
//
// Thread safety: every function is pure and may be called concurrently.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

inline constexpr size_t kMaxBatchOrders = 1000;
inline constexpr size_t kMaxLinesPerOrder = 1000;
inline constexpr int64_t kMaxQuantity = 100'000;  // as the WMS CSV (docs/orders-csv.md)
inline constexpr size_t kMaxFieldErrors = 50;
inline constexpr size_t kMaxVisits = 1000;
inline constexpr size_t kMaxOrdersPerPage = 500;

// Where a bad value was: a member of the JSON body (name is its pointer), or
// a query, path or header parameter (name is the parameter's).
enum class ParamIn { kBody, kQuery, kPath, kHeader };
std::string_view to_string(ParamIn in);

struct FieldError {
  ParamIn in = ParamIn::kBody;
  std::string name;
  std::string message;   // "quantity: expected an integer in 1..100000, got 0"
  std::string expected;  // "integer in 1..100000"
};

// A parsed value or every error found.
template <typename T>
class Parsed {
 public:
  Parsed(T value) : data_(std::move(value)) {}  // NOLINT: implicit by design
  Parsed(std::vector<FieldError> errors) : data_(std::move(errors)) {}  // NOLINT
  bool ok() const { return std::holds_alternative<T>(data_); }
  T& value() { return std::get<T>(data_); }
  const T& value() const { return std::get<T>(data_); }
  const std::vector<FieldError>& errors() const { return std::get<std::vector<FieldError>>(data_); }

 private:
  std::variant<T, std::vector<FieldError>> data_;
};

// Serialises without throwing: invalid UTF-8 (a path echoed back, say)
// becomes U+FFFD.
std::string dump_json(const nlohmann::json& value);

// RFC 6901: "~" -> "~0", "/" -> "~1".
std::string pointer_escape(std::string_view key);

// RFC 3339 date-time with a mandatory offset ("Z" or +hh:mm), an instant
// from 1970-01-01T00:00:00Z to 9999-12-31T23:59:59.999Z (so that
// format_timestamp writes it back as it parses), fractional seconds truncated
// to milliseconds.
Result<Millis> parse_timestamp(std::string_view text);
std::string format_timestamp(Millis t);

// ------------------------------------------------------------- requests --

// A parsed JSON document, or the error naming the byte where it broke, or
// the first member an object repeats (by JSON pointer): RFC 8259 leaves
// repeated names to the parser, and keeping the last one would silently
// drop what the client also sent.
Result<nlohmann::json> parse_json_body(std::string_view body);

// The order members of POST /v1/orders (pointer prefix "").
Parsed<NewOrder> parse_order(const nlohmann::json& body);
// {"orders": [order, ...]} of POST /v1/order-batches.
Parsed<std::vector<NewOrder>> parse_order_batch(const nlohmann::json& body);
Parsed<OrderUpdate> parse_order_update(const nlohmann::json& body);
// {"zone": n | null} (may be omitted: the whole site).
Parsed<std::optional<ZoneId>> parse_login(const nlohmann::json& body);
// {"zone": n | null}, zone required.
Parsed<std::optional<ZoneId>> parse_zone_change(const nlohmann::json& body);
// The picker comes from the path; these fill every other member.
Parsed<PickConfirmation> parse_pick(const nlohmann::json& body, PickerId picker);
Parsed<ShortReport> parse_short(const nlohmann::json& body, PickerId picker);
Parsed<DwellSettingsPatch> parse_dwell_patch(const nlohmann::json& body);

// A path or query parameter holding a dense id (0..2^32-1).
Parsed<uint32_t> parse_id_param(std::string_view text, ParamIn in, std::string_view name);
// The query of GET /v1/visits: limit (1..kMaxVisits, default 100), robot.
Parsed<VisitQuery> parse_visit_query(const std::optional<std::string>& limit,
                                     const std::optional<std::string>& robot);
// The query of GET /v1/orders: external_id (checked as an order's member
// is), after (an order id), limit (1..kMaxOrdersPerPage, default 100), state
// (an OrderState's name), changed_after (a revision >= 0; with neither
// after nor external_id).
Parsed<OrderQuery> parse_order_query(const std::optional<std::string>& external_id,
                                     const std::optional<std::string>& after,
                                     const std::optional<std::string>& limit,
                                     const std::optional<std::string>& state,
                                     const std::optional<std::string>& changed_after);
// The query of GET /v1/events: types=a,b (default: all).
Parsed<EventFilter> parse_event_types(const std::optional<std::string>& types);
// Where GET /v1/events resumes: the Last-Event-ID header (the SSE standard)
// or the query parameter last_event_id (for clients that cannot set
// headers), a decimal uint64; both given must agree. Empty or absent: no
// resume (as the SSE standard has an empty last event id mean none).
Parsed<std::optional<uint64_t>> parse_last_event_id(const std::optional<std::string>& header,
                                                    const std::optional<std::string>& query);
// The Idempotency-Key header: 1..200 visible ASCII characters.
Parsed<std::string> parse_idempotency_key(const std::optional<std::string>& header);

// -------------------------------------------------------------- replies --

nlohmann::json to_json(const SiteInfo& site);
// GET /v1/me: the caller's token name and role, and the picker its token is
// bound to (`bound`, looked up by the caller's label; null when unbound).
nlohmann::json to_json(const Caller& caller, const std::optional<PickerView>& bound);
nlohmann::json to_json(const SubmittedOrder& order);
nlohmann::json to_json(const SubmitReply& reply);
nlohmann::json to_json(const OrderView& order);
nlohmann::json to_json(const OrderPage& page);
nlohmann::json to_json(const PickerSession& session);
nlohmann::json to_json(const NextTask& task);
nlohmann::json to_json(const PickReceipt& receipt);
nlohmann::json to_json(const Location& location);
nlohmann::json to_json(const VehicleLink& vehicle);
nlohmann::json to_json(const RobotView& robot);
nlohmann::json to_json(const PickerView& picker);
nlohmann::json to_json(const VisitView& visit);
nlohmann::json to_json(const Kpis& kpis);
nlohmann::json to_json(const KpiHistory& history);
nlohmann::json to_json(const DwellSettings& settings);

}  // namespace fleetpick::server
