// SqliteStorage: the long-term memory in one SQLite database file (schema:
// docs/database_schema.md). SQLite stays private to the library.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "engram/export.hpp"
#include "engram/storage/storage.hpp"

namespace engram::storage {

struct ENGRAM_EXPORT SqliteStorageOptions {
  /// Open an existing database for reading only (localization, tools); write() then throws
  /// LogicError. A missing or empty file, or one at an older schema version (which only a
  /// writer migrates), is an IoError in this mode. Default false.
  bool read_only = false;
  /// Encoding of colour (CV_8UC3) and grey (CV_8UC1) images: ".jpg" (lossy, about 63 KiB for
  /// a real 640x480 frame at quality 90) or ".png" (lossless, about 485 KiB); default ".jpg".
  /// Depth is always lossless PNG: CV_16UC1 millimetres as 16-bit grey, CV_32FC1 metres as
  /// the float's bytes in 4 channels (docs/database_schema.md, "Encodings").
  std::string image_format = ".jpg";
  /// JPEG quality, [1, 100] (default 90).
  int jpeg_quality = 90;
  /// Run SQLite's quick_check when an existing file is opened, so that a corrupted database
  /// is refused before anything is written (default true; reads the whole file once).
  bool verify_on_open = true;

  std::optional<std::string> validate() const;
};

/// The database (schema: docs/database_schema.md): WAL journal, synchronous=NORMAL, one
/// transaction per write() that a broken rule (LogicError) or an SQLite error (IoError with
/// the path and SQLite's message) rolls back entirely. Images and depth are encoded before the
/// transaction; write() refuses with LogicError an image that is not CV_8UC1/CV_8UC3, a depth
/// that is not CV_16UC1/CV_32FC1, or descriptors that are not CV_8UC1/CV_32FC1.
///
/// Opening refuses, with an IoError naming the file and without changing it (nor creating
/// anything beside it): a file that is not an SQLite database, an SQLite database of another
/// application, a corrupted database, or one written by a newer schema version than this
/// library knows. An older schema version is migrated in place, one numbered migration after
/// the other, each in its own transaction.
///
/// One writer per file: a read-write storage caches the node and word counts. Any number of
/// read-only storages (other processes, tools) may read while it writes; each load sees
/// the writes committed before it.
/// Not thread-safe: use from one thread at a time (AsyncStorage serialises for you).
class ENGRAM_EXPORT SqliteStorage final : public Storage {
 public:
  /// Opens `path`, creating it (and nothing else: the folder must exist) unless read_only.
  /// Throws InvalidOptionsError for invalid options and IoError as described above.
  explicit SqliteStorage(const std::string& path, const SqliteStorageOptions& options = {});
  ~SqliteStorage() override;
  SqliteStorage(const SqliteStorage&) = delete;
  SqliteStorage& operator=(const SqliteStorage&) = delete;

  /// The schema version this library writes.
  static int currentSchemaVersion();
  /// The schema version of the opened file (after migration: currentSchemaVersion()).
  int schemaVersion() const;
  const std::string& path() const;

  void write(const FrameBatch& batch) override;
  std::optional<NodeRecord> loadNode(NodeId id) const override;
  std::optional<SensorData> loadSensorData(NodeId id) const override;
  std::vector<Link> loadLinks(NodeId id) const override;
  std::vector<WordRecord> loadWords(const std::vector<WordId>& ids) const override;
  std::vector<NodeId> nodesIn(MemoryLocation location) const override;
  std::int64_t nodeCount() const override;
  std::int64_t wordCount() const override;
  NodeId maxNodeId() const override;
  WordId maxWordId() const override;
  std::vector<SessionRecord> sessions() const override;
  std::vector<FrameStatistics> statistics() const override;
  std::optional<ResumeState> resumeState() const override;
  bool readOnly() const override;
  std::string describe() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::storage
