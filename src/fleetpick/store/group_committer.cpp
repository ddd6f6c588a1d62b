// The shared write path (group_committer.h).
#include "fleetpick/store/group_committer.h"

#include <fmt/format.h>

#include <algorithm>
#include <limits>

namespace fleetpick::store {

void GroupCommitter::start() {
  thread_ = std::thread([this] { main(); });
}

void GroupCommitter::stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  work_cv_.notify_all();
  space_cv_.notify_all();
  if (thread_.joinable()) thread_.join();  // drains the queue first
}

StoreStatus GroupCommitter::enqueue(Request&& request) {
  std::unique_lock lock(mu_);
  const bool space = space_cv_.wait_for(lock, options_.enqueue_timeout, [&] {
    return stopping_ || queue_.size() < options_.max_queue;
  });
  if (stopping_) {
    return StoreError{StoreErrc::kUnavailable, fmt::format("order store {}: closed", name_)};
  }
  if (!space) {
    return StoreError{StoreErrc::kUnavailable,
                      fmt::format("order store {}: the write queue is full ({} requests waited "
                                  "longer than {} ms); retry later",
                                  name_, queue_.size(), options_.enqueue_timeout.count())};
  }
  queue_.push_back(std::move(request));
  lock.unlock();
  work_cv_.notify_one();
  return {};
}

std::future<StoreResult<SubmitResult>> GroupCommitter::submit_async(Submission submission) {
  SubmitJob job;
  auto future = job.done.get_future();
  if (auto st = validate(submission, options_); !st) {
    job.done.set_value(st.error());
    return future;
  }
  job.fingerprint = fingerprint(submission);
  job.submission = std::move(submission);
  Request request(std::move(job));
  if (auto st = enqueue(std::move(request)); !st) {
    std::get<SubmitJob>(request).done.set_value(st.error());
  }
  return future;
}

StoreStatus GroupCommitter::record(std::vector<OrderEvent> events, Ack ack) {
  if (auto st = validate(events); !st) return st;
  RecordJob job;
  job.events = std::move(events);
  job.detached = ack == Ack::kQueued;
  auto future = job.done.get_future();
  if (auto st = enqueue(Request(std::move(job))); !st) return st;
  if (ack == Ack::kQueued) return {};
  return future.get();
}

StoreStatus GroupCommitter::flush() {
  FlushJob job;
  auto future = job.done.get_future();
  if (auto st = enqueue(Request(std::move(job))); !st) return st;
  return future.get();
}

StoreStats GroupCommitter::stats() const {
  StoreStats s;
  {
    std::lock_guard lock(stats_mu_);
    s = stats_;
  }
  std::lock_guard lock(mu_);
  s.queue_depth = queue_.size();
  return s;
}

void GroupCommitter::main() {
  std::vector<Request> group;
  for (;;) {
    {
      std::unique_lock lock(mu_);
      work_cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, and everything queued is done
      const size_t n = std::min(queue_.size(), std::max<size_t>(1, options_.max_group_requests));
      for (size_t i = 0; i < n; ++i) {
        group.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
    }
    space_cv_.notify_all();
    std::vector<Request> retry = run_group(group);
    group.clear();
    writer_.after_group();
    if (retry.empty()) {
      retry_pause_ = Millis{0};
      continue;
    }
    // Back to the head of the queue, in their order, ahead of what came
    // since; a pause first, so that a lock or an outage can pass.
    retry_pause_ =
        retry_pause_ == Millis{0} ? Millis{50} : std::min(retry_pause_ * 2, Millis{2000});
    std::unique_lock lock(mu_);
    for (auto it = retry.rbegin(); it != retry.rend(); ++it) queue_.push_front(std::move(*it));
    work_cv_.wait_for(lock, retry_pause_, [&] { return stopping_; });
  }
}

std::vector<GroupCommitter::Request> GroupCommitter::run_group(std::vector<Request>& group) {
  struct Outcome {
    std::optional<StoreResult<SubmitResult>> submit;
    StoreStatus status;
  };
  std::vector<Outcome> outcomes(group.size());
  const bool writes = std::any_of(group.begin(), group.end(), [](const Request& r) {
    return !std::holds_alternative<FlushJob>(r);
  });
  StoreStatus group_status;
  uint64_t created = 0;
  int64_t group_number = -1;  // given once BEGIN succeeded
  bool commit_sent = false;   // COMMIT was asked for: it may have committed
  bool committed = false;     // COMMIT succeeded (even if its answer is then lost)
  if (writes) {
    StoreResult<GroupStart> start = GroupStart{};
    if (options_.before_begin_for_testing) {
      if (auto st = options_.before_begin_for_testing(); !st) start = st.error();
    }
    if (start) start = writer_.begin_group();
    if (start) {
      next_order_id_ = start->next_order_id;
      group_number = last_group_ = std::max(last_group_, start->committed_group) + 1;
      settle_unsure_jobs(group, start->committed_group);
      // A refusal inside a group that did commit is that write's outcome.
      for (size_t i = 0; i < group.size(); ++i)
        if (auto* rec = std::get_if<RecordJob>(&group[i]); rec && rec->committed_earlier) {
          if (rec->unsure_refusal) outcomes[i].status = *rec->unsure_refusal;
        }
    } else {
      group_status = start.error();
    }
    for (size_t i = 0; i < group.size() && group_status; ++i) {
      if (std::holds_alternative<FlushJob>(group[i])) continue;
      if (const auto* rec = std::get_if<RecordJob>(&group[i]); rec && rec->committed_earlier)
        continue;  // in the store already: applying it again would double it
      if (group_status = writer_.begin_request(); !group_status) break;
      const int64_t next_before = next_order_id_;
      const StoreError* refused = nullptr;
      if (const auto* submit = std::get_if<SubmitJob>(&group[i])) {
        outcomes[i].submit = apply(*submit);
        if (!outcomes[i].submit->ok()) {
          refused = &outcomes[i].submit->error();
        } else if (!(*outcomes[i].submit)->replayed) {
          created += (*outcomes[i].submit)->orders.size();
        }
      } else {
        outcomes[i].status = apply_events(writer_, std::get<RecordJob>(group[i]).events);
        if (!outcomes[i].status) refused = &outcomes[i].status.error();
      }
      if (refused != nullptr && (refused->code == StoreErrc::kIo || writer_.connection_lost())) {
        group_status = *refused;  // the database failed: the whole group goes
        break;
      }
      if (refused != nullptr) {
        // Only this request is undone; the rest of the group commits.
        next_order_id_ = next_before;
        if (group_status = writer_.undo_request(); !group_status) break;
      }
      if (group_status = writer_.end_request(); !group_status) break;
    }
    if (group_status && options_.before_commit_for_testing) {
      group_status = options_.before_commit_for_testing(group.size());
    }
    if (group_status) {
      commit_sent = true;
      if (options_.commit_lost_for_testing)
        group_status = options_.commit_lost_for_testing(group.size());
      if (group_status) {
        group_status = writer_.commit_group(group_number);
        committed = group_status.ok();
      }
    }
    if (committed && options_.after_commit_for_testing) {
      group_status = options_.after_commit_for_testing(group.size());
    }
    if (!group_status && !committed) writer_.rollback_group();
  }

  // Stats and background errors first: whoever a promise wakes sees them.
  std::vector<StoreError> background_errors;
  std::vector<bool> retried(group.size(), false);
  uint64_t requests = 0, retries = 0, failures = 0;
  bool stopping = false;
  {
    std::lock_guard lock(mu_);
    stopping = stopping_;
  }
  const auto now = std::chrono::steady_clock::now();
  for (size_t i = 0; i < group.size(); ++i) {
    if (std::holds_alternative<FlushJob>(group[i])) continue;
    ++requests;
    auto* rec = std::get_if<RecordJob>(&group[i]);
    if (rec == nullptr || !rec->detached) continue;
    if (rec->committed_earlier) {
      // Done in the earlier group: its outcome there (a refusal) is told now.
      if (!outcomes[i].status) {
        ++failures;
        background_errors.push_back(outcomes[i].status.error());
      }
      continue;
    }
    if (!group_status) {
      if (!rec->first_failure) rec->first_failure = now;
      StoreError e = group_status.error();
      if (!stopping && now - *rec->first_failure < options_.background_retry_for) {
        retried[i] = true;
        // Only a COMMIT that was sent can have committed: after a failed
        // BEGIN or statement the job keeps what it knew (an earlier unsure
        // group, or none).
        if (commit_sent) {
          rec->unsure_group = group_number;
          rec->unsure_refusal.reset();
          if (!outcomes[i].status) rec->unsure_refusal = outcomes[i].status.error();
        }
        ++retries;
        e.message += " (a queued write: kept, and tried again)";
      } else {
        ++failures;
      }
      background_errors.push_back(std::move(e));
    } else if (!outcomes[i].status) {
      ++failures;
      background_errors.push_back(outcomes[i].status.error());
    }
  }
  {
    std::lock_guard lock(stats_mu_);
    if (writes && group_status) {
      ++stats_.transactions;
      stats_.requests += requests;
      stats_.orders_created += created;
      stats_.largest_group = std::max<uint64_t>(stats_.largest_group, requests);
    } else if (writes) {
      ++stats_.failed_transactions;
    }
    stats_.background_failures += failures;
    stats_.background_retries += retries;
  }
  if (options_.on_background_error) {
    for (const auto& e : background_errors) options_.on_background_error(e);
  }

  std::vector<Request> retry;
  for (size_t i = 0; i < group.size(); ++i) {
    if (retried[i]) {
      retry.push_back(std::move(group[i]));
      continue;
    }
    if (auto* submit = std::get_if<SubmitJob>(&group[i])) {
      if (!group_status) {
        submit->done.set_value(group_status.error());
      } else {
        submit->done.set_value(std::move(*outcomes[i].submit));
      }
    } else if (auto* rec = std::get_if<RecordJob>(&group[i])) {
      rec->done.set_value(rec->committed_earlier || group_status ? outcomes[i].status
                                                                 : group_status);
    } else {
      std::get<FlushJob>(group[i]).done.set_value(group_status);
    }
  }
  return retry;
}

void GroupCommitter::settle_unsure_jobs(std::vector<Request>& group, int64_t committed_group) {
  // The group numbers only rise, and a failed group's retried jobs (at most
  // one group's worth) went back to the head of the queue: they are all in
  // the first group after it, whose marker is the failed group's number or
  // one before it.
  for (Request& request : group) {
    auto* rec = std::get_if<RecordJob>(&request);
    if (rec == nullptr || rec->unsure_group < 0) continue;
    rec->committed_earlier = committed_group >= rec->unsure_group;
    rec->unsure_group = -1;
  }
}

StoreResult<SubmitResult> GroupCommitter::apply(const SubmitJob& job) {
  const Submission& sub = job.submission;
  auto earlier = writer_.find_key(sub.idempotency_key);
  if (!earlier) return earlier.error();
  SubmitResult result;
  if (*earlier) {
    const StoredKey& key = **earlier;
    if (key.fingerprint != job.fingerprint) return key_reused(sub, key);
    // A submission's orders got consecutive ids, so a range finds them.
    auto orders =
        writer_.orders_between(key.first_order_id, key.first_order_id + key.order_count - 1);
    if (!orders) return orders.error();
    result.replayed = true;
    result.received_at = key.received_at;
    result.orders = std::move(*orders);
    return result;
  }

  auto submission_id = writer_.insert_submission(sub, job.fingerprint, next_order_id_);
  if (!submission_id) return submission_id.error();
  result.received_at = sub.received_at;
  result.orders.reserve(sub.orders.size());
  for (size_t i = 0; i < sub.orders.size(); ++i) {
    const NewOrder& order = sub.orders[i];
    if (next_order_id_ > std::numeric_limits<uint32_t>::max()) return no_ids_left(name_);
    const int64_t id = next_order_id_++;
    auto inserted = writer_.insert_order(id, *submission_id, order, sub.received_at);
    if (!inserted) return inserted.error();
    if (!*inserted) {
      auto owner = writer_.external_id_owner(order.external_id);
      if (!owner) return owner.error();
      return external_id_taken(i, order.external_id, owner->first);
    }
    if (auto st = writer_.insert_lines(id, order); !st) return st.error();
    result.orders.push_back(
        SubmittedOrder{OrderId{static_cast<uint32_t>(id)}, order.external_id, true});
  }
  return result;
}

}  // namespace fleetpick::store
