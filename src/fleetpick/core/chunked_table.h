// A table of records indexed by a dense id (0, 1, 2, ...) whose records can
// be released one by one, for a process that runs for ever and keeps only
// the records still in use: the ids are never reused, and each run of
// kChunk consecutive ids lives in one allocation that is freed as soon as
// every record in it has been released. So its memory follows the records
// still held (plus one pointer per chunk of ids ever used), not the history.
//
// Contract:
//   - size(): one past the highest id made (make, push_back). It only grows.
//   - make(i): REQUIRES !released(i). Allocates i's chunk if needed (value-
//     initialised records, T{}) and returns i's record. Ids skipped over
//     cost nothing unless their chunk is allocated.
//   - release(i): id i is used for good, whether it was made or not (an id
//     its owner will never make must be released too, or its chunk stays).
//     Once all kChunk ids of a chunk are released, the chunk is destroyed
//     (the records' destructors run). Returns false, changing nothing, if
//     i was released before.
//   - held(i): i's chunk is allocated. Only then may operator[] read it. A
//     released record may still be held (its chunk waits for the others):
//     released(i) tells.
// Besides the records, the table keeps one pointer per chunk and one bit
// per id ever used (released or not). Pointers and references to records
// stay valid until their chunk is freed (growth never moves a record). Not
// thread-safe.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace fleetpick {

template <typename T, unsigned kChunkBits = 10>
class ChunkedTable {
 public:
  static constexpr size_t kChunk = size_t{1} << kChunkBits;

  size_t size() const { return size_; }
  bool held(size_t i) const {
    const size_t c = i >> kChunkBits;
    return c < chunks_.size() && chunks_[c] != nullptr;
  }
  bool released(size_t i) const {
    const size_t word = i / 64;
    return word < released_bits_.size() && (released_bits_[word] >> (i % 64) & 1) != 0;
  }
  // Chunks allocated now: the table holds about this times kChunk records.
  size_t chunks_held() const { return chunks_live_; }

  T& operator[](size_t i) {
    assert(held(i));
    return chunks_[i >> kChunkBits][i & (kChunk - 1)];
  }
  const T& operator[](size_t i) const {
    assert(held(i));
    return chunks_[i >> kChunkBits][i & (kChunk - 1)];
  }

  T& make(size_t i) {
    assert(!released(i));
    const size_t c = i >> kChunkBits;
    grow_chunks(c + 1);
    if (!chunks_[c]) {
      chunks_[c] = std::make_unique<T[]>(kChunk);
      ++chunks_live_;
    }
    if (i >= size_) size_ = i + 1;
    return chunks_[c][i & (kChunk - 1)];
  }
  T& push_back(T value) {
    T& slot = make(size_);
    slot = std::move(value);
    return slot;
  }

  bool release(size_t i) {
    if (released(i)) return false;
    const size_t c = i >> kChunkBits;
    grow_chunks(c + 1);
    released_bits_[i / 64] |= uint64_t{1} << (i % 64);
    if (++released_count_[c] == kChunk && chunks_[c]) {
      chunks_[c].reset();
      --chunks_live_;
    }
    return true;
  }

 private:
  static_assert(kChunkBits >= 6, "a chunk holds whole words of released_bits_");
  void grow_chunks(size_t chunks) {
    if (chunks <= chunks_.size()) return;
    chunks_.resize(chunks);
    released_count_.resize(chunks, 0);
    released_bits_.resize(chunks * (kChunk / 64), 0);
  }

  std::vector<std::unique_ptr<T[]>> chunks_;
  std::vector<uint32_t> released_count_;  // per chunk
  std::vector<uint64_t> released_bits_;   // per id
  size_t size_ = 0;
  size_t chunks_live_ = 0;
};

}  // namespace fleetpick
