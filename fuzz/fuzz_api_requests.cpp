// Fuzz target: what a WMS, a picker's tablet or anyone on the network sends
// to `fleetpick serve` (src/fleetpick/server/json_io.h): request bodies, path
// and query parameters and headers. The first byte picks the parser, the rest
// is the text. Properties:
// - no input crashes or throws;
// - a refusal lists 1..kMaxFieldErrors errors, each with a message and what
//   was expected, a body error naming its member by JSON pointer ("" or
//   "/...");
// - what is accepted lies within the documented bounds (docs/api/openapi.yaml:
//   1..1000 lines of 1..100000 units, max dwell 1 s..1 h, pages of 1..500
//   orders, ...);
// - a timestamp written back by format_timestamp parses to the same instant,
//   an id written in decimal parses to the same id; a Last-Event-ID taken is
//   the one given (header and parameter agreeing);
// - dump_json writes any parsed document as JSON that parses again.
#include <algorithm>
#include <optional>
#include <string>

#include "fleetpick/server/json_io.h"
#include "fuzz_util.h"

namespace {

using namespace fleetpick::server;
using fleetpick::fuzz::check;

template <typename T>
void check_refusal(const Parsed<T>& parsed, ParamIn in, const char* what) {
  if (parsed.ok()) return;
  const auto& errors = parsed.errors();
  check(!errors.empty(), std::string(what) + ": refused without an error");
  check(errors.size() <= kMaxFieldErrors, std::string(what) + ": more than kMaxFieldErrors errors");
  for (const FieldError& e : errors) {
    check(e.in == in, std::string(what) + ": an error of the wrong parameter kind");
    check(!e.message.empty() && !e.expected.empty(),
          std::string(what) + ": an error without a message or what was expected");
    if (in == ParamIn::kBody)
      check(e.name.empty() || e.name.front() == '/',
            std::string(what) + ": body error names '" + e.name + "', not a JSON pointer");
  }
}

void check_order(const NewOrder& order, const char* what) {
  check(!order.lines.empty() && order.lines.size() <= kMaxLinesPerOrder,
        std::string(what) + ": accepted an order with no or too many lines");
  for (const NewOrderLine& line : order.lines) {
    check(!line.sku.empty(), std::string(what) + ": accepted a line without a sku");
    check(line.quantity >= 1 && line.quantity <= kMaxQuantity,
          std::string(what) + ": accepted a quantity outside 1..kMaxQuantity");
  }
}

// `text` split at its first newline: the parameter absent when its part is
// the single character '-' (so inputs can name present-but-empty too).
std::pair<std::optional<std::string>, std::optional<std::string>> two_params(
    std::string_view text) {
  const size_t cut = text.find('\n');
  auto part = [](std::string_view p) -> std::optional<std::string> {
    if (p == "-") return std::nullopt;
    return std::string(p);
  };
  if (cut == std::string_view::npos) return {part(text), std::nullopt};
  return {part(text.substr(0, cut)), part(text.substr(cut + 1))};
}

void body(uint8_t kind, std::string_view text) {
  auto doc = parse_json_body(text);
  if (!doc.ok()) {
    check(!doc.error().message.empty(), "parse_json_body: refused without a message");
    return;
  }
  const std::string written = dump_json(*doc);
  check(parse_json_body(written).ok(), "dump_json wrote JSON that does not parse");
  switch (kind) {
    case 0: {
      auto order = parse_order(*doc);
      check_refusal(order, ParamIn::kBody, "parse_order");
      if (order.ok()) check_order(order.value(), "parse_order");
      break;
    }
    case 1: {
      auto batch = parse_order_batch(*doc);
      check_refusal(batch, ParamIn::kBody, "parse_order_batch");
      if (batch.ok()) {
        check(!batch.value().empty() && batch.value().size() <= kMaxBatchOrders,
              "parse_order_batch: accepted no or too many orders");
        for (const NewOrder& o : batch.value()) check_order(o, "parse_order_batch");
      }
      break;
    }
    case 2: {
      auto update = parse_order_update(*doc);
      check_refusal(update, ParamIn::kBody, "parse_order_update");
      if (update.ok())
        check(!(update.value().clear_due && update.value().due),
              "parse_order_update: both clears and sets due");
      break;
    }
    case 3:
      check_refusal(parse_login(*doc), ParamIn::kBody, "parse_login");
      break;
    case 4:
      check_refusal(parse_zone_change(*doc), ParamIn::kBody, "parse_zone_change");
      break;
    case 5: {
      auto pick = parse_pick(*doc, fleetpick::PickerId{7});
      check_refusal(pick, ParamIn::kBody, "parse_pick");
      if (pick.ok()) {
        check(pick.value().picker.value == 7, "parse_pick: the picker is not the path's");
        check(pick.value().quantity >= 1 && pick.value().quantity <= kMaxQuantity,
              "parse_pick: accepted a quantity outside 1..kMaxQuantity");
      }
      break;
    }
    case 6: {
      auto report = parse_short(*doc, fleetpick::PickerId{7});
      check_refusal(report, ParamIn::kBody, "parse_short");
      if (report.ok())
        check(report.value().picked_quantity >= 0 && report.value().picked_quantity < kMaxQuantity,
              "parse_short: accepted a picked quantity outside 0..kMaxQuantity-1");
      break;
    }
    default: {
      auto patch = parse_dwell_patch(*doc);
      check_refusal(patch, ParamIn::kBody, "parse_dwell_patch");
      if (patch.ok()) {
        const DwellSettingsPatch& p = patch.value();
        check(p.skipping_enabled || p.max_dwell || p.rule, "parse_dwell_patch: accepted nothing");
        if (p.max_dwell)
          check(p.max_dwell->count() >= 1000 && p.max_dwell->count() <= 3'600'000,
                "parse_dwell_patch: accepted a max dwell outside 1 s..1 h");
      }
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view text = fleetpick::fuzz::as_text(data + 1, size - 1);
  const uint8_t kind = data[0] % 15;
  switch (kind) {
    case 8: {
      auto t = fleetpick::server::parse_timestamp(text);
      if (t.ok()) {
        const std::string written = fleetpick::server::format_timestamp(*t);
        auto again = fleetpick::server::parse_timestamp(written);
        check(again.ok() && *again == *t,
              "timestamp " + written + " (format_timestamp) does not parse to the same instant");
      }
      break;
    }
    case 9: {
      auto id = parse_id_param(text, ParamIn::kPath, "order_id");
      check_refusal(id, ParamIn::kPath, "parse_id_param");
      if (id.ok()) {
        auto again = parse_id_param(std::to_string(id.value()), ParamIn::kPath, "order_id");
        check(again.ok() && again.value() == id.value(), "an id in decimal does not parse again");
      }
      break;
    }
    case 10: {
      const auto [limit, robot] = two_params(text);
      auto query = parse_visit_query(limit, robot);
      check_refusal(query, ParamIn::kQuery, "parse_visit_query");
      if (query.ok())
        check(query.value().limit >= 1 && query.value().limit <= kMaxVisits,
              "parse_visit_query: accepted a limit outside 1..kMaxVisits");
      break;
    }
    case 11:
      check_refusal(parse_event_types(std::string(text)), ParamIn::kQuery, "parse_event_types");
      break;
    case 12: {
      auto key = parse_idempotency_key(std::string(text));
      check_refusal(key, ParamIn::kHeader, "parse_idempotency_key");
      if (key.ok())
        check(!key.value().empty() && key.value().size() <= 200 &&
                  std::all_of(key.value().begin(), key.value().end(),
                              [](char c) { return c > 0x20 && c < 0x7f; }),
              "parse_idempotency_key: accepted a key that is not 1..200 visible ASCII characters");
      break;
    }
    case 13: {
      // after, limit, state, external_id and changed_after, one per line
      // ('-' or no line: absent).
      using Params = decltype(two_params(text));
      const auto [after, rest] = two_params(text);
      const auto [limit, more] = rest ? two_params(*rest) : Params{};
      const auto [state, last] = more ? two_params(*more) : Params{};
      const auto [external_id, changed_after] = last ? two_params(*last) : Params{};
      auto query = parse_order_query(external_id, after, limit, state, changed_after);
      check_refusal(query, ParamIn::kQuery, "parse_order_query");
      if (query.ok()) {
        check(query.value().limit >= 1 && query.value().limit <= kMaxOrdersPerPage,
              "parse_order_query: accepted a limit outside 1..kMaxOrdersPerPage");
        if (const auto& id = query.value().external_id)
          check(!id->empty() && id->size() <= 400 &&
                    std::none_of(id->begin(), id->end(),
                                 [](char c) { return static_cast<unsigned char>(c) < 0x20; }),
                "parse_order_query: accepted an empty, overlong or control-character external_id");
        if (const auto& revision = query.value().changed_after)
          check(*revision >= 0 && !query.value().after && !query.value().external_id,
                "parse_order_query: accepted a negative changed_after, or one with a cursor");
      }
      break;
    }
    case 14: {
      // The Last-Event-ID header and the last_event_id parameter, one per
      // line ('-' or no line: absent).
      const auto [header, query] = two_params(text);
      auto id = parse_last_event_id(header, query);
      if (!id.ok()) {
        check(!id.errors().empty() && id.errors().size() <= 2,
              "parse_last_event_id: refused without an error, or with more than two");
        for (const FieldError& e : id.errors())
          check((e.in == ParamIn::kHeader || e.in == ParamIn::kQuery) && !e.message.empty() &&
                    !e.expected.empty(),
                "parse_last_event_id: an error without its parameter, message or expectation");
      } else if (const auto& value = id.value()) {
        // What was accepted is what was given, in decimal, by each of the two present.
        const std::string written = std::to_string(*value);
        for (const auto& given : {header, query}) {
          if (!given || given->empty()) continue;
          check(std::all_of(given->begin(), given->end(),
                            [](char c) { return c >= '0' && c <= '9'; }),
                "parse_last_event_id: accepted an id that is not decimal digits");
          check(std::stoull(*given) == *value,
                "parse_last_event_id: accepted an id other than the one given");
        }
        check(parse_last_event_id(written, std::nullopt).ok(),
              "parse_last_event_id: an id in decimal does not parse again");
      } else {
        check((!header || header->empty()) && (!query || query->empty()),
              "parse_last_event_id: a given id was taken as none");
      }
      break;
    }
    default:
      body(kind, text);
      break;
  }
  return 0;
}
