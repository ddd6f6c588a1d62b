// Distributions for every random quantity in a scenario, implemented here
// (not with std::*_distribution, whose output differs between standard
// libraries). Continuous distributions produce non-negative values in their
// own unit (seconds for durations); discrete ones produce counts.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/rng.h"
#include "fleetpick/core/time.h"

namespace fleetpick {

struct Fixed { double value = 0; };
struct Uniform { double lo = 0, hi = 0; };
struct Triangular { double lo = 0, mode = 0, hi = 0; };
struct Exponential { double mean = 1; };
// Parameterised by the mean and standard deviation of the variable itself
// (what people measure), not of its logarithm.
struct Lognormal { double mean = 1, sd = 0; };
// Draws uniformly from observed values (e.g. a CSV column).
struct Empirical { std::vector<double> values; };

using ContinuousDist = std::variant<Fixed, Uniform, Triangular, Exponential, Lognormal, Empirical>;

double sample(const ContinuousDist& dist, Rng& rng);
double mean_of(const ContinuousDist& dist);
// For durations given in seconds: the sample rounded to whole milliseconds.
Millis sample_duration(const ContinuousDist& dist_seconds, Rng& rng);
// Checks parameters (lo <= mode <= hi, positive means, non-empty empirical...).
Status validate(const ContinuousDist& dist, const std::string& key);
std::string describe(const ContinuousDist& dist);

struct FixedCount { int64_t value = 1; };
struct UniformCount { int64_t lo = 1, hi = 1; };
// Number of trials to the first success, support {min, min+1, ...}, with the
// given mean (>= min).
struct GeometricCount { double mean = 1; int64_t min = 1; };
// min + Poisson(mean - min).
struct PoissonCount { double mean = 1; int64_t min = 0; };
struct EmpiricalCount { std::vector<int64_t> values; };

using DiscreteDist = std::variant<FixedCount, UniformCount, GeometricCount, PoissonCount, EmpiricalCount>;

int64_t sample(const DiscreteDist& dist, Rng& rng);
double mean_of(const DiscreteDist& dist);
Status validate(const DiscreteDist& dist, const std::string& key);
std::string describe(const DiscreteDist& dist);

}  // namespace fleetpick
