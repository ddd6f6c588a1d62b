// The SQLite OrderStore: a committer thread that group-commits every write and
// checkpoints the WAL between groups, and a pool of read connections.
#include "fleetpick/store/sqlite_store.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <thread>
#include <unordered_set>
#include <utility>

#include "fleetpick/core/sha256.h"
#include "fleetpick/store/sqlite_db.h"

namespace fleetpick::store {
namespace {

using sqlite::Connection;
using sqlite::Statement;
using sqlite::StatementUse;

// Every statement, prepared once per connection on first use.
enum Stmt : size_t {
  kBegin,
  kCommit,
  kRollback,
  kSavepoint,
  kRelease,
  kRollbackTo,
  kNextOrderId,
  kFindSubmission,
  kInsertSubmission,
  kInsertOrder,
  kInsertLine,
  kSubmissionOrders,
  kExternalIdOwner,
  kAssign,
  kUnassign,
  kPick,
  kShort,
  kPack,
  kCancel,
  kSetPriority,
  kSetDue,
  kInsertAudit,
  kOrderStateOf,
  kLineOf,
  kOpenLinesOf,
  kGetById,
  kGetByExternalId,
  kUnfinished,
  kListAll,
  kListInState,
  kListUnfinished,
  kListInStates,
  kAuditLog,
  kCounts,
  kStmtCount,
};

#define FLEETPICK_ORDER_SELECT                                                                    \
  "SELECT o.id, o.external_id, s.idempotency_key, o.priority, o.due_at, o.received_at, o.state, " \
  "o.robot, o.assigned_at, o.finished_at, l.line_no, l.sku, l.quantity, l.function, l.state, "    \
  "l.picked_quantity, l.picker, l.picked_at, l.short_at, l.short_reason, o.release_at "
#define FLEETPICK_ORDER_JOINS                     \
  "JOIN submissions s ON s.id = o.submission_id " \
  "LEFT JOIN order_lines l ON l.order_id = o.id "
#define FLEETPICK_ORDER_COLUMNS FLEETPICK_ORDER_SELECT "FROM orders o " FLEETPICK_ORDER_JOINS

constexpr const char* kSql[kStmtCount] = {
    "BEGIN IMMEDIATE",
    "COMMIT",
    "ROLLBACK",
    "SAVEPOINT request",
    "RELEASE request",
    "ROLLBACK TO request",
    "SELECT coalesce(max(id) + 1, 0) FROM orders",
    "SELECT fingerprint, received_at, first_order_id, order_count FROM submissions "
    "WHERE idempotency_key = ?1",
    "INSERT INTO submissions(idempotency_key, fingerprint, received_at, first_order_id, "
    "order_count) VALUES (?1, ?2, ?3, ?4, ?5)",
    "INSERT INTO orders(id, external_id, submission_id, priority, due_at, received_at, state, "
    "updated_at, release_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'queued', ?6, ?7)",
    "INSERT INTO order_lines(order_id, line_no, sku, quantity, function) VALUES (?1, ?2, ?3, ?4, "
    "?5)",
    "SELECT id, external_id FROM orders WHERE id BETWEEN ?1 AND ?2 ORDER BY id",
    "SELECT o.id, s.idempotency_key FROM orders o JOIN submissions s ON s.id = o.submission_id "
    "WHERE o.external_id = ?1",
    // kAssign .. kSetDue: the WHERE clause is the transition's precondition;
    // when nothing changes, the committer asks why (kOrderStateOf, kLineOf).
    "UPDATE orders SET state = 'assigned', robot = ?2, assigned_at = ?3, updated_at = ?3 "
    "WHERE id = ?1 AND state = 'queued'",
    "UPDATE orders SET state = 'queued', robot = NULL, assigned_at = NULL, updated_at = ?2 "
    "WHERE id = ?1 AND state = 'assigned'",
    "UPDATE order_lines SET picked_quantity = picked_quantity + ?3, "
    "state = CASE WHEN picked_quantity + ?3 = quantity THEN 'picked' ELSE 'open' END, "
    "picker = ?4, picked_at = ?5 "
    "WHERE order_id = ?1 AND line_no = ?2 AND state = 'open' AND picked_quantity + ?3 <= quantity "
    "AND EXISTS (SELECT 1 FROM orders WHERE id = ?1 AND state = 'assigned')",
    "UPDATE order_lines SET state = 'short', picker = ?3, short_at = ?4, short_reason = ?5 "
    "WHERE order_id = ?1 AND line_no = ?2 AND state = 'open' "
    "AND EXISTS (SELECT 1 FROM orders WHERE id = ?1 AND state = 'assigned')",
    "UPDATE orders SET state = 'packed', finished_at = ?2, updated_at = ?2 "
    "WHERE id = ?1 AND state = 'assigned' "
    "AND NOT EXISTS (SELECT 1 FROM order_lines WHERE order_id = ?1 AND state = 'open')",
    "UPDATE orders SET state = 'cancelled', finished_at = ?2, updated_at = ?2 "
    "WHERE id = ?1 AND state = 'queued'",
    "UPDATE orders SET priority = ?2, updated_at = ?3 "
    "WHERE id = ?1 AND state IN ('queued', 'assigned')",
    "UPDATE orders SET due_at = ?2, updated_at = ?3 "
    "WHERE id = ?1 AND state IN ('queued', 'assigned')",
    "INSERT INTO audit_log(at, actor, action, target, detail) VALUES (?1, ?2, ?3, ?4, ?5)",
    "SELECT state, robot FROM orders WHERE id = ?1",
    "SELECT state, quantity, picked_quantity FROM order_lines WHERE order_id = ?1 AND line_no = ?2",
    "SELECT group_concat(line_no, ', ') FROM order_lines WHERE order_id = ?1 AND state = 'open'",
    FLEETPICK_ORDER_COLUMNS "WHERE o.id = ?1 ORDER BY l.line_no",
    FLEETPICK_ORDER_COLUMNS "WHERE o.external_id = ?1 ORDER BY l.line_no",
    // The index is named: given orders_by_state (v4) too, SQLite would pick
    // that one for the IN and sort every unfinished order.
    FLEETPICK_ORDER_SELECT "FROM orders o INDEXED BY orders_unfinished " FLEETPICK_ORDER_JOINS
                           "WHERE o.state IN ('queued', 'assigned') ORDER BY o.id, l.line_no",
    // kListAll .. kListInStates: the page's ids are chosen first, so that
    // LIMIT counts orders, not order lines; each names its access path, for
    // the reason above. ?1 after, ?2 limit, ?3.. states.
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders NOT INDEXED WHERE id > ?1 ORDER BY id LIMIT ?2) "
    "ORDER BY o.id, l.line_no",
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders INDEXED BY orders_by_state "
    "WHERE state = ?3 AND id > ?1 ORDER BY id LIMIT ?2) ORDER BY o.id, l.line_no",
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders INDEXED BY orders_unfinished "
    "WHERE state IN ('queued', 'assigned') AND id > ?1 ORDER BY id LIMIT ?2) "
    "ORDER BY o.id, l.line_no",
    // Two or three states: the ids from ?1 up, each one's state checked.
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders NOT INDEXED "
    "WHERE id > ?1 AND state IN (?3, ?4, ?5) ORDER BY id LIMIT ?2) ORDER BY o.id, l.line_no",
    "SELECT seq, at, actor, action, target, detail FROM audit_log ORDER BY seq DESC LIMIT ?1",
    "SELECT state, count(*) FROM orders GROUP BY state",
};
#undef FLEETPICK_ORDER_COLUMNS
#undef FLEETPICK_ORDER_JOINS
#undef FLEETPICK_ORDER_SELECT

std::string_view function_text(LineFunction f) {
  switch (f) {
    case LineFunction::kPick:
      return "pick";
    case LineFunction::kPlace:
      return "place";
    case LineFunction::kMaintenance:
      return "maintenance";
  }
  return "pick";
}

std::optional<LineFunction> parse_function(std::string_view text) {
  if (text == "pick") return LineFunction::kPick;
  if (text == "place") return LineFunction::kPlace;
  if (text == "maintenance") return LineFunction::kMaintenance;
  return std::nullopt;
}

std::optional<OrderState> parse_order_state(std::string_view text) {
  for (auto s :
       {OrderState::kQueued, OrderState::kAssigned, OrderState::kPacked, OrderState::kCancelled}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

std::optional<LineState> parse_line_state(std::string_view text) {
  for (auto s : {LineState::kOpen, LineState::kPicked, LineState::kShort}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

StoreError invalid(std::string message) {
  return StoreError{StoreErrc::kInvalidArgument, std::move(message)};
}

// The submitted content, so that a replay with the same key can be told
// apart from a different batch reusing it. Length-prefixed: no separator can
// make two batches collide.
std::string fingerprint(const Submission& s) {
  std::string canonical;
  auto text = [&](std::string_view t) {
    canonical += std::to_string(t.size());
    canonical += ':';
    canonical += t;
  };
  auto number = [&](int64_t n) {
    canonical += std::to_string(n);
    canonical += ';';
  };
  number(static_cast<int64_t>(s.orders.size()));
  for (const auto& o : s.orders) {
    text(o.external_id);
    number(o.priority);
    if (o.due) {
      number(o.due->count());
    } else {
      canonical += "-;";
    }
    // Only when given: submissions from before release times keep their
    // fingerprints.
    if (o.release_at) {
      canonical += "r";
      number(o.release_at->count());
    }
    number(static_cast<int64_t>(o.lines.size()));
    for (const auto& l : o.lines) {
      text(l.sku);
      number(l.quantity);
      text(function_text(l.function));
    }
  }
  return sha256_hex(canonical);
}

// What is wrong with a text field, or nullopt. The field's name is only
// formatted on failure: validation runs for every order on the hot path.
std::optional<std::string> text_problem(std::string_view value, size_t max_bytes) {
  if (value.empty()) return "expected a non-empty string";
  if (value.size() > max_bytes) {
    return fmt::format("expected at most {} bytes, got {}", max_bytes, value.size());
  }
  return std::nullopt;
}

StoreStatus validate(const Submission& s, const SqliteOptions& o) {
  if (auto p = text_problem(s.idempotency_key, o.max_text_bytes)) {
    return invalid("idempotency_key: " + *p);
  }
  if (s.orders.empty()) return invalid("orders: expected at least one order");
  if (s.orders.size() > o.max_orders_per_submission) {
    return invalid(fmt::format("orders: expected at most {} orders per submission, got {}",
                               o.max_orders_per_submission, s.orders.size()));
  }
  std::unordered_set<std::string_view> seen;
  for (size_t i = 0; i < s.orders.size(); ++i) {
    const NewOrder& order = s.orders[i];
    if (auto p = text_problem(order.external_id, o.max_text_bytes)) {
      return invalid(fmt::format("orders[{}].external_id: {}", i, *p));
    }
    if (!seen.insert(order.external_id).second) {
      return invalid(fmt::format("orders[{}].external_id: '{}' appears twice in this submission", i,
                                 order.external_id));
    }
    if (order.due && order.due->count() < 0) {
      return invalid(
          fmt::format("orders[{}].due: expected a time at or after the Unix epoch, got {} ms", i,
                      order.due->count()));
    }
    if (order.release_at && order.release_at->count() < 0) {
      return invalid(fmt::format(
          "orders[{}].release_at: expected a time at or after the Unix epoch, got {} ms", i,
          order.release_at->count()));
    }
    if (order.lines.empty()) {
      return invalid(fmt::format("orders[{}].lines: expected at least one line", i));
    }
    if (order.lines.size() > o.max_lines_per_order) {
      return invalid(fmt::format("orders[{}].lines: expected at most {} lines, got {}", i,
                                 o.max_lines_per_order, order.lines.size()));
    }
    for (size_t j = 0; j < order.lines.size(); ++j) {
      const OrderLine& line = order.lines[j];
      if (auto p = text_problem(line.sku, o.max_text_bytes)) {
        return invalid(fmt::format("orders[{}].lines[{}].sku: {}", i, j, *p));
      }
      if (line.quantity <= 0) {
        return invalid(
            fmt::format("orders[{}].lines[{}].quantity: expected a positive integer, "
                        "got {}",
                        i, j, line.quantity));
      }
    }
  }
  return {};
}

StoreStatus validate(const std::vector<OrderEvent>& events) {
  if (events.empty()) return invalid("events: expected at least one event");
  for (size_t i = 0; i < events.size(); ++i) {
    if (const auto* p = std::get_if<LinePicked>(&events[i]); p && p->quantity <= 0) {
      return invalid(
          fmt::format("events[{}].quantity: expected a positive integer, got {}", i, p->quantity));
    }
    if (const auto* s = std::get_if<LineShort>(&events[i]); s && s->reason.empty()) {
      return invalid(
          fmt::format("events[{}].reason: expected a non-empty reason for the short pick", i));
    }
    if (const auto* a = std::get_if<AuditEntry>(&events[i])) {
      if (a->actor.empty()) return invalid(fmt::format("events[{}].actor: expected who acted", i));
      if (a->action.empty()) {
        return invalid(fmt::format("events[{}].action: expected what was done", i));
      }
    }
  }
  return {};
}

struct SubmitJob {
  Submission submission;
  std::string fingerprint;
  std::promise<StoreResult<SubmitResult>> done;
};
struct RecordJob {
  std::vector<OrderEvent> events;
  bool detached = false;
  std::promise<StoreStatus> done;
};
struct FlushJob {
  std::promise<StoreStatus> done;
};
using Request = std::variant<SubmitJob, RecordJob, FlushJob>;

class SqliteOrderStore final : public OrderStore {
 public:
  SqliteOrderStore(std::string path, SqliteOptions options)
      : path_(std::move(path)), options_(std::move(options)) {}
  ~SqliteOrderStore() override { close(); }

  Status open();

  std::future<StoreResult<SubmitResult>> submit_async(Submission submission) override;
  StoreStatus record(std::vector<OrderEvent> events, Ack ack) override;
  using OrderStore::record;
  StoreStatus flush() override;
  StoreResult<StoredOrder> get(OrderId id) override;
  StoreResult<StoredOrder> find_order(std::string_view external_id) override;
  StoreResult<std::vector<StoredOrder>> load_unfinished() override;
  StoreResult<std::vector<StoredOrder>> list_orders(const OrderListQuery& query) override;
  StoreResult<std::vector<AuditRecord>> audit_log(size_t limit) override;
  StoreResult<OrderCounts> count_orders() override;
  StoreStats stats() const override;
  void close() override;

 private:
  // A read connection lent to one caller; returned to the pool on scope exit.
  class Lease {
   public:
    Lease(SqliteOrderStore* store, std::unique_ptr<Connection> c)
        : store_(store), conn_(std::move(c)) {}
    Lease(Lease&&) = default;
    Lease& operator=(Lease&&) = delete;
    Lease(const Lease&) = delete;
    ~Lease() {
      if (conn_) store_->return_reader(std::move(conn_));
    }
    Connection& operator*() { return *conn_; }
    Connection* operator->() { return conn_.get(); }

   private:
    SqliteOrderStore* store_;
    std::unique_ptr<Connection> conn_;
  };

  Status open_lock_file();
  Status configure_writer();
  Status check_and_migrate();
  Result<std::unique_ptr<Connection>> open_reader();

  StoreStatus enqueue(Request&& request);
  void committer_main();
  void checkpoint_if_due();
  static int on_wal_commit(void* self, sqlite3* db, const char* name, int frames);
  void run_group(std::vector<Request>& group);

  StoreError db_error(const Connection& c, std::string_view what) const;
  StoreError db_error(std::string_view what) const { return db_error(*writer_, what); }
  Statement& ws(Stmt s) { return *writer_->statement(s, kSql[s]); }
  StoreStatus run_simple(Stmt s, std::string_view what);

  StoreResult<SubmitResult> apply(const SubmitJob& job);
  StoreStatus apply(const std::vector<OrderEvent>& events);
  StoreStatus apply(const OrderEvent& event);
  StoreResult<std::string> order_state(OrderId id);  // kNotFound if absent
  // Why a guarded UPDATE changed nothing: kNotFound or kConflict.
  StoreError order_refusal(OrderId id, std::string_view action, std::string_view expected);
  StoreError line_refusal(OrderId id, uint32_t line, std::string_view action,
                          std::optional<int64_t> adding);

  StoreResult<Lease> acquire_reader();
  void return_reader(std::unique_ptr<Connection> c);
  StoreResult<std::vector<StoredOrder>> read_orders(Stmt s,
                                                    const std::function<void(Statement&)>& bind);

  const std::string path_;
  const SqliteOptions options_;
  int lock_fd_ = -1;
  std::unique_ptr<Connection> writer_;  // committer thread only (after open)
  int64_t next_order_id_ = 0;           // within the current group

  mutable std::mutex mu_;  // queue_, stopping_
  std::condition_variable work_cv_, space_cv_;
  std::deque<Request> queue_;
  bool stopping_ = false;
  std::thread committer_;

  int wal_frames_ = 0;  // after the last commit; committer thread only

  std::mutex pool_mu_;
  std::condition_variable pool_cv_;
  std::vector<std::unique_ptr<Connection>> idle_readers_;
  size_t open_readers_ = 0, leased_readers_ = 0;
  bool pool_closed_ = false;

  mutable std::mutex stats_mu_;
  StoreStats stats_;
};

// ---- Opening ---------------------------------------------------------------

Status SqliteOrderStore::open_lock_file() {
  const std::string lock_path = path_ + "-lock";
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    return Error{fmt::format("order store {}: cannot create its lock file {}: {}", path_, lock_path,
                             std::strerror(errno))};
  }
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (err == EWOULDBLOCK) {
      return Error{fmt::format(
          "order store {}: in use by another process or store object ({} is locked); stop the "
          "other fleetpick serve first",
          path_, lock_path)};
    }
    return Error{
        fmt::format("order store {}: cannot lock {}: {}", path_, lock_path, std::strerror(err))};
  }
  return {};
}

// The result of a one-row PRAGMA, or an error naming what was asked.
Result<std::string> pragma_text(Connection& c, const char* sql) {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(c.db(), sql, -1, &raw, nullptr) != SQLITE_OK) {
    return Error{c.error_message()};
  }
  Statement stmt(raw);
  const int rc = stmt.step();
  if (rc == SQLITE_ROW) return stmt.text(0);
  if (rc == SQLITE_DONE) return std::string();
  return Error{c.error_message()};
}

Status SqliteOrderStore::configure_writer() {
  Connection& c = *writer_;
  // The first statement reads the header: a file that is not a database fails here.
  auto mode = pragma_text(c, "PRAGMA journal_mode = WAL");
  if (!mode) {
    const int code = sqlite3_errcode(c.db());
    if (code == SQLITE_NOTADB) {
      return Error{
          fmt::format("order store {}: not an SQLite database ({})", path_, mode.error().message)};
    }
    if (code == SQLITE_CORRUPT) {
      return Error{
          fmt::format("order store {}: the database is corrupt ({})", path_, mode.error().message)};
    }
    return Error{
        fmt::format("order store {}: cannot read the database: {}", path_, mode.error().message)};
  }
  if (*mode != "wal") {
    return Error{fmt::format(
        "order store {}: cannot switch to WAL journal mode (got '{}'); is the folder on a "
        "file system without shared memory support?",
        path_, *mode)};
  }
  const std::string pragmas = fmt::format(
      "PRAGMA synchronous = {}; PRAGMA foreign_keys = ON; PRAGMA journal_size_limit = {};",
      options_.synchronous == Synchronous::kFull ? "FULL" : "NORMAL", 64 << 20);
  if (c.exec(pragmas.c_str()) != SQLITE_OK) {
    return Error{fmt::format("order store {}: cannot configure: {}", path_, c.error_message())};
  }
  sqlite3_busy_timeout(c.db(), static_cast<int>(options_.busy_timeout.count()));
  // Not inside COMMIT, where its callers would wait for it: checkpoint_if_due().
  sqlite3_wal_autocheckpoint(c.db(), 0);
  return {};
}

Status SqliteOrderStore::check_and_migrate() {
  Connection& c = *writer_;
  auto read_int = [&](const char* sql) -> Result<int64_t> {
    auto text = pragma_text(c, sql);
    if (!text) {
      return Error{
          fmt::format("order store {}: cannot read the database: {}", path_, text.error().message)};
    }
    return text->empty() ? 0 : std::stoll(*text);
  };
  auto version = read_int("PRAGMA user_version");
  if (!version) return version.error();
  auto app_id = read_int("PRAGMA application_id");
  if (!app_id) return app_id.error();
  auto objects = read_int("SELECT count(*) FROM sqlite_schema");
  if (!objects) return objects.error();

  const bool fresh = *version == 0 && *app_id == 0 && *objects == 0;
  if (!fresh && *app_id != kSqliteApplicationId) {
    return Error{
        fmt::format("order store {}: an SQLite database that is not a fleetpick order store "
                    "(application_id {:#x}, expected {:#x}; {} schema objects)",
                    path_, *app_id, kSqliteApplicationId, *objects)};
  }
  const int latest = sqlite_schema_version();
  if (*version > latest) {
    return Error{fmt::format(
        "order store {}: schema version {} is newer than this fleetpick supports (up to {}); "
        "run a newer fleetpick on it",
        path_, *version, latest)};
  }
  if (!fresh && options_.quick_check_on_open) {
    auto check = pragma_text(c, "PRAGMA quick_check(1)");
    if (check && *check != "ok") std::replace(check->begin(), check->end(), '\n', ' ');
    if (!check || *check != "ok") {
      return Error{fmt::format("order store {}: the database is corrupt (quick_check: {})", path_,
                               check ? *check : check.error().message)};
    }
  }
  for (const SqliteMigration& m : sqlite_migrations()) {
    if (m.version <= *version) continue;
    const std::string sql = fmt::format(
        "BEGIN IMMEDIATE; {} PRAGMA application_id = {}; PRAGMA user_version = {}; COMMIT;", m.sql,
        kSqliteApplicationId, m.version);
    if (c.exec(sql.c_str()) != SQLITE_OK) {
      const std::string message = c.error_message();
      if (!sqlite3_get_autocommit(c.db())) c.exec("ROLLBACK");
      return Error{
          fmt::format("order store {}: migration from schema version {} to {} ({}) failed: {}",
                      path_, m.version - 1, m.version, m.description, message)};
    }
  }
  // Every statement compiles against the schema now, or the store does not open.
  for (size_t s = 0; s < kStmtCount; ++s) {
    if (c.statement(s, kSql[s]) == nullptr) {
      return Error{fmt::format("order store {}: schema version {} lacks what this build needs: {}",
                               path_, latest, c.error_message())};
    }
  }
  return {};
}

Result<std::unique_ptr<Connection>> SqliteOrderStore::open_reader() {
  auto c = Connection::open(path_, SQLITE_OPEN_READWRITE);
  if (!c) return c.error();
  sqlite3_busy_timeout((*c)->db(), static_cast<int>(options_.busy_timeout.count()));
  if ((*c)->exec("PRAGMA query_only = ON") != SQLITE_OK) {
    return Error{
        fmt::format("order store {}: cannot configure a reader: {}", path_, (*c)->error_message())};
  }
  return c;
}

// The checks that cost nothing, before SQLite sees the file: its header, and
// that the file holds as many pages as the header counts. SQLite reads a page
// only when a query needs it, so a truncated file would otherwise open fine and
// fail later, on some old order. (The full check, PRAGMA quick_check, reads
// every page: seconds per 100 MB; quick_check_on_open.)
Status check_file_header(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size == 0) return {};  // absent or empty: a new store
  std::ifstream in(path, std::ios::binary);
  unsigned char h[100] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto got = static_cast<size_t>(in.gcount());
  static constexpr char kMagic[] = "SQLite format 3";  // and its NUL: 16 bytes
  if (std::memcmp(h, kMagic, std::min<size_t>(got, sizeof kMagic)) != 0) {
    return Error{
        fmt::format("order store {}: not an SQLite database (its first bytes are not "
                    "\"SQLite format 3\")",
                    path)};
  }
  if (got < sizeof h) {
    return Error{fmt::format(
        "order store {}: truncated: {} bytes, shorter than an SQLite header (100 bytes)", path,
        size)};
  }
  auto be32 = [&](int at) {
    return uint32_t{h[at]} << 24 | uint32_t{h[at + 1]} << 16 | uint32_t{h[at + 2]} << 8 |
           uint32_t{h[at + 3]};
  };
  const uint32_t raw_page = uint32_t{h[16]} << 8 | h[17];
  const uint64_t page_size = raw_page == 1 ? 65536 : raw_page;
  if (page_size < 512 || (page_size & (page_size - 1)) != 0) {
    return Error{fmt::format("order store {}: the database is corrupt (page size {} in its header)",
                             path, page_size)};
  }
  // After a crash the WAL may hold pages the file does not have yet; SQLite
  // recovers them. Only a file without a WAL must be whole by itself.
  const auto wal_size = std::filesystem::file_size(path + "-wal", ec);
  if (!ec && wal_size > 0) return {};
  const uint32_t pages = be32(28);
  const bool pages_valid = be32(92) == be32(24);  // "version-valid-for" == change counter
  if (size % page_size != 0 || (pages_valid && size < pages * page_size)) {
    return Error{fmt::format(
        "order store {}: truncated: {} bytes, but its header counts {} pages of {} bytes ({} "
        "bytes)",
        path, size, pages, page_size, pages * page_size)};
  }
  return {};
}

Status SqliteOrderStore::open() {
  if (auto st = open_lock_file(); !st) return st;
  if (auto st = check_file_header(path_); !st) return st;
  auto writer = Connection::open(path_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (!writer) return writer.error();
  writer_ = std::move(*writer);
  if (auto st = configure_writer(); !st) return st;
  if (auto st = check_and_migrate(); !st) return st;
  sqlite3_wal_hook(writer_->db(), &SqliteOrderStore::on_wal_commit, this);
  committer_ = std::thread([this] { committer_main(); });
  return {};
}

void SqliteOrderStore::close() {
  {
    std::lock_guard lock(mu_);
    if (stopping_) return;
    stopping_ = true;
  }
  {
    std::lock_guard lock(pool_mu_);
    pool_closed_ = true;  // reads from now on fail; running ones finish below
  }
  pool_cv_.notify_all();
  work_cv_.notify_all();
  space_cv_.notify_all();
  if (committer_.joinable()) committer_.join();  // drains the queue first
  {
    std::unique_lock lock(pool_mu_);
    pool_cv_.wait(lock, [&] { return leased_readers_ == 0; });
    idle_readers_.clear();
  }
  // The last connection to close checkpoints the WAL into the database.
  writer_.reset();
  if (lock_fd_ >= 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
}

// ---- Writing ---------------------------------------------------------------

StoreStatus SqliteOrderStore::enqueue(Request&& request) {
  std::unique_lock lock(mu_);
  const bool space = space_cv_.wait_for(lock, options_.enqueue_timeout, [&] {
    return stopping_ || queue_.size() < options_.max_queue;
  });
  if (stopping_) {
    return StoreError{StoreErrc::kUnavailable, fmt::format("order store {}: closed", path_)};
  }
  if (!space) {
    return StoreError{StoreErrc::kUnavailable,
                      fmt::format("order store {}: the write queue is full ({} requests waited "
                                  "longer than {} ms); retry later",
                                  path_, queue_.size(), options_.enqueue_timeout.count())};
  }
  queue_.push_back(std::move(request));
  lock.unlock();
  work_cv_.notify_one();
  return {};
}

std::future<StoreResult<SubmitResult>> SqliteOrderStore::submit_async(Submission submission) {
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

StoreStatus SqliteOrderStore::record(std::vector<OrderEvent> events, Ack ack) {
  if (auto st = validate(events); !st) return st;
  RecordJob job;
  job.events = std::move(events);
  job.detached = ack == Ack::kQueued;
  auto future = job.done.get_future();
  if (auto st = enqueue(Request(std::move(job))); !st) return st;
  if (ack == Ack::kQueued) return {};
  return future.get();
}

StoreStatus SqliteOrderStore::flush() {
  FlushJob job;
  auto future = job.done.get_future();
  if (auto st = enqueue(Request(std::move(job))); !st) return st;
  return future.get();
}

void SqliteOrderStore::committer_main() {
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
    run_group(group);
    group.clear();
    checkpoint_if_due();
  }
}

StoreError SqliteOrderStore::db_error(const Connection& c, std::string_view what) const {
  return StoreError{StoreErrc::kIo,
                    fmt::format("order store {}: {}: {}", path_, what, c.error_message())};
}

StoreStatus SqliteOrderStore::run_simple(Stmt s, std::string_view what) {
  StatementUse use(ws(s));
  if (use->step() != SQLITE_DONE) return db_error(what);
  return {};
}

void SqliteOrderStore::run_group(std::vector<Request>& group) {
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
  if (writes) {
    group_status = run_simple(kBegin, "BEGIN");
    if (group_status) {
      StatementUse next(ws(kNextOrderId));
      if (next->step() == SQLITE_ROW) {
        next_order_id_ = next->int64(0);
      } else {
        group_status = db_error("reading the next order id");
      }
    }
    for (size_t i = 0; i < group.size() && group_status; ++i) {
      if (std::holds_alternative<FlushJob>(group[i])) continue;
      if (group_status = run_simple(kSavepoint, "SAVEPOINT"); !group_status) break;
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
        outcomes[i].status = apply(std::get<RecordJob>(group[i]).events);
        if (!outcomes[i].status) refused = &outcomes[i].status.error();
      }
      if (refused != nullptr && refused->code == StoreErrc::kIo) {
        group_status = *refused;  // the database failed: the whole group goes
        break;
      }
      if (refused != nullptr) {
        // Only this request is undone; the rest of the group commits.
        next_order_id_ = next_before;
        if (group_status = run_simple(kRollbackTo, "ROLLBACK TO SAVEPOINT"); !group_status) break;
      }
      if (group_status = run_simple(kRelease, "RELEASE SAVEPOINT"); !group_status) break;
    }
    if (group_status && options_.before_commit_for_testing) {
      group_status = options_.before_commit_for_testing(group.size());
    }
    if (group_status) group_status = run_simple(kCommit, "COMMIT");
    if (!group_status && !sqlite3_get_autocommit(writer_->db())) {
      StatementUse rollback(ws(kRollback));
      rollback->step();
    }
  }

  // Stats and background errors first: whoever a promise wakes sees them.
  std::vector<StoreError> background_errors;
  uint64_t requests = 0;
  for (size_t i = 0; i < group.size(); ++i) {
    if (std::holds_alternative<FlushJob>(group[i])) continue;
    ++requests;
    const auto* rec = std::get_if<RecordJob>(&group[i]);
    if (rec == nullptr || !rec->detached) continue;
    if (!group_status) {
      background_errors.push_back(group_status.error());
    } else if (!outcomes[i].status) {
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
    stats_.background_failures += background_errors.size();
  }
  if (options_.on_background_error) {
    for (const auto& e : background_errors) options_.on_background_error(e);
  }

  for (size_t i = 0; i < group.size(); ++i) {
    if (auto* submit = std::get_if<SubmitJob>(&group[i])) {
      if (!group_status) {
        submit->done.set_value(group_status.error());
      } else {
        submit->done.set_value(std::move(*outcomes[i].submit));
      }
    } else if (auto* rec = std::get_if<RecordJob>(&group[i])) {
      rec->done.set_value(group_status ? outcomes[i].status : group_status);
    } else {
      std::get<FlushJob>(group[i]).done.set_value(group_status);
    }
  }
}

StoreResult<SubmitResult> SqliteOrderStore::apply(const SubmitJob& job) {
  const Submission& sub = job.submission;
  SubmitResult result;
  int64_t first_id = 0, count = 0;
  {
    StatementUse find(ws(kFindSubmission));
    find->bind(1, sub.idempotency_key);
    const int rc = find->step();
    if (rc == SQLITE_ROW) {
      if (find->text(0) != job.fingerprint) {
        return StoreError{
            StoreErrc::kConflict,
            fmt::format("idempotency_key '{}': already used, at {} ms, for a different batch of "
                        "orders; a resubmission must repeat the orders exactly, new orders need "
                        "a new key",
                        sub.idempotency_key, find->int64(1))};
      }
      result.replayed = true;
      result.received_at = Millis{find->int64(1)};
      first_id = find->int64(2);
      count = find->int64(3);
    } else if (rc != SQLITE_DONE) {
      return db_error("looking up an idempotency key");
    }
  }
  if (result.replayed) {
    // A submission's orders got consecutive ids, so a range finds them.
    StatementUse orders(ws(kSubmissionOrders));
    orders->bind(1, first_id);
    orders->bind(2, first_id + count - 1);
    int rc;
    while ((rc = orders->step()) == SQLITE_ROW) {
      result.orders.push_back(
          SubmittedOrder{OrderId{static_cast<uint32_t>(orders->int64(0))}, orders->text(1), false});
    }
    if (rc != SQLITE_DONE) return db_error("reading a replayed submission's orders");
    return result;
  }

  int64_t submission_id = 0;
  {
    StatementUse insert(ws(kInsertSubmission));
    insert->bind(1, sub.idempotency_key);
    insert->bind(2, job.fingerprint);
    insert->bind(3, sub.received_at.count());
    insert->bind(4, next_order_id_);
    insert->bind(5, static_cast<int64_t>(sub.orders.size()));
    if (insert->step() != SQLITE_DONE) return db_error("inserting a submission");
    submission_id = sqlite3_last_insert_rowid(writer_->db());
  }
  result.received_at = sub.received_at;
  result.orders.reserve(sub.orders.size());
  for (size_t i = 0; i < sub.orders.size(); ++i) {
    const NewOrder& order = sub.orders[i];
    if (next_order_id_ > std::numeric_limits<uint32_t>::max()) {
      return StoreError{StoreErrc::kUnavailable,
                        fmt::format("order store {}: no order ids left (the last is {})", path_,
                                    std::numeric_limits<uint32_t>::max())};
    }
    const int64_t id = next_order_id_++;
    {
      StatementUse insert(ws(kInsertOrder));
      insert->bind(1, id);
      insert->bind(2, order.external_id);
      insert->bind(3, submission_id);
      insert->bind(4, static_cast<int64_t>(order.priority));
      insert->bind(5, order.due ? std::optional<int64_t>(order.due->count()) : std::nullopt);
      insert->bind(6, sub.received_at.count());
      insert->bind(7, order.release_at ? std::optional<int64_t>(order.release_at->count())
                                       : std::nullopt);
      const int rc = insert->step();
      if (rc == SQLITE_CONSTRAINT_UNIQUE) {
        insert->reset();
        StatementUse owner(ws(kExternalIdOwner));
        owner->bind(1, order.external_id);
        if (owner->step() != SQLITE_ROW) return db_error("looking up an external id's order");
        return StoreError{
            StoreErrc::kConflict,
            fmt::format("orders[{}].external_id: '{}' already exists as order {} (submitted "
                        "with idempotency key '{}'); nothing of this submission was stored",
                        i, order.external_id, owner->int64(0), owner->text(1))};
      }
      if (rc != SQLITE_DONE) return db_error(fmt::format("inserting orders[{}]", i));
    }
    for (size_t j = 0; j < order.lines.size(); ++j) {
      const OrderLine& line = order.lines[j];
      StatementUse insert(ws(kInsertLine));
      insert->bind(1, id);
      insert->bind(2, static_cast<int64_t>(j));
      insert->bind(3, line.sku);
      insert->bind(4, line.quantity);
      insert->bind(5, function_text(line.function));
      if (insert->step() != SQLITE_DONE) {
        return db_error(fmt::format("inserting orders[{}].lines[{}]", i, j));
      }
    }
    result.orders.push_back(
        SubmittedOrder{OrderId{static_cast<uint32_t>(id)}, order.external_id, true});
  }
  return result;
}

StoreStatus SqliteOrderStore::apply(const std::vector<OrderEvent>& events) {
  for (size_t i = 0; i < events.size(); ++i) {
    if (auto st = apply(events[i]); !st) {
      if (events.size() == 1 || st.error().code == StoreErrc::kIo) return st;
      return StoreError{st.error().code, fmt::format("events[{}]: {}; none of the {} events was "
                                                     "recorded",
                                                     i, st.error().message, events.size())};
    }
  }
  return {};
}

StoreResult<std::string> SqliteOrderStore::order_state(OrderId id) {
  StatementUse q(ws(kOrderStateOf));
  q->bind(1, static_cast<int64_t>(id.value));
  const int rc = q->step();
  if (rc == SQLITE_DONE) {
    return StoreError{StoreErrc::kNotFound, fmt::format("order {}: no such order", id.value)};
  }
  if (rc != SQLITE_ROW) return db_error(fmt::format("reading order {}", id.value));
  return q->text(0);
}

StoreError SqliteOrderStore::order_refusal(OrderId id, std::string_view action,
                                           std::string_view expected) {
  StatementUse q(ws(kOrderStateOf));
  q->bind(1, static_cast<int64_t>(id.value));
  const int rc = q->step();
  if (rc == SQLITE_DONE) {
    return StoreError{StoreErrc::kNotFound, fmt::format("order {}: no such order", id.value)};
  }
  if (rc != SQLITE_ROW) return db_error(fmt::format("reading order {}", id.value));
  std::string state = q->text(0);
  if (auto robot = q->optional_int64(1); robot && state == "assigned") {
    state += fmt::format(" to robot {}", *robot);
  }
  return StoreError{StoreErrc::kConflict, fmt::format("order {} is {}: cannot {} (expected {})",
                                                      id.value, state, action, expected)};
}

StoreError SqliteOrderStore::line_refusal(OrderId id, uint32_t line, std::string_view action,
                                          std::optional<int64_t> adding) {
  auto state = order_state(id);
  if (!state) return state.error();
  if (*state != "assigned") {
    return StoreError{StoreErrc::kConflict,
                      fmt::format("order {} is {}: cannot {} line {} (expected an order on a "
                                  "robot)",
                                  id.value, *state, action, line)};
  }
  StatementUse q(ws(kLineOf));
  q->bind(1, static_cast<int64_t>(id.value));
  q->bind(2, static_cast<int64_t>(line));
  const int rc = q->step();
  if (rc == SQLITE_DONE) {
    return StoreError{StoreErrc::kNotFound,
                      fmt::format("order {} line {}: no such line", id.value, line)};
  }
  if (rc != SQLITE_ROW) return db_error(fmt::format("reading order {} line {}", id.value, line));
  if (const std::string state = q->text(0); state != "open") {
    return StoreError{StoreErrc::kConflict, fmt::format("order {} line {} is {}: cannot {} it "
                                                        "(expected an open line)",
                                                        id.value, line, state, action)};
  }
  return StoreError{StoreErrc::kConflict,
                    fmt::format("order {} line {}: picking {} more would exceed its quantity {} "
                                "({} already picked)",
                                id.value, line, adding.value_or(0), q->int64(1), q->int64(2))};
}

StoreStatus SqliteOrderStore::apply(const OrderEvent& event) {
  // Runs a guarded UPDATE; nullopt when it changed a row.
  auto update = [&](Stmt s, auto&& bind) -> std::optional<StoreStatus> {
    StatementUse u(ws(s));
    bind(*u);
    if (u->step() != SQLITE_DONE) return StoreStatus(db_error("recording a state change"));
    if (sqlite3_changes(writer_->db()) == 0) return StoreStatus();  // caller explains
    return std::nullopt;
  };
  auto id64 = [](OrderId id) { return static_cast<int64_t>(id.value); };
  auto guarded = [&](Stmt s, OrderId id, std::string_view action, std::string_view expected,
                     auto&& bind) -> StoreStatus {
    auto r = update(s, bind);
    if (!r) return {};
    if (!*r) return *r;
    return order_refusal(id, action, expected);
  };
  return std::visit(
      [&](const auto& e) -> StoreStatus {
        using E = std::decay_t<decltype(e)>;
        if constexpr (std::is_same_v<E, OrderAssigned>) {
          return guarded(kAssign, e.order, fmt::format("assign it to robot {}", e.robot.value),
                         "a queued order", [&](Statement& s) {
                           s.bind(1, id64(e.order));
                           s.bind(2, static_cast<int64_t>(e.robot.value));
                           s.bind(3, e.at.count());
                         });
        } else if constexpr (std::is_same_v<E, OrderUnassigned>) {
          return guarded(kUnassign, e.order, "return it to the queue", "an order on a robot",
                         [&](Statement& s) {
                           s.bind(1, id64(e.order));
                           s.bind(2, e.at.count());
                         });
        } else if constexpr (std::is_same_v<E, LinePicked>) {
          auto r = update(kPick, [&](Statement& s) {
            s.bind(1, id64(e.order));
            s.bind(2, static_cast<int64_t>(e.line));
            s.bind(3, e.quantity);
            s.bind(4, static_cast<int64_t>(e.picker.value));
            s.bind(5, e.at.count());
          });
          if (!r) return {};
          if (!*r) return *r;
          return line_refusal(e.order, e.line, "pick", e.quantity);
        } else if constexpr (std::is_same_v<E, LineShort>) {
          auto r = update(kShort, [&](Statement& s) {
            s.bind(1, id64(e.order));
            s.bind(2, static_cast<int64_t>(e.line));
            if (e.picker) {
              s.bind(3, static_cast<int64_t>(e.picker->value));
            } else {
              s.bind_null(3);
            }
            s.bind(4, e.at.count());
            s.bind(5, e.reason);
          });
          if (!r) return {};
          if (!*r) return *r;
          return line_refusal(e.order, e.line, "report short", std::nullopt);
        } else if constexpr (std::is_same_v<E, OrderPacked>) {
          auto r = update(kPack, [&](Statement& s) {
            s.bind(1, id64(e.order));
            s.bind(2, e.at.count());
          });
          if (!r) return {};
          if (!*r) return *r;
          auto state = order_state(e.order);
          if (!state) return state.error();
          if (*state != "assigned") {
            return order_refusal(e.order, "pack it", "an order on a robot");
          }
          StatementUse open(ws(kOpenLinesOf));
          open->bind(1, id64(e.order));
          if (open->step() != SQLITE_ROW) return db_error("reading open lines");
          return StoreError{StoreErrc::kConflict,
                            fmt::format("order {}: cannot pack it, lines {} are still open "
                                        "(expected every line picked or short)",
                                        e.order.value, open->text(0))};
        } else if constexpr (std::is_same_v<E, OrderCancelled>) {
          return guarded(kCancel, e.order, "cancel it", "a queued order, not yet on a robot",
                         [&](Statement& s) {
                           s.bind(1, id64(e.order));
                           s.bind(2, e.at.count());
                         });
        } else if constexpr (std::is_same_v<E, PriorityChanged>) {
          return guarded(kSetPriority, e.order, "change its priority", "an unfinished order",
                         [&](Statement& s) {
                           s.bind(1, id64(e.order));
                           s.bind(2, static_cast<int64_t>(e.priority));
                           s.bind(3, e.at.count());
                         });
        } else if constexpr (std::is_same_v<E, DueChanged>) {
          return guarded(kSetDue, e.order, "change its due time", "an unfinished order",
                         [&](Statement& s) {
                           s.bind(1, id64(e.order));
                           s.bind(2, e.due ? std::optional<int64_t>(e.due->count()) : std::nullopt);
                           s.bind(3, e.at.count());
                         });
        } else {
          static_assert(std::is_same_v<E, AuditEntry>);
          StatementUse insert(ws(kInsertAudit));
          insert->bind(1, e.at.count());
          insert->bind(2, e.actor);
          insert->bind(3, e.action);
          insert->bind(4, e.target);
          insert->bind(5, e.detail);
          if (insert->step() != SQLITE_DONE) return db_error("inserting an audit entry");
          return {};
        }
      },
      event);
}

// ---- Checkpoints ---------------------------------------------------------------

int SqliteOrderStore::on_wal_commit(void* self, sqlite3*, const char*, int frames) {
  static_cast<SqliteOrderStore*>(self)->wal_frames_ = frames;
  return SQLITE_OK;
}

// Runs on the committer between groups, once the last group's callers are
// released: nothing is written meanwhile, so the checkpoint can copy the whole
// WAL, and the next transaction starts the WAL over instead of growing it
// (a checkpointer thread racing the committer never catches up, and the WAL
// grows without bound). Requests arriving meanwhile wait and form a larger
// group.
void SqliteOrderStore::checkpoint_if_due() {
  if (wal_frames_ < static_cast<int>(options_.checkpoint_frames)) return;
  wal_frames_ = 0;
  const auto start = std::chrono::steady_clock::now();
  const int rc = sqlite3_wal_checkpoint_v2(writer_->db(), nullptr, SQLITE_CHECKPOINT_PASSIVE,
                                           nullptr, nullptr);
  const auto took = std::chrono::duration_cast<Millis>(std::chrono::steady_clock::now() - start);
  if (rc == SQLITE_OK) {
    std::lock_guard lock(stats_mu_);
    ++stats_.checkpoints;
    stats_.checkpoint_time += took;
    stats_.longest_checkpoint = std::max(stats_.longest_checkpoint, took);
  } else if (rc != SQLITE_BUSY && options_.on_background_error) {
    options_.on_background_error(db_error("WAL checkpoint"));
  }
}

// ---- Reading ---------------------------------------------------------------

StoreResult<SqliteOrderStore::Lease> SqliteOrderStore::acquire_reader() {
  std::unique_lock lock(pool_mu_);
  const size_t limit = std::max<size_t>(1, options_.reader_connections);
  pool_cv_.wait(lock,
                [&] { return pool_closed_ || !idle_readers_.empty() || open_readers_ < limit; });
  if (pool_closed_) {
    return StoreError{StoreErrc::kUnavailable, fmt::format("order store {}: closed", path_)};
  }
  ++leased_readers_;
  if (!idle_readers_.empty()) {
    auto c = std::move(idle_readers_.back());
    idle_readers_.pop_back();
    return Lease(this, std::move(c));
  }
  ++open_readers_;
  lock.unlock();
  auto c = open_reader();
  if (!c) {
    lock.lock();
    --open_readers_;
    --leased_readers_;
    lock.unlock();
    pool_cv_.notify_all();
    return StoreError{StoreErrc::kIo, c.error().message};
  }
  return Lease(this, std::move(*c));
}

void SqliteOrderStore::return_reader(std::unique_ptr<Connection> c) {
  {
    std::lock_guard lock(pool_mu_);
    --leased_readers_;
    idle_readers_.push_back(std::move(c));
  }
  pool_cv_.notify_all();
}

StoreResult<std::vector<StoredOrder>> SqliteOrderStore::read_orders(
    Stmt s, const std::function<void(Statement&)>& bind) {
  auto lease = acquire_reader();
  if (!lease) return lease.error();
  Connection& c = **lease;
  Statement* stmt = c.statement(s, kSql[s]);
  if (stmt == nullptr) return db_error(c, "preparing a query");
  // One statement: one consistent snapshot of an order and its lines.
  StatementUse q(*stmt);
  bind(*q);
  std::vector<StoredOrder> orders;
  int rc;
  while ((rc = q->step()) == SQLITE_ROW) {
    const auto id = static_cast<uint32_t>(q->int64(0));
    if (orders.empty() || orders.back().id.value != id) {
      StoredOrder o;
      o.id = OrderId{id};
      o.external_id = q->text(1);
      o.idempotency_key = q->text(2);
      o.priority = static_cast<int>(q->int64(3));
      if (auto due = q->optional_int64(4)) o.due = Millis{*due};
      if (auto release = q->optional_int64(20)) o.release_at = Millis{*release};
      o.received_at = Millis{q->int64(5)};
      const std::string state = q->text(6);
      auto parsed = parse_order_state(state);
      if (!parsed) {
        return StoreError{StoreErrc::kIo, fmt::format("order store {}: order {} has the unknown "
                                                      "state '{}'",
                                                      path_, id, state)};
      }
      o.state = *parsed;
      if (auto robot = q->optional_int64(7)) o.robot = RobotId{static_cast<uint32_t>(*robot)};
      if (auto at = q->optional_int64(8)) o.assigned_at = Millis{*at};
      if (auto at = q->optional_int64(9)) o.finished_at = Millis{*at};
      orders.push_back(std::move(o));
    }
    if (!q->optional_int64(10)) continue;  // no lines (never stored so)
    StoredLine line;
    line.line.sku = q->text(11);
    line.line.quantity = q->int64(12);
    const std::string function = q->text(13);
    const std::string state = q->text(14);
    auto f = parse_function(function);
    auto ls = parse_line_state(state);
    if (!f || !ls) {
      return StoreError{StoreErrc::kIo,
                        fmt::format("order store {}: order {} line {} has the unknown function "
                                    "'{}' or state '{}'",
                                    path_, id, q->int64(10), function, state)};
    }
    line.line.function = *f;
    line.state = *ls;
    line.picked_quantity = q->int64(15);
    if (auto p = q->optional_int64(16)) line.picker = PickerId{static_cast<uint32_t>(*p)};
    if (auto at = q->optional_int64(17)) line.picked_at = Millis{*at};
    if (auto at = q->optional_int64(18)) line.short_at = Millis{*at};
    line.short_reason = q->text(19);
    orders.back().lines.push_back(std::move(line));
  }
  if (rc != SQLITE_DONE) return db_error(c, "reading orders");
  return orders;
}

StoreResult<StoredOrder> SqliteOrderStore::get(OrderId id) {
  auto orders = read_orders(kGetById, [&](Statement& s) { s.bind(1, int64_t{id.value}); });
  if (!orders) return orders.error();
  if (orders->empty()) {
    return StoreError{StoreErrc::kNotFound, fmt::format("order {}: no such order", id.value)};
  }
  return std::move(orders->front());
}

StoreResult<StoredOrder> SqliteOrderStore::find_order(std::string_view external_id) {
  auto orders = read_orders(kGetByExternalId, [&](Statement& s) { s.bind(1, external_id); });
  if (!orders) return orders.error();
  if (orders->empty()) {
    return StoreError{StoreErrc::kNotFound,
                      fmt::format("external id '{}': no such order", external_id)};
  }
  return std::move(orders->front());
}

StoreResult<std::vector<StoredOrder>> SqliteOrderStore::load_unfinished() {
  return read_orders(kUnfinished, [](Statement&) {});
}

StoreResult<std::vector<StoredOrder>> SqliteOrderStore::list_orders(const OrderListQuery& query) {
  if (query.limit < 1 || query.limit > kMaxListOrders) {
    return invalid(
        fmt::format("limit: expected 1..{} orders, got {}", kMaxListOrders, query.limit));
  }
  bool in[4] = {false, false, false, false};
  for (const OrderState s : query.states) in[static_cast<size_t>(s)] = true;
  std::vector<OrderState> states;
  for (const auto s :
       {OrderState::kQueued, OrderState::kAssigned, OrderState::kPacked, OrderState::kCancelled}) {
    if (in[static_cast<size_t>(s)]) states.push_back(s);
  }
  Stmt stmt = kListInStates;
  if (states.empty() || states.size() == 4) {
    stmt = kListAll;
  } else if (states.size() == 1) {
    stmt = kListInState;
  } else if (states.size() == 2 && states[0] == OrderState::kQueued &&
             states[1] == OrderState::kAssigned) {
    stmt = kListUnfinished;
  }
  const int64_t after = query.after ? int64_t{query.after->value} : -1;
  return read_orders(stmt, [&](Statement& s) {
    s.bind(1, after);
    s.bind(2, static_cast<int64_t>(query.limit));
    if (stmt == kListInState || stmt == kListInStates) {
      // Unused places repeat the last state: IN (a, b, b) is IN (a, b).
      for (int i = 0; i < (stmt == kListInState ? 1 : 3); ++i) {
        s.bind(3 + i, to_string(states[std::min<size_t>(i, states.size() - 1)]));
      }
    }
  });
}

StoreResult<std::vector<AuditRecord>> SqliteOrderStore::audit_log(size_t limit) {
  auto lease = acquire_reader();
  if (!lease) return lease.error();
  Connection& c = **lease;
  Statement* stmt = c.statement(kAuditLog, kSql[kAuditLog]);
  if (stmt == nullptr) return db_error(c, "preparing a query");
  StatementUse q(*stmt);
  q->bind(1, static_cast<int64_t>(std::min<size_t>(limit, std::numeric_limits<int64_t>::max())));
  std::vector<AuditRecord> records;
  int rc;
  while ((rc = q->step()) == SQLITE_ROW) {
    AuditRecord r;
    r.sequence = q->int64(0);
    r.entry = AuditEntry{Millis{q->int64(1)}, q->text(2), q->text(3), q->text(4), q->text(5)};
    records.push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) return db_error(c, "reading the audit log");
  return records;
}

StoreResult<OrderCounts> SqliteOrderStore::count_orders() {
  auto lease = acquire_reader();
  if (!lease) return lease.error();
  Connection& c = **lease;
  Statement* stmt = c.statement(kCounts, kSql[kCounts]);
  if (stmt == nullptr) return db_error(c, "preparing a query");
  StatementUse q(*stmt);
  OrderCounts counts;
  int rc;
  while ((rc = q->step()) == SQLITE_ROW) {
    const auto state = parse_order_state(q->text(0));
    const int64_t n = q->int64(1);
    if (!state) continue;
    switch (*state) {
      case OrderState::kQueued:
        counts.queued = n;
        break;
      case OrderState::kAssigned:
        counts.assigned = n;
        break;
      case OrderState::kPacked:
        counts.packed = n;
        break;
      case OrderState::kCancelled:
        counts.cancelled = n;
        break;
    }
  }
  if (rc != SQLITE_DONE) return db_error(c, "counting orders");
  return counts;
}

StoreStats SqliteOrderStore::stats() const {
  StoreStats s;
  {
    std::lock_guard lock(stats_mu_);
    s = stats_;
  }
  std::lock_guard lock(mu_);
  s.queue_depth = queue_.size();
  return s;
}

}  // namespace

Result<std::unique_ptr<OrderStore>> open_sqlite_store(const std::string& path,
                                                      SqliteOptions options) {
  if (path.empty()) return Error{"order store: expected a database file path, got an empty one"};
  auto store = std::make_unique<SqliteOrderStore>(path, std::move(options));
  if (auto st = store->open(); !st) return st.error();
  return std::unique_ptr<OrderStore>(std::move(store));
}

}  // namespace fleetpick::store
