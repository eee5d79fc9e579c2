#include "sqlite_database.hpp"

namespace engram::storage::sqlite {

// How long a statement waits for a lock held by another connection before failing with
// SQLITE_BUSY. In WAL mode readers never wait for the writer, so only a second writer (or a
// checkpoint racing a reader's recovery) waits; a few seconds covers a slow disk.
constexpr int kBusyTimeoutMs = 5000;

Statement::Statement(Connection& connection, std::string_view sql) : connection_(connection) {
  const int code = sqlite3_prepare_v2(connection.handle(), sql.data(), static_cast<int>(sql.size()),
                                      &statement_, nullptr);
  if (code != SQLITE_OK) {
    sqlite3_finalize(statement_);
    statement_ = nullptr;
    connection.fail(code, "cannot prepare \"" + std::string(sql.substr(0, 60)) + "\"");
  }
}

Statement::~Statement() {
  sqlite3_finalize(statement_);
}

void Statement::bindInteger(int index, std::int64_t value) {
  connection_.check(sqlite3_bind_int64(statement_, index, value), "bind");
}

void Statement::bindReal(int index, double value) {
  connection_.check(sqlite3_bind_double(statement_, index, value), "bind");
}

void Statement::bindText(int index, std::string_view text) {
  connection_.check(
      sqlite3_bind_text64(statement_, index, text.data(), text.size(), SQLITE_STATIC, SQLITE_UTF8),
      "bind");
}

void Statement::bindBlob(int index, const void* data, std::size_t size) {
  // sqlite3_bind_blob with a null pointer binds NULL; an empty vector's data() may be null.
  const int code = size == 0 ? sqlite3_bind_zeroblob(statement_, index, 0)
                             : sqlite3_bind_blob64(statement_, index, data, size, SQLITE_STATIC);
  connection_.check(code, "bind");
}

void Statement::bindNull(int index) {
  connection_.check(sqlite3_bind_null(statement_, index), "bind");
}

bool Statement::step() {
  const int code = sqlite3_step(statement_);
  if (code == SQLITE_ROW) return true;
  if (code == SQLITE_DONE) return false;
  connection_.fail(code,
                   "cannot run \"" + std::string(sqlite3_sql(statement_)).substr(0, 60) + "\"");
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() noexcept {
  sqlite3_reset(statement_);
  sqlite3_clear_bindings(statement_);
}

bool Statement::isNull(int column) const {
  return sqlite3_column_type(statement_, column) == SQLITE_NULL;
}

std::int64_t Statement::integer(int column) const {
  return sqlite3_column_int64(statement_, column);
}

double Statement::real(int column) const {
  return sqlite3_column_double(statement_, column);
}

std::string Statement::text(int column) const {
  const unsigned char* text = sqlite3_column_text(statement_, column);
  const int size = sqlite3_column_bytes(statement_, column);
  return text == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(text), size);
}

std::string_view Statement::blob(int column) const {
  // sqlite3_column_blob first, then sqlite3_column_bytes: the documented safe order.
  const void* data = sqlite3_column_blob(statement_, column);
  const int size = sqlite3_column_bytes(statement_, column);
  if (data == nullptr || size <= 0) return {};
  return {static_cast<const char*>(data), static_cast<std::size_t>(size)};
}

Connection::Connection(const std::string& path, int flags, const std::string& uri) : path_(path) {
  const int code =
      sqlite3_open_v2(uri.empty() ? path.c_str() : uri.c_str(), &database_, flags, nullptr);
  if (code != SQLITE_OK) {
    const std::string message =
        database_ != nullptr ? sqlite3_errmsg(database_) : sqlite3_errstr(code);
    sqlite3_close_v2(database_);
    database_ = nullptr;
    throw SqliteError(path, "cannot open the database: " + message, code & 0xff);
  }
  sqlite3_extended_result_codes(database_, 1);
  sqlite3_busy_timeout(database_, kBusyTimeoutMs);
}

Connection::~Connection() {
  statements_.clear();  // every statement must be finalized before the connection closes
  sqlite3_close_v2(database_);
}

void Connection::execute(const std::string& sql) {
  char* error = nullptr;
  const int code = sqlite3_exec(database_, sql.c_str(), nullptr, nullptr, &error);
  if (code != SQLITE_OK) {
    const std::string message = error != nullptr ? error : sqlite3_errstr(code);
    sqlite3_free(error);
    throw SqliteError(path_, "cannot run \"" + sql.substr(0, 60) + "\": " + message, code & 0xff);
  }
}

std::int64_t Connection::queryInteger(const std::string& sql) {
  Statement statement(*this, sql);
  return statement.step() ? statement.integer(0) : 0;
}

std::string Connection::queryText(const std::string& sql) {
  Statement statement(*this, sql);
  return statement.step() ? statement.text(0) : std::string();
}

Statement& Connection::cached(const std::string& sql) {
  auto found = statements_.find(sql);
  if (found == statements_.end()) {
    found = statements_.emplace(sql, std::make_unique<Statement>(*this, sql)).first;
  }
  return *found->second;
}

void Connection::check(int code, std::string_view what) const {
  if (code != SQLITE_OK) fail(code, what);
}

void Connection::fail(int code, std::string_view what) const {
  throw SqliteError(path_, std::string(what) + ": " + sqlite3_errmsg(database_), code & 0xff);
}

Transaction::Transaction(Connection& connection) : connection_(connection) {
  connection_.execute("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  // Some errors (SQLITE_FULL, SQLITE_IOERR, ...) already roll the transaction back; then the
  // connection is in autocommit mode again and there is nothing to undo.
  if (open_ && sqlite3_get_autocommit(connection_.handle()) == 0) {
    sqlite3_exec(connection_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
  }
}

void Transaction::commit() {
  connection_.execute("COMMIT");
  open_ = false;
}

}  // namespace engram::storage::sqlite
