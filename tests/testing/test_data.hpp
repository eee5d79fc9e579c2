// Access to the shared real data (ENGRAM_DATA_DIR) and temporary folders for tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace engram::testing {

/// The shared data folder: $ENGRAM_DATA_DIR, else the build-time default (../shared/data
/// relative to the source tree). Empty when it does not exist.
std::filesystem::path dataDir();

/// `relative` inside the data folder, or an empty path when the data folder or the file is
/// missing (callers skip with ENGRAM_REQUIRE_DATA).
std::filesystem::path dataFile(const std::string& relative);

/// A fresh, empty temporary folder removed (with its content) on destruction.
class TemporaryDirectory {
 public:
  TemporaryDirectory();
  ~TemporaryDirectory();
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace engram::testing

/// Declares `variable` as the path of `relative` in the shared data, or skips the test with a
/// message naming what is missing.
#define ENGRAM_REQUIRE_DATA(variable, relative)                                          \
  const std::filesystem::path variable = ::engram::testing::dataFile(relative);          \
  if (variable.empty()) {                                                                \
    GTEST_SKIP() << "shared data not found: " << (relative)                              \
                 << " (set ENGRAM_DATA_DIR to the folder of ../shared/data)";            \
  }
