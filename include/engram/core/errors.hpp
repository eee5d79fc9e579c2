// Typed exceptions for environment and data failures, all derived from engram::Error.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

#include "engram/export.hpp"

namespace engram {

/// Base of every exception the library throws on purpose.
class ENGRAM_EXPORT Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file could not be opened, read or written. Likely causes: a wrong path, missing
/// permissions, a full disk, or a compressed stream that is corrupted.
class ENGRAM_EXPORT IoError : public Error {
 public:
  IoError(std::string path, const std::string& what);
  /// The file the failure is about.
  const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
};

/// A file was read but its content is malformed: a truncated line, an unknown tag, a NaN,
/// a wrong column count. `line()` is 1-based, or 0 when the problem is not tied to one line.
class ENGRAM_EXPORT ParseError : public Error {
 public:
  ParseError(std::string path, std::size_t line, const std::string& what);
  const std::string& path() const noexcept { return path_; }
  std::size_t line() const noexcept { return line_; }

 private:
  std::string path_;
  std::size_t line_;
};

/// In-memory data given to the library is inconsistent (e.g. a SensorData whose depth image
/// does not match its RGB image). The message names the frame and the field.
class ENGRAM_EXPORT DataError : public Error {
 public:
  using Error::Error;
};

/// An options struct failed its validate(); the message names the field and the constraint.
class ENGRAM_EXPORT InvalidOptionsError : public Error {
 public:
  using Error::Error;
};

/// A broken precondition or invariant inside the library or in how it is called
/// (thrown by the default ENGRAM_CHECK handler, see check.hpp).
class ENGRAM_EXPORT LogicError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

}  // namespace engram
