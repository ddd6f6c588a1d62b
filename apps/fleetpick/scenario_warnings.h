// Warnings about a scenario that is valid but will not do what its author
// most likely meant: they go to stderr before the run, which goes ahead
// (exit 0) because the result is well defined, only empty. Read-only checks
// of the scenario's inputs; a file that cannot be read here is reported by
// the run's own loader, with its error, so these checks stay silent on it.
#pragma once

#include <optional>
#include <string>

#include "fleetpick/sim/scenario.h"

namespace fleetpick::cli {

// With orders.source csv: orders of the file released at or after the end
// of the shift (release_s >= shift, as the simulator takes them) are left
// out. When all are, a warning naming the file, the shift and the first
// release; when some are, one naming how many and the last release;
// nullopt otherwise.
std::optional<std::string> orders_outside_shift_warning(const sim::Scenario& scenario);

// Simulated pickers with awareness zone and more zones than pickers: picker
// p picks in zone p mod zones, so the zones above the pickers have nobody,
// and a robot with an item there waits until the shift ends. A warning
// naming the keys and the zones without a picker; nullopt otherwise.
std::optional<std::string> zones_without_pickers_warning(const sim::Scenario& scenario);

// Awareness zone on a generated layout with more zones than aisles: the
// zones that hold no aisle (controller::zones_without_aisles) have no work,
// so their pickers never pick. A warning naming those zones; nullopt
// otherwise (and for a layout from files, whose aisles are known only once
// it is read).
std::optional<std::string> zones_without_aisles_warning(const sim::Scenario& scenario);

// traffic.model zones on a generated layout whose aisle width lies within
// kLaneEdgeShare of a lane below the next lane count (2.9 m with 1.5 m
// lanes: one lane, where 3.0 m holds two) or above its own (3.0 m with
// 1.5 m lanes): a cm of width flips an aisle between one robot at a time
// and robots passing, and the site's throughput with it. A warning naming
// both widths; nullopt otherwise.
inline constexpr double kLaneEdgeShare = 0.1;
std::optional<std::string> aisle_lanes_on_an_edge_warning(const sim::Scenario& scenario);

// Prints the scenario's warnings to stderr, each once per process (a sweep
// asks for every point).
void warn_about_scenario(const sim::Scenario& scenario);

}  // namespace fleetpick::cli
