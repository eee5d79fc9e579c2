#include "sqlite_schema.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <filesystem>
#include <fstream>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/log.hpp"
#include "sqlite_database.hpp"

namespace engram::storage::sqlite {
namespace {

// Version 1: the map. Blobs are described in docs/database_schema.md ("Encodings").
constexpr const char* kMigration1 = R"sql(
CREATE TABLE sessions (
  map_id INTEGER PRIMARY KEY,
  started_at REAL NOT NULL
);
CREATE TABLE nodes (
  id INTEGER PRIMARY KEY,
  map_id INTEGER NOT NULL,
  weight INTEGER NOT NULL,
  stamp REAL NOT NULL,
  frame_id INTEGER NOT NULL,
  label TEXT NOT NULL,
  odometry_pose BLOB,
  bad INTEGER NOT NULL,
  location INTEGER NOT NULL,
  wm_order INTEGER NOT NULL
);
CREATE TABLE features (
  node_id INTEGER PRIMARY KEY REFERENCES nodes(id),
  feature_count INTEGER NOT NULL,
  word_ids BLOB NOT NULL,
  keypoints BLOB NOT NULL,
  points BLOB,
  descriptor_type TEXT,
  descriptor_cols INTEGER NOT NULL,
  descriptors BLOB
);
CREATE TABLE sensor_data (
  node_id INTEGER PRIMARY KEY REFERENCES nodes(id),
  frame_id INTEGER NOT NULL,
  stamp REAL NOT NULL,
  image_codec TEXT,
  image BLOB,
  depth_codec TEXT,
  depth BLOB,
  camera_fx REAL,
  camera_fy REAL,
  camera_cx REAL,
  camera_cy REAL,
  camera_width INTEGER,
  camera_height INTEGER,
  camera_T_robot_camera BLOB,
  scan_points BLOB,
  scan_ranges BLOB,
  scan_angle_min REAL NOT NULL,
  scan_angle_increment REAL NOT NULL,
  scan_range_min REAL NOT NULL,
  scan_range_max REAL NOT NULL,
  scan_T_robot_laser BLOB NOT NULL,
  ground_truth BLOB
);
CREATE TABLE links (
  from_id INTEGER NOT NULL REFERENCES nodes(id),
  to_id INTEGER NOT NULL REFERENCES nodes(id),
  kind TEXT NOT NULL,
  transform BLOB NOT NULL,
  information BLOB NOT NULL,
  CHECK (from_id <> to_id)
);
CREATE UNIQUE INDEX links_pair ON links (min(from_id, to_id), max(from_id, to_id));
CREATE INDEX links_from ON links (from_id);
CREATE INDEX links_to ON links (to_id);
CREATE TABLE words (
  id INTEGER PRIMARY KEY,
  descriptor_type TEXT NOT NULL,
  descriptor_cols INTEGER NOT NULL,
  descriptor BLOB NOT NULL
);
)sql";

// Version 2: what reports and a resuming Memory need, and the index of Memory's reload of
// WM and STM (nodesIn), which would otherwise scan every node of LTM.
constexpr const char* kMigration2 = R"sql(
CREATE INDEX nodes_location ON nodes (location, wm_order);
CREATE TABLE frame_statistics (
  frame_index INTEGER PRIMARY KEY,
  frame_id INTEGER NOT NULL,
  stamp REAL NOT NULL,
  node_id INTEGER NOT NULL,
  map_id INTEGER NOT NULL,
  hypothesis_id INTEGER NOT NULL,
  hypothesis_value REAL NOT NULL,
  loop_closure_id INTEGER NOT NULL,
  rehearsal_merged INTEGER NOT NULL,
  wm_size INTEGER NOT NULL,
  stm_size INTEGER NOT NULL,
  ltm_size INTEGER NOT NULL,
  dictionary_size INTEGER NOT NULL,
  words INTEGER NOT NULL,
  retrieved INTEGER NOT NULL,
  transferred INTEGER NOT NULL,
  features_ms REAL NOT NULL,
  memory_ms REAL NOT NULL,
  likelihood_ms REAL NOT NULL,
  posterior_ms REAL NOT NULL,
  hypothesis_ms REAL NOT NULL,
  retrieval_ms REAL NOT NULL,
  transfer_ms REAL NOT NULL,
  total_ms REAL NOT NULL
);
CREATE TABLE resume_state (
  id INTEGER PRIMARY KEY CHECK (id = 1),
  last_loop_closure_id INTEGER NOT NULL,
  previous_hypothesis_value REAL NOT NULL
);
CREATE TABLE resume_posterior (
  node_id INTEGER PRIMARY KEY,
  probability REAL NOT NULL
);
)sql";

// Version 3: geometric verification (issue 5) — the candidate it rejected and its time.
constexpr const char* kMigration3 = R"sql(
ALTER TABLE frame_statistics ADD COLUMN rejected_loop_closure_id INTEGER NOT NULL DEFAULT 0;
ALTER TABLE frame_statistics ADD COLUMN verification_ms REAL NOT NULL DEFAULT 0;
)sql";

// Version 4: reports from the database alone (issue 8) — the local-map size and the time
// limit of each frame.
constexpr const char* kMigration4 = R"sql(
ALTER TABLE frame_statistics ADD COLUMN local_map_size INTEGER NOT NULL DEFAULT 0;
ALTER TABLE frame_statistics ADD COLUMN time_limit_ms REAL NOT NULL DEFAULT 0;
)sql";

// Version 5: every stage of process() stored (issue 18) — the four stage times that versions
// 2 to 4 did not keep, 0 in the rows written before.
constexpr const char* kMigration5 = R"sql(
ALTER TABLE frame_statistics ADD COLUMN odometry_refinement_ms REAL NOT NULL DEFAULT 0;
ALTER TABLE frame_statistics ADD COLUMN optimization_ms REAL NOT NULL DEFAULT 0;
ALTER TABLE frame_statistics ADD COLUMN proximity_ms REAL NOT NULL DEFAULT 0;
ALTER TABLE frame_statistics ADD COLUMN storage_ms REAL NOT NULL DEFAULT 0;
)sql";

constexpr char kSqliteHeader[16] = {'S', 'Q', 'L', 'i', 't', 'e', ' ', 'f',
                                    'o', 'r', 'm', 'a', 't', ' ', '3', '\0'};

// The magic string every SQLite database file starts with ("SQLite format 3\0").
bool hasSqliteHeader(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw IoError(path, "cannot read the file");
  std::array<char, sizeof(kSqliteHeader)> header{};
  file.read(header.data(), header.size());
  return file.gcount() == static_cast<std::streamsize>(header.size()) &&
         std::equal(header.begin(), header.end(), kSqliteHeader);
}

// "file:" URI of `path` with immutable=1: SQLite then takes no lock and creates no -shm or
// -wal file next to it.
std::string immutableUri(const std::string& path) {
  static const char* digits = "0123456789ABCDEF";
  const std::string absolute = std::filesystem::absolute(path).lexically_normal().generic_string();
  std::string uri = "file://";
  for (const unsigned char c : absolute) {
    if (std::isalnum(c) != 0 || c == '/' || c == '-' || c == '.' || c == '_' || c == '~') {
      uri += static_cast<char>(c);
    } else {
      uri += '%';
      uri += digits[c >> 4];
      uri += digits[c & 0xF];
    }
  }
  return uri + "?immutable=1";
}

// A read-only connection for validation. When no journal or WAL lies next to the file, no
// process has it open and its content is complete: it is read as immutable, so that even a
// WAL database that is then refused gets no -shm/-wal files beside it. Otherwise an ordinary
// read-only connection reads through the other process's WAL.
std::unique_ptr<Connection> openForInspection(const std::string& path) {
  std::error_code error;
  const bool journal_beside = std::filesystem::exists(path + "-wal", error) ||
                              std::filesystem::exists(path + "-journal", error);
  if (journal_beside) return std::make_unique<Connection>(path, SQLITE_OPEN_READONLY);
  return std::make_unique<Connection>(path, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI,
                                      immutableUri(path));
}

// Identification and integrity of an existing file, through a read-only connection so that
// a refused file is never written. Returns the file's schema version.
int inspect(const std::string& path, bool verify) {
  if (!hasSqliteHeader(path)) throw IoError(path, "not an SQLite database");
  const std::unique_ptr<Connection> connection = openForInspection(path);
  int version = 0;
  try {
    const std::int64_t application_id = connection->queryInteger("PRAGMA application_id");
    const std::int64_t tables = connection->queryInteger("SELECT count(*) FROM sqlite_master");
    version = static_cast<int>(connection->queryInteger("PRAGMA user_version"));
    // A blank SQLite file (no table, no id, no version) is adopted like an empty file.
    if (application_id != kApplicationId && (application_id != 0 || tables > 0 || version != 0)) {
      throw IoError(path, "not an Engram database (application_id " +
                              std::to_string(application_id) + ", expected " +
                              std::to_string(kApplicationId) + ")");
    }
    if (version > currentSchemaVersion()) {
      throw IoError(path, "schema version " + std::to_string(version) +
                              " is newer than this library's " +
                              std::to_string(currentSchemaVersion()));
    }
    if (verify) {
      // quick_check: every b-tree page and cell, overflow chains, page usage; O(file size)
      // but without the index-content cross-check of integrity_check.
      Statement check(*connection, "PRAGMA quick_check(5)");
      std::string problems;
      while (check.step()) {
        const std::string row = check.text(0);
        if (row == "ok") continue;
        problems += (problems.empty() ? "" : "; ") + row;
      }
      if (!problems.empty()) throw IoError(path, "database is corrupted: " + problems);
    }
  } catch (const SqliteError& error) {
    if (error.code() == SQLITE_NOTADB) throw IoError(path, "not an SQLite database");
    if (error.code() == SQLITE_CORRUPT) {
      throw IoError(path, "database is corrupted: " + error.detail());
    }
    throw;
  }
  return version;
}

void configureWriter(Connection& connection) {
  // WAL: readers (read-only tools, the next retrieval) never block on the per-frame writes,
  // and a commit is one append. NORMAL: a commit does not wait for fsync; a power cut may
  // lose the last frames but never corrupts the database.
  const std::string mode = connection.queryText("PRAGMA journal_mode=WAL");
  if (mode != "wal") {
    log(LogLevel::kWarning, connection.path() + ": journal_mode stays \"" + mode +
                                "\" (WAL unsupported here); writes will block readers");
  }
  connection.execute("PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON");
}

// Runs the migrations after `from_version` up to `to_version`, one transaction each, so that
// a failure leaves the file at the last version that completed.
void migrate(Connection& connection, int from_version, int to_version) {
  for (const Migration& migration : migrations()) {
    if (migration.version <= from_version || migration.version > to_version) continue;
    try {
      Transaction transaction(connection);
      connection.execute(migration.sql);
      if (migration.version == 1) {
        connection.execute("PRAGMA application_id = " + std::to_string(kApplicationId));
      }
      connection.execute("PRAGMA user_version = " + std::to_string(migration.version));
      transaction.commit();
    } catch (const SqliteError& error) {
      throw IoError(connection.path(), "migration to schema version " +
                                           std::to_string(migration.version) + " (" +
                                           migration.description + ") failed: " + error.detail());
    }
    if (from_version > 0) {
      log(LogLevel::kInfo, connection.path() + ": migrated to schema version " +
                               std::to_string(migration.version) + " (" + migration.description +
                               ")");
    }
  }
}

}  // namespace

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> list = {
      {1, "map: sessions, nodes, features, sensor data, links, words", kMigration1},
      {2, "frame statistics, resume state, nodes by location", kMigration2},
      {3, "frame statistics: rejected loop closure, verification time", kMigration3},
      {4, "frame statistics: local-map size, time limit", kMigration4},
      {5, "frame statistics: odometry refinement, optimization, proximity, storage times",
       kMigration5},
  };
  return list;
}

int currentSchemaVersion() {
  return migrations().back().version;
}

std::unique_ptr<Connection> openDatabase(const std::string& path, bool read_only, bool verify) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  const bool exists = fs::exists(status);
  if (exists && fs::is_directory(status)) throw IoError(path, "is a folder, not a database file");
  const bool empty = exists && fs::file_size(path, error) == 0 && !error;
  if (read_only && !exists) throw IoError(path, "cannot open read-only: no such file");
  if (read_only && empty) throw IoError(path, "cannot open read-only: empty file, no database");

  const int version = exists && !empty ? inspect(path, verify) : 0;
  if (read_only) {
    if (version < currentSchemaVersion()) {
      throw IoError(path, "schema version " + std::to_string(version) +
                              " is older than this library's " +
                              std::to_string(currentSchemaVersion()) +
                              ": open it read-write once to migrate it");
    }
    // Not the immutable validating connection: this one must see a writer's later commits.
    return std::make_unique<Connection>(path, SQLITE_OPEN_READONLY);
  }
  auto connection = std::make_unique<Connection>(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  configureWriter(*connection);
  migrate(*connection, version, currentSchemaVersion());
  return connection;
}

void createDatabaseAtVersion(const std::string& path, int version) {
  ENGRAM_CHECK(version >= 1 && version <= currentSchemaVersion(),
               "createDatabaseAtVersion: version ", version, " not in [1, ", currentSchemaVersion(),
               "]");
  std::error_code error;
  ENGRAM_CHECK(
      !std::filesystem::exists(path, error) || std::filesystem::file_size(path, error) == 0,
      "createDatabaseAtVersion: ", path, " is not a new file");
  Connection connection(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  configureWriter(connection);
  migrate(connection, 0, version);
}

void executeSql(const std::string& path, const std::string& sql) {
  Connection connection(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  connection.execute(sql);
}

std::vector<std::vector<std::string>> queryRows(const std::string& path, const std::string& sql) {
  Connection connection(path, SQLITE_OPEN_READONLY);
  Statement statement(connection, sql);
  std::vector<std::vector<std::string>> rows;
  while (statement.step()) {
    std::vector<std::string>& row = rows.emplace_back();
    for (int column = 0; column < statement.columnCount(); ++column) {
      row.push_back(statement.isNull(column) ? "NULL" : statement.text(column));
    }
  }
  return rows;
}

}  // namespace engram::storage::sqlite
