#include "engram/core/errors.hpp"

#include <utility>

namespace engram {

IoError::IoError(std::string path, const std::string& what)
    : Error(path + ": " + what), path_(std::move(path)) {}

namespace {
std::string locate(const std::string& path, std::size_t line) {
  return line > 0 ? path + ":" + std::to_string(line) : path;
}
}  // namespace

ParseError::ParseError(std::string path, std::size_t line, const std::string& what)
    : Error(locate(path, line) + ": " + what), path_(std::move(path)), line_(line) {}

}  // namespace engram
