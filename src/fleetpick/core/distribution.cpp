#include "fleetpick/core/distribution.h"

#include <fmt/format.h>

#include <cmath>

namespace fleetpick {
namespace {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

// Knuth's multiplication method; exact for small means.
int64_t poisson_small(double mean, Rng& rng) {
  const double limit = std::exp(-mean);
  int64_t k = 0;
  double product = rng.uniform_open0();
  while (product > limit) {
    ++k;
    product *= rng.uniform_open0();
  }
  return k;
}

Error bad(const std::string& key, const std::string& what) {
  return Error{fmt::format("{}: {}", key, what)};
}

}  // namespace

double sample(const ContinuousDist& dist, Rng& rng) {
  return std::visit(
      Overloaded{
          [](const Fixed& d) { return d.value; },
          [&](const Uniform& d) { return d.lo + (d.hi - d.lo) * rng.uniform01(); },
          [&](const Triangular& d) {
            const double u = rng.uniform01();
            const double width = d.hi - d.lo;
            if (width <= 0) return d.lo;
            const double split = (d.mode - d.lo) / width;
            if (u < split) return d.lo + std::sqrt(u * width * (d.mode - d.lo));
            return d.hi - std::sqrt((1 - u) * width * (d.hi - d.mode));
          },
          [&](const Exponential& d) { return -d.mean * std::log(rng.uniform_open0()); },
          [&](const Lognormal& d) {
            if (d.sd <= 0) return d.mean;
            const double sigma2 = std::log1p((d.sd * d.sd) / (d.mean * d.mean));
            const double mu = std::log(d.mean) - sigma2 / 2;
            return std::exp(mu + std::sqrt(sigma2) * rng.normal());
          },
          [&](const Empirical& d) {
            if (d.values.empty()) return 0.0;
            const auto n = static_cast<int64_t>(d.values.size());
            return d.values[static_cast<size_t>(rng.uniform_int(0, n - 1))];
          },
      },
      dist);
}

double mean_of(const ContinuousDist& dist) {
  return std::visit(Overloaded{
                        [](const Fixed& d) { return d.value; },
                        [](const Uniform& d) { return (d.lo + d.hi) / 2; },
                        [](const Triangular& d) { return (d.lo + d.mode + d.hi) / 3; },
                        [](const Exponential& d) { return d.mean; },
                        [](const Lognormal& d) { return d.mean; },
                        [](const Empirical& d) {
                          double sum = 0;
                          for (double v : d.values) sum += v;
                          return d.values.empty() ? 0.0
                                                  : sum / static_cast<double>(d.values.size());
                        },
                    },
                    dist);
}

Millis sample_duration(const ContinuousDist& dist_seconds, Rng& rng) {
  const double s = sample(dist_seconds, rng);
  return s <= 0 ? Millis{0} : from_seconds(s);
}

Status validate(const ContinuousDist& dist, const std::string& key) {
  return std::visit(Overloaded{
                        [&](const Fixed& d) -> Status {
                          if (!(d.value >= 0)) return bad(key, "fixed value must be >= 0");
                          return {};
                        },
                        [&](const Uniform& d) -> Status {
                          if (!(d.lo >= 0 && d.lo <= d.hi))
                            return bad(key, "uniform needs 0 <= lo <= hi");
                          return {};
                        },
                        [&](const Triangular& d) -> Status {
                          if (!(d.lo >= 0 && d.lo <= d.mode && d.mode <= d.hi))
                            return bad(key, "triangular needs 0 <= lo <= mode <= hi");
                          return {};
                        },
                        [&](const Exponential& d) -> Status {
                          if (!(d.mean > 0)) return bad(key, "exponential mean must be > 0");
                          return {};
                        },
                        [&](const Lognormal& d) -> Status {
                          if (!(d.mean > 0 && d.sd >= 0))
                            return bad(key, "lognormal needs mean > 0 and sd >= 0");
                          return {};
                        },
                        [&](const Empirical& d) -> Status {
                          if (d.values.empty())
                            return bad(key, "empirical distribution has no values");
                          for (double v : d.values)
                            if (!(v >= 0)) return bad(key, "empirical values must be >= 0");
                          return {};
                        },
                    },
                    dist);
}

std::string describe(const ContinuousDist& dist) {
  return std::visit(
      Overloaded{
          [](const Fixed& d) { return fmt::format("fixed({})", d.value); },
          [](const Uniform& d) { return fmt::format("uniform({}, {})", d.lo, d.hi); },
          [](const Triangular& d) {
            return fmt::format("triangular({}, {}, {})", d.lo, d.mode, d.hi);
          },
          [](const Exponential& d) { return fmt::format("exponential(mean={})", d.mean); },
          [](const Lognormal& d) { return fmt::format("lognormal(mean={}, sd={})", d.mean, d.sd); },
          [](const Empirical& d) { return fmt::format("empirical({} values)", d.values.size()); },
      },
      dist);
}

int64_t sample(const DiscreteDist& dist, Rng& rng) {
  return std::visit(Overloaded{
                        [](const FixedCount& d) { return d.value; },
                        [&](const UniformCount& d) { return rng.uniform_int(d.lo, d.hi); },
                        [&](const GeometricCount& d) {
                          const double extra_mean = d.mean - static_cast<double>(d.min);
                          if (extra_mean <= 0) return d.min;
                          const double p = 1.0 / (extra_mean + 1.0);
                          const double g =
                              std::floor(std::log(rng.uniform_open0()) / std::log1p(-p));
                          return d.min + static_cast<int64_t>(g);
                        },
                        [&](const PoissonCount& d) {
                          double remaining = d.mean - static_cast<double>(d.min);
                          int64_t k = d.min;
                          // Poisson is additive: split large means into exact small pieces.
                          while (remaining > 30.0) {
                            k += poisson_small(30.0, rng);
                            remaining -= 30.0;
                          }
                          if (remaining > 0) k += poisson_small(remaining, rng);
                          return k;
                        },
                        [&](const EmpiricalCount& d) {
                          if (d.values.empty()) return int64_t{0};
                          const auto n = static_cast<int64_t>(d.values.size());
                          return d.values[static_cast<size_t>(rng.uniform_int(0, n - 1))];
                        },
                    },
                    dist);
}

double mean_of(const DiscreteDist& dist) {
  return std::visit(
      Overloaded{
          [](const FixedCount& d) { return static_cast<double>(d.value); },
          [](const UniformCount& d) { return static_cast<double>(d.lo + d.hi) / 2; },
          [](const GeometricCount& d) { return std::max(d.mean, static_cast<double>(d.min)); },
          [](const PoissonCount& d) { return std::max(d.mean, static_cast<double>(d.min)); },
          [](const EmpiricalCount& d) {
            double sum = 0;
            for (auto v : d.values) sum += static_cast<double>(v);
            return d.values.empty() ? 0.0 : sum / static_cast<double>(d.values.size());
          },
      },
      dist);
}

Status validate(const DiscreteDist& dist, const std::string& key) {
  return std::visit(Overloaded{
                        [&](const FixedCount& d) -> Status {
                          if (d.value < 1) return bad(key, "fixed count must be >= 1");
                          return {};
                        },
                        [&](const UniformCount& d) -> Status {
                          if (!(d.lo >= 1 && d.lo <= d.hi))
                            return bad(key, "uniform count needs 1 <= lo <= hi");
                          return {};
                        },
                        [&](const GeometricCount& d) -> Status {
                          if (d.min < 1 || d.mean < static_cast<double>(d.min))
                            return bad(key, "geometric count needs min >= 1 and mean >= min");
                          return {};
                        },
                        [&](const PoissonCount& d) -> Status {
                          if (d.min < 0 || d.mean < static_cast<double>(d.min) || d.mean > 1e6)
                            return bad(key, "poisson count needs 0 <= min <= mean <= 1e6");
                          return {};
                        },
                        [&](const EmpiricalCount& d) -> Status {
                          if (d.values.empty()) return bad(key, "empirical count has no values");
                          for (auto v : d.values)
                            if (v < 1) return bad(key, "empirical counts must be >= 1");
                          return {};
                        },
                    },
                    dist);
}

std::string describe(const DiscreteDist& dist) {
  return std::visit(
      Overloaded{
          [](const FixedCount& d) { return fmt::format("fixed({})", d.value); },
          [](const UniformCount& d) { return fmt::format("uniform({}, {})", d.lo, d.hi); },
          [](const GeometricCount& d) {
            return fmt::format("geometric(mean={}, min={})", d.mean, d.min);
          },
          [](const PoissonCount& d) {
            return fmt::format("poisson(mean={}, min={})", d.mean, d.min);
          },
          [](const EmpiricalCount& d) {
            return fmt::format("empirical({} values)", d.values.size());
          },
      },
      dist);
}

}  // namespace fleetpick
