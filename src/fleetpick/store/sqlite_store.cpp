// The SQLite OrderStore: the shared committer (group_committer.h) writes
// through one connection and checkpoints the WAL between groups; reads use a
// pool of connections.
#include "fleetpick/store/sqlite_store.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <type_traits>
#include <utility>

#include "fleetpick/store/group_committer.h"
#include "fleetpick/store/reader_pool.h"
#include "fleetpick/store/sqlite_db.h"
#include "fleetpick/store/store_rules.h"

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
  kUnloadCancelled,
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
  kChangesAll,
  kChangesInStates,
  kAuditLog,
  kLastAudit,
  kCounts,
  kLatestRevision,
  kMarkGroup,
  kStmtCount,
};

#define FLEETPICK_ORDER_SELECT                                                                    \
  "SELECT o.id, o.external_id, s.idempotency_key, o.priority, o.due_at, o.received_at, o.state, " \
  "o.robot, o.assigned_at, o.finished_at, l.line_no, l.sku, l.quantity, l.function, l.state, "    \
  "l.picked_quantity, l.picker, l.picked_at, l.short_at, l.short_reason, o.release_at, "          \
  "o.revision "
#define FLEETPICK_ORDER_JOINS                     \
  "JOIN submissions s ON s.id = o.submission_id " \
  "LEFT JOIN order_lines l ON l.order_id = o.id "
#define FLEETPICK_ORDER_COLUMNS FLEETPICK_ORDER_SELECT "FROM orders o " FLEETPICK_ORDER_JOINS
// What every statement that writes an order row sets its revision to (the
// lines' trigger, schema v5, does the same); one index lookup.
#define FLEETPICK_NEXT_REVISION "(SELECT coalesce(max(revision), 0) + 1 FROM orders)"

constexpr const char* kSql[kStmtCount] = {
    "BEGIN IMMEDIATE",
    "COMMIT",
    "ROLLBACK",
    "SAVEPOINT request",
    "RELEASE request",
    "ROLLBACK TO request",
    "SELECT coalesce(max(id) + 1, 0), (SELECT last_group FROM commit_marker) FROM orders",
    "SELECT fingerprint, received_at, first_order_id, order_count FROM submissions "
    "WHERE idempotency_key = ?1",
    "INSERT INTO submissions(idempotency_key, fingerprint, received_at, first_order_id, "
    "order_count) VALUES (?1, ?2, ?3, ?4, ?5)",
    "INSERT INTO orders(id, external_id, submission_id, priority, due_at, received_at, state, "
    "updated_at, release_at, revision) VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'queued', ?6, "
    "?7, " FLEETPICK_NEXT_REVISION ")",
    "INSERT INTO order_lines(order_id, line_no, sku, quantity, function) VALUES (?1, ?2, ?3, ?4, "
    "?5)",
    "SELECT id, external_id FROM orders WHERE id BETWEEN ?1 AND ?2 ORDER BY id",
    "SELECT o.id, s.idempotency_key FROM orders o JOIN submissions s ON s.id = o.submission_id "
    "WHERE o.external_id = ?1",
    // kAssign .. kSetDue: the WHERE clause is the transition's precondition;
    // when nothing changes, the committer asks why (kOrderStateOf, kLineOf).
    "UPDATE orders SET state = 'assigned', robot = ?2, assigned_at = ?3, updated_at = ?3, "
    "revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state = 'queued'",
    "UPDATE orders SET state = 'queued', robot = NULL, assigned_at = NULL, updated_at = ?2, "
    "revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state = 'assigned'",
    "UPDATE order_lines SET picked_quantity = picked_quantity + ?3, "
    "state = CASE WHEN picked_quantity + ?3 = quantity THEN 'picked' ELSE 'open' END, "
    "picker = ?4, picked_at = ?5 "
    "WHERE order_id = ?1 AND line_no = ?2 AND state = 'open' AND picked_quantity + ?3 <= quantity "
    "AND EXISTS (SELECT 1 FROM orders WHERE id = ?1 AND state = 'assigned')",
    "UPDATE order_lines SET state = 'short', picker = ?3, short_at = ?4, short_reason = ?5 "
    "WHERE order_id = ?1 AND line_no = ?2 AND state = 'open' "
    "AND EXISTS (SELECT 1 FROM orders WHERE id = ?1 AND state = 'assigned')",
    "UPDATE orders SET state = 'packed', finished_at = ?2, updated_at = ?2, "
    "revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state = 'assigned' "
    "AND NOT EXISTS (SELECT 1 FROM order_lines WHERE order_id = ?1 AND state = 'open')",
    // The robot stays only with units of the order in its totes.
    "UPDATE orders SET state = 'cancelled', finished_at = ?2, updated_at = ?2, "
    "robot = CASE WHEN EXISTS (SELECT 1 FROM order_lines WHERE order_id = ?1 "
    "AND picked_quantity > 0) THEN robot END, "
    "revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state IN ('queued', 'assigned')",
    "UPDATE orders SET robot = NULL, updated_at = ?2, revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state = 'cancelled' AND robot IS NOT NULL",
    "UPDATE orders SET priority = ?2, updated_at = ?3, revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state IN ('queued', 'assigned')",
    "UPDATE orders SET due_at = ?2, updated_at = ?3, revision = " FLEETPICK_NEXT_REVISION
    " "
    "WHERE id = ?1 AND state IN ('queued', 'assigned')",
    "INSERT INTO audit_log(at, actor, action, target, detail) VALUES (?1, ?2, ?3, ?4, ?5)",
    "SELECT state, robot FROM orders WHERE id = ?1",
    "SELECT state, quantity, picked_quantity FROM order_lines WHERE order_id = ?1 AND line_no = ?2",
    "SELECT group_concat(line_no, ', ') FROM order_lines WHERE order_id = ?1 AND state = 'open'",
    FLEETPICK_ORDER_COLUMNS "WHERE o.id = ?1 ORDER BY l.line_no",
    FLEETPICK_ORDER_COLUMNS "WHERE o.external_id = ?1 ORDER BY l.line_no",
    // The index is named: given orders_by_state (v4) too, SQLite would pick
    // that one for the IN and sort every unfinished order.
    // The cancelled orders whose units are on a robot have an index of their
    // own (v6).
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders INDEXED BY orders_unfinished "
    "WHERE state IN ('queued', 'assigned') UNION ALL SELECT id FROM orders "
    "INDEXED BY orders_units_aboard WHERE state = 'cancelled' AND robot IS NOT NULL) "
    "ORDER BY o.id, l.line_no",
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
    // kChangesAll, kChangesInStates: by revision from ?1. No index of states
    // by revision: it cost the intake a sixth of its rate, and a follower
    // reads the few changes since its last poll anyway.
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders INDEXED BY orders_by_revision "
    "WHERE revision > ?1 AND revision <= ?6 ORDER BY revision LIMIT ?2) "
    "ORDER BY o.revision, l.line_no",
    FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders INDEXED BY orders_by_revision "
    "WHERE revision > ?1 AND revision <= ?6 AND state IN (?3, ?4, ?5) ORDER BY revision "
    "LIMIT ?2) ORDER BY o.revision, l.line_no",
    "SELECT seq, at, actor, action, target, detail FROM audit_log ORDER BY seq DESC LIMIT ?1",
    "SELECT seq, at, actor, action, target, detail FROM audit_log WHERE action = ?1 "
    "ORDER BY seq DESC LIMIT 1",
    "SELECT state, count(*) FROM orders GROUP BY state",
    "SELECT coalesce(max(revision), 0) FROM orders",
    "UPDATE commit_marker SET last_group = ?1",
};
#undef FLEETPICK_NEXT_REVISION
#undef FLEETPICK_ORDER_COLUMNS
#undef FLEETPICK_ORDER_JOINS
#undef FLEETPICK_ORDER_SELECT

class SqliteOrderStore final : public OrderStore, private GroupWriter {
 public:
  SqliteOrderStore(std::string path, SqliteOptions options)
      : path_(std::move(path)),
        options_(std::move(options)),
        committer_(path_, options_, *this),
        readers_(path_, options_.reader_connections, [this] { return open_reader(); }) {}
  ~SqliteOrderStore() override { close(); }

  Status open();

  std::future<StoreResult<SubmitResult>> submit_async(Submission submission) override {
    return committer_.submit_async(std::move(submission));
  }
  StoreStatus record(std::vector<OrderEvent> events, Ack ack) override {
    return committer_.record(std::move(events), ack);
  }
  using OrderStore::record;
  StoreStatus flush() override { return committer_.flush(); }
  StoreResult<StoredOrder> get(OrderId id) override;
  StoreResult<StoredOrder> find_order(std::string_view external_id) override;
  StoreResult<std::vector<StoredOrder>> load_unfinished() override;
  StoreResult<std::vector<StoredOrder>> list_orders(const OrderListQuery& query) override;
  StoreResult<std::vector<AuditRecord>> audit_log(size_t limit) override;
  StoreResult<std::optional<AuditRecord>> last_audit(std::string_view action) override;
  StoreResult<OrderCounts> count_orders() override;
  StoreResult<int64_t> latest_revision() override;
  StoreStats stats() const override;
  void close() override;

 private:
  Status open_lock_file();
  Status configure_writer();
  Status check_and_migrate();
  Result<std::unique_ptr<Connection>> open_reader();

  static int on_wal_commit(void* self, sqlite3* db, const char* name, int frames);
  void checkpoint_if_due();

  // GroupWriter, on the committer thread.
  StoreResult<GroupStart> begin_group() override;
  StoreStatus begin_request() override { return run_simple(kSavepoint, "SAVEPOINT"); }
  StoreStatus undo_request() override { return run_simple(kRollbackTo, "ROLLBACK TO SAVEPOINT"); }
  StoreStatus end_request() override { return run_simple(kRelease, "RELEASE SAVEPOINT"); }
  StoreStatus commit_group(int64_t group) override;
  void rollback_group() override;
  void after_group() override { checkpoint_if_due(); }
  StoreResult<std::optional<StoredKey>> find_key(const std::string& key) override;
  StoreResult<std::vector<SubmittedOrder>> orders_between(int64_t first, int64_t last) override;
  StoreResult<int64_t> insert_submission(const Submission& s, const std::string& fingerprint,
                                         int64_t first_order_id) override;
  StoreResult<bool> insert_order(int64_t id, int64_t submission_id, const NewOrder& order,
                                 Millis received_at) override;
  StoreStatus insert_lines(int64_t id, const NewOrder& order) override;
  StoreResult<std::pair<int64_t, std::string>> external_id_owner(
      const std::string& external_id) override;
  StoreResult<bool> apply_guarded(const OrderEvent& event) override;
  StoreResult<std::optional<OrderFacts>> order_facts(OrderId id) override;
  StoreResult<std::optional<LineFacts>> line_facts(OrderId id, uint32_t line) override;
  StoreResult<std::string> open_lines(OrderId id) override;

  StoreError db_error(const Connection& c, std::string_view what) const;
  StoreError db_error(std::string_view what) const { return db_error(*writer_, what); }
  Statement& ws(Stmt s) { return *writer_->statement(s, kSql[s]); }
  StoreStatus run_simple(Stmt s, std::string_view what);

  StoreResult<std::vector<StoredOrder>> read_orders(Stmt s,
                                                    const std::function<void(Statement&)>& bind);
  // What every read shares: a reader's connection and its prepared
  // statement s, reset after read(connection, statement) returns.
  template <class Read>
  std::invoke_result_t<Read&, Connection&, Statement&> read_with(Stmt s, Read&& read) {
    auto lease = readers_.acquire();
    if (!lease) return lease.error();
    Connection& c = **lease;
    Statement* stmt = c.statement(s, kSql[s]);
    if (stmt == nullptr) return db_error(c, "preparing a query");
    StatementUse q(*stmt);
    return read(c, *q);
  }

  const std::string path_;
  const SqliteOptions options_;
  int lock_fd_ = -1;
  std::unique_ptr<Connection> writer_;  // committer thread only (after open)
  GroupCommitter committer_;
  ReaderPool<Connection> readers_;
  bool closed_ = false;

  int wal_frames_ = 0;  // after the last commit; committer thread only

  mutable std::mutex stats_mu_;
  StoreStats checkpoint_stats_;  // checkpoints, checkpoint_time, longest_checkpoint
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
  committer_.start();
  return {};
}

void SqliteOrderStore::close() {
  {
    std::lock_guard lock(stats_mu_);
    if (closed_) return;
    closed_ = true;
  }
  readers_.close();   // reads from now on fail; running ones finish below
  committer_.stop();  // drains the queue first
  readers_.drain();
  // The last connection to close checkpoints the WAL into the database.
  writer_.reset();
  if (lock_fd_ >= 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
}

// ---- Writing ---------------------------------------------------------------

StoreError SqliteOrderStore::db_error(const Connection& c, std::string_view what) const {
  return StoreError{StoreErrc::kIo,
                    fmt::format("order store {}: {}: {}", path_, what, c.error_message())};
}

StoreStatus SqliteOrderStore::run_simple(Stmt s, std::string_view what) {
  StatementUse use(ws(s));
  if (use->step() != SQLITE_DONE) return db_error(what);
  return {};
}

StoreResult<GroupStart> SqliteOrderStore::begin_group() {
  if (auto st = run_simple(kBegin, "BEGIN"); !st) return st.error();
  StatementUse next(ws(kNextOrderId));
  if (next->step() != SQLITE_ROW) return db_error("reading the next order id");
  return GroupStart{next->int64(0), next->int64(1)};
}

StoreStatus SqliteOrderStore::commit_group(int64_t group) {
  {
    StatementUse mark(ws(kMarkGroup));
    mark->bind(1, group);
    if (mark->step() != SQLITE_DONE) return db_error("writing the commit marker");
  }
  return run_simple(kCommit, "COMMIT");
}

void SqliteOrderStore::rollback_group() {
  if (sqlite3_get_autocommit(writer_->db())) return;
  StatementUse rollback(ws(kRollback));
  rollback->step();
}

StoreResult<std::optional<StoredKey>> SqliteOrderStore::find_key(const std::string& key) {
  StatementUse find(ws(kFindSubmission));
  find->bind(1, key);
  const int rc = find->step();
  if (rc == SQLITE_DONE) return std::optional<StoredKey>();
  if (rc != SQLITE_ROW) return db_error("looking up an idempotency key");
  return std::optional<StoredKey>(
      StoredKey{find->text(0), Millis{find->int64(1)}, find->int64(2), find->int64(3)});
}

StoreResult<std::vector<SubmittedOrder>> SqliteOrderStore::orders_between(int64_t first,
                                                                          int64_t last) {
  StatementUse orders(ws(kSubmissionOrders));
  orders->bind(1, first);
  orders->bind(2, last);
  std::vector<SubmittedOrder> result;
  int rc;
  while ((rc = orders->step()) == SQLITE_ROW) {
    result.push_back(
        SubmittedOrder{OrderId{static_cast<uint32_t>(orders->int64(0))}, orders->text(1), false});
  }
  if (rc != SQLITE_DONE) return db_error("reading a replayed submission's orders");
  return result;
}

StoreResult<int64_t> SqliteOrderStore::insert_submission(const Submission& s,
                                                         const std::string& fingerprint,
                                                         int64_t first_order_id) {
  StatementUse insert(ws(kInsertSubmission));
  insert->bind(1, s.idempotency_key);
  insert->bind(2, fingerprint);
  insert->bind(3, s.received_at.count());
  insert->bind(4, first_order_id);
  insert->bind(5, static_cast<int64_t>(s.orders.size()));
  if (insert->step() != SQLITE_DONE) return db_error("inserting a submission");
  return sqlite3_last_insert_rowid(writer_->db());
}

StoreResult<bool> SqliteOrderStore::insert_order(int64_t id, int64_t submission_id,
                                                 const NewOrder& order, Millis received_at) {
  StatementUse insert(ws(kInsertOrder));
  insert->bind(1, id);
  insert->bind(2, order.external_id);
  insert->bind(3, submission_id);
  insert->bind(4, static_cast<int64_t>(order.priority));
  insert->bind(5, order.due ? std::optional<int64_t>(order.due->count()) : std::nullopt);
  insert->bind(6, received_at.count());
  insert->bind(7,
               order.release_at ? std::optional<int64_t>(order.release_at->count()) : std::nullopt);
  const int rc = insert->step();
  if (rc == SQLITE_CONSTRAINT_UNIQUE) return false;
  if (rc != SQLITE_DONE) return db_error(fmt::format("inserting order {}", id));
  return true;
}

StoreStatus SqliteOrderStore::insert_lines(int64_t id, const NewOrder& order) {
  for (size_t j = 0; j < order.lines.size(); ++j) {
    const OrderLine& line = order.lines[j];
    StatementUse insert(ws(kInsertLine));
    insert->bind(1, id);
    insert->bind(2, static_cast<int64_t>(j));
    insert->bind(3, line.sku);
    insert->bind(4, line.quantity);
    insert->bind(5, fleetpick::to_string(line.function));
    if (insert->step() != SQLITE_DONE) {
      return db_error(fmt::format("inserting order {} line {}", id, j));
    }
  }
  return {};
}

StoreResult<std::pair<int64_t, std::string>> SqliteOrderStore::external_id_owner(
    const std::string& external_id) {
  StatementUse owner(ws(kExternalIdOwner));
  owner->bind(1, external_id);
  if (owner->step() != SQLITE_ROW) return db_error("looking up an external id's order");
  return std::pair<int64_t, std::string>(owner->int64(0), owner->text(1));
}

StoreResult<std::optional<OrderFacts>> SqliteOrderStore::order_facts(OrderId id) {
  StatementUse q(ws(kOrderStateOf));
  q->bind(1, static_cast<int64_t>(id.value));
  const int rc = q->step();
  if (rc == SQLITE_DONE) return std::optional<OrderFacts>();
  if (rc != SQLITE_ROW) return db_error(fmt::format("reading order {}", id.value));
  return std::optional<OrderFacts>(OrderFacts{q->text(0), q->optional_int64(1)});
}

StoreResult<std::optional<LineFacts>> SqliteOrderStore::line_facts(OrderId id, uint32_t line) {
  StatementUse q(ws(kLineOf));
  q->bind(1, static_cast<int64_t>(id.value));
  q->bind(2, static_cast<int64_t>(line));
  const int rc = q->step();
  if (rc == SQLITE_DONE) return std::optional<LineFacts>();
  if (rc != SQLITE_ROW) return db_error(fmt::format("reading order {} line {}", id.value, line));
  return std::optional<LineFacts>(LineFacts{q->text(0), q->int64(1), q->int64(2)});
}

StoreResult<std::string> SqliteOrderStore::open_lines(OrderId id) {
  StatementUse open(ws(kOpenLinesOf));
  open->bind(1, static_cast<int64_t>(id.value));
  if (open->step() != SQLITE_ROW) return db_error("reading open lines");
  return open->text(0);
}

StoreResult<bool> SqliteOrderStore::apply_guarded(const OrderEvent& event) {
  if (const auto* a = std::get_if<AuditEntry>(&event)) {
    StatementUse insert(ws(kInsertAudit));
    insert->bind(1, a->at.count());
    insert->bind(2, a->actor);
    insert->bind(3, a->action);
    insert->bind(4, a->target);
    insert->bind(5, a->detail);
    if (insert->step() != SQLITE_DONE) return db_error("inserting an audit entry");
    return true;
  }
  // The WHERE clause of each statement is the step's precondition.
  Stmt stmt = kAssign;
  std::function<void(Statement&)> bind;
  std::visit(
      [&](const auto& e) {
        using E = std::decay_t<decltype(e)>;
        if constexpr (!std::is_same_v<E, AuditEntry>) {
          const int64_t id = e.order.value;
          if constexpr (std::is_same_v<E, OrderAssigned>) {
            stmt = kAssign;
            bind = [&e, id](Statement& s) {
              s.bind(1, id);
              s.bind(2, static_cast<int64_t>(e.robot.value));
              s.bind(3, e.at.count());
            };
          } else if constexpr (std::is_same_v<E, LinePicked>) {
            stmt = kPick;
            bind = [&e, id](Statement& s) {
              s.bind(1, id);
              s.bind(2, static_cast<int64_t>(e.line));
              s.bind(3, e.quantity);
              s.bind(4, static_cast<int64_t>(e.picker.value));
              s.bind(5, e.at.count());
            };
          } else if constexpr (std::is_same_v<E, LineShort>) {
            stmt = kShort;
            bind = [&e, id](Statement& s) {
              s.bind(1, id);
              s.bind(2, static_cast<int64_t>(e.line));
              if (e.picker) {
                s.bind(3, static_cast<int64_t>(e.picker->value));
              } else {
                s.bind_null(3);
              }
              s.bind(4, e.at.count());
              s.bind(5, e.reason);
            };
          } else if constexpr (std::is_same_v<E, PriorityChanged>) {
            stmt = kSetPriority;
            bind = [&e, id](Statement& s) {
              s.bind(1, id);
              s.bind(2, static_cast<int64_t>(e.priority));
              s.bind(3, e.at.count());
            };
          } else if constexpr (std::is_same_v<E, DueChanged>) {
            stmt = kSetDue;
            bind = [&e, id](Statement& s) {
              s.bind(1, id);
              s.bind(2, e.due ? std::optional<int64_t>(e.due->count()) : std::nullopt);
              s.bind(3, e.at.count());
            };
          } else {
            // OrderUnassigned, OrderPacked, OrderCancelled, CancelledUnitsUnloaded:
            // the order and a time.
            if constexpr (std::is_same_v<E, OrderUnassigned>) {
              stmt = kUnassign;
            } else if constexpr (std::is_same_v<E, OrderPacked>) {
              stmt = kPack;
            } else if constexpr (std::is_same_v<E, CancelledUnitsUnloaded>) {
              stmt = kUnloadCancelled;
            } else {
              static_assert(std::is_same_v<E, OrderCancelled>);
              stmt = kCancel;
            }
            bind = [&e, id](Statement& s) {
              s.bind(1, id);
              s.bind(2, e.at.count());
            };
          }
        }
      },
      event);
  StatementUse u(ws(stmt));
  bind(*u);
  if (u->step() != SQLITE_DONE) return db_error("recording a state change");
  return sqlite3_changes(writer_->db()) > 0;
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
    ++checkpoint_stats_.checkpoints;
    checkpoint_stats_.checkpoint_time += took;
    checkpoint_stats_.longest_checkpoint = std::max(checkpoint_stats_.longest_checkpoint, took);
  } else if (rc != SQLITE_BUSY && options_.on_background_error) {
    options_.on_background_error(db_error("WAL checkpoint"));
  }
}

// ---- Reading ---------------------------------------------------------------

// A row of a stepped statement as assemble_orders() reads it.
struct SqliteRow {
  Statement* q;
  int64_t int64(int c) const { return q->int64(c); }
  std::optional<int64_t> optional_int64(int c) const { return q->optional_int64(c); }
  std::string text(int c) const { return q->text(c); }
};

StoreResult<std::vector<StoredOrder>> SqliteOrderStore::read_orders(
    Stmt s, const std::function<void(Statement&)>& bind) {
  // One statement: one consistent snapshot of an order and its lines.
  return read_with(s, [&](Connection& c, Statement& q) -> StoreResult<std::vector<StoredOrder>> {
    bind(q);
    SqliteRow row{&q};
    int rc = SQLITE_DONE;
    auto orders = assemble_orders<SqliteRow>(path_, [&]() -> const SqliteRow* {
      rc = q.step();
      return rc == SQLITE_ROW ? &row : nullptr;
    });
    if (!orders) return orders.error();
    if (rc != SQLITE_DONE) return db_error(c, "reading orders");
    return orders;
  });
}

StoreResult<StoredOrder> SqliteOrderStore::get(OrderId id) {
  auto orders = read_orders(kGetById, [&](Statement& s) { s.bind(1, int64_t{id.value}); });
  if (!orders) return orders.error();
  if (orders->empty()) return no_such_order(id);
  return std::move(orders->front());
}

StoreResult<StoredOrder> SqliteOrderStore::find_order(std::string_view external_id) {
  auto orders = read_orders(kGetByExternalId, [&](Statement& s) { s.bind(1, external_id); });
  if (!orders) return orders.error();
  if (orders->empty()) return no_such_external_id(external_id);
  return std::move(orders->front());
}

StoreResult<std::vector<StoredOrder>> SqliteOrderStore::load_unfinished() {
  return read_orders(kUnfinished, [](Statement&) {});
}

StoreResult<std::vector<StoredOrder>> SqliteOrderStore::list_orders(const OrderListQuery& query) {
  auto listed = list_states(query);
  if (!listed) return listed.error();
  const std::vector<OrderState>& states = *listed;
  Stmt stmt = kListInStates;
  if (query.changed_after) {
    stmt = states.empty() ? kChangesAll : kChangesInStates;
  } else if (states.empty()) {
    stmt = kListAll;
  } else if (states.size() == 1) {
    stmt = kListInState;
  } else if (states.size() == 2 && states[0] == OrderState::kQueued &&
             states[1] == OrderState::kAssigned) {
    stmt = kListUnfinished;
  }
  const int64_t from = query.changed_after ? *query.changed_after
                       : query.after       ? int64_t{query.after->value}
                                           : -1;
  const bool one_state = stmt == kListInState;
  const bool some_states = stmt == kListInStates || stmt == kChangesInStates;
  return read_orders(stmt, [&](Statement& s) {
    s.bind(1, from);
    s.bind(2, static_cast<int64_t>(query.limit));
    if (query.changed_after)
      s.bind(6, query.changed_through.value_or(std::numeric_limits<int64_t>::max()));
    if (one_state || some_states) {
      // Unused places repeat the last state: IN (a, b, b) is IN (a, b).
      for (int i = 0; i < (one_state ? 1 : 3); ++i) {
        s.bind(3 + i, to_string(states[std::min<size_t>(i, states.size() - 1)]));
      }
    }
  });
}

StoreResult<std::vector<AuditRecord>> SqliteOrderStore::audit_log(size_t limit) {
  return read_with(
      kAuditLog, [&](Connection& c, Statement& q) -> StoreResult<std::vector<AuditRecord>> {
        q.bind(1,
               static_cast<int64_t>(std::min<size_t>(limit, std::numeric_limits<int64_t>::max())));
        std::vector<AuditRecord> records;
        int rc;
        while ((rc = q.step()) == SQLITE_ROW) {
          AuditRecord r;
          r.sequence = q.int64(0);
          r.entry = AuditEntry{Millis{q.int64(1)}, q.text(2), q.text(3), q.text(4), q.text(5)};
          records.push_back(std::move(r));
        }
        if (rc != SQLITE_DONE) return db_error(c, "reading the audit log");
        return records;
      });
}

StoreResult<std::optional<AuditRecord>> SqliteOrderStore::last_audit(std::string_view action) {
  return read_with(
      kLastAudit, [&](Connection& c, Statement& q) -> StoreResult<std::optional<AuditRecord>> {
        q.bind(1, action);
        const int rc = q.step();
        if (rc == SQLITE_DONE) return std::optional<AuditRecord>{};
        if (rc != SQLITE_ROW) return db_error(c, "reading the audit log");
        AuditRecord r;
        r.sequence = q.int64(0);
        r.entry = AuditEntry{Millis{q.int64(1)}, q.text(2), q.text(3), q.text(4), q.text(5)};
        return std::optional<AuditRecord>{std::move(r)};
      });
}

StoreResult<OrderCounts> SqliteOrderStore::count_orders() {
  return read_with(kCounts, [&](Connection& c, Statement& q) -> StoreResult<OrderCounts> {
    OrderCounts counts;
    int rc;
    while ((rc = q.step()) == SQLITE_ROW) add_count(counts, q.text(0), q.int64(1));
    if (rc != SQLITE_DONE) return db_error(c, "counting orders");
    return counts;
  });
}

StoreResult<int64_t> SqliteOrderStore::latest_revision() {
  return read_with(kLatestRevision, [&](Connection& c, Statement& q) -> StoreResult<int64_t> {
    if (q.step() != SQLITE_ROW) return db_error(c, "reading the latest revision");
    return q.int64(0);
  });
}

StoreStats SqliteOrderStore::stats() const {
  StoreStats s = committer_.stats();
  std::lock_guard lock(stats_mu_);
  s.checkpoints = checkpoint_stats_.checkpoints;
  s.checkpoint_time = checkpoint_stats_.checkpoint_time;
  s.longest_checkpoint = checkpoint_stats_.longest_checkpoint;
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
