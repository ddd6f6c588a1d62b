// Internal to the routing module: the grid search engine shared by
// distance_field, shortest_distance, validate_reachability and DistanceOracle.
//
// Costs are integers in fixed point (kStraight units per cell) so that a path
// length is an exact integer sum: the same shortest length comes out whatever
// the search order or direction, which makes distances bit-for-bit symmetric.
//
// Searches run on a PaddedGrid: the free flags with a one-cell blocked border,
// so neighbour offsets need no bounds checks.
//
// Thread safety: a PaddedGrid is immutable after construction and may be
// shared; each thread needs its own SearchScratch.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "fleetpick/routing/routing.h"

namespace fleetpick::routing_internal {

inline constexpr uint64_t kStraight = uint64_t{1} << 30;
// round(2^30 * sqrt(2)) = round(1518500249.988...); tests check it.
inline constexpr uint64_t kDiagonal = 1'518'500'250;
inline constexpr uint64_t kUnreached = std::numeric_limits<uint64_t>::max();
inline constexpr uint32_t kNoCell = std::numeric_limits<uint32_t>::max();

// The one conversion from fixed point to metres, so every entry point rounds
// the same way.
inline double to_metres(uint64_t key, double resolution) {
  return static_cast<double>(key) * (resolution / static_cast<double>(kStraight));
}
inline float to_metres_float(uint64_t key, double resolution) {
  return key == kUnreached ? std::numeric_limits<float>::infinity()
                           : static_cast<float>(to_metres(key, resolution));
}

class PaddedGrid {
 public:
  explicit PaddedGrid(const OccupancyGrid& grid);

  uint32_t index(Cell c) const {
    return static_cast<uint32_t>((c.row + 1) * stride_ + (c.col + 1));
  }
  Cell cell_at(uint32_t index) const {
    return Cell{static_cast<int>(index % stride_) - 1, static_cast<int>(index / stride_) - 1};
  }
  bool is_free(uint32_t index) const { return free_[index] != 0; }
  size_t size() const { return free_.size(); }
  int64_t stride() const { return stride_; }
  const uint8_t* free_data() const { return free_.data(); }
  const OccupancyGrid& grid() const { return *grid_; }

 private:
  const OccupancyGrid* grid_;
  int64_t stride_;
  std::vector<uint8_t> free_;
};

struct QueueEntry {
  uint64_t key;
  uint32_t index;
};

// A FIFO on a power-of-two ring. Only the search wavefront is live at any
// time, so the ring stays small (it fits in cache) however large the grid.
class RingQueue {
 public:
  void clear() { head_ = tail_ = 0; }
  bool empty() const { return head_ == tail_; }
  const QueueEntry& front() const { return buf_[head_ & mask_]; }
  void pop() { ++head_; }
  void push(QueueEntry e) {
    if (tail_ - head_ == buf_.size()) {
      grow();
    }
    buf_[tail_++ & mask_] = e;
  }

 private:
  void grow();

  std::vector<QueueEntry> buf_;
  size_t mask_ = 0, head_ = 0, tail_ = 0;
};

// Reused between searches so that a search allocates nothing once warm.
struct SearchScratch {
  std::vector<uint64_t> dist;  // by padded index
  RingQueue straight, diagonal;
};

// One scratch per thread for the free functions (distance_field and friends),
// which have no object to own one. It keeps O(cells) memory until thread exit.
SearchScratch& thread_scratch();

// Exact Dijkstra from `source` (a free padded index). Edge costs take only two
// values, so instead of a heap it keeps one FIFO queue per cost: cells leave
// the search in nondecreasing distance, hence keys pushed into each queue
// (settled distance + that queue's cost) are nondecreasing too, each queue
// stays sorted, and the minimum is the smaller of the two heads. O(cells),
// no heap. A cell is pushed only on a strict improvement, so an entry whose
// key differs from dist[] is stale and skipped (lazy deletion).
//
// on_settle(index) is called once per cell as its distance becomes final, in
// nondecreasing distance order; returning false stops the search (cells not
// yet settled then hold tentative distances). Afterwards scratch.dist holds
// the distances (kUnreached where none).
template <typename OnSettle>
void dijkstra(const PaddedGrid& grid, uint32_t source, SearchScratch& scratch,
              OnSettle&& on_settle) {
  scratch.dist.assign(grid.size(), kUnreached);
  scratch.straight.clear();
  scratch.diagonal.clear();
  if (!grid.is_free(source)) {
    return;
  }

  const uint8_t* free = grid.free_data();
  uint64_t* dist = scratch.dist.data();
  RingQueue& qs = scratch.straight;
  RingQueue& qd = scratch.diagonal;
  const int64_t w = grid.stride();

  dist[source] = 0;
  qs.push({0, source});
  while (true) {
    QueueEntry e;
    if (!qs.empty()) {
      if (!qd.empty() && qd.front().key < qs.front().key) {
        e = qd.front();
        qd.pop();
      } else {
        e = qs.front();
        qs.pop();
      }
    } else if (!qd.empty()) {
      e = qd.front();
      qd.pop();
    } else {
      break;
    }
    if (e.key != dist[e.index]) {
      continue;
    }
    if (!on_settle(e.index)) {
      return;
    }

    const int64_t u = e.index;
    const uint64_t ks = e.key + kStraight, kd = e.key + kDiagonal;
    const auto relax = [dist](RingQueue& q, int64_t v, uint64_t key) {
      if (key < dist[v]) {
        dist[v] = key;
        q.push({key, static_cast<uint32_t>(v)});
      }
    };
    const bool east = free[u + 1], west = free[u - 1], north = free[u + w], south = free[u - w];
    if (east) {
      relax(qs, u + 1, ks);
    }
    if (west) {
      relax(qs, u - 1, ks);
    }
    if (north) {
      relax(qs, u + w, ks);
    }
    if (south) {
      relax(qs, u - w, ks);
    }
    // No corner cutting: a diagonal step needs both orthogonal cells free.
    if (north && east && free[u + w + 1]) {
      relax(qd, u + w + 1, kd);
    }
    if (north && west && free[u + w - 1]) {
      relax(qd, u + w - 1, kd);
    }
    if (south && east && free[u - w + 1]) {
      relax(qd, u - w + 1, kd);
    }
    if (south && west && free[u - w - 1]) {
      relax(qd, u - w - 1, kd);
    }
  }
}

}  // namespace fleetpick::routing_internal
