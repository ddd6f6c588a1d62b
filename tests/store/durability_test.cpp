// Durability of acknowledged orders: many threads submitting at once, and
// child processes killed with SIGKILL at a seeded random moment while they
// submit. After a reopen every acknowledged order is present exactly once.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "fleetpick/core/rng.h"
#include "store/store_test_util.h"

namespace fleetpick::store {
namespace {

using testing::make_order;
using testing::make_submission;

class Durability : public testing::StoreFolder {
 protected:
  struct Presence {
    int64_t stored = -1;
    size_t missing = 0;  // acknowledged, but absent or under another id
  };
  // Every acknowledged order is stored once, under the id it was acknowledged
  // with; ids are dense.
  Presence check_present(OrderStore& store, const std::map<std::string, OrderId>& acked) {
    auto counts = store.count_orders();
    EXPECT_TRUE(counts.ok()) << counts.error().message;
    if (!counts.ok()) return {};
    size_t missing = 0;
    for (const auto& [external_id, id] : acked) {
      auto o = store.find_order(external_id);
      if (!o.ok() || o->id != id) ++missing;
    }
    EXPECT_EQ(missing, 0u) << "acknowledged orders missing or under another id";
    const int64_t total = counts->total();
    EXPECT_GE(total, static_cast<int64_t>(acked.size()));
    if (total > 0) {
      EXPECT_TRUE(store.get(OrderId{static_cast<uint32_t>(total - 1)}).ok());
    }
    EXPECT_EQ(store.get(OrderId{static_cast<uint32_t>(total)}).error().code, StoreErrc::kNotFound);
    return {total, missing};
  }
};

TEST_F(Durability, ConcurrentSubmittersAreAllPresentExactlyOnceAfterReopen) {
  constexpr int kThreads = 8;
  constexpr int kSubmitsPerThread = 60;
  std::vector<std::map<std::string, OrderId>> acked(kThreads);
  std::atomic<int> failures{0};
  StoreStats stats;
  {
    auto store = open_store();
    ASSERT_TRUE(store);
    std::vector<std::thread> threads;
    threads.reserve(kThreads);
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        for (int i = 0; i < kSubmitsPerThread; ++i) {
          const std::string key = fmt::format("t{}-{}", t, i);
          std::vector<NewOrder> orders;
          for (int k = 0; k <= i % 2; ++k)
            orders.push_back(make_order(fmt::format("{}-{}", key, k)));
          auto r = store->submit(make_submission(key, orders));
          if (!r.ok()) {
            ++failures;
            continue;
          }
          for (const auto& o : r->orders) acked[t][o.external_id] = o.id;
          // Durable means visible: a read right after the acknowledgement sees it.
          auto got = store->get(r->orders.back().id);
          if (!got.ok() || got->external_id != r->orders.back().external_id) ++failures;
        }
      });
    }
    for (auto& th : threads) th.join();
    stats = store->stats();
  }
  EXPECT_EQ(failures.load(), 0);
  std::map<std::string, OrderId> all;
  std::set<uint32_t> ids;
  for (const auto& m : acked) {
    for (const auto& [ext, id] : m) {
      all[ext] = id;
      ids.insert(id.value);
    }
  }
  ASSERT_EQ(all.size(), static_cast<size_t>(kThreads * kSubmitsPerThread * 3 / 2));
  EXPECT_EQ(ids.size(), all.size()) << "two acknowledged orders share an id";
  auto store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(check_present(*store, all).stored, static_cast<int64_t>(all.size()));
  std::cout << "[ store ] " << kThreads * kSubmitsPerThread << " submits from " << kThreads
            << " threads: " << stats.transactions << " transactions, largest group "
            << stats.largest_group << " requests\n";
}

// What a child writes to the pipe for each acknowledged order. 16 bytes: one
// write() of it is atomic (< PIPE_BUF), so a kill never leaves half a record.
struct AckRecord {
  uint32_t id;
  uint32_t thread;
  uint32_t seq;
  uint32_t ok;  // 0: the child failed before or while submitting
};

std::string crash_key(int round, uint32_t thread, uint32_t seq) {
  return fmt::format("r{}-t{}-{}", round, thread, seq);
}

constexpr uint32_t kChildThreads = 4;
constexpr uint32_t kChildMaxSubmits = 20000;  // per thread; the kill comes long before

[[noreturn]] void run_child(const std::string& path, int fd, int round) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive a failed test
  auto store = open_sqlite_store(path);
  if (!store.ok()) {
    AckRecord fail{0, 0, 0, 0};
    (void)!::write(fd, &fail, sizeof fail);
    ::_exit(3);
  }
  std::vector<std::thread> threads;
  threads.reserve(kChildThreads);
  for (uint32_t t = 0; t < kChildThreads; ++t) {
    threads.emplace_back([&, t] {
      for (uint32_t seq = 0; seq < kChildMaxSubmits; ++seq) {
        const std::string key = crash_key(round, t, seq);
        auto r = (*store)->submit(make_submission(key, {make_order(key, 3)}));
        AckRecord rec{r.ok() ? r->orders[0].id.value : 0, t, seq, r.ok() ? 1u : 0u};
        if (::write(fd, &rec, sizeof rec) != sizeof rec || !r.ok()) ::_exit(4);
      }
    });
  }
  for (auto& th : threads) th.join();
  ::_exit(0);
}

TEST_F(Durability, EveryAcknowledgedOrderSurvivesSigkillAtASeededRandomMoment) {
  constexpr int kRounds = 5;
  Rng rng(20261215);  // our own generator: the same moments on every standard library
  std::map<std::string, OrderId> acked;  // over all rounds: one store file throughout
  for (int round = 0; round < kRounds; ++round) {
    const int kill_after = static_cast<int>(rng.uniform_int(20, 400));
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0) << std::strerror(errno);
    if (pid == 0) {
      ::close(fds[0]);
      run_child(db_path(), fds[1], round);
    }
    ::close(fds[1]);
    int this_round = 0;
    bool killed = false, child_failed = false, stalled = false;
    std::string buffer;
    for (;;) {
      pollfd p{fds[0], POLLIN, 0};
      if (::poll(&p, 1, 30'000) <= 0) {  // a bounded wait, never a sleep
        stalled = true;
        ::kill(pid, SIGKILL);
        break;
      }
      char chunk[4096];
      const ssize_t n = ::read(fds[0], chunk, sizeof chunk);
      if (n <= 0) break;  // EOF: the child is gone
      buffer.append(chunk, static_cast<size_t>(n));
      while (buffer.size() >= sizeof(AckRecord)) {
        AckRecord rec;
        std::memcpy(&rec, buffer.data(), sizeof rec);
        buffer.erase(0, sizeof rec);
        if (rec.ok == 0) {
          child_failed = true;
          continue;
        }
        acked[crash_key(round, rec.thread, rec.seq)] = OrderId{rec.id};
        if (++this_round >= kill_after && !killed) {
          ::kill(pid, SIGKILL);
          killed = true;
        }
      }
    }
    ::close(fds[0]);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_FALSE(stalled) << "round " << round << ": the child stopped acknowledging";
    ASSERT_FALSE(child_failed) << "round " << round << ": the child could not submit";
    ASSERT_TRUE(killed);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "status " << status;
    EXPECT_TRUE(buffer.empty()) << "a partial record";

    auto store = open_store();
    ASSERT_TRUE(store);
    const auto [stored, missing] = check_present(*store, acked);
    // Committed but killed before it could report: at most one per child
    // thread and round. More would mean an order stored twice.
    EXPECT_LE(stored - static_cast<int64_t>(acked.size()),
              static_cast<int64_t>(kChildThreads) * (round + 1));
    std::cout << "[ store ] kill " << round + 1 << "/" << kRounds << " after " << this_round
              << " acknowledgements (chosen: " << kill_after << "): acknowledged " << acked.size()
              << " in total, stored " << stored << ", missing " << missing << "\n";
    store->close();
  }
}

}  // namespace
}  // namespace fleetpick::store
