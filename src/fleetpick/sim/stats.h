// Small-sample statistics shared by compare, sweep and size: Student t
// quantiles for confidence intervals over replications (pure), and the worker
// pool that runs their replications.
//
// The tables cover 1..30 degrees of freedom; beyond that the normal quantile
// is used (at most 2 % narrower than the exact t at 31 df).
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace fleetpick::sim {

// Two-sided 95 % (the 0.975 quantile). df = 0 gives 0 (no interval).
double t975(size_t df);
// One-sided 95 % (the 0.95 quantile). df = 0 gives 0 (no interval).
double t95(size_t df);
// The t with P(|T| <= t) = coverage for Student's T with df degrees of
// freedom, at any coverage in (0, 1): for intervals at other levels than
// 95 %, e.g. simultaneous ones (Bonferroni: 1 - 0.05 / m for m intervals).
// Exact to about 1e-9 (the closed-form series of the t distribution for
// integer df, Abramowitz & Stegun 26.7.3-4, inverted by bisection); elementary
// functions only. df = 0 gives 0.
double t_two_sided(double coverage, size_t df);

struct SampleStats {
  double mean = 0;
  double sd = 0;  // sample standard deviation (n - 1); 0 when n < 2
  size_t n = 0;
  double standard_error() const;
};
// REQUIRES nothing; an empty sample gives zeros.
SampleStats sample_stats(const std::vector<double>& values);

// Runs job(0) .. job(jobs - 1) on `threads` threads (the caller's included),
// each job once, in no fixed order; job j must write only its own slot, so
// results do not depend on the thread count. `progress(done, jobs)`, if set,
// is called after each job, one call at a time.
void run_jobs(size_t jobs, int threads, const std::function<void(size_t)>& job,
              const std::function<void(size_t, size_t)>& progress);

}  // namespace fleetpick::sim
