// VDA 5050 messages as typed structs: the subset of the 2.0.0 / 2.1.0
// schemas (third_party/vda5050/) that fleetpick's master control and its
// vehicle simulator use. Field names follow the spec in snake_case; optional
// schema fields are std::optional (absent on the wire when empty), required
// ones are plain members. Enumerations are C++ enums; their wire spelling is
// in codec.h. Units are the spec's: metres, radians, m/s, percent.
//
// Version differences that matter here (docs/vda5050.md has the full list):
// 2.1.0 added state.maps, edge corridors and the map instant actions; we
// emit none of them, so a 2.0.0 message differs from a 2.1.0 one only in
// its header.version. Parsing accepts both and ignores unknown fields.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace fleetpick::vda5050 {

enum class ProtocolVersion { kV2_0_0, kV2_1_0 };

// Every message starts with these fields (not an object on the wire).
struct Header {
  uint32_t header_id = 0;
  std::string timestamp;  // ISO 8601 UTC, e.g. "2026-12-15T05:40:36.123Z"
  std::string version = "2.1.0";
  std::string manufacturer;
  std::string serial_number;
};

enum class BlockingType { kNone, kSoft, kHard };

struct ActionParameter {
  std::string key;
  nlohmann::json value;  // the schema allows any scalar, array or object
};

struct Action {
  std::string action_type;
  std::string action_id;
  std::optional<std::string> action_description;
  BlockingType blocking_type = BlockingType::kHard;
  std::vector<ActionParameter> action_parameters;
};

struct NodePosition {
  double x = 0, y = 0;
  std::optional<double> theta;
  std::optional<double> allowed_deviation_xy;
  std::optional<double> allowed_deviation_theta;
  std::string map_id;
};

struct Node {
  std::string node_id;
  uint32_t sequence_id = 0;  // even: nodes and edges share one sequence
  std::optional<std::string> node_description;
  bool released = true;  // released = base, not released = horizon
  std::optional<NodePosition> node_position;
  std::vector<Action> actions;
};

struct Edge {
  std::string edge_id;
  uint32_t sequence_id = 0;  // odd
  bool released = true;
  std::string start_node_id;
  std::string end_node_id;
  std::optional<double> max_speed;
  std::optional<double> length;
  std::vector<Action> actions;
};

struct Order {
  Header header;
  std::string order_id;
  uint32_t order_update_id = 0;
  std::vector<Node> nodes;
  std::vector<Edge> edges;
};

struct InstantActions {
  Header header;
  std::vector<Action> actions;
};

// PAUSED is in the spec's action table (6.8.2) and the 2.0.0 schema but not
// in the 2.1.0 state schema's enum: we parse it and never send it.
enum class ActionStatus { kWaiting, kInitializing, kRunning, kPaused, kFinished, kFailed };

struct NodeState {
  std::string node_id;
  uint32_t sequence_id = 0;
  bool released = true;
  std::optional<NodePosition> node_position;
};

struct EdgeState {
  std::string edge_id;
  uint32_t sequence_id = 0;
  bool released = true;
};

struct AgvPosition {
  double x = 0, y = 0, theta = 0;
  std::string map_id;
  bool position_initialized = true;
  std::optional<double> localization_score;
};

struct Velocity {
  std::optional<double> vx, vy, omega;
};

struct ActionState {
  std::string action_id;
  std::optional<std::string> action_type;
  ActionStatus action_status = ActionStatus::kWaiting;
  std::optional<std::string> result_description;
};

struct BatteryState {
  double battery_charge = 100;  // percent
  bool charging = false;
  std::optional<double> battery_voltage;
  std::optional<double> reach;  // metres
};

enum class ErrorLevel { kWarning, kFatal };

struct ErrorReference {
  std::string reference_key;
  std::string reference_value;
};

struct VehicleError {
  std::string error_type;
  std::vector<ErrorReference> error_references;
  std::optional<std::string> error_description;
  ErrorLevel error_level = ErrorLevel::kWarning;
};

enum class OperatingMode { kAutomatic, kSemiautomatic, kManual, kService, kTeachin };
enum class EStop { kAutoack, kManual, kRemote, kNone };

struct SafetyState {
  EStop e_stop = EStop::kNone;
  bool field_violation = false;
};

struct State {
  Header header;
  std::string order_id;  // "" when the vehicle holds no order
  uint32_t order_update_id = 0;
  std::string last_node_id;
  uint32_t last_node_sequence_id = 0;
  bool driving = false;
  std::optional<bool> paused;
  std::optional<bool> new_base_request;
  std::optional<double> distance_since_last_node;
  OperatingMode operating_mode = OperatingMode::kAutomatic;
  std::vector<NodeState> node_states;
  std::vector<EdgeState> edge_states;
  std::optional<AgvPosition> agv_position;
  std::optional<Velocity> velocity;
  std::vector<ActionState> action_states;
  BatteryState battery_state;
  std::vector<VehicleError> errors;
  SafetyState safety_state;
};

enum class ConnectionState { kOnline, kOffline, kConnectionBroken };

struct Connection {
  Header header;
  ConnectionState connection_state = ConnectionState::kOnline;
};

struct Visualization {
  Header header;
  std::optional<AgvPosition> agv_position;
  std::optional<Velocity> velocity;
};

// The factsheet fields a master reads (6.15); the codec writes a complete,
// schema-valid factsheet from them with the rest at conservative defaults.
struct Factsheet {
  Header header;
  std::string series_name = "fleetpick-amr";
  std::optional<std::string> series_description;
  double max_load_mass = 50;                                  // kg
  double speed_min = 0.01, speed_max = 1.5;                   // m/s
  double acceleration_max = 1.0, deceleration_max = 1.0;      // m/s^2
  double height_max = 0.5, width = 0.6, length = 0.8;         // metres
  double min_order_interval = 0.1, min_state_interval = 0.1;  // seconds
  std::optional<double> default_state_interval;
  // Action types the vehicle supports, with the scopes INSTANT / NODE / EDGE.
  struct AgvAction {
    std::string action_type;
    std::vector<std::string> action_scopes;
    std::optional<std::string> action_description;
  };
  std::vector<AgvAction> agv_actions;
};

}  // namespace fleetpick::vda5050
