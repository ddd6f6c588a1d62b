// A scenario: everything a simulation run depends on (layout, demand, fleet,
// pickers, policy, output), with documented defaults (docs/scenario.md).
//
// Loading is strict: an unknown or duplicate key, a wrong type or a value out
// of its documented range is an error naming the key path (and file, line and
// column for YAML input) and what was expected. Every key is declared once in
// scenario_schema.h. Durations accept "250ms", "90s", "1.5min", "8h" or a bare number
// of seconds; distances "10m" or a bare number of metres; speeds "1.2m/s".
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fleetpick/controller/config.h"
#include "fleetpick/core/distribution.h"
#include "fleetpick/dwell/policy.h"
#include "fleetpick/orders/sequencing.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/site/layout.h"
#include "fleetpick/warehouse/generator.h"

namespace fleetpick::sim {

// The layout section lives with the site (site/layout.h), the picker rules
// with the controller that applies them (controller/config.h).
using controller::PickerAwareness;
using controller::PickerDispatch;
using controller::StationRule;
using fleetpick::LayoutSection;
using fleetpick::LayoutSource;
enum class OrderSource { kPoisson, kCsv };

struct OrdersSection {
  OrderSource source = OrderSource::kPoisson;
  OrderStreamDef stream;
  std::string csv;  // for kCsv
  // An infinite backlog: the order server always has generated orders, each
  // released the moment it is taken; throughput is then the site's maximum
  // sustainable rate. The rate and profile are not used.
  bool saturation = false;
};

// Orders a saturated run generates: more than the pickers could serve in the
// shift at the mean service time, plus a full order set for every robot.
size_t saturation_order_count(const struct Scenario& scenario);

struct OrderServerSection {
  int totes_per_robot = 4;  // K: orders per order set
  SequencingMethod sequencing = SequencingMethod::kNearestNeighbor2Opt;
};

struct StationSection {
  int lanes = 2;  // robots served at once per station
  ContinuousDist time_s = Fixed{20};
  // Pickers of pickers.count assigned to each station of the kind
  // (docs/model.md "Staffed stations"): a staffed station serves a robot only
  // with one of its staff there; between robots they pick. 0: no staff
  // needed, the station serves on its own.
  int staff = 0;
};

// Which induction / packing station a robot uses when the layout has
// several (controller/station_choice.h).
struct StationsSection {
  StationRule rule = StationRule::kNearest;
};

// Robot batteries and chargers (docs/model.md "Charging"). Levels are % of
// a full charge. Off by default: the outputs are then as without it.
struct ChargingSection {
  bool enabled = false;
  double drain_per_km = 0.5;    // % per km driven
  double drain_per_hour = 8.0;  // % per hour on shift, any state but charging
  double threshold = 30.0;      // below it, a robot charges before its next induction
  double critical = 10.0;       // below it at a stop or parked, it leaves service to charge at once
  double rate_per_hour = 60.0;  // % gained per hour on a charger
  double leave_at = 90.0;       // it leaves the charger at this level
  double initial = 100.0;       // robot 0's level at the shift's start
  double initial_spread = 0.0;  // robot r starts at initial - spread * r / (robots - 1)
};

struct RobotSection {
  int count = 60;
  double speed_mps = 1.0;
  // Per pick stop (docs/model.md "Other timings"): braking and aligning at
  // the face before the dwell starts, and accelerating away after it.
  Millis dock_time{3000};
  Millis departure_time{1000};
};

// Robots in aisles (docs/model.md "Traffic"): `none` = robots pass through
// each other; `zones` = each pick aisle holds at most `lanes` robots, lanes
// from its corridor width, and a robot at a full aisle's mouth waits.
enum class TrafficModel { kNone, kZones };

struct TrafficSection {
  TrafficModel model = TrafficModel::kNone;
  double lane_width_m = 1.5;     // a 3 m aisle: 2 lanes; 1.5 to 2.99 m: 1
  double robot_spacing_m = 1.5;  // along a lane: a robot's length and its gap
  int report_aisles = 5;         // the worst aisles listed in the summary
};

// What the controller is told of where pickers are: `exact` (the simulated
// world's truth) or `estimated` (controller/picker_estimator.h, as a live
// site without a position feed knows it).
enum class PositionKnowledge { kExact, kEstimated };

// Whether idle simulated pickers walk a beat looking for waiting robots
// (docs/model.md, "Patrol"): `auto` patrols exactly when awareness is
// `visibility`, the one mode in which where an idle picker stands decides
// which robots it knows of.
enum class PatrolMode { kAuto, kOn, kOff };

struct PickerSection {
  int count = 20;
  double speed_mps = 1.2;
  PickerDispatch dispatch = PickerDispatch::kNearest;
  PickerAwareness awareness = PickerAwareness::kAll;
  int zones = 1;                                // for awareness: zone
  double visibility_radius_m = 15.0;            // for awareness: visibility
  Millis visibility_fallback{Millis{120'000}};  // then any idle picker is directed
  ContinuousDist pick_time_per_line_s = Lognormal{6.0, 3.0};
  ContinuousDist pick_time_per_unit_s = Lognormal{2.5, 1.0};
  ContinuousDist place_time_per_line_s = Lognormal{10.0, 4.0};
  ContinuousDist maintenance_time_per_line_s = Lognormal{20.0, 8.0};
  PositionKnowledge position_knowledge = PositionKnowledge::kExact;
  PatrolMode patrol = PatrolMode::kAuto;
  Millis patrol_pause{0};  // a patrolling picker stands this long at each look point
};

// Whether the scenario's idle simulated pickers patrol (PatrolMode::kAuto
// resolved against the awareness).
bool pickers_patrol(const PickerSection& pickers);

struct OutputSection {
  Millis time_series_interval{Millis{15 * 60 * 1000}};
  bool event_log = false;
};

struct Scenario {
  std::string name = "default";
  uint64_t seed = 1;
  Millis shift{Millis{8 * 3600 * 1000}};
  // Orders still open at the end of the shift are reported, not completed.
  // Every KPI is measured over [warm_up, shift) (sim/metrics.h); 0 = all.
  Millis warm_up{0};
  LayoutSection layout;
  OrdersSection orders;
  OrderServerSection order_server;
  StationSection induction{4, Fixed{15}, 0};
  StationSection packing{4, Fixed{15}, 0};
  StationsSection stations;
  RobotSection robots;
  TrafficSection traffic;
  ChargingSection charging;
  PickerSection pickers;
  DwellPolicyDef policy;
  OutputSection output;
  // Not a key: the folder of the scenario file whose relative paths were
  // resolved against it ("" when none was). The paths are kept resolved,
  // for use; scenario_to_yaml writes them back as the file gave them, so the
  // written scenario, its hash and a run's id do not depend on the folder
  // the command ran in.
  std::string file_dir;
};

// The embedded default: the default layout, 60 robots, 20 pickers, 8 h, 1500
// orders/h on average with a morning ramp, a lunch dip and an afternoon peak.
Scenario default_scenario();

// Applies a YAML document on top of `base`. `source` names the file in errors.
Result<Scenario> apply_scenario_yaml(const Scenario& base, const std::string& yaml_text,
                                     const std::string& source);
Result<Scenario> load_scenario_file(const std::string& path);
// `--set a.b.c=value`: value is read as a YAML scalar/flow node.
Result<Scenario> apply_override(const Scenario& base, const std::string& assignment);
// The scenario a command runs: the default, or `scenario_file` (if not empty)
// on top of it, then each `--set` in order; the cross-key checks run once at
// the end, so they judge the combination, not a half-applied step.
Result<Scenario> resolve_scenario(const std::string& scenario_file,
                                  const std::vector<std::string>& overrides);
// Checks cross-key constraints (a path a source needs, shares with a positive
// sum, the memory a run would need); each key's own type and range is checked
// when it is read (scenario_schema.h).
Status validate_scenario(const Scenario& scenario);
// The fully resolved scenario as YAML, with paths as the scenario file gave
// them (Scenario::file_dir): what its hash, a run's id and the reports are
// made of, the same from any current folder. Loadable again from the
// scenario file's folder.
std::string scenario_to_yaml(const Scenario& scenario);
// The same, with every path absolute: loadable again from anywhere
// (`--print-scenario`).
std::string scenario_to_yaml_with_absolute_paths(const Scenario& scenario);

Result<Millis> parse_duration(const std::string& text);
std::string format_duration(Millis d);

}  // namespace fleetpick::sim
