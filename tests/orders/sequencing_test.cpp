// Pick sequencing: tour length, nearest neighbour + 2-opt (a permutation of
// the stops, never longer than nearest neighbour alone, 2-opt optimal), and
// the S-shape traversal order.
#include "fleetpick/orders/sequencing.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "fleetpick/core/rng.h"

namespace fleetpick {
namespace {

// Sites are points in the plane; distance is Euclidean (symmetric).
struct Plane {
  std::vector<Point2> points;
  SiteDistance distance() const {
    return [this](size_t a, size_t b) {
      return std::hypot(points[a].x - points[b].x, points[a].y - points[b].y);
    };
  }
};

Plane random_plane(Rng& rng, size_t n) {
  Plane p;
  for (size_t i = 0; i < n; ++i) p.points.push_back({rng.uniform01() * 100, rng.uniform01() * 40});
  return p;
}

// Nearest neighbour written independently of the module, with its tie-break
// (the lower site index), to compare the 2-opt result against.
std::vector<size_t> nearest_neighbour(size_t start, std::vector<size_t> stops,
                                      const SiteDistance& d) {
  std::vector<size_t> tour;
  size_t at = start;
  while (!stops.empty()) {
    auto best = stops.begin();
    for (auto it = stops.begin(); it != stops.end(); ++it) {
      const double di = d(at, *it), db = d(at, *best);
      if (di < db || (di == db && *it < *best)) best = it;
    }
    at = *best;
    tour.push_back(at);
    stops.erase(best);
  }
  return tour;
}

TEST(TourLength, CountsBothEnds) {
  Plane p{{{0, 0}, {3, 0}, {3, 4}, {0, 4}}};
  EXPECT_DOUBLE_EQ(tour_length(0, {1, 2}, 3, p.distance()), 3 + 4 + 3);
  EXPECT_DOUBLE_EQ(tour_length(0, {}, 2, p.distance()), 5);
  EXPECT_DOUBLE_EQ(tour_length(0, {2, 1}, 0, p.distance()), 5 + 4 + 3);
}

TEST(NearestNeighbor2Opt, OrdersStopsOnALine) {
  // Sites 0..4 at x = 0, 5, 1, 3, 10: the only sensible tour is 2, 3, 1.
  Plane p{{{0, 0}, {5, 0}, {1, 0}, {3, 0}, {10, 0}}};
  const auto tour = sequence_nearest_neighbor_2opt(0, {1, 2, 3}, 4, p.distance());
  EXPECT_EQ(tour, (std::vector<size_t>{2, 3, 1}));
  EXPECT_DOUBLE_EQ(tour_length(0, tour, 4, p.distance()), 10);
}

TEST(NearestNeighbor2Opt, TwoOptRemovesTheCrossingNearestNeighbourMakes) {
  // From the start at (0, 0), nearest neighbour goes to (1, 0) first and
  // must then come back across its own path; 2-opt uncrosses it.
  Plane p{{{0, 0}, {1, 0}, {-2, 0}, {-2, 5}, {4, 5}, {4, 0}}};
  const std::vector<size_t> stops = {1, 2, 3, 4, 5};
  const auto d = p.distance();
  const auto nn = nearest_neighbour(0, stops, d);
  const auto tour = sequence_nearest_neighbor_2opt(0, stops, 0, d);
  EXPECT_LT(tour_length(0, tour, 0, d), tour_length(0, nn, 0, d) - 1e-6);
}

TEST(NearestNeighbor2Opt, NeverLongerThanNearestNeighbourAndTwoOptOptimal) {
  Rng rng(2024);
  for (int instance = 0; instance < 150; ++instance) {
    SCOPED_TRACE(instance);
    const size_t n = 2 + static_cast<size_t>(rng.uniform_int(0, 14));
    const Plane p = random_plane(rng, n + 2);
    const auto d = p.distance();
    std::vector<size_t> stops;
    for (size_t s = 2; s < n + 2; ++s) stops.push_back(s);
    const auto tour = sequence_nearest_neighbor_2opt(0, stops, 1, d, /*max_passes=*/1000);
    // A permutation of the stops.
    std::vector<size_t> sorted = tour;
    std::sort(sorted.begin(), sorted.end());
    ASSERT_EQ(sorted, stops);
    const double length = tour_length(0, tour, 1, d);
    EXPECT_LE(length, tour_length(0, nearest_neighbour(0, stops, d), 1, d) + 1e-9);
    // No reversal of tour[i..j] shortens it by more than the module's epsilon.
    for (size_t i = 0; i < tour.size(); ++i) {
      for (size_t j = i + 1; j < tour.size(); ++j) {
        std::vector<size_t> moved = tour;
        std::reverse(moved.begin() + static_cast<std::ptrdiff_t>(i),
                     moved.begin() + static_cast<std::ptrdiff_t>(j + 1));
        EXPECT_GE(tour_length(0, moved, 1, d), length - 1e-6) << "reversing " << i << ".." << j;
      }
    }
  }
}

TEST(NearestNeighbor2Opt, ZeroPassesIsNearestNeighbour) {
  Rng rng(7);
  const Plane p = random_plane(rng, 12);
  const std::vector<size_t> stops = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  EXPECT_EQ(sequence_nearest_neighbor_2opt(0, stops, 1, p.distance(), 0),
            nearest_neighbour(0, stops, p.distance()));
}

TEST(NearestNeighbor2Opt, TiesBreakTowardsTheLowerSiteWhateverTheInputOrder) {
  // Sites 1 and 2 are both 1 m from the start.
  Plane p{{{0, 0}, {1, 0}, {-1, 0}, {0, 9}}};
  const auto d = p.distance();
  const auto a = sequence_nearest_neighbor_2opt(0, {2, 1}, 3, d);
  const auto b = sequence_nearest_neighbor_2opt(0, {1, 2}, 3, d);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.front(), 1u);
}

TEST(NearestNeighbor2Opt, TrivialInputs) {
  Plane p{{{0, 0}, {1, 1}, {2, 2}}};
  EXPECT_TRUE(sequence_nearest_neighbor_2opt(0, {}, 2, p.distance()).empty());
  EXPECT_EQ(sequence_nearest_neighbor_2opt(0, {1}, 2, p.distance()), (std::vector<size_t>{1}));
}

TEST(SShape, TraversesAislesInOrderAlternatingDirection) {
  // stops[i] with places[i]: aisles 3, 1, 2, 0 (outside), 1, 3, 0, 2.
  const std::vector<size_t> stops = {10, 11, 12, 13, 14, 15, 16, 17};
  const std::vector<StopPlace> places = {{3, 5.0}, {1, 8.0}, {2, 1.0}, {0, 0.0},
                                         {1, 2.0}, {3, 9.0}, {0, 0.0}, {2, 7.0}};
  // Aisle 1 up (2, 8), aisle 2 down (7, 1), aisle 3 up (5, 9), then the stops
  // outside aisles in the given order.
  EXPECT_EQ(sequence_s_shape(stops, places), (std::vector<size_t>{14, 11, 17, 12, 10, 15, 13, 16}));
}

TEST(SShape, DirectionAlternatesOverVisitedAislesOnly) {
  // Aisles 2 and 5 hold stops; aisles 3 and 4 are skipped, so aisle 5 is
  // the second aisle traversed and goes down.
  const std::vector<size_t> stops = {1, 2, 3, 4};
  const std::vector<StopPlace> places = {{5, 1.0}, {2, 4.0}, {5, 6.0}, {2, 3.0}};
  EXPECT_EQ(sequence_s_shape(stops, places), (std::vector<size_t>{4, 2, 3, 1}));
}

TEST(SShape, EqualPositionsBreakTowardsTheLowerStop) {
  const std::vector<size_t> stops = {9, 4, 6};
  const std::vector<StopPlace> places = {{1, 2.0}, {1, 2.0}, {1, 2.0}};
  EXPECT_EQ(sequence_s_shape(stops, places), (std::vector<size_t>{4, 6, 9}));
}

TEST(SShape, KeepsEveryStop) {
  Rng rng(5);
  std::vector<size_t> stops;
  std::vector<StopPlace> places;
  for (size_t i = 0; i < 60; ++i) {
    stops.push_back(100 + i);
    places.push_back({static_cast<int>(rng.uniform_int(0, 6)), rng.uniform01() * 30});
  }
  auto seq = sequence_s_shape(stops, places);
  std::sort(seq.begin(), seq.end());
  EXPECT_EQ(seq, stops);
}

}  // namespace
}  // namespace fleetpick
