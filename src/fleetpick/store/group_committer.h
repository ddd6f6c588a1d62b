// The write path every OrderStore backend shares: a bounded request queue and
// one committer thread that takes what queued up, applies it in one
// transaction (each request inside its own savepoint, so that a refused one
// fails alone), commits once and then releases every caller.
//
// Contract:
// - A backend implements GroupWriter (the database half: transactions,
//   savepoints, the guarded statements); GroupCommitter holds the rules:
//   validation before queueing, idempotency keys and fingerprints, external id
//   conflicts, dense order ids (read once per group, given out in request
//   order, handed back by a refused request), the stats, the background errors
//   of Ack::kQueued requests.
// - Every GroupWriter call happens on the committer thread, between start()
//   and stop(); a kIo error from any of them, or any error once
//   connection_lost() says so, fails the whole group and nothing of it is
//   applied.
// - stop() drains the queue, joins the thread and is idempotent; requests after
//   it fail with kUnavailable naming the store.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <future>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <variant>
#include <vector>

#include "fleetpick/store/order_store.h"
#include "fleetpick/store/store_rules.h"

namespace fleetpick::store {

// What a group's transaction starts from, read inside it.
struct GroupStart {
  int64_t next_order_id = 0;    // max(id) + 1, 0 when empty
  int64_t committed_group = 0;  // the commit marker: the last group committed
};

class GroupWriter : public EventWriter {
 public:
  // BEGIN, the next free order id and the commit marker.
  virtual StoreResult<GroupStart> begin_group() = 0;
  virtual StoreStatus begin_request() = 0;  // SAVEPOINT
  virtual StoreStatus undo_request() = 0;   // ROLLBACK TO SAVEPOINT
  virtual StoreStatus end_request() = 0;    // RELEASE SAVEPOINT
  // Sets the commit marker to `group` (larger than any before), then COMMIT.
  virtual StoreStatus commit_group(int64_t group) = 0;
  // After a failure anywhere in the group; must leave no transaction open.
  virtual void rollback_group() = 0;
  // Between groups, once the callers are released (SQLite checkpoints here).
  virtual void after_group() {}
  // True once the database connection broke in this group: the request's
  // error is the connection's, not a refusal, so the group cannot go on.
  virtual bool connection_lost() const { return false; }

  virtual StoreResult<std::optional<StoredKey>> find_key(const std::string& key) = 0;
  // The orders with ids first..last, by id.
  virtual StoreResult<std::vector<SubmittedOrder>> orders_between(int64_t first, int64_t last) = 0;
  // The new submission's row id.
  virtual StoreResult<int64_t> insert_submission(const Submission& s,
                                                 const std::string& fingerprint,
                                                 int64_t first_order_id) = 0;
  // false: the external id is taken (nothing inserted, the transaction usable).
  virtual StoreResult<bool> insert_order(int64_t id, int64_t submission_id, const NewOrder& order,
                                         Millis received_at) = 0;
  virtual StoreStatus insert_lines(int64_t id, const NewOrder& order) = 0;
  // The order holding an external id, and its submission's key.
  virtual StoreResult<std::pair<int64_t, std::string>> external_id_owner(
      const std::string& external_id) = 0;
};

class GroupCommitter {
 public:
  // name: how errors name the store (a path, a URI without its password).
  GroupCommitter(std::string name, const StoreOptions& options, GroupWriter& writer)
      : name_(std::move(name)), options_(options), writer_(writer) {}
  ~GroupCommitter() { stop(); }
  GroupCommitter(const GroupCommitter&) = delete;
  GroupCommitter& operator=(const GroupCommitter&) = delete;

  void start();
  void stop();

  std::future<StoreResult<SubmitResult>> submit_async(Submission submission);
  StoreStatus record(std::vector<OrderEvent> events, Ack ack);
  StoreStatus flush();
  // Transactions, requests, orders, groups, background failures, queue depth.
  StoreStats stats() const;

 private:
  struct SubmitJob {
    Submission submission;
    std::string fingerprint;
    std::promise<StoreResult<SubmitResult>> done;
  };
  struct RecordJob {
    std::vector<OrderEvent> events;
    bool detached = false;
    std::promise<StoreStatus> done;
    // A detached job whose group failed: when it first did (retries go on
    // until StoreOptions::background_retry_for after it).
    std::optional<std::chrono::steady_clock::time_point> first_failure;
    // The number of the group it was applied in when that group failed: it
    // may have committed after all (a lost COMMIT answer), which the next
    // group's commit marker tells; -1 when nothing of it can have committed.
    int64_t unsure_group = -1;
    std::optional<StoreError> unsure_refusal;  // its refusal in that group
    bool committed_earlier = false;            // what the marker told: it is done
  };
  struct FlushJob {
    std::promise<StoreStatus> done;
  };
  using Request = std::variant<SubmitJob, RecordJob, FlushJob>;

  StoreStatus enqueue(Request&& request);
  void main();
  // Returns the detached jobs of a failed group to be tried again.
  std::vector<Request> run_group(std::vector<Request>& group);
  StoreResult<SubmitResult> apply(const SubmitJob& job);
  // With the commit marker read at a group's start: settles the jobs of
  // this group whose earlier group's outcome was unknown.
  void settle_unsure_jobs(std::vector<Request>& group, int64_t committed_group);

  const std::string name_;
  const StoreOptions& options_;
  GroupWriter& writer_;
  int64_t next_order_id_ = 0;  // within the current group; committer thread only
  int64_t last_group_ = 0;     // the last group number given out; committer thread
  Millis retry_pause_{0};      // before the next retry; 0 after a group commits

  mutable std::mutex mu_;  // queue_, stopping_
  std::condition_variable work_cv_, space_cv_;
  std::deque<Request> queue_;
  bool stopping_ = false;
  std::thread thread_;

  mutable std::mutex stats_mu_;
  StoreStats stats_;
};

}  // namespace fleetpick::store
