// DistanceOracle: site-to-site distances from cached per-site rows.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "fleetpick/routing/search.h"

namespace fleetpick {

namespace ri = routing_internal;

namespace {

// Per cached row besides its floats: the vector header, its heap block header,
// the unique_ptr and the LRU list node (two links and the value).
constexpr size_t kRowOverheadBytes = sizeof(std::vector<float>) + 6 * sizeof(void*);

}  // namespace

struct DistanceOracle::Engine {
  explicit Engine(const OccupancyGrid& grid) : padded(grid) {}

  // The row of a site with a free cell: its distance to every site. The
  // search stops once every site cell is settled.
  std::vector<float> compute_row(size_t site, ri::SearchScratch& scratch) const {
    size_t remaining = distinct_site_cells;
    const uint8_t* mark = site_mark.data();
    ri::dijkstra(padded, site_index[site], scratch,
                 [&](uint32_t i) { return !(mark[i] && --remaining == 0); });
    std::vector<float> row(site_index.size());
    const double res = padded.grid().resolution();
    for (size_t b = 0; b < site_index.size(); ++b) {
      row[b] = site_index[b] == ri::kNoCell ? std::numeric_limits<float>::infinity()
                                            : ri::to_metres_float(scratch.dist[site_index[b]], res);
    }
    return row;
  }

  ri::PaddedGrid padded;
  std::vector<uint32_t> site_index;  // padded index of each site's free cell, or kNoCell
  std::vector<uint8_t> site_mark;    // by padded index: 1 if some site is there
  size_t distinct_site_cells = 0;
  ri::SearchScratch scratch;  // for the calling thread
};

DistanceOracle::DistanceOracle(const OccupancyGrid& grid, std::vector<Point2> sites,
                               size_t memory_budget_bytes)
    : grid_(grid),
      sites_(std::move(sites)),
      budget_bytes_(memory_budget_bytes),
      engine_(std::make_unique<Engine>(grid)) {
  const size_t n = sites_.size();
  site_cells_.resize(n);
  rows_.resize(n);
  lru_pos_.resize(n, lru_.end());
  engine_->site_index.assign(n, ri::kNoCell);
  engine_->site_mark.assign(engine_->padded.size(), 0);
  for (size_t i = 0; i < n; ++i) {
    const auto cell = grid_.cell_of(sites_[i]);
    if (!cell || !grid_.is_free(*cell)) {
      continue;
    }
    site_cells_[i] = *cell;
    const uint32_t pi = engine_->padded.index(*cell);
    engine_->site_index[i] = pi;
    if (!engine_->site_mark[pi]) {
      engine_->site_mark[pi] = 1;
      ++engine_->distinct_site_cells;
    }
  }
  row_bytes_ = n * sizeof(float) + kRowOverheadBytes;
  max_rows_ = std::max<size_t>(1, budget_bytes_ / row_bytes_);
}

DistanceOracle::~DistanceOracle() = default;
DistanceOracle::DistanceOracle(DistanceOracle&&) noexcept = default;

size_t DistanceOracle::memory_bytes() const { return lru_.size() * row_bytes_; }

void DistanceOracle::touch(size_t site) {
  // With room for every row nothing is ever evicted, so recency is moot.
  if (max_rows_ >= sites_.size()) {
    return;
  }
  lru_.splice(lru_.begin(), lru_, lru_pos_[site]);
}

void DistanceOracle::insert_row(size_t site, std::unique_ptr<std::vector<float>> row) {
  if (lru_.size() >= max_rows_) {
    const size_t victim = lru_.back();
    lru_.pop_back();
    rows_[victim].reset();
    lru_pos_[victim] = lru_.end();
  }
  rows_[site] = std::move(row);
  lru_.push_front(site);
  lru_pos_[site] = lru_.begin();
}

const std::vector<float>& DistanceOracle::row(size_t site) {
  if (!rows_[site]) {
    insert_row(site,
               std::make_unique<std::vector<float>>(engine_->compute_row(site, engine_->scratch)));
    ++rows_computed_;
  } else {
    touch(site);
  }
  return *rows_[site];
}

std::optional<double> DistanceOracle::distance(size_t a, size_t b) {
  if (!site_cells_[a] || !site_cells_[b]) {
    return std::nullopt;
  }
  if (a == b) {
    return 0.0;
  }
  float d;
  if (rows_[a]) {
    touch(a);
    d = (*rows_[a])[b];
  } else if (rows_[b]) {
    touch(b);
    d = (*rows_[b])[a];
  } else {
    d = row(a)[b];
  }
  if (std::isinf(d)) {
    return std::nullopt;
  }
  return static_cast<double>(d);
}

void DistanceOracle::warm(const std::vector<size_t>& sites) { warm_parallel(sites, 1); }

void DistanceOracle::warm_parallel(const std::vector<size_t>& sites, int threads) {
  // Serially querying `sites` in order would leave the last max_rows_
  // distinct (usable) sites cached, most recent first: only those are worth
  // computing.
  std::vector<size_t> keep;  // most recent first
  std::vector<uint8_t> seen(sites_.size(), 0);
  for (auto it = sites.rbegin(); it != sites.rend() && keep.size() < max_rows_; ++it) {
    const size_t s = *it;
    if (seen[s] || !site_cells_[s]) {
      continue;
    }
    seen[s] = 1;
    keep.push_back(s);
  }
  std::vector<size_t> missing;
  for (size_t s : keep) {
    if (!rows_[s]) {
      missing.push_back(s);
    }
  }

  // Compute the missing rows; each worker claims the next unclaimed one, and
  // each result goes to its own slot, so the outcome is independent of timing.
  std::vector<std::unique_ptr<std::vector<float>>> computed(missing.size());
  std::atomic<size_t> next{0};
  const auto work = [&](ri::SearchScratch& scratch) {
    for (size_t k = next++; k < missing.size(); k = next++) {
      computed[k] = std::make_unique<std::vector<float>>(engine_->compute_row(missing[k], scratch));
    }
  };
  size_t workers = threads > 0 ? static_cast<size_t>(threads)
                               : std::max<size_t>(1, std::thread::hardware_concurrency());
  workers = std::max<size_t>(1, std::min(workers, missing.size()));
  {
    // Declared before the pool so that the threads are joined before their
    // scratch goes away.
    std::vector<ri::SearchScratch> scratch(workers - 1);
    std::vector<std::jthread> pool;
    for (size_t t = 0; t + 1 < workers; ++t) {
      pool.emplace_back([&, t] { work(scratch[t]); });
    }
    work(engine_->scratch);
  }  // joins

  // Commit. Rows already cached move to the front first, so inserting the new
  // ones only ever evicts rows that are not kept; then replay the order.
  for (auto it = keep.rbegin(); it != keep.rend(); ++it) {
    if (rows_[*it]) {
      lru_.splice(lru_.begin(), lru_, lru_pos_[*it]);
    }
  }
  for (size_t k = missing.size(); k-- > 0;) {
    insert_row(missing[k], std::move(computed[k]));
  }
  rows_computed_ += missing.size();
  for (auto it = keep.rbegin(); it != keep.rend(); ++it) {
    lru_.splice(lru_.begin(), lru_, lru_pos_[*it]);
  }
}

}  // namespace fleetpick
