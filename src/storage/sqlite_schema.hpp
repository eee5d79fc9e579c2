// The SqliteStorage schema: identification (application_id, user_version), the numbered
// migrations and the open sequence that validates a file before anything is written to it
// (docs/database_schema.md). Private to src/storage; the tests include it to build databases
// of an older version and to look inside a database without the SQLite headers.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace engram::storage::sqlite {

class Connection;

/// PRAGMA application_id of every Engram database: "Engr" in ASCII.
inline constexpr std::int32_t kApplicationId = 0x456E6772;

/// One step of the schema history, run in its own transaction that also sets
/// PRAGMA user_version = version. A released migration is never edited: a schema change is
/// a new migration at the end of the list.
struct Migration {
  int version;              ///< user_version after the migration (1, 2, ...).
  const char* description;  ///< What it adds, for messages.
  const char* sql;          ///< The statements.
};

/// Every migration, in order of version (1, 2, ...).
const std::vector<Migration>& migrations();
/// The version of the last migration: the schema this library writes.
int currentSchemaVersion();

/// Opens `path` for SqliteStorage. An existing non-empty file is first opened read-only and
/// validated, and refused with an IoError naming it (the file unchanged) when it is not an
/// SQLite database, belongs to another application, has a newer schema version, or (with
/// `verify`) fails PRAGMA quick_check. Then, unless `read_only`, it is reopened read-write in
/// WAL mode (synchronous=NORMAL, foreign keys on) and migrated to currentSchemaVersion(); a
/// missing or empty file is created with the current schema. `read_only` requires an
/// existing database at the current version.
std::unique_ptr<Connection> openDatabase(const std::string& path, bool read_only, bool verify);

// Helpers for tests and tools.

/// Creates a new Engram database at `path` with the migrations up to `version` only, as an
/// older library would have left it. Precondition: `path` does not exist or is empty, and
/// 1 <= version <= currentSchemaVersion() (checked).
void createDatabaseAtVersion(const std::string& path, int version);
/// Runs `sql` on `path` through a read-write connection (created when missing), e.g. to
/// build foreign databases or inject faults.
void executeSql(const std::string& path, const std::string& sql);
/// The rows of `sql` on `path` through a read-only connection, every value as text (NULL as
/// "NULL").
std::vector<std::vector<std::string>> queryRows(const std::string& path, const std::string& sql);

}  // namespace engram::storage::sqlite
