// The PostgreSQL OrderStore: the shared committer (group_committer.h) writes
// through one connection; reads use a pool of connections, one statement per
// read (one statement is one snapshot in PostgreSQL).
#include "fleetpick/store/pg_store.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <pqxx/pqxx>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "fleetpick/store/group_committer.h"
#include "fleetpick/store/reader_pool.h"
#include "fleetpick/store/store_rules.h"

// NULL-able integer parameters (libpqxx 6 has no std::optional parameters).
namespace pqxx {
template <>
struct string_traits<std::optional<int64_t>> {
  static constexpr const char* name() noexcept { return "std::optional<int64_t>"; }
  static constexpr bool has_null() noexcept { return true; }
  static bool is_null(const std::optional<int64_t>& v) { return !v.has_value(); }
  static std::optional<int64_t> null() { return std::nullopt; }
  static void from_string(const char text[], std::optional<int64_t>& v) {
    int64_t n = 0;
    string_traits<int64_t>::from_string(text, n);
    v = n;
  }
  static std::string to_string(const std::optional<int64_t>& v) {
    return v ? string_traits<int64_t>::to_string(*v) : std::string();
  }
};
}  // namespace pqxx

namespace fleetpick::store {

bool is_postgres_uri(std::string_view db) {
  return db.rfind("postgresql://", 0) == 0 || db.rfind("postgres://", 0) == 0;
}

std::string redact_postgres_uri(std::string_view uri) {
  std::string out(uri);
  const size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const size_t start = scheme + 3;
    const size_t end = std::min(out.find_first_of("/?", start), out.size());
    const size_t at = out.rfind('@', end == 0 ? 0 : end - 1);
    if (at != std::string::npos && at >= start) {
      const size_t colon = out.find(':', start);
      if (colon != std::string::npos && colon < at) out.replace(colon + 1, at - colon - 1, "***");
    }
  }
  // password=... among the query parameters.
  for (size_t p = out.find("password="); p != std::string::npos; p = out.find("password=", p + 1)) {
    if (p > 0 && out[p - 1] != '?' && out[p - 1] != '&') continue;
    const size_t value = p + 9;
    const size_t end = std::min(out.find('&', value), out.size());
    out.replace(value, end - value, "***");
  }
  return out;
}

namespace {

struct PgMigration {
  int version;  // fleetpick.schema_version after this step
  const char* description;
  const char* sql;  // run in one transaction with the version bump
};

// Append a step for every change; never edit one that has shipped.
const std::vector<PgMigration>& pg_migrations() {
  static const std::vector<PgMigration> migrations = {
      {1, "orders, lines, submissions (idempotency keys), audit log, indexes", R"sql(
CREATE TABLE submissions (
  id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  idempotency_key TEXT NOT NULL UNIQUE,
  fingerprint TEXT NOT NULL,          -- SHA-256 of the submitted orders
  received_at BIGINT NOT NULL,        -- ms since the Unix epoch
  first_order_id BIGINT NOT NULL,     -- its orders have consecutive ids
  order_count BIGINT NOT NULL CHECK (order_count > 0)
);
CREATE TABLE orders (
  id BIGINT PRIMARY KEY CHECK (id >= 0),   -- OrderId: dense from 0
  external_id TEXT NOT NULL UNIQUE,
  submission_id BIGINT NOT NULL REFERENCES submissions(id),
  priority BIGINT NOT NULL,
  due_at BIGINT,
  received_at BIGINT NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('queued', 'assigned', 'packed', 'cancelled')),
  robot BIGINT,
  assigned_at BIGINT,
  finished_at BIGINT,
  updated_at BIGINT NOT NULL,
  release_at BIGINT
);
CREATE TABLE order_lines (
  order_id BIGINT NOT NULL REFERENCES orders(id),
  line_no BIGINT NOT NULL CHECK (line_no >= 0),
  sku TEXT NOT NULL CHECK (sku <> ''),
  quantity BIGINT NOT NULL CHECK (quantity > 0),
  function TEXT NOT NULL CHECK (function IN ('pick', 'place', 'maintenance')),
  state TEXT NOT NULL DEFAULT 'open' CHECK (state IN ('open', 'picked', 'short')),
  picked_quantity BIGINT NOT NULL DEFAULT 0 CHECK (picked_quantity BETWEEN 0 AND quantity),
  picker BIGINT,
  picked_at BIGINT,
  short_at BIGINT,
  short_reason TEXT,
  PRIMARY KEY (order_id, line_no)
);
CREATE TABLE audit_log (
  seq BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  at BIGINT NOT NULL,
  actor TEXT NOT NULL CHECK (actor <> ''),
  action TEXT NOT NULL CHECK (action <> ''),
  target TEXT NOT NULL,
  detail TEXT NOT NULL
);
CREATE INDEX orders_unfinished ON orders(id) WHERE state IN ('queued', 'assigned');
CREATE INDEX orders_by_state ON orders(state, id);
)sql"},
      // As SQLite's version 5: a trigger numbers every write to an order or
      // its lines; the one-writer lock makes the numbers rise in commit order.
      // max + 1 rather than a sequence, which would need one more grant.
      {2, "revisions: each order's last change numbered in commit order, for the change feed",
       R"sql(
ALTER TABLE orders ADD COLUMN revision BIGINT;
UPDATE orders SET revision = id + 1;
CREATE UNIQUE INDEX orders_by_revision ON orders(revision);
CREATE FUNCTION fleetpick.next_order_revision() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  NEW.revision := (SELECT coalesce(max(revision), 0) + 1 FROM fleetpick.orders);
  RETURN NEW;
END $$;
CREATE TRIGGER orders_revision BEFORE INSERT OR UPDATE ON orders
  FOR EACH ROW EXECUTE FUNCTION fleetpick.next_order_revision();
CREATE FUNCTION fleetpick.touch_order_of_line() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  UPDATE fleetpick.orders SET revision = revision WHERE id = NEW.order_id;
  RETURN NULL;
END $$;
CREATE TRIGGER lines_revision AFTER UPDATE ON order_lines
  FOR EACH ROW EXECUTE FUNCTION fleetpick.touch_order_of_line();
)sql"},
      // As SQLite's version 6. The revision trigger is off for the update,
      // so that the migration renumbers nothing (as SQLite's does not): the
      // feed would otherwise show every order it touches again.
      {3,
       "a cancelled order keeps its robot only while units of it are aboard (indexed); audit "
       "entries indexed by action",
       R"sql(
ALTER TABLE orders DISABLE TRIGGER orders_revision;
WITH last_packed AS MATERIALIZED (
  SELECT o.robot, max(o.finished_at) AS at FROM orders o
  WHERE o.state = 'packed'
    AND EXISTS (SELECT 1 FROM order_lines l WHERE l.order_id = o.id AND l.picked_quantity > 0)
  GROUP BY o.robot)
UPDATE orders SET robot = NULL
WHERE state = 'cancelled' AND robot IS NOT NULL AND (
  NOT EXISTS (SELECT 1 FROM order_lines l WHERE l.order_id = orders.id AND l.picked_quantity > 0)
  OR EXISTS (SELECT 1 FROM audit_log a WHERE a.action = 'unload_cancelled'
             AND a.target = orders.external_id)
  OR EXISTS (SELECT 1 FROM last_packed p WHERE p.robot = orders.robot
             AND p.at > orders.finished_at));
ALTER TABLE orders ENABLE TRIGGER orders_revision;
CREATE INDEX orders_units_aboard ON orders(id) WHERE state = 'cancelled' AND robot IS NOT NULL;
CREATE INDEX audit_by_action ON audit_log(action, seq);
)sql"},
      // As SQLite's version 7. A COMMIT whose answer the lost connection
      // took may have committed: the next group reads this to know.
      {4, "the commit marker: the number of the last write group committed", R"sql(
CREATE TABLE commit_marker (
  id BIGINT PRIMARY KEY CHECK (id = 0),
  last_group BIGINT NOT NULL CHECK (last_group >= 0)
);
INSERT INTO commit_marker VALUES (0, 0);
)sql"},
  };
  return migrations;
}

// The refusal of a schema this build does not know, on open and on reconnect.
std::string newer_schema(std::string_view store_name, int version, int latest) {
  return fmt::format(
      "order store {}: schema version {} is newer than this fleetpick supports (up to {}); "
      "run a newer fleetpick on it",
      store_name, version, latest);
}

// Any constant: the key of the one-writer advisory lock (per database).
constexpr int64_t kWriterLockKey = 0x464C504B'00000001;

#define FLEETPICK_ORDER_COLUMNS                                                                   \
  "SELECT o.id, o.external_id, s.idempotency_key, o.priority, o.due_at, o.received_at, o.state, " \
  "o.robot, o.assigned_at, o.finished_at, l.line_no, l.sku, l.quantity, l.function, l.state, "    \
  "l.picked_quantity, l.picker, l.picked_at, l.short_at, l.short_reason, o.release_at, "          \
  "o.revision FROM orders o JOIN submissions s ON s.id = o.submission_id "                        \
  "LEFT JOIN order_lines l ON l.order_id = o.id "

// The writer's statements, prepared once under these names.
struct Prepared {
  const char* name;
  const char* sql;
};
constexpr Prepared kFindKey{"find_key",
                            "SELECT fingerprint, received_at, first_order_id, order_count "
                            "FROM submissions WHERE idempotency_key = $1"};
constexpr Prepared kOrdersBetween{
    "orders_between", "SELECT id, external_id FROM orders WHERE id BETWEEN $1 AND $2 ORDER BY id"};
constexpr Prepared kInsertSubmission{
    "insert_submission",
    "INSERT INTO submissions(idempotency_key, fingerprint, received_at, first_order_id, "
    "order_count) VALUES ($1, $2, $3, $4, $5) RETURNING id"};
// A taken external id inserts nothing instead of failing, so that the
// transaction stays usable for naming its owner.
constexpr Prepared kInsertOrder{
    "insert_order",
    "INSERT INTO orders(id, external_id, submission_id, priority, due_at, received_at, state, "
    "updated_at, release_at) VALUES ($1, $2, $3, $4, $5, $6, 'queued', $6, $7) "
    "ON CONFLICT (external_id) DO NOTHING"};
// All lines in one round trip: $2.. are arrays in line order.
constexpr Prepared kInsertLines{
    "insert_lines",
    "INSERT INTO order_lines(order_id, line_no, sku, quantity, function) "
    "SELECT $1, t.n - 1, t.sku, t.quantity, t.function "
    "FROM unnest($2::text[], $3::bigint[], $4::text[]) WITH ORDINALITY "
    "AS t(sku, quantity, function, n)"};
constexpr Prepared kExternalIdOwner{
    "external_id_owner",
    "SELECT o.id, s.idempotency_key FROM orders o JOIN submissions s ON s.id = o.submission_id "
    "WHERE o.external_id = $1"};
// kAssign .. kSetDue: the WHERE clause is the transition's precondition.
constexpr Prepared kAssign{
    "assign",
    "UPDATE orders SET state = 'assigned', robot = $2, assigned_at = $3, updated_at = $3 "
    "WHERE id = $1 AND state = 'queued'"};
constexpr Prepared kUnassign{
    "unassign",
    "UPDATE orders SET state = 'queued', robot = NULL, assigned_at = NULL, updated_at = $2 "
    "WHERE id = $1 AND state = 'assigned'"};
constexpr Prepared kPick{
    "pick",
    "UPDATE order_lines SET picked_quantity = picked_quantity + $3, "
    "state = CASE WHEN picked_quantity + $3 = quantity THEN 'picked' ELSE 'open' END, "
    "picker = $4, picked_at = $5 "
    "WHERE order_id = $1 AND line_no = $2 AND state = 'open' AND picked_quantity + $3 <= quantity "
    "AND EXISTS (SELECT 1 FROM orders WHERE id = $1 AND state = 'assigned')"};
constexpr Prepared kShort{
    "short",
    "UPDATE order_lines SET state = 'short', picker = $3, short_at = $4, short_reason = $5 "
    "WHERE order_id = $1 AND line_no = $2 AND state = 'open' "
    "AND EXISTS (SELECT 1 FROM orders WHERE id = $1 AND state = 'assigned')"};
constexpr Prepared kPack{
    "pack",
    "UPDATE orders SET state = 'packed', finished_at = $2, updated_at = $2 "
    "WHERE id = $1 AND state = 'assigned' "
    "AND NOT EXISTS (SELECT 1 FROM order_lines WHERE order_id = $1 AND state = 'open')"};
// The robot stays only with units of the order in its totes.
constexpr Prepared kCancel{
    "cancel",
    "UPDATE orders SET state = 'cancelled', finished_at = $2, updated_at = $2, "
    "robot = CASE WHEN EXISTS (SELECT 1 FROM order_lines WHERE order_id = $1 "
    "AND picked_quantity > 0) THEN robot END "
    "WHERE id = $1 AND state IN ('queued', 'assigned')"};
constexpr Prepared kUnloadCancelled{"unload_cancelled",
                                    "UPDATE orders SET robot = NULL, updated_at = $2 "
                                    "WHERE id = $1 AND state = 'cancelled' AND robot IS NOT NULL"};
constexpr Prepared kSetPriority{"set_priority",
                                "UPDATE orders SET priority = $2, updated_at = $3 "
                                "WHERE id = $1 AND state IN ('queued', 'assigned')"};
constexpr Prepared kSetDue{"set_due",
                           "UPDATE orders SET due_at = $2, updated_at = $3 "
                           "WHERE id = $1 AND state IN ('queued', 'assigned')"};
constexpr Prepared kInsertAudit{
    "insert_audit",
    "INSERT INTO audit_log(at, actor, action, target, detail) VALUES ($1, $2, $3, $4, $5)"};
constexpr Prepared kOrderFacts{"order_facts", "SELECT state, robot FROM orders WHERE id = $1"};
constexpr Prepared kLineFacts{"line_facts",
                              "SELECT state, quantity, picked_quantity FROM order_lines "
                              "WHERE order_id = $1 AND line_no = $2"};
constexpr Prepared kOpenLines{"open_lines",
                              "SELECT string_agg(line_no::text, ', ' ORDER BY line_no) "
                              "FROM order_lines WHERE order_id = $1 AND state = 'open'"};
constexpr Prepared kWriterStatements[] = {
    kFindKey,         kOrdersBetween, kInsertSubmission,
    kInsertOrder,     kInsertLines,   kExternalIdOwner,
    kAssign,          kUnassign,      kPick,
    kShort,           kPack,          kCancel,
    kSetPriority,     kSetDue,        kInsertAudit,
    kOrderFacts,      kLineFacts,     kOpenLines,
    kUnloadCancelled,
};

constexpr const char* kGetById = FLEETPICK_ORDER_COLUMNS "WHERE o.id = $1 ORDER BY l.line_no";
constexpr const char* kGetByExternalId =
    FLEETPICK_ORDER_COLUMNS "WHERE o.external_id = $1 ORDER BY l.line_no";
// The cancelled orders whose units are on a robot have an index of their
// own (v3).
constexpr const char* kUnfinished = FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders WHERE state IN ('queued', 'assigned') "
    "UNION ALL SELECT id FROM orders WHERE state = 'cancelled' AND robot IS NOT NULL) "
    "ORDER BY o.id, l.line_no";
// The page's ids are chosen first, so that LIMIT counts orders, not lines.
constexpr const char* kListAll = FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders WHERE id > $1 ORDER BY id LIMIT $2) "
    "ORDER BY o.id, l.line_no";
constexpr const char* kListInStates = FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders WHERE id > $1 AND state = ANY($3::text[]) "
    "ORDER BY id LIMIT $2) ORDER BY o.id, l.line_no";
// The change feed: the orders whose revision is above $1 and at most $3,
// by revision.
constexpr const char* kChangesAll = FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders WHERE revision > $1 AND revision <= $3 "
    "ORDER BY revision LIMIT $2) ORDER BY o.revision, l.line_no";
constexpr const char* kChangesInStates = FLEETPICK_ORDER_COLUMNS
    "WHERE o.id IN (SELECT id FROM orders WHERE revision > $1 AND revision <= $3 "
    "AND state = ANY($4::text[]) ORDER BY revision LIMIT $2) ORDER BY o.revision, l.line_no";
#undef FLEETPICK_ORDER_COLUMNS

// A PostgreSQL array literal of texts: {"a","b\"c"}.
std::string text_array(const std::vector<std::string_view>& items) {
  std::string out = "{";
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += ',';
    out += '"';
    for (const char c : items[i]) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    out += '"';
  }
  out += '}';
  return out;
}

std::string int_array(const std::vector<int64_t>& items) {
  std::string out = "{";
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += ',';
    out += std::to_string(items[i]);
  }
  out += '}';
  return out;
}

// A result row as assemble_orders() reads it.
struct PgRow {
  pqxx::row row;
  int64_t int64(int c) const { return row[c].as<int64_t>(); }
  std::optional<int64_t> optional_int64(int c) const {
    if (row[c].is_null()) return std::nullopt;
    return row[c].as<int64_t>();
  }
  std::string text(int c) const { return row[c].is_null() ? std::string() : row[c].c_str(); }
};

std::optional<int64_t> opt(const std::optional<Millis>& t) {
  return t ? std::optional<int64_t>(t->count()) : std::nullopt;
}

class PostgresOrderStore final : public OrderStore, private GroupWriter {
 public:
  PostgresOrderStore(std::string uri, PostgresOptions options)
      : uri_(std::move(uri)),
        name_(redact_postgres_uri(uri_)),
        options_(std::move(options)),
        committer_(name_, options_, *this),
        readers_(name_, options_.reader_connections, [this] { return connect("fleetpick"); }) {}
  ~PostgresOrderStore() override { close(); }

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
  // application_name tells the writer's session from the readers' (for
  // operators, and for tests that terminate it).
  Result<std::unique_ptr<pqxx::connection>> connect(std::string_view application_name);
  Status take_writer_lock(pqxx::connection& c);
  Status prepare_writer(pqxx::connection& c);
  Status migrate();
  // After a reconnect: the schema is still the one open() migrated to (a
  // restore or a newer fleetpick may have replaced it during the outage).
  Status check_schema(pqxx::connection& c);
  std::chrono::steady_clock::time_point now() const {
    return options_.clock_for_testing ? options_.clock_for_testing()
                                      : std::chrono::steady_clock::now();
  }
  // A new writer connection after a loss, unless the backoff has not passed.
  StoreStatus reconnect();
  void report(const StoreError& e) const {
    if (options_.on_background_error) options_.on_background_error(e);
  }

  // Runs f on the writer's open transaction; a database error is kIo naming
  // what was done.
  template <typename F>
  auto on_writer(std::string_view what, F&& f)
      -> StoreResult<std::invoke_result_t<F&, pqxx::nontransaction&>> {
    if (!tx_) {
      return StoreError{StoreErrc::kIo,
                        fmt::format("order store {}: {}: no open transaction", name_, what)};
    }
    try {
      return f(*tx_);
    } catch (const std::exception& e) {
      return writer_error(what, e);
    }
  }
  StoreError db_error(std::string_view what, const std::exception& e) const {
    return StoreError{StoreErrc::kIo,
                      fmt::format("order store {}: {}: {}", name_, what, one_line(e.what()))};
  }
  static std::string one_line(std::string message) {
    while (!message.empty() && message.back() == '\n') message.pop_back();
    std::replace(message.begin(), message.end(), '\n', ' ');
    return message;
  }
  static bool broken(const std::exception& e, const pqxx::connection* c) {
    return dynamic_cast<const pqxx::broken_connection*>(&e) != nullptr || c == nullptr ||
           !c->is_open();
  }
  // kUnavailable for a lost connection (and marks it lost), else db_error.
  StoreError writer_error(std::string_view what, const std::exception& e);
  bool connection_lost() const override { return writer_lost_; }
  StoreStatus exec(std::string_view what, const char* sql);
  // Runs one read statement on a pooled connection.
  template <typename... Args>
  StoreResult<pqxx::result> read(std::string_view what, const char* sql, Args&&... args);
  template <typename... Args>
  StoreResult<std::vector<StoredOrder>> read_orders(const char* sql, Args&&... args);

  // GroupWriter, on the committer thread.
  StoreResult<GroupStart> begin_group() override;
  StoreStatus begin_request() override { return exec("SAVEPOINT", "SAVEPOINT request"); }
  StoreStatus undo_request() override {
    return exec("ROLLBACK TO SAVEPOINT", "ROLLBACK TO SAVEPOINT request");
  }
  StoreStatus end_request() override {
    return exec("RELEASE SAVEPOINT", "RELEASE SAVEPOINT request");
  }
  StoreStatus commit_group(int64_t group) override;
  void rollback_group() override;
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

  const std::string uri_;
  const std::string name_;  // uri_ without its password
  const PostgresOptions options_;
  std::unique_ptr<pqxx::connection> writer_;  // committer thread only (after open)
  // Committer thread only: the writer's session (a libpqxx reconnect behind
  // our back would show as a new pid, without the lock), whether it is lost,
  // and when the next reconnect may be tried.
  int writer_pid_ = 0;
  bool writer_lost_ = false;
  Millis backoff_{0};
  std::chrono::steady_clock::time_point next_reconnect_{};
  std::atomic<uint64_t> connection_losses_{0}, reconnects_{0}, reconnect_failures_{0};
  // The group's transaction, driven by explicit BEGIN/SAVEPOINT/COMMIT.
  std::unique_ptr<pqxx::nontransaction> tx_;
  GroupCommitter committer_;
  ReaderPool<pqxx::connection> readers_;
  std::mutex close_mu_;
  bool closed_ = false;
};

// ---- Opening ---------------------------------------------------------------

Result<std::unique_ptr<pqxx::connection>> PostgresOrderStore::connect(
    std::string_view application_name) {
  std::string conninfo = uri_;
  if (conninfo.find("connect_timeout=") == std::string::npos) {
    conninfo += conninfo.find('?') == std::string::npos ? '?' : '&';
    conninfo += fmt::format("connect_timeout={}",
                            std::max<int64_t>(1, (options_.connect_timeout.count() + 999) / 1000));
  }
  try {
    auto c = std::make_unique<pqxx::connection>(conninfo);
    pqxx::nontransaction tx(*c);
    // Unqualified names are the store's tables; commits wait for the WAL flush
    // whatever the server's default.
    tx.exec(fmt::format(
        "SET search_path = fleetpick; SET synchronous_commit = on; SET application_name = '{}'",
        application_name));
    return c;
  } catch (const std::exception& e) {
    return Error{fmt::format("order store {}: cannot connect: {}", name_, one_line(e.what()))};
  }
}

Status PostgresOrderStore::take_writer_lock(pqxx::connection& c) {
  try {
    pqxx::nontransaction tx(c);
    if (!tx.exec_params("SELECT pg_try_advisory_lock($1)", kWriterLockKey)[0][0].as<bool>()) {
      return Error{fmt::format(
          "order store {}: in use by another fleetpick serve (or store object) on this database "
          "(advisory lock {} is held); stop the other one first",
          name_, kWriterLockKey)};
    }
  } catch (const std::exception& e) {
    return Error{fmt::format("order store {}: cannot take the one-writer lock: {}", name_,
                             one_line(e.what()))};
  }
  return {};
}

Status PostgresOrderStore::prepare_writer(pqxx::connection& c) {
  // Every statement compiles against the schema now, or the store does not write.
  try {
    for (const Prepared& p : kWriterStatements) {
      c.prepare(p.name, p.sql);
      c.prepare_now(p.name);
    }
  } catch (const std::exception& e) {
    return Error{fmt::format("order store {}: schema version {} lacks what this build needs: {}",
                             name_, postgres_schema_version(), one_line(e.what()))};
  }
  return {};
}

Status PostgresOrderStore::check_schema(pqxx::connection& c) {
  const int latest = postgres_schema_version();
  try {
    pqxx::nontransaction tx(c);
    const auto rows = tx.exec("SELECT version FROM fleetpick.schema_version");
    if (rows.size() != 1) {
      return Error{
          fmt::format("order store {}: fleetpick.schema_version holds {} rows, expected one", name_,
                      rows.size())};
    }
    const int version = rows[0][0].as<int>();
    if (version > latest) return Error{newer_schema(name_, version, latest)};
    if (version < latest) {
      return Error{fmt::format(
          "order store {}: schema version {} is older than the version {} this store opened "
          "(the database was restored or replaced while the connection was lost); restart "
          "fleetpick serve to migrate it",
          name_, version, latest)};
    }
  } catch (const std::exception& e) {
    return Error{fmt::format("order store {}: cannot read the schema version: {}", name_,
                             one_line(e.what()))};
  }
  return {};
}

Status PostgresOrderStore::migrate() {
  const int latest = postgres_schema_version();
  try {
    pqxx::nontransaction tx(*writer_);
    tx.exec("BEGIN");
    // Created only when absent: CREATE ... IF NOT EXISTS would need the CREATE
    // privilege even then, and a user that only reads and writes may run us.
    if (tx.exec("SELECT to_regclass('fleetpick.schema_version') IS NULL")[0][0].as<bool>()) {
      tx.exec(
          "CREATE SCHEMA IF NOT EXISTS fleetpick; "
          "CREATE TABLE fleetpick.schema_version (version INTEGER NOT NULL)");
    }
    const auto rows = tx.exec("SELECT version FROM fleetpick.schema_version");
    if (rows.size() > 1) {
      tx.exec("ROLLBACK");
      return Error{
          fmt::format("order store {}: fleetpick.schema_version holds {} rows, expected one", name_,
                      rows.size())};
    }
    const int version = rows.empty() ? 0 : rows[0][0].as<int>();
    if (version > latest) {
      tx.exec("ROLLBACK");
      return Error{newer_schema(name_, version, latest)};
    }
    if (rows.empty()) tx.exec("INSERT INTO fleetpick.schema_version VALUES (0)");
    for (const PgMigration& m : pg_migrations()) {
      if (m.version <= version) continue;
      try {
        tx.exec(m.sql);
        tx.exec_params("UPDATE fleetpick.schema_version SET version = $1", m.version);
      } catch (const std::exception& e) {
        try {
          tx.exec("ROLLBACK");
        } catch (const std::exception&) {
        }
        return Error{
            fmt::format("order store {}: migration from schema version {} to {} ({}) failed: {}",
                        name_, m.version - 1, m.version, m.description, e.what())};
      }
    }
    tx.exec("COMMIT");
  } catch (const std::exception& e) {
    return Error{
        fmt::format("order store {}: cannot create or migrate the schema: {}", name_, e.what())};
  }
  return {};
}

Status PostgresOrderStore::open() {
  auto writer = connect("fleetpick writer");
  if (!writer) return writer.error();
  writer_ = std::move(*writer);
  writer_pid_ = writer_->backendpid();
  if (auto st = take_writer_lock(*writer_); !st) return st;
  if (auto st = migrate(); !st) return st;
  if (auto st = prepare_writer(*writer_); !st) return st;
  committer_.start();
  return {};
}

StoreStats PostgresOrderStore::stats() const {
  StoreStats s = committer_.stats();
  s.connection_losses = connection_losses_.load();
  s.reconnects = reconnects_.load();
  s.reconnect_failures = reconnect_failures_.load();
  return s;
}

void PostgresOrderStore::close() {
  {
    std::lock_guard lock(close_mu_);
    if (closed_) return;
    closed_ = true;
  }
  readers_.close();
  committer_.stop();  // drains the queue first
  readers_.drain();
  tx_.reset();
  writer_.reset();  // ends the session: its advisory lock goes with it
}

// ---- Writing ---------------------------------------------------------------

StoreStatus PostgresOrderStore::exec(std::string_view what, const char* sql) {
  auto r = on_writer(what, [&](pqxx::nontransaction& tx) {
    tx.exec(sql);
    return true;
  });
  if (!r) return r.error();
  return {};
}

StoreError PostgresOrderStore::writer_error(std::string_view what, const std::exception& e) {
  if (!broken(e, writer_.get())) return db_error(what, e);
  if (!writer_lost_) {
    writer_lost_ = true;
    ++connection_losses_;
  }
  StoreError error{StoreErrc::kUnavailable, ""};
  if (what == "COMMIT") {
    // The server may have committed before the connection went: only a
    // replay can tell, and the idempotency key makes it safe.
    error.message = fmt::format(
        "order store {}: the connection to the database was lost during COMMIT ({}): whether "
        "the request was stored is unknown; retry it (a submission with the same idempotency "
        "key answers with what was stored); the store reconnects",
        name_, one_line(e.what()));
  } else if (what == "BEGIN") {
    // Nothing has run: begin_group() reconnects and goes on.
    error.message = fmt::format(
        "order store {}: BEGIN: the connection to the database was lost ({}); reconnecting", name_,
        one_line(e.what()));
  } else {
    error.message = fmt::format(
        "order store {}: {}: the connection to the database was lost ({}); nothing of the "
        "request was stored; retry later, the store reconnects",
        name_, what, one_line(e.what()));
  }
  report(error);
  return error;
}

StoreStatus PostgresOrderStore::reconnect() {
  if (const auto at = now(); at < next_reconnect_) {
    const auto wait = std::chrono::ceil<Millis>(next_reconnect_ - at);
    return StoreError{StoreErrc::kUnavailable,
                      fmt::format("order store {}: the connection to the database is lost and "
                                  "reconnecting failed; next attempt in {} ms; retry later",
                                  name_, wait.count())};
  }
  tx_.reset();
  writer_.reset();  // its session, if any is left, ends with it
  Status st;
  if (auto c = connect("fleetpick writer"); !c) {
    st = c.error();
  } else if (st = take_writer_lock(**c); st) {
    if (st = check_schema(**c); st) {
      if (st = prepare_writer(**c); st) writer_ = std::move(*c);
    }
  }
  if (!st) {
    ++reconnect_failures_;
    backoff_ = backoff_.count() == 0 ? options_.reconnect_backoff
                                     : std::min(backoff_ * 2, options_.max_reconnect_backoff);
    next_reconnect_ = now() + backoff_;
    StoreError error{StoreErrc::kUnavailable,
                     fmt::format("{} (reconnecting after a lost connection; this store writes "
                                 "nothing until it succeeds; next attempt in {} ms)",
                                 st.error().message, backoff_.count())};
    report(error);
    return error;
  }
  writer_pid_ = writer_->backendpid();
  writer_lost_ = false;
  backoff_ = Millis{0};
  next_reconnect_ = {};
  ++reconnects_;
  return {};
}

StoreResult<GroupStart> PostgresOrderStore::begin_group() {
  // READ COMMITTED suffices: the table lock makes this the only writer of
  // orders until COMMIT, so max(id) cannot move under the group.
  constexpr const char* kBegin =
      "BEGIN ISOLATION LEVEL READ COMMITTED; SET LOCAL search_path = fleetpick; "
      "SET LOCAL synchronous_commit = on; LOCK TABLE orders IN EXCLUSIVE MODE; "
      "SELECT coalesce(max(id) + 1, 0), (SELECT last_group FROM commit_marker) FROM orders";
  // A loss found at BEGIN has cost nothing yet: reconnect and try once more.
  for (int attempt = 0;; ++attempt) {
    if (!writer_lost_ && (!writer_ || writer_->backendpid() != writer_pid_)) {
      writer_lost_ = true;  // see below: libpqxx reconnected on its own
      ++connection_losses_;
    }
    if (writer_lost_) {
      if (auto st = reconnect(); !st) return st.error();
    }
    StoreResult<GroupStart> next = StoreError{};
    try {
      tx_ = std::make_unique<pqxx::nontransaction>(*writer_);
      next = on_writer("BEGIN", [&](pqxx::nontransaction& tx) {
        const pqxx::result r = tx.exec(kBegin);
        return GroupStart{r[0][0].as<int64_t>(), r[0][1].as<int64_t>()};
      });
    } catch (const std::exception& e) {
      next = writer_error("BEGIN", e);
    }
    if (next && writer_->backendpid() != writer_pid_) {
      // libpqxx 6 reopens a broken connection by itself when a transaction
      // starts: a session without the lock and the settings must not write.
      rollback_group();
      writer_lost_ = true;
      ++connection_losses_;
      next = StoreError{StoreErrc::kUnavailable,
                        fmt::format("order store {}: the writer's session was replaced", name_)};
    }
    if (next || !writer_lost_ || attempt > 0) return next;
    tx_.reset();
  }
}

StoreStatus PostgresOrderStore::commit_group(int64_t group) {
  // One round trip: the marker goes with the COMMIT.
  const std::string sql = fmt::format("UPDATE commit_marker SET last_group = {}; COMMIT", group);
  auto st = exec("COMMIT", sql.c_str());
  if (st) tx_.reset();
  return st;
}

void PostgresOrderStore::rollback_group() {
  if (!tx_) return;
  // A lost connection has no transaction left to roll back, and using it
  // would let libpqxx try to reopen it here, where no backoff applies.
  if (!writer_lost_) {
    try {
      tx_->exec("ROLLBACK");
    } catch (const std::exception&) {
      // Broken after all: the next group's BEGIN finds out and reconnects.
    }
  }
  tx_.reset();
}

StoreResult<std::optional<StoredKey>> PostgresOrderStore::find_key(const std::string& key) {
  return on_writer("looking up an idempotency key", [&](pqxx::nontransaction& tx) {
    const auto r = tx.exec_prepared(kFindKey.name, key);
    if (r.empty()) return std::optional<StoredKey>();
    return std::optional<StoredKey>(StoredKey{r[0][0].c_str(), Millis{r[0][1].as<int64_t>()},
                                              r[0][2].as<int64_t>(), r[0][3].as<int64_t>()});
  });
}

StoreResult<std::vector<SubmittedOrder>> PostgresOrderStore::orders_between(int64_t first,
                                                                            int64_t last) {
  return on_writer("reading a replayed submission's orders", [&](pqxx::nontransaction& tx) {
    std::vector<SubmittedOrder> orders;
    for (const auto& row : tx.exec_prepared(kOrdersBetween.name, first, last)) {
      orders.push_back(SubmittedOrder{OrderId{static_cast<uint32_t>(row[0].as<int64_t>())},
                                      row[1].c_str(), false});
    }
    return orders;
  });
}

StoreResult<int64_t> PostgresOrderStore::insert_submission(const Submission& s,
                                                           const std::string& fingerprint,
                                                           int64_t first_order_id) {
  return on_writer("inserting a submission", [&](pqxx::nontransaction& tx) {
    return tx
        .exec_prepared(kInsertSubmission.name, s.idempotency_key, fingerprint,
                       s.received_at.count(), first_order_id,
                       static_cast<int64_t>(s.orders.size()))[0][0]
        .as<int64_t>();
  });
}

StoreResult<bool> PostgresOrderStore::insert_order(int64_t id, int64_t submission_id,
                                                   const NewOrder& order, Millis received_at) {
  return on_writer(fmt::format("inserting order {}", id), [&](pqxx::nontransaction& tx) {
    return tx.exec_prepared(kInsertOrder.name, id, order.external_id, submission_id,
                            static_cast<int64_t>(order.priority), opt(order.due),
                            received_at.count(), opt(order.release_at))
               .affected_rows() == 1;
  });
}

StoreStatus PostgresOrderStore::insert_lines(int64_t id, const NewOrder& order) {
  std::vector<std::string_view> skus, functions;
  std::vector<int64_t> quantities;
  for (const OrderLine& line : order.lines) {
    skus.push_back(line.sku);
    quantities.push_back(line.quantity);
    functions.push_back(fleetpick::to_string(line.function));
  }
  auto r = on_writer(fmt::format("inserting order {}'s lines", id), [&](pqxx::nontransaction& tx) {
    tx.exec_prepared(kInsertLines.name, id, text_array(skus), int_array(quantities),
                     text_array(functions));
    return true;
  });
  if (!r) return r.error();
  return {};
}

StoreResult<std::pair<int64_t, std::string>> PostgresOrderStore::external_id_owner(
    const std::string& external_id) {
  return on_writer("looking up an external id's order", [&](pqxx::nontransaction& tx) {
    const auto r = tx.exec_prepared(kExternalIdOwner.name, external_id);
    return std::pair<int64_t, std::string>(r.at(0)[0].as<int64_t>(), r.at(0)[1].c_str());
  });
}

StoreResult<bool> PostgresOrderStore::apply_guarded(const OrderEvent& event) {
  return on_writer("recording a state change", [&](pqxx::nontransaction& tx) {
    return std::visit(
        [&](const auto& e) -> bool {
          using E = std::decay_t<decltype(e)>;
          if constexpr (std::is_same_v<E, AuditEntry>) {
            tx.exec_prepared(kInsertAudit.name, e.at.count(), e.actor, e.action, e.target,
                             e.detail);
            return true;
          } else {
            const int64_t id = e.order.value;
            pqxx::result r;
            if constexpr (std::is_same_v<E, OrderAssigned>) {
              r = tx.exec_prepared(kAssign.name, id, static_cast<int64_t>(e.robot.value),
                                   e.at.count());
            } else if constexpr (std::is_same_v<E, OrderUnassigned>) {
              r = tx.exec_prepared(kUnassign.name, id, e.at.count());
            } else if constexpr (std::is_same_v<E, LinePicked>) {
              r = tx.exec_prepared(kPick.name, id, static_cast<int64_t>(e.line), e.quantity,
                                   static_cast<int64_t>(e.picker.value), e.at.count());
            } else if constexpr (std::is_same_v<E, LineShort>) {
              const std::optional<int64_t> picker =
                  e.picker ? std::optional<int64_t>(e.picker->value) : std::nullopt;
              r = tx.exec_prepared(kShort.name, id, static_cast<int64_t>(e.line), picker,
                                   e.at.count(), e.reason);
            } else if constexpr (std::is_same_v<E, OrderPacked>) {
              r = tx.exec_prepared(kPack.name, id, e.at.count());
            } else if constexpr (std::is_same_v<E, OrderCancelled>) {
              r = tx.exec_prepared(kCancel.name, id, e.at.count());
            } else if constexpr (std::is_same_v<E, CancelledUnitsUnloaded>) {
              r = tx.exec_prepared(kUnloadCancelled.name, id, e.at.count());
            } else if constexpr (std::is_same_v<E, PriorityChanged>) {
              r = tx.exec_prepared(kSetPriority.name, id, static_cast<int64_t>(e.priority),
                                   e.at.count());
            } else {
              static_assert(std::is_same_v<E, DueChanged>);
              r = tx.exec_prepared(kSetDue.name, id, opt(e.due), e.at.count());
            }
            return r.affected_rows() > 0;
          }
        },
        event);
  });
}

StoreResult<std::optional<OrderFacts>> PostgresOrderStore::order_facts(OrderId id) {
  return on_writer(fmt::format("reading order {}", id.value), [&](pqxx::nontransaction& tx) {
    const auto r = tx.exec_prepared(kOrderFacts.name, static_cast<int64_t>(id.value));
    if (r.empty()) return std::optional<OrderFacts>();
    return std::optional<OrderFacts>(OrderFacts{r[0][0].c_str(), PgRow{r[0]}.optional_int64(1)});
  });
}

StoreResult<std::optional<LineFacts>> PostgresOrderStore::line_facts(OrderId id, uint32_t line) {
  return on_writer(
      fmt::format("reading order {} line {}", id.value, line), [&](pqxx::nontransaction& tx) {
        const auto r = tx.exec_prepared(kLineFacts.name, static_cast<int64_t>(id.value),
                                        static_cast<int64_t>(line));
        if (r.empty()) return std::optional<LineFacts>();
        return std::optional<LineFacts>(
            LineFacts{r[0][0].c_str(), r[0][1].as<int64_t>(), r[0][2].as<int64_t>()});
      });
}

StoreResult<std::string> PostgresOrderStore::open_lines(OrderId id) {
  return on_writer("reading open lines", [&](pqxx::nontransaction& tx) {
    return PgRow{tx.exec_prepared(kOpenLines.name, static_cast<int64_t>(id.value))[0]}.text(0);
  });
}

// ---- Reading ---------------------------------------------------------------

template <typename... Args>
StoreResult<pqxx::result> PostgresOrderStore::read(std::string_view what, const char* sql,
                                                   Args&&... args) {
  // A pooled connection may have died idle (a server restart): once more on a
  // fresh one. Reads change nothing, so a retry is always safe.
  for (int attempt = 0;; ++attempt) {
    auto lease = readers_.acquire();
    if (!lease) return lease.error();
    try {
      pqxx::nontransaction tx(**lease);
      return tx.exec_params(sql, args...);
    } catch (const std::exception& e) {
      if (!broken(e, &**lease)) return db_error(what, e);
      lease->discard();
      readers_.drop_idle();
      if (attempt == 0) continue;
      return StoreError{StoreErrc::kUnavailable,
                        fmt::format("order store {}: {}: the connection to the database was lost "
                                    "({}); retry later",
                                    name_, what, one_line(e.what()))};
    }
  }
}

template <typename... Args>
StoreResult<std::vector<StoredOrder>> PostgresOrderStore::read_orders(const char* sql,
                                                                      Args&&... args) {
  auto rows = read("reading orders", sql, std::forward<Args>(args)...);
  if (!rows) return rows.error();
  size_t next = 0;
  PgRow row;
  try {
    return assemble_orders<PgRow>(name_, [&]() -> const PgRow* {
      if (next == rows->size()) return nullptr;
      row.row = (*rows)[static_cast<pqxx::result::size_type>(next++)];
      return &row;
    });
  } catch (const std::exception& e) {
    return db_error("reading orders", e);
  }
}

StoreResult<StoredOrder> PostgresOrderStore::get(OrderId id) {
  auto orders = read_orders(kGetById, static_cast<int64_t>(id.value));
  if (!orders) return orders.error();
  if (orders->empty()) return no_such_order(id);
  return std::move(orders->front());
}

StoreResult<StoredOrder> PostgresOrderStore::find_order(std::string_view external_id) {
  auto orders = read_orders(kGetByExternalId, std::string(external_id));
  if (!orders) return orders.error();
  if (orders->empty()) return no_such_external_id(external_id);
  return std::move(orders->front());
}

StoreResult<std::vector<StoredOrder>> PostgresOrderStore::load_unfinished() {
  return read_orders(kUnfinished);
}

StoreResult<std::vector<StoredOrder>> PostgresOrderStore::list_orders(const OrderListQuery& query) {
  auto states = list_states(query);
  if (!states) return states.error();
  const auto limit = static_cast<int64_t>(query.limit);
  std::vector<std::string_view> names;
  for (const OrderState s : *states) names.push_back(to_string(s));
  if (query.changed_after) {
    const int64_t through = query.changed_through.value_or(std::numeric_limits<int64_t>::max());
    if (states->empty()) return read_orders(kChangesAll, *query.changed_after, limit, through);
    return read_orders(kChangesInStates, *query.changed_after, limit, through, text_array(names));
  }
  const int64_t after = query.after ? int64_t{query.after->value} : -1;
  if (states->empty()) return read_orders(kListAll, after, limit);
  return read_orders(kListInStates, after, limit, text_array(names));
}

StoreResult<std::vector<AuditRecord>> PostgresOrderStore::audit_log(size_t limit) {
  auto rows =
      read("reading the audit log",
           "SELECT seq, at, actor, action, target, detail FROM audit_log "
           "ORDER BY seq DESC LIMIT $1",
           static_cast<int64_t>(std::min<size_t>(limit, std::numeric_limits<int64_t>::max())));
  if (!rows) return rows.error();
  std::vector<AuditRecord> records;
  for (const auto& row : *rows) {
    AuditRecord r;
    r.sequence = row[0].as<int64_t>();
    r.entry = AuditEntry{Millis{row[1].as<int64_t>()}, row[2].c_str(), row[3].c_str(),
                         row[4].c_str(), row[5].c_str()};
    records.push_back(std::move(r));
  }
  return records;
}

StoreResult<std::optional<AuditRecord>> PostgresOrderStore::last_audit(std::string_view action) {
  auto rows = read("reading the audit log",
                   "SELECT seq, at, actor, action, target, detail FROM audit_log "
                   "WHERE action = $1 ORDER BY seq DESC LIMIT 1",
                   std::string(action));
  if (!rows) return rows.error();
  if (rows->empty()) return std::optional<AuditRecord>{};
  const auto& row = (*rows)[0];
  AuditRecord r;
  r.sequence = row[0].as<int64_t>();
  r.entry = AuditEntry{Millis{row[1].as<int64_t>()}, row[2].c_str(), row[3].c_str(), row[4].c_str(),
                       row[5].c_str()};
  return std::optional<AuditRecord>{std::move(r)};
}

StoreResult<OrderCounts> PostgresOrderStore::count_orders() {
  auto rows = read("counting orders", "SELECT state, count(*) FROM orders GROUP BY state");
  if (!rows) return rows.error();
  OrderCounts counts;
  for (const auto& row : *rows) add_count(counts, row[0].c_str(), row[1].as<int64_t>());
  return counts;
}

StoreResult<int64_t> PostgresOrderStore::latest_revision() {
  auto rows = read("reading the latest revision", "SELECT coalesce(max(revision), 0) FROM orders");
  if (!rows) return rows.error();
  return rows->front()[0].as<int64_t>();
}

}  // namespace

int postgres_schema_version() { return pg_migrations().back().version; }

Result<std::unique_ptr<OrderStore>> open_postgres_store(const std::string& uri,
                                                        PostgresOptions options) {
  if (!is_postgres_uri(uri)) {
    return Error{
        fmt::format("order store {}: expected a postgresql:// or postgres:// URI, e.g. "
                    "postgresql://user@host:5432/dbname",
                    redact_postgres_uri(uri))};
  }
  // A zero backoff would retry a connection on every group of an outage, each
  // up to connect_timeout, which is what the backoff is for; 1 ms is the
  // shortest wait there is.
  if (options.reconnect_backoff.count() <= 0) {
    return Error{
        fmt::format("order store {}: reconnect_backoff is {} ms; expected a positive number of "
                    "milliseconds, at most max_reconnect_backoff ({} ms)",
                    redact_postgres_uri(uri), options.reconnect_backoff.count(),
                    options.max_reconnect_backoff.count())};
  }
  if (options.max_reconnect_backoff < options.reconnect_backoff) {
    return Error{fmt::format(
        "order store {}: max_reconnect_backoff is {} ms; expected at least reconnect_backoff "
        "({} ms)",
        redact_postgres_uri(uri), options.max_reconnect_backoff.count(),
        options.reconnect_backoff.count())};
  }
  auto store = std::make_unique<PostgresOrderStore>(uri, std::move(options));
  if (auto st = store->open(); !st) return st.error();
  return std::unique_ptr<OrderStore>(std::move(store));
}

}  // namespace fleetpick::store
