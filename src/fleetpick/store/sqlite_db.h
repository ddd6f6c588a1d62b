// Internal to the store module: owning wrappers of the SQLite C API.
//
// A Connection is used by one thread at a time (opened SQLITE_OPEN_NOMUTEX;
// the store arranges the exclusion). Its statements are prepared once, on
// first use, and reused: statement(slot, sql) always returns the same one for
// a slot. Text is bound without copying (SQLITE_STATIC), so bound strings must
// outlive the step; every use is bind, step..., reset within one scope.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"

namespace fleetpick::store::sqlite {

class Statement {
 public:
  Statement() = default;
  explicit Statement(sqlite3_stmt* stmt) : stmt_(stmt) {}
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  bool prepared() const { return stmt_ != nullptr; }

  // Parameters are 1-based. A failed bind is reported by the next step().
  void bind(int index, int64_t value);
  void bind(int index, std::string_view text);
  void bind(int index, std::optional<int64_t> value);
  void bind_null(int index);

  // SQLITE_ROW, SQLITE_DONE or an error code.
  int step();
  // Ends the current use: the statement releases its read snapshot.
  void reset();

  int64_t int64(int column) const;
  std::optional<int64_t> optional_int64(int column) const;
  std::string text(int column) const;

 private:
  sqlite3_stmt* stmt_ = nullptr;
  int bind_error_ = SQLITE_OK;
};

// Resets a statement when the scope that steps it ends.
class StatementUse {
 public:
  explicit StatementUse(Statement& stmt) : stmt_(stmt) {}
  ~StatementUse() { stmt_.reset(); }
  StatementUse(const StatementUse&) = delete;
  StatementUse& operator=(const StatementUse&) = delete;
  Statement* operator->() { return &stmt_; }
  Statement& operator*() { return stmt_; }

 private:
  Statement& stmt_;
};

class Connection {
 public:
  // flags: SQLITE_OPEN_* (NOMUTEX is added). Errors name the path.
  static Result<std::unique_ptr<Connection>> open(const std::string& path, int flags);
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();

  sqlite3* db() const { return db_; }
  const std::string& path() const { return path_; }

  // Runs SQL text (several statements allowed); returns the SQLite code.
  int exec(const char* sql);
  // The last error of this connection, e.g. "file is not a database (26)".
  std::string error_message() const;

  // The prepared statement of `slot`, prepared from `sql` on first use.
  // nullptr on failure (error_message() says why).
  Statement* statement(size_t slot, const char* sql);

 private:
  Connection(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}

  sqlite3* db_ = nullptr;
  std::string path_;
  std::vector<Statement> statements_;
};

}  // namespace fleetpick::store::sqlite
