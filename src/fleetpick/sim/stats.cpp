#include "fleetpick/sim/stats.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <numbers>
#include <thread>

namespace fleetpick::sim {

double t975(size_t df) {
  static const double table[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                                 2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                                 2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                                 2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (df == 0) return 0;
  if (df <= 30) return table[df - 1];
  return 1.96;
}

namespace {

// P(|T| <= t), T ~ Student t with df >= 1 degrees of freedom.
double t_central(double t, size_t df) {
  const double theta = std::atan(t / std::sqrt(static_cast<double>(df)));
  const double c = std::cos(theta), s = std::sin(theta), c2 = c * c;
  if (df % 2 == 1) {
    // (2/pi) (theta + sin(theta) (cos + 2/3 cos^3 + (2*4)/(3*5) cos^5 + ...)), last cos^(df-2).
    double sum = 0, term = c;
    for (size_t k = 1; 2 * k + 1 <= df; ++k) {
      sum += term;
      term *= c2 * static_cast<double>(2 * k) / static_cast<double>(2 * k + 1);
    }
    return 2 / std::numbers::pi * (theta + (df > 1 ? s * sum : 0));
  }
  // sin(theta) (1 + 1/2 cos^2 + (1*3)/(2*4) cos^4 + ...), last cos^(df-2).
  double sum = 0, term = 1;
  for (size_t k = 0; 2 * k + 2 <= df; ++k) {
    sum += term;
    term *= c2 * static_cast<double>(2 * k + 1) / static_cast<double>(2 * k + 2);
  }
  return s * sum;
}

}  // namespace

double t_two_sided(double coverage, size_t df) {
  if (df == 0 || !(coverage > 0)) return 0;
  double lo = 0, hi = 1;
  while (t_central(hi, df) < coverage && hi < 1e12) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-10 * hi; ++i) {
    const double mid = (lo + hi) / 2;
    (t_central(mid, df) < coverage ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

double t95(size_t df) {
  static const double table[] = {6.314, 2.920, 2.353, 2.132, 2.015, 1.943, 1.895, 1.860,
                                 1.833, 1.812, 1.796, 1.782, 1.771, 1.761, 1.753, 1.746,
                                 1.740, 1.734, 1.729, 1.725, 1.721, 1.717, 1.714, 1.711,
                                 1.708, 1.706, 1.703, 1.701, 1.699, 1.697};
  if (df == 0) return 0;
  if (df <= 30) return table[df - 1];
  return 1.645;
}

double SampleStats::standard_error() const {
  return n < 2 ? 0.0 : sd / std::sqrt(static_cast<double>(n));
}

SampleStats sample_stats(const std::vector<double>& values) {
  SampleStats s;
  s.n = values.size();
  if (values.empty()) return s;
  double sum = 0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return s;
  double ss = 0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(ss / static_cast<double>(values.size() - 1));
  return s;
}

void run_jobs(size_t jobs, int threads, const std::function<void(size_t)>& job,
              const std::function<void(size_t, size_t)>& progress) {
  std::atomic<size_t> next{0};
  std::mutex progress_mutex;
  size_t done = 0;
  auto worker = [&] {
    for (size_t j = next++; j < jobs; j = next++) {
      job(j);
      if (progress) {
        std::lock_guard lock(progress_mutex);
        progress(++done, jobs);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

}  // namespace fleetpick::sim
