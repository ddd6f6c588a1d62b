// JSON encoding and decoding of the VDA 5050 messages (messages.h).
//
// to_json(x) writes what the official schema requires and the optional
// fields that are set; the output validates against third_party/vda5050/
// 2.1.0 (tests/vda5050/schema_test.cpp checks every kind). The wire spelling
// of header.version is the caller's (Header::version).
//
// parse_*(text) never throws and never crashes on any input: malformed JSON,
// a missing required field, a wrong type or an unknown enum value is an
// Error naming the message kind, the field path and what was expected, e.g.
//   state: actionStates[2].actionStatus: expected one of WAITING,
//   INITIALIZING, RUNNING, PAUSED, FINISHED, FAILED, got "DONE"
// The caller counts such messages and ignores them. Unknown fields are
// ignored (forward compatibility with minor versions).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fleetpick/core/result.h"
#include "fleetpick/vda5050/messages.h"

namespace fleetpick::vda5050 {

std::string_view version_string(ProtocolVersion version);  // "2.0.0" / "2.1.0"
// Accepts any 2.x.y; an Error for other majors.
Result<ProtocolVersion> parse_version(std::string_view text);

std::string_view to_string(BlockingType v);
std::string_view to_string(ActionStatus v);
std::string_view to_string(ErrorLevel v);
std::string_view to_string(OperatingMode v);
std::string_view to_string(ConnectionState v);
std::string_view to_string(EStop v);

nlohmann::json to_json(const Order& m);
nlohmann::json to_json(const InstantActions& m);
nlohmann::json to_json(const State& m);
nlohmann::json to_json(const Connection& m);
nlohmann::json to_json(const Visualization& m);
nlohmann::json to_json(const Factsheet& m);

Result<Order> parse_order(std::string_view text);
Result<InstantActions> parse_instant_actions(std::string_view text);
Result<State> parse_state(std::string_view text);
Result<Connection> parse_connection(std::string_view text);
Result<Visualization> parse_visualization(std::string_view text);
// Reads the header, typeSpecification.seriesName, physicalParameters.speed*
// and protocolFeatures.agvActions; the rest is not needed by the master.
Result<Factsheet> parse_factsheet(std::string_view text);

}  // namespace fleetpick::vda5050
