// core/chunked_table.h: records keep their values across growth, a chunk is
// freed exactly when its last id is released (and its records' destructors
// run then), ids never made count once released, and an id is released
// once only.
#include "fleetpick/core/chunked_table.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace fleetpick {
namespace {

using Table = ChunkedTable<std::string, 6>;  // chunks of 64 ids
constexpr size_t kChunk = Table::kChunk;

TEST(ChunkedTable, RecordsStayPutWhileTheTableGrows) {
  Table table;
  EXPECT_EQ(table.size(), 0u);
  EXPECT_FALSE(table.held(0));
  std::string& first = table.push_back("order 0");
  for (int i = 1; i < 150; ++i) table.push_back("order " + std::to_string(i));
  EXPECT_EQ(table.size(), 150u);
  EXPECT_EQ(&first, &table[0]);  // growth moved nothing
  for (size_t i = 0; i < 150; ++i) EXPECT_EQ(table[i], "order " + std::to_string(i));
  EXPECT_EQ(table.chunks_held(), 3u);
  EXPECT_TRUE(table.held(150));  // in the last chunk, not made yet
  EXPECT_FALSE(table.held(3 * kChunk));
}

TEST(ChunkedTable, AChunkIsFreedWhenItsLastIdIsReleased) {
  Table table;
  for (size_t i = 0; i < 2 * kChunk + 1; ++i) table.push_back(std::string(40, 'x'));
  // Out of order, as orders finish: odd ids, then even ones but one.
  for (size_t i = 1; i < kChunk; i += 2) EXPECT_TRUE(table.release(i));
  for (size_t i = 2; i < kChunk; i += 2) EXPECT_TRUE(table.release(i));
  EXPECT_TRUE(table.held(0));
  EXPECT_TRUE(table.released(1));
  EXPECT_FALSE(table.released(0));
  EXPECT_EQ(table[0], std::string(40, 'x'));
  EXPECT_EQ(table.chunks_held(), 3u);
  EXPECT_TRUE(table.release(0));
  for (size_t i = 0; i < kChunk; ++i) {
    EXPECT_FALSE(table.held(i)) << i;
    EXPECT_TRUE(table.released(i)) << i;
  }
  EXPECT_EQ(table.chunks_held(), 2u);
  EXPECT_TRUE(table.held(kChunk));
  // Released once only: a second release changes nothing.
  EXPECT_FALSE(table.release(0));
  EXPECT_TRUE(table.release(kChunk));
  EXPECT_FALSE(table.release(kChunk));
  EXPECT_TRUE(table.held(kChunk + 1));
  // The ids stay used: the next record gets the next id, not a freed one.
  table.push_back("next");
  EXPECT_EQ(table.size(), 2 * kChunk + 2);
  EXPECT_EQ(table[2 * kChunk + 1], "next");
}

TEST(ChunkedTable, FreeingAChunkDestroysItsRecords) {
  ChunkedTable<std::shared_ptr<int>, 6> table;
  auto watched = std::make_shared<int>(7);
  table.push_back(watched);
  for (size_t i = 0; i + 1 < kChunk; ++i) table.release(i + 1);  // never made
  EXPECT_EQ(watched.use_count(), 2);                             // its chunk waits for id 0
  table.release(0);
  EXPECT_EQ(watched.use_count(), 1);
  EXPECT_EQ(table.chunks_held(), 0u);
}

TEST(ChunkedTable, IdsNeverMadeCostNothingAndCountOnceReleased) {
  Table table;
  table.make(kChunk + 1) = "one past";  // ids 0..64 skipped
  EXPECT_EQ(table.size(), kChunk + 2);
  EXPECT_EQ(table.chunks_held(), 1u);
  EXPECT_FALSE(table.held(3));
  EXPECT_TRUE(table.held(kChunk));
  EXPECT_EQ(table[kChunk], "");  // value-initialised
  // A whole chunk of ids released without being made allocates nothing.
  for (size_t i = 0; i < kChunk; ++i) EXPECT_TRUE(table.release(i));
  EXPECT_EQ(table.chunks_held(), 1u);
  EXPECT_TRUE(table.released(5));
  // The second chunk: one id made, the others never; it goes with the last.
  for (size_t i = kChunk; i < 2 * kChunk; ++i) EXPECT_TRUE(table.release(i));
  EXPECT_FALSE(table.held(kChunk + 1));
  EXPECT_EQ(table.chunks_held(), 0u);
  // A skipped id of a live chunk can still be made.
  table.make(2 * kChunk + 5) = "live";
  table.make(2 * kChunk + 2) = "two";
  EXPECT_EQ(table[2 * kChunk + 2], "two");
  EXPECT_EQ(table[2 * kChunk + 5], "live");
}

}  // namespace
}  // namespace fleetpick
