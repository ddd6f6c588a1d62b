// The internal search engine: its queue and the Dijkstra invariants that the
// oracle's early exit relies on.

#include "fleetpick/routing/search.h"

#include <gtest/gtest.h>

#include <deque>

#include "fleetpick/core/rng.h"
#include "routing/layouts.h"

namespace fleetpick::routing_internal {
namespace {

TEST(RingQueue, StaysFirstInFirstOutAcrossGrowthWhileWrapped) {
  RingQueue q;
  std::deque<uint32_t> model;
  Rng rng(5, StreamKind::kLayout, 9);
  uint32_t next = 0;
  // Pushes outnumber pops, so the ring grows many times with its head at
  // arbitrary positions.
  for (int step = 0; step < 20000; ++step) {
    if (model.empty() || rng.uniform_int(0, 2) != 0) {
      q.push({uint64_t{next} * 3, next});
      model.push_back(next++);
    } else {
      ASSERT_FALSE(q.empty());
      EXPECT_EQ(q.front().index, model.front());
      EXPECT_EQ(q.front().key, uint64_t{model.front()} * 3);
      q.pop();
      model.pop_front();
    }
  }
  EXPECT_GT(model.size(), 2048u);
  while (!model.empty()) {
    ASSERT_FALSE(q.empty());
    EXPECT_EQ(q.front().index, model.front());
    q.pop();
    model.pop_front();
  }
  EXPECT_TRUE(q.empty());
}

TEST(Dijkstra, SettlesEachReachableCellOnceInNondecreasingOrder) {
  // A large floor with obstacles, so the wavefront is long and ragged.
  Warehouse w;
  w.bounds = Rect{0, 0, 200, 150};
  for (int i = 0; i < 30; ++i) {
    w.shelves.push_back(Rect{5.0 + 6.3 * i, 10, 7.2 + 6.3 * i, 140});
  }
  const OccupancyGrid g = OccupancyGrid::from_warehouse(w);
  const PaddedGrid padded(g);
  SearchScratch scratch;
  std::vector<int> settled(padded.size(), 0);
  uint64_t last = 0;
  bool ordered = true;
  size_t count = 0;
  dijkstra(padded, padded.index(Cell{1, 1}), scratch, [&](uint32_t i) {
    ++settled[i];
    ++count;
    if (scratch.dist[i] < last) {
      ordered = false;
    }
    last = scratch.dist[i];
    return true;
  });
  EXPECT_TRUE(ordered);
  EXPECT_EQ(count, g.free_cell_count());  // one connected floor
  EXPECT_EQ(*std::max_element(settled.begin(), settled.end()), 1);
}

TEST(Dijkstra, StopsWhenTheCallbackSaysSo) {
  const OccupancyGrid g = routing_test::open_grid(50, 50);
  const PaddedGrid padded(g);
  SearchScratch scratch;
  size_t count = 0;
  dijkstra(padded, padded.index(Cell{25, 25}), scratch, [&](uint32_t) { return ++count < 10; });
  EXPECT_EQ(count, 10u);
}

}  // namespace
}  // namespace fleetpick::routing_internal
