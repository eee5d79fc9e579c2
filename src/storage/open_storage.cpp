#include "engram/core/options.hpp"
#include "engram/storage/async_storage.hpp"
#include "engram/storage/storage_options.hpp"

namespace engram::storage {

std::optional<std::string> StorageOptions::validate() const {
  if (database_path.empty() && sqlite.read_only) {
    return std::string("StorageOptions::sqlite.read_only = true, violated: needs a database_path");
  }
  return sqlite.validate();
}

std::unique_ptr<Storage> openStorage(const StorageOptions& options) {
  requireValid(options);
  std::unique_ptr<Storage> storage;
  if (options.database_path.empty()) {
    storage = std::make_unique<InMemoryStorage>();
  } else {
    storage = std::make_unique<SqliteStorage>(options.database_path, options.sqlite);
  }
  if (options.async_writes) storage = std::make_unique<AsyncStorage>(std::move(storage));
  return storage;
}

}  // namespace engram::storage
