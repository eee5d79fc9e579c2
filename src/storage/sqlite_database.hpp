// RAII wrappers of the SQLite C API for the storage module: a connection that caches its
// prepared statements, statements, and a write transaction. Private to src/storage.
#pragma once

#include <sqlite3.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

#include "engram/core/errors.hpp"

namespace engram::storage::sqlite {

/// An IoError that keeps SQLite's primary result code, so that the open sequence can tell
/// "not a database" and "corrupted" from other failures.
class SqliteError : public IoError {
 public:
  SqliteError(const std::string& path, const std::string& detail, int code)
      : IoError(path, detail), detail_(detail), code_(code) {}
  /// The primary result code (SQLITE_NOTADB, SQLITE_CORRUPT, ...).
  int code() const noexcept { return code_; }
  /// The message without the path.
  const std::string& detail() const noexcept { return detail_; }

 private:
  std::string detail_;
  int code_;
};

class Connection;

/// A prepared statement. Blobs and text are bound without copying (SQLITE_STATIC): the
/// caller keeps them alive until the statement is reset, which StatementReset does.
class Statement {
 public:
  Statement(Connection& connection, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Parameters are 1-based, as in SQL (?1, ?2, ...).
  void bindInteger(int index, std::int64_t value);
  void bindReal(int index, double value);
  void bindText(int index, std::string_view text);
  /// A zero-length blob stays a blob (not NULL), unlike sqlite3_bind_blob with no data.
  void bindBlob(int index, const void* data, std::size_t size);
  void bindNull(int index);

  /// Runs one step: true when a row is available, false when the statement is done.
  bool step();
  /// Steps a statement that returns no row.
  void run();
  /// Ready for the next use: resets the statement and clears its bindings. Never throws.
  void reset() noexcept;

  // Columns are 0-based, as in the SQLite API.
  int columnCount() const { return sqlite3_column_count(statement_); }
  bool isNull(int column) const;
  std::int64_t integer(int column) const;
  double real(int column) const;
  std::string text(int column) const;
  /// The blob of the current row, valid until the next step or reset.
  std::string_view blob(int column) const;

 private:
  Connection& connection_;
  sqlite3_stmt* statement_ = nullptr;
};

/// Resets a statement when it leaves scope, so that no cached statement keeps a read
/// transaction open or points at freed bound buffers.
class StatementReset {
 public:
  explicit StatementReset(Statement& statement) : statement_(statement) {}
  ~StatementReset() { statement_.reset(); }
  StatementReset(const StatementReset&) = delete;
  StatementReset& operator=(const StatementReset&) = delete;

 private:
  Statement& statement_;
};

/// One database connection (sqlite3_open_v2 with `flags`). Errors throw SqliteError naming
/// the file with sqlite3_errmsg. Not thread-safe; one thread at a time.
class Connection {
 public:
  /// Opens `path`, or `uri` when given (with SQLITE_OPEN_URI in `flags`); `path` is what
  /// messages name.
  Connection(const std::string& path, int flags, const std::string& uri = {});
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  const std::string& path() const { return path_; }
  sqlite3* handle() const { return database_; }

  /// Runs one or more SQL statements that return nothing of interest.
  void execute(const std::string& sql);
  /// The first column of the first row of `sql` as an integer (0 when there is no row).
  std::int64_t queryInteger(const std::string& sql);
  /// The first column of the first row of `sql` as text (empty when there is no row).
  std::string queryText(const std::string& sql);
  /// A statement prepared on first use and kept for the connection's lifetime (the per-frame
  /// writes and the loads). `sql` is the cache key. Use it under a StatementReset.
  Statement& cached(const std::string& sql);

  /// Throws SqliteError(path, what + ": " + sqlite3_errmsg, code) when `code` is an error.
  void check(int code, std::string_view what) const;
  [[noreturn]] void fail(int code, std::string_view what) const;

 private:
  std::string path_;
  sqlite3* database_ = nullptr;
  std::unordered_map<std::string, std::unique_ptr<Statement>> statements_;
};

/// BEGIN IMMEDIATE on construction (the write lock is taken at once, so a busy database
/// fails here rather than in the middle of the batch); ROLLBACK on destruction unless
/// commit() succeeded.
class Transaction {
 public:
  explicit Transaction(Connection& connection);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit();

 private:
  Connection& connection_;
  bool open_ = true;
};

}  // namespace engram::storage::sqlite
