#include "test_data.hpp"

#include <atomic>
#include <cstdlib>
#include <random>
#include <system_error>

namespace engram::testing {

std::filesystem::path dataDir() {
  const char* from_environment = std::getenv("ENGRAM_DATA_DIR");
  const std::filesystem::path folder =
      from_environment != nullptr && *from_environment != '\0' ? from_environment : ENGRAM_DEFAULT_DATA_DIR;
  std::error_code error;
  return std::filesystem::is_directory(folder, error) ? folder : std::filesystem::path();
}

std::filesystem::path dataFile(const std::string& relative) {
  const std::filesystem::path folder = dataDir();
  if (folder.empty()) return {};
  const std::filesystem::path file = folder / relative;
  std::error_code error;
  return std::filesystem::exists(file, error) ? file : std::filesystem::path();
}

TemporaryDirectory::TemporaryDirectory() {
  static std::atomic<unsigned> counter{0};
  std::random_device seed;
  const std::filesystem::path base = std::filesystem::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::filesystem::path candidate =
        base / ("engram_test_" + std::to_string(seed()) + "_" + std::to_string(counter++));
    std::error_code error;
    if (std::filesystem::create_directory(candidate, error)) {
      path_ = candidate;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary directory in " + base.string());
}

TemporaryDirectory::~TemporaryDirectory() {
  std::error_code error;
  std::filesystem::remove_all(path_, error);
}

}  // namespace engram::testing
