// A run's visit and order records (the rows of visits.csv and orders.csv),
// where they go as they finish (RecordSink), and the figures computed from
// them (RunStats): so a run need not keep its records to report on them.
//
// File order: visits in the order they were booked (when their dwell ended),
// orders by their index in the books (release order for generated orders).
// A record may still change after it is booked (an order is inducted and
// packed later; an external picker's visit gets its service end later), so
// a streaming world holds each in a ReorderBuffer and passes a record on
// once it and every record before it in file order are final; the rest go
// at the end of the run, in file order, as they then stand. A sink thus
// sees exactly the rows, in exactly the order, of the in-memory books.
//
// RunStats is updated record by record in file order, so its sums are taken
// in the order the vectors would be summed (identical doubles), and keeps
// one int64 per visit and per packed order for the percentiles only.
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"

namespace fleetpick::sim {

struct VisitRecord {
  uint32_t robot = 0;
  uint32_t site = 0;
  FiducialId fiducial;
  Millis arrival{0};
  Millis dwell_end{0};    // picker arrival, or departure when skipped
  Millis service_end{0};  // = dwell_end when skipped
  bool served = false;
  bool return_visit = false;  // the stop had been skipped before
  int skips_before = 0;
  int lines = 0;
  int64_t units = 0;
  int32_t picker = -1;
  Millis dwell() const { return dwell_end - arrival; }
};

struct OrderRecord {
  std::string external_id;
  Millis release{0};
  Millis due{0};  // 0 = none
  std::optional<Millis> inducted;
  std::optional<Millis> packed;
  int32_t robot = -1;
  int lines = 0;
  int64_t units = 0;
  int lines_picked = 0;  // picked or short (a short line is done, with fewer units)
  // Cancelled (a live order): while queued, or while a robot out of service
  // held it (then `robot` is that robot and its picked lines stay picked).
  bool cancelled = false;
};

// Where finished records go, in file order. Errors (a full disk) are the
// sink's to keep and report when it is closed: the world does not stop.
class RecordSink {
 public:
  virtual ~RecordSink() = default;
  virtual void visit(const VisitRecord& v) = 0;
  virtual void order(const OrderRecord& o) = 0;
};

// Keeps nothing (a run whose records are only counted).
class DiscardRecords final : public RecordSink {
 public:
  void visit(const VisitRecord&) override {}
  void order(const OrderRecord&) override {}
};

// Keeps every record, as the in-memory books do (tests).
class CollectRecords final : public RecordSink {
 public:
  void visit(const VisitRecord& v) override { visits.push_back(v); }
  void order(const OrderRecord& o) override { orders.push_back(o); }
  std::vector<VisitRecord> visits;
  std::vector<OrderRecord> orders;
};

// Records by their index in file order, each open until finish(i). A record
// leaves (to emit, with its index) once it and all before it are finished;
// flush() sends the rest in order. Indices are dense from 0.
template <class T>
class ReorderBuffer {
 public:
  using Emit = std::function<void(size_t index, T&& record)>;
  explicit ReorderBuffer(Emit emit) : emit_(std::move(emit)) {}

  // Books the next record (index size()); a finished one may leave at once.
  size_t push(T record, bool finished) {
    const size_t i = base_ + items_.size();
    items_.emplace_back(std::move(record), finished);
    peak_ = std::max(peak_, items_.size());
    release();
    return i;
  }
  bool holds(size_t i) const { return i >= base_ && i < base_ + items_.size(); }
  // REQUIRES holds(i): the record is still open or waiting for one before it.
  T& at(size_t i) { return items_[i - base_].first; }
  void finish(size_t i) {
    items_[i - base_].second = true;
    release();
  }
  // Every record left, open or not, in order.
  void flush() {
    while (!items_.empty()) pop();
  }
  size_t size() const { return base_ + items_.size(); }  // records booked
  size_t buffered() const { return items_.size(); }
  size_t peak_buffered() const { return peak_; }

 private:
  void release() {
    while (!items_.empty() && items_.front().second) pop();
  }
  void pop() {
    T record = std::move(items_.front().first);
    items_.pop_front();
    emit_(base_++, std::move(record));
  }

  Emit emit_;
  std::deque<std::pair<T, bool>> items_;
  size_t base_ = 0;
  size_t peak_ = 0;
};

// Everything the KPIs (sim/metrics.h), the summary, the report and the
// invariant check read from the records. Windowed figures follow
// metrics.h's conventions for warm_up; per-site figures and the invariant
// books cover every record.
class RunStats {
 public:
  explicit RunStats(Millis warm_up = Millis{0}) : warm_up_(warm_up) {}
  void add(const VisitRecord& v);
  void add(const OrderRecord& o);

  // Visits whose dwell ended in the window.
  int64_t visits = 0, skips = 0, returns = 0, skipped_twice = 0;
  double dwell_total_s = 0, return_dwell_s = 0;  // summed in file order
  // Orders: packed in the window, released in it, open at the end (any
  // release), packed after their due in the window; open at warm_up
  // (released before it, not packed by then: 0 without a warm-up), so
  // open_at_warm_up + released - completed = open.
  int64_t orders_completed = 0, orders_released = 0, orders_open = 0, orders_late_packed = 0;
  int64_t orders_open_at_warm_up = 0;

  // Every visit, by site index (sites never visited have visits == 0).
  struct SiteStats {
    int64_t visits = 0, skips = 0;
    double dwell_sum_s = 0, dwell_max_s = 0;
  };
  const std::vector<SiteStats>& by_site() const { return by_site_; }

  // Dwell (s) of the window's visits (served_only: served ones), ascending.
  std::vector<double> dwells_s(bool served_only) const;
  // Release to packing (s) of the orders packed in the window, ascending.
  std::vector<double> cycle_times_s() const;
  // Open orders past their due at `horizon` plus orders_late_packed.
  int64_t orders_late(Millis horizon) const;

  // The invariants sim::check_invariants checks on in-memory books, taken
  // record by record: a stream must give each robot's (picker's) visits in
  // time order, as the world books them. `horizon`: the run's end.
  Status check(Millis horizon, int64_t lines_picked) const;

 private:
  Millis warm_up_;
  std::vector<int64_t> dwell_code_;  // 2 * dwell ms + served, per window visit
  std::vector<int64_t> cycle_ms_;
  std::vector<Millis> open_dues_;  // of open orders with a due
  std::vector<SiteStats> by_site_;
  // Invariant books.
  std::optional<std::string> violation_;  // the first
  int64_t order_lines_picked_ = 0, served_lines_ = 0;
  // Served visits' (service end, lines) not yet known to end before the
  // horizon; pruned below the latest dwell end (no later than the horizon).
  std::vector<std::pair<Millis, int>> serving_;
  Millis latest_dwell_end_{0};
  std::vector<Millis> robot_free_, picker_free_;  // last service end
};

}  // namespace fleetpick::sim
