#include "fleetpick/vda5050/codec.h"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

namespace fleetpick::vda5050 {

using nlohmann::json;

namespace {

// ---- enum spellings --------------------------------------------------------

template <typename E, size_t N>
using Names = std::array<std::pair<E, std::string_view>, N>;

constexpr Names<BlockingType, 3> kBlocking{
    {{BlockingType::kNone, "NONE"}, {BlockingType::kSoft, "SOFT"}, {BlockingType::kHard, "HARD"}}};
constexpr Names<ActionStatus, 6> kActionStatus{{{ActionStatus::kWaiting, "WAITING"},
                                                {ActionStatus::kInitializing, "INITIALIZING"},
                                                {ActionStatus::kRunning, "RUNNING"},
                                                {ActionStatus::kPaused, "PAUSED"},
                                                {ActionStatus::kFinished, "FINISHED"},
                                                {ActionStatus::kFailed, "FAILED"}}};
constexpr Names<ErrorLevel, 2> kErrorLevel{
    {{ErrorLevel::kWarning, "WARNING"}, {ErrorLevel::kFatal, "FATAL"}}};
constexpr Names<OperatingMode, 5> kOperatingMode{{{OperatingMode::kAutomatic, "AUTOMATIC"},
                                                  {OperatingMode::kSemiautomatic, "SEMIAUTOMATIC"},
                                                  {OperatingMode::kManual, "MANUAL"},
                                                  {OperatingMode::kService, "SERVICE"},
                                                  {OperatingMode::kTeachin, "TEACHIN"}}};
constexpr Names<ConnectionState, 3> kConnectionState{
    {{ConnectionState::kOnline, "ONLINE"},
     {ConnectionState::kOffline, "OFFLINE"},
     {ConnectionState::kConnectionBroken, "CONNECTIONBROKEN"}}};
constexpr Names<EStop, 4> kEStop{{{EStop::kAutoack, "AUTOACK"},
                                  {EStop::kManual, "MANUAL"},
                                  {EStop::kRemote, "REMOTE"},
                                  {EStop::kNone, "NONE"}}};

template <typename E, size_t N>
std::string_view name_of(const Names<E, N>& names, E value) {
  for (const auto& [v, n] : names) {
    if (v == value) return n;
  }
  return "?";
}

template <typename E, size_t N>
std::string one_of(const Names<E, N>& names) {
  std::string out = "one of ";
  for (size_t i = 0; i < N; ++i) out += (i ? ", " : "") + std::string(names[i].second);
  return out;
}

// ---- reading with a field path for the error message ------------------------

// The first error wins; later reads return defaults and add nothing.
struct Ctx {
  std::string_view kind;
  std::optional<std::string> error;

  void fail(const std::string& path, std::string_view expected, const json* got) {
    if (error) return;
    std::string what = "missing";
    if (got != nullptr) {
      what = got->dump(-1, ' ', false, json::error_handler_t::replace);
      if (what.size() > 60) what = what.substr(0, 57) + "...";
      what = "got " + what;
    }
    error = fmt::format("{}: {}: expected {}, {}", kind, path.empty() ? "(message)" : path,
                        expected, what);
  }
};

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

// The member, or nullptr (and an error if required).
const json* member(Ctx& c, const json& obj, const std::string& path, const char* key, bool required,
                   std::string_view expected) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) {
    if (required) c.fail(join(path, key), expected, nullptr);
    return nullptr;
  }
  return &*it;
}

std::optional<std::string> read_string(Ctx& c, const json& obj, const std::string& path,
                                       const char* key, bool required) {
  const json* v = member(c, obj, path, key, required, "a string");
  if (v == nullptr) return std::nullopt;
  if (!v->is_string()) {
    c.fail(join(path, key), "a string", v);
    return std::nullopt;
  }
  return v->get<std::string>();
}
std::string req_string(Ctx& c, const json& obj, const std::string& path, const char* key) {
  return read_string(c, obj, path, key, true).value_or("");
}

std::optional<double> read_number(Ctx& c, const json& obj, const std::string& path, const char* key,
                                  bool required) {
  const json* v = member(c, obj, path, key, required, "a number");
  if (v == nullptr) return std::nullopt;
  if (!v->is_number() || !std::isfinite(v->get<double>())) {
    c.fail(join(path, key), "a finite number", v);
    return std::nullopt;
  }
  return v->get<double>();
}
double req_number(Ctx& c, const json& obj, const std::string& path, const char* key) {
  return read_number(c, obj, path, key, true).value_or(0);
}

uint32_t req_uint32(Ctx& c, const json& obj, const std::string& path, const char* key) {
  const json* v = member(c, obj, path, key, true, "an integer in 0..4294967295");
  if (v == nullptr) return 0;
  if (v->is_number_unsigned() && v->get<uint64_t>() <= std::numeric_limits<uint32_t>::max())
    return static_cast<uint32_t>(v->get<uint64_t>());
  if (v->is_number_integer() && v->get<int64_t>() >= 0 &&
      v->get<int64_t>() <= std::numeric_limits<uint32_t>::max())
    return static_cast<uint32_t>(v->get<int64_t>());
  c.fail(join(path, key), "an integer in 0..4294967295", v);
  return 0;
}

std::optional<bool> read_bool(Ctx& c, const json& obj, const std::string& path, const char* key,
                              bool required) {
  const json* v = member(c, obj, path, key, required, "true or false");
  if (v == nullptr) return std::nullopt;
  if (!v->is_boolean()) {
    c.fail(join(path, key), "true or false", v);
    return std::nullopt;
  }
  return v->get<bool>();
}
bool req_bool(Ctx& c, const json& obj, const std::string& path, const char* key) {
  return read_bool(c, obj, path, key, true).value_or(false);
}

template <typename E, size_t N>
E req_enum(Ctx& c, const json& obj, const std::string& path, const char* key,
           const Names<E, N>& names, E fallback) {
  const std::string expected = one_of(names);
  const json* v = member(c, obj, path, key, true, expected);
  if (v == nullptr) return fallback;
  if (v->is_string()) {
    const std::string s = v->get<std::string>();
    for (const auto& [value, name] : names) {
      if (name == s) return value;
    }
  }
  c.fail(join(path, key), expected, v);
  return fallback;
}

// Calls fn(element, element_path) for each element of the array `key`.
template <typename Fn>
void for_each(Ctx& c, const json& obj, const std::string& path, const char* key, bool required,
              Fn fn) {
  const json* v = member(c, obj, path, key, required, "an array");
  if (v == nullptr) return;
  if (!v->is_array()) {
    c.fail(join(path, key), "an array", v);
    return;
  }
  for (size_t i = 0; i < v->size() && !c.error; ++i) {
    const std::string at = fmt::format("{}[{}]", join(path, key), i);
    if (!(*v)[i].is_object()) {
      c.fail(at, "an object", &(*v)[i]);
      return;
    }
    fn((*v)[i], at);
  }
}

// The object `key`, or nullptr (an error if required or not an object).
const json* object(Ctx& c, const json& obj, const std::string& path, const char* key,
                   bool required) {
  const json* v = member(c, obj, path, key, required, "an object");
  if (v != nullptr && !v->is_object()) {
    c.fail(join(path, key), "an object", v);
    return nullptr;
  }
  return v;
}

// Parses the text as a JSON object, then runs read(ctx, root).
template <typename T, typename Read>
Result<T> parse_with(std::string_view kind, std::string_view text, Read read) {
  json root = json::parse(text.begin(), text.end(), nullptr, false);
  if (root.is_discarded()) return Error{fmt::format("{}: not valid JSON", kind)};
  if (!root.is_object())
    return Error{fmt::format("{}: expected a JSON object at the top level", kind)};
  Ctx c{kind, std::nullopt};
  T out = read(c, root);
  if (c.error) return Error{*c.error};
  return out;
}

Header read_header(Ctx& c, const json& j) {
  Header h;
  h.header_id = req_uint32(c, j, "", "headerId");
  h.timestamp = req_string(c, j, "", "timestamp");
  h.version = req_string(c, j, "", "version");
  h.manufacturer = req_string(c, j, "", "manufacturer");
  h.serial_number = req_string(c, j, "", "serialNumber");
  if (!c.error && !parse_version(h.version).ok()) {
    const json v = h.version;
    c.fail("version", "a 2.x.y protocol version", &v);
  }
  return h;
}

Action read_action(Ctx& c, const json& j, const std::string& p) {
  Action a;
  a.action_type = req_string(c, j, p, "actionType");
  a.action_id = req_string(c, j, p, "actionId");
  a.action_description = read_string(c, j, p, "actionDescription", false);
  a.blocking_type = req_enum(c, j, p, "blockingType", kBlocking, BlockingType::kHard);
  for_each(c, j, p, "actionParameters", false, [&](const json& e, const std::string& ep) {
    ActionParameter param;
    param.key = req_string(c, e, ep, "key");
    const json* v = member(c, e, ep, "value", true, "a value");
    if (v != nullptr) param.value = *v;
    a.action_parameters.push_back(std::move(param));
  });
  return a;
}

std::vector<Action> read_actions(Ctx& c, const json& j, const std::string& p, bool required) {
  std::vector<Action> out;
  for_each(c, j, p, "actions", required,
           [&](const json& e, const std::string& ep) { out.push_back(read_action(c, e, ep)); });
  return out;
}

std::optional<NodePosition> read_node_position(Ctx& c, const json& j, const std::string& p) {
  const json* o = object(c, j, p, "nodePosition", false);
  if (o == nullptr) return std::nullopt;
  const std::string op = join(p, "nodePosition");
  NodePosition n;
  n.x = req_number(c, *o, op, "x");
  n.y = req_number(c, *o, op, "y");
  n.theta = read_number(c, *o, op, "theta", false);
  n.allowed_deviation_xy = read_number(c, *o, op, "allowedDeviationXY", false);
  n.allowed_deviation_theta = read_number(c, *o, op, "allowedDeviationTheta", false);
  n.map_id = req_string(c, *o, op, "mapId");
  return n;
}

std::optional<AgvPosition> read_agv_position(Ctx& c, const json& j) {
  const json* o = object(c, j, "", "agvPosition", false);
  if (o == nullptr) return std::nullopt;
  AgvPosition a;
  a.x = req_number(c, *o, "agvPosition", "x");
  a.y = req_number(c, *o, "agvPosition", "y");
  a.theta = req_number(c, *o, "agvPosition", "theta");
  a.map_id = req_string(c, *o, "agvPosition", "mapId");
  a.position_initialized = req_bool(c, *o, "agvPosition", "positionInitialized");
  a.localization_score = read_number(c, *o, "agvPosition", "localizationScore", false);
  return a;
}

std::optional<Velocity> read_velocity(Ctx& c, const json& j) {
  const json* o = object(c, j, "", "velocity", false);
  if (o == nullptr) return std::nullopt;
  Velocity v;
  v.vx = read_number(c, *o, "velocity", "vx", false);
  v.vy = read_number(c, *o, "velocity", "vy", false);
  v.omega = read_number(c, *o, "velocity", "omega", false);
  return v;
}

// ---- writing ----------------------------------------------------------------

void write_header(json& j, const Header& h) {
  j["headerId"] = h.header_id;
  j["timestamp"] = h.timestamp;
  j["version"] = h.version;
  j["manufacturer"] = h.manufacturer;
  j["serialNumber"] = h.serial_number;
}

template <typename T>
void put_opt(json& j, const char* key, const std::optional<T>& v) {
  if (v) j[key] = *v;
}

json action_json(const Action& a) {
  json j = {{"actionType", a.action_type},
            {"actionId", a.action_id},
            {"blockingType", name_of(kBlocking, a.blocking_type)}};
  put_opt(j, "actionDescription", a.action_description);
  if (!a.action_parameters.empty()) {
    json params = json::array();
    for (const auto& p : a.action_parameters)
      params.push_back({{"key", p.key}, {"value", p.value}});
    j["actionParameters"] = std::move(params);
  }
  return j;
}

json actions_json(const std::vector<Action>& actions) {
  json out = json::array();
  for (const auto& a : actions) out.push_back(action_json(a));
  return out;
}

json node_position_json(const NodePosition& n) {
  json j = {{"x", n.x}, {"y", n.y}, {"mapId", n.map_id}};
  put_opt(j, "theta", n.theta);
  put_opt(j, "allowedDeviationXY", n.allowed_deviation_xy);
  put_opt(j, "allowedDeviationTheta", n.allowed_deviation_theta);
  return j;
}

json agv_position_json(const AgvPosition& a) {
  json j = {{"x", a.x},
            {"y", a.y},
            {"theta", a.theta},
            {"mapId", a.map_id},
            {"positionInitialized", a.position_initialized}};
  put_opt(j, "localizationScore", a.localization_score);
  return j;
}

json velocity_json(const Velocity& v) {
  json j = json::object();
  put_opt(j, "vx", v.vx);
  put_opt(j, "vy", v.vy);
  put_opt(j, "omega", v.omega);
  return j;
}

}  // namespace

std::string_view version_string(ProtocolVersion version) {
  return version == ProtocolVersion::kV2_0_0 ? "2.0.0" : "2.1.0";
}

Result<ProtocolVersion> parse_version(std::string_view text) {
  // [Major].[Minor].[Patch], digits only.
  int parts = 0;
  bool digit_seen = false;
  for (char ch : text) {
    if (ch >= '0' && ch <= '9') {
      digit_seen = true;
    } else if (ch == '.' && digit_seen) {
      ++parts;
      digit_seen = false;
    } else {
      parts = -1;
      break;
    }
  }
  if (parts != 2 || !digit_seen || text.substr(0, 2) != "2.")
    return Error{fmt::format("protocol version '{}': expected 2.x.y", text)};
  return text.substr(0, 4) == "2.0." ? ProtocolVersion::kV2_0_0 : ProtocolVersion::kV2_1_0;
}

std::string_view to_string(BlockingType v) { return name_of(kBlocking, v); }
std::string_view to_string(ActionStatus v) { return name_of(kActionStatus, v); }
std::string_view to_string(ErrorLevel v) { return name_of(kErrorLevel, v); }
std::string_view to_string(OperatingMode v) { return name_of(kOperatingMode, v); }
std::string_view to_string(ConnectionState v) { return name_of(kConnectionState, v); }
std::string_view to_string(EStop v) { return name_of(kEStop, v); }

json to_json(const Order& m) {
  json j;
  write_header(j, m.header);
  j["orderId"] = m.order_id;
  j["orderUpdateId"] = m.order_update_id;
  json nodes = json::array();
  for (const auto& n : m.nodes) {
    json node = {{"nodeId", n.node_id},
                 {"sequenceId", n.sequence_id},
                 {"released", n.released},
                 {"actions", actions_json(n.actions)}};
    put_opt(node, "nodeDescription", n.node_description);
    if (n.node_position) node["nodePosition"] = node_position_json(*n.node_position);
    nodes.push_back(std::move(node));
  }
  j["nodes"] = std::move(nodes);
  json edges = json::array();
  for (const auto& e : m.edges) {
    json edge = {{"edgeId", e.edge_id},        {"sequenceId", e.sequence_id},
                 {"released", e.released},     {"startNodeId", e.start_node_id},
                 {"endNodeId", e.end_node_id}, {"actions", actions_json(e.actions)}};
    put_opt(edge, "maxSpeed", e.max_speed);
    put_opt(edge, "length", e.length);
    edges.push_back(std::move(edge));
  }
  j["edges"] = std::move(edges);
  return j;
}

json to_json(const InstantActions& m) {
  json j;
  write_header(j, m.header);
  // The 2.0.0 schema names the array "instantActions"; 2.1.0 renamed it to
  // "actions" (the name the 2.0.0 spec text already used).
  j[m.header.version.rfind("2.0.", 0) == 0 ? "instantActions" : "actions"] =
      actions_json(m.actions);
  return j;
}

json to_json(const State& m) {
  json j;
  write_header(j, m.header);
  j["orderId"] = m.order_id;
  j["orderUpdateId"] = m.order_update_id;
  j["lastNodeId"] = m.last_node_id;
  j["lastNodeSequenceId"] = m.last_node_sequence_id;
  j["driving"] = m.driving;
  put_opt(j, "paused", m.paused);
  put_opt(j, "newBaseRequest", m.new_base_request);
  put_opt(j, "distanceSinceLastNode", m.distance_since_last_node);
  j["operatingMode"] = name_of(kOperatingMode, m.operating_mode);
  json nodes = json::array();
  for (const auto& n : m.node_states) {
    json node = {{"nodeId", n.node_id}, {"sequenceId", n.sequence_id}, {"released", n.released}};
    if (n.node_position) {
      json pos = {
          {"x", n.node_position->x}, {"y", n.node_position->y}, {"mapId", n.node_position->map_id}};
      put_opt(pos, "theta", n.node_position->theta);
      node["nodePosition"] = std::move(pos);
    }
    nodes.push_back(std::move(node));
  }
  j["nodeStates"] = std::move(nodes);
  json edges = json::array();
  for (const auto& e : m.edge_states)
    edges.push_back(
        {{"edgeId", e.edge_id}, {"sequenceId", e.sequence_id}, {"released", e.released}});
  j["edgeStates"] = std::move(edges);
  if (m.agv_position) j["agvPosition"] = agv_position_json(*m.agv_position);
  if (m.velocity) j["velocity"] = velocity_json(*m.velocity);
  json actions = json::array();
  for (const auto& a : m.action_states) {
    json s = {{"actionId", a.action_id}, {"actionStatus", name_of(kActionStatus, a.action_status)}};
    put_opt(s, "actionType", a.action_type);
    put_opt(s, "resultDescription", a.result_description);
    actions.push_back(std::move(s));
  }
  j["actionStates"] = std::move(actions);
  json battery = {{"batteryCharge", m.battery_state.battery_charge},
                  {"charging", m.battery_state.charging}};
  put_opt(battery, "batteryVoltage", m.battery_state.battery_voltage);
  put_opt(battery, "reach", m.battery_state.reach);
  j["batteryState"] = std::move(battery);
  json errors = json::array();
  for (const auto& e : m.errors) {
    json err = {{"errorType", e.error_type}, {"errorLevel", name_of(kErrorLevel, e.error_level)}};
    put_opt(err, "errorDescription", e.error_description);
    if (!e.error_references.empty()) {
      json refs = json::array();
      for (const auto& r : e.error_references)
        refs.push_back({{"referenceKey", r.reference_key}, {"referenceValue", r.reference_value}});
      err["errorReferences"] = std::move(refs);
    }
    errors.push_back(std::move(err));
  }
  j["errors"] = std::move(errors);
  j["safetyState"] = {{"eStop", name_of(kEStop, m.safety_state.e_stop)},
                      {"fieldViolation", m.safety_state.field_violation}};
  return j;
}

json to_json(const Connection& m) {
  json j;
  write_header(j, m.header);
  j["connectionState"] = name_of(kConnectionState, m.connection_state);
  return j;
}

json to_json(const Visualization& m) {
  json j;
  write_header(j, m.header);
  if (m.agv_position) j["agvPosition"] = agv_position_json(*m.agv_position);
  if (m.velocity) j["velocity"] = velocity_json(*m.velocity);
  return j;
}

json to_json(const Factsheet& m) {
  json j;
  write_header(j, m.header);
  json type = {{"seriesName", m.series_name},
               {"agvKinematic", "DIFF"},
               {"agvClass", "CARRIER"},
               {"maxLoadMass", m.max_load_mass},
               {"localizationTypes", {"DMC"}},  // fiducials on the floor
               {"navigationTypes", {"VIRTUAL_LINE_GUIDED"}}};
  put_opt(type, "seriesDescription", m.series_description);
  j["typeSpecification"] = std::move(type);
  j["physicalParameters"] = {{"speedMin", m.speed_min},
                             {"speedMax", m.speed_max},
                             {"accelerationMax", m.acceleration_max},
                             {"decelerationMax", m.deceleration_max},
                             {"heightMax", m.height_max},
                             {"width", m.width},
                             {"length", m.length}};
  json timing = {{"minOrderInterval", m.min_order_interval},
                 {"minStateInterval", m.min_state_interval}};
  put_opt(timing, "defaultStateInterval", m.default_state_interval);
  j["protocolLimits"] = {{"maxStringLens", json::object()},
                         {"maxArrayLens", json::object()},
                         {"timing", std::move(timing)}};
  json actions = json::array();
  for (const auto& a : m.agv_actions) {
    json action = {{"actionType", a.action_type}, {"actionScopes", a.action_scopes}};
    put_opt(action, "actionDescription", a.action_description);
    actions.push_back(std::move(action));
  }
  j["protocolFeatures"] = {{"optionalParameters", json::array()},
                           {"agvActions", std::move(actions)}};
  j["agvGeometry"] = json::object();
  j["loadSpecification"] = json::object();
  return j;
}

Result<Order> parse_order(std::string_view text) {
  return parse_with<Order>("order", text, [](Ctx& c, const json& j) {
    Order m;
    m.header = read_header(c, j);
    m.order_id = req_string(c, j, "", "orderId");
    m.order_update_id = req_uint32(c, j, "", "orderUpdateId");
    for_each(c, j, "", "nodes", true, [&](const json& e, const std::string& p) {
      Node n;
      n.node_id = req_string(c, e, p, "nodeId");
      n.sequence_id = req_uint32(c, e, p, "sequenceId");
      n.node_description = read_string(c, e, p, "nodeDescription", false);
      n.released = req_bool(c, e, p, "released");
      n.node_position = read_node_position(c, e, p);
      n.actions = read_actions(c, e, p, true);
      m.nodes.push_back(std::move(n));
    });
    for_each(c, j, "", "edges", true, [&](const json& e, const std::string& p) {
      Edge ed;
      ed.edge_id = req_string(c, e, p, "edgeId");
      ed.sequence_id = req_uint32(c, e, p, "sequenceId");
      ed.released = req_bool(c, e, p, "released");
      ed.start_node_id = req_string(c, e, p, "startNodeId");
      ed.end_node_id = req_string(c, e, p, "endNodeId");
      ed.max_speed = read_number(c, e, p, "maxSpeed", false);
      ed.length = read_number(c, e, p, "length", false);
      ed.actions = read_actions(c, e, p, true);
      m.edges.push_back(std::move(ed));
    });
    // 6.6.1: at least one node, and one edge fewer than nodes.
    if (!c.error && m.nodes.empty()) {
      const json n = json::array();
      c.fail("nodes", "at least one node", &n);
    }
    if (!c.error && m.edges.size() + 1 != m.nodes.size()) {
      const json n = m.edges.size();
      c.fail("edges", fmt::format("{} edges (one fewer than nodes)", m.nodes.size() - 1), &n);
    }
    return m;
  });
}

Result<InstantActions> parse_instant_actions(std::string_view text) {
  return parse_with<InstantActions>("instantActions", text, [](Ctx& c, const json& j) {
    InstantActions m;
    m.header = read_header(c, j);
    if (j.contains("actions") || !j.contains("instantActions")) {
      m.actions = read_actions(c, j, "", true);
    } else {
      for_each(c, j, "", "instantActions", true, [&](const json& e, const std::string& ep) {
        m.actions.push_back(read_action(c, e, ep));
      });
    }
    return m;
  });
}

Result<State> parse_state(std::string_view text) {
  return parse_with<State>("state", text, [](Ctx& c, const json& j) {
    State m;
    m.header = read_header(c, j);
    m.order_id = req_string(c, j, "", "orderId");
    m.order_update_id = req_uint32(c, j, "", "orderUpdateId");
    m.last_node_id = req_string(c, j, "", "lastNodeId");
    m.last_node_sequence_id = req_uint32(c, j, "", "lastNodeSequenceId");
    m.driving = req_bool(c, j, "", "driving");
    m.paused = read_bool(c, j, "", "paused", false);
    m.new_base_request = read_bool(c, j, "", "newBaseRequest", false);
    m.distance_since_last_node = read_number(c, j, "", "distanceSinceLastNode", false);
    m.operating_mode =
        req_enum(c, j, "", "operatingMode", kOperatingMode, OperatingMode::kAutomatic);
    for_each(c, j, "", "nodeStates", true, [&](const json& e, const std::string& p) {
      NodeState n;
      n.node_id = req_string(c, e, p, "nodeId");
      n.sequence_id = req_uint32(c, e, p, "sequenceId");
      n.released = req_bool(c, e, p, "released");
      n.node_position = read_node_position(c, e, p);
      m.node_states.push_back(std::move(n));
    });
    for_each(c, j, "", "edgeStates", true, [&](const json& e, const std::string& p) {
      EdgeState s;
      s.edge_id = req_string(c, e, p, "edgeId");
      s.sequence_id = req_uint32(c, e, p, "sequenceId");
      s.released = req_bool(c, e, p, "released");
      m.edge_states.push_back(std::move(s));
    });
    m.agv_position = read_agv_position(c, j);
    m.velocity = read_velocity(c, j);
    for_each(c, j, "", "actionStates", true, [&](const json& e, const std::string& p) {
      ActionState s;
      s.action_id = req_string(c, e, p, "actionId");
      s.action_type = read_string(c, e, p, "actionType", false);
      s.action_status = req_enum(c, e, p, "actionStatus", kActionStatus, ActionStatus::kWaiting);
      s.result_description = read_string(c, e, p, "resultDescription", false);
      m.action_states.push_back(std::move(s));
    });
    if (const json* b = object(c, j, "", "batteryState", true)) {
      m.battery_state.battery_charge = req_number(c, *b, "batteryState", "batteryCharge");
      m.battery_state.charging = req_bool(c, *b, "batteryState", "charging");
      m.battery_state.battery_voltage = read_number(c, *b, "batteryState", "batteryVoltage", false);
      m.battery_state.reach = read_number(c, *b, "batteryState", "reach", false);
    }
    for_each(c, j, "", "errors", true, [&](const json& e, const std::string& p) {
      VehicleError err;
      err.error_type = req_string(c, e, p, "errorType");
      err.error_description = read_string(c, e, p, "errorDescription", false);
      err.error_level = req_enum(c, e, p, "errorLevel", kErrorLevel, ErrorLevel::kWarning);
      for_each(c, e, p, "errorReferences", false, [&](const json& r, const std::string& rp) {
        err.error_references.push_back(
            {req_string(c, r, rp, "referenceKey"), req_string(c, r, rp, "referenceValue")});
      });
      m.errors.push_back(std::move(err));
    });
    if (const json* s = object(c, j, "", "safetyState", true)) {
      m.safety_state.e_stop = req_enum(c, *s, "safetyState", "eStop", kEStop, EStop::kNone);
      m.safety_state.field_violation = req_bool(c, *s, "safetyState", "fieldViolation");
    }
    return m;
  });
}

Result<Connection> parse_connection(std::string_view text) {
  return parse_with<Connection>("connection", text, [](Ctx& c, const json& j) {
    Connection m;
    m.header = read_header(c, j);
    m.connection_state =
        req_enum(c, j, "", "connectionState", kConnectionState, ConnectionState::kOnline);
    return m;
  });
}

Result<Visualization> parse_visualization(std::string_view text) {
  return parse_with<Visualization>("visualization", text, [](Ctx& c, const json& j) {
    Visualization m;
    // Every visualization field is optional in the schema; a header we can
    // attribute is still required to use the message at all.
    m.header = read_header(c, j);
    m.agv_position = read_agv_position(c, j);
    m.velocity = read_velocity(c, j);
    return m;
  });
}

Result<Factsheet> parse_factsheet(std::string_view text) {
  return parse_with<Factsheet>("factsheet", text, [](Ctx& c, const json& j) {
    Factsheet m;
    m.header.version = req_string(c, j, "", "version");
    m.header.manufacturer = req_string(c, j, "", "manufacturer");
    m.header.serial_number = req_string(c, j, "", "serialNumber");
    if (const json* t = object(c, j, "", "typeSpecification", true)) {
      m.series_name = req_string(c, *t, "typeSpecification", "seriesName");
      m.series_description = read_string(c, *t, "typeSpecification", "seriesDescription", false);
    }
    if (const json* p = object(c, j, "", "physicalParameters", true)) {
      m.speed_min = req_number(c, *p, "physicalParameters", "speedMin");
      m.speed_max = req_number(c, *p, "physicalParameters", "speedMax");
    }
    if (const json* f = object(c, j, "", "protocolFeatures", true)) {
      for_each(c, *f, "protocolFeatures", "agvActions", true,
               [&](const json& e, const std::string& p) {
                 Factsheet::AgvAction a;
                 a.action_type = req_string(c, e, p, "actionType");
                 a.action_description = read_string(c, e, p, "actionDescription", false);
                 const json* scopes = member(c, e, p, "actionScopes", true, "an array of strings");
                 if (scopes != nullptr && scopes->is_array()) {
                   for (const auto& s : *scopes) {
                     if (s.is_string()) a.action_scopes.push_back(s.get<std::string>());
                   }
                 }
                 m.agv_actions.push_back(std::move(a));
               });
    }
    return m;
  });
}

}  // namespace fleetpick::vda5050
