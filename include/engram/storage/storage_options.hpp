// Which long-term memory Rtabmap opens, and how.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "engram/export.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "engram/storage/storage.hpp"

namespace engram::storage {

struct ENGRAM_EXPORT StorageOptions {
  /// SQLite database of the map: created when missing, resumed when it holds a map. Empty
  /// (the default): the LTM lives in RAM (InMemoryStorage) and ends with the process; it
  /// keeps every node's raw images there, so long runs want a database.
  std::string database_path;
  /// Write each frame's batch on a background thread (AsyncStorage), finished before the next
  /// read (default false: the write is part of the frame's time).
  bool async_writes = false;
  /// Options of the SQLite backend (used when database_path is set).
  SqliteStorageOptions sqlite;

  std::optional<std::string> validate() const;
};

/// The storage `options` describe. Throws InvalidOptionsError and SqliteStorage's IoError.
ENGRAM_EXPORT std::unique_ptr<Storage> openStorage(const StorageOptions& options);

}  // namespace engram::storage
