// A small pool of read connections shared by the store backends: a caller
// leases one connection for one read and the lease gives it back.
//
// Contract:
// - At most `limit` connections are open; a caller waits for a free one.
//   Connections are opened lazily by `open` (outside the lock).
// - close() makes every later acquire() fail with kUnavailable naming the
//   store, waits for the running leases to come back, and drops the idle
//   connections. Thread-safe.
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/store/order_store.h"

namespace fleetpick::store {

template <typename Conn>
class ReaderPool {
 public:
  using Opener = std::function<Result<std::unique_ptr<Conn>>()>;

  // A connection lent to one caller; returned to the pool on scope exit.
  class Lease {
   public:
    Lease(ReaderPool* pool, std::unique_ptr<Conn> c) : pool_(pool), conn_(std::move(c)) {}
    Lease(Lease&&) = default;
    Lease& operator=(Lease&&) = delete;
    Lease(const Lease&) = delete;
    ~Lease() {
      if (conn_) pool_->give_back(std::move(conn_));
    }
    Conn& operator*() { return *conn_; }
    Conn* operator->() { return conn_.get(); }
    // A broken connection is closed instead of going back to the pool.
    void discard() {
      if (conn_) pool_->drop(std::move(conn_));
    }

   private:
    ReaderPool* pool_;
    std::unique_ptr<Conn> conn_;
  };

  ReaderPool(std::string name, size_t limit, Opener open)
      : name_(std::move(name)), limit_(std::max<size_t>(1, limit)), open_(std::move(open)) {}

  StoreResult<Lease> acquire() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return closed_ || !idle_.empty() || open_count_ < limit_; });
    if (closed_) {
      return StoreError{StoreErrc::kUnavailable, fmt::format("order store {}: closed", name_)};
    }
    ++leased_;
    if (!idle_.empty()) {
      auto c = std::move(idle_.back());
      idle_.pop_back();
      return Lease(this, std::move(c));
    }
    ++open_count_;
    lock.unlock();
    auto c = open_();
    if (!c) {
      lock.lock();
      --open_count_;
      --leased_;
      lock.unlock();
      cv_.notify_all();
      return StoreError{StoreErrc::kIo, c.error().message};
    }
    return Lease(this, std::move(*c));
  }

  // Closes the idle connections: after one broke, the others (as old) likely
  // did too, e.g. when the server restarted.
  void drop_idle() {
    {
      std::lock_guard lock(mu_);
      open_count_ -= idle_.size();
      idle_.clear();
    }
    cv_.notify_all();
  }

  // Stops new leases at once; drain() waits for the running ones.
  void close() {
    {
      std::lock_guard lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  void drain() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return leased_ == 0; });
    idle_.clear();
  }

 private:
  void give_back(std::unique_ptr<Conn> c) {
    {
      std::lock_guard lock(mu_);
      --leased_;
      idle_.push_back(std::move(c));
    }
    cv_.notify_all();
  }

  void drop(std::unique_ptr<Conn> c) {
    c.reset();
    {
      std::lock_guard lock(mu_);
      --leased_;
      --open_count_;
    }
    cv_.notify_all();
  }

  const std::string name_;
  const size_t limit_;
  const Opener open_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<Conn>> idle_;
  size_t open_count_ = 0, leased_ = 0;
  bool closed_ = false;
};

}  // namespace fleetpick::store
