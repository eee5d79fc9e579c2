// ENGRAM_CHECK: precondition and invariant checks that call a replaceable failure handler.
#pragma once

#include <functional>
#include <sstream>
#include <string>

#include "engram/export.hpp"

namespace engram {

/// Called when an ENGRAM_CHECK fails, with the failed expression, its location and a message.
/// The default handler throws engram::LogicError; a replacement must not return normally
/// (it may throw or abort). Not thread-safe to replace while checks are running.
using CheckFailureHandler = std::function<void(const char* expression, const char* file, int line,
                                               const std::string& message)>;

/// Installs `handler` (an empty function restores the default) and returns the previous one.
ENGRAM_EXPORT CheckFailureHandler setCheckFailureHandler(CheckFailureHandler handler);

namespace detail {
[[noreturn]] ENGRAM_EXPORT void checkFailed(const char* expression, const char* file, int line,
                                            const std::string& message);

template <typename... Args>
std::string concatenate(const Args&... args) {
  std::ostringstream stream;
  (stream << ... << args);
  return stream.str();
}
}  // namespace detail
}  // namespace engram

/// Checks `condition`; on failure calls the handler with the streamed message parts (at
/// least one), e.g. `ENGRAM_CHECK(stm_size > 0, "stm_size = ", stm_size)`.
#define ENGRAM_CHECK(condition, ...)                                                \
  do {                                                                              \
    if (!(condition)) {                                                             \
      ::engram::detail::checkFailed(#condition, __FILE__, __LINE__,                 \
                                    ::engram::detail::concatenate(__VA_ARGS__));    \
    }                                                                               \
  } while (false)
