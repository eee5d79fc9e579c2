// Library logging: levels and a replaceable sink. Silent by default; never throws.
#pragma once

#include <functional>
#include <string_view>

#include "engram/export.hpp"

namespace engram {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

/// Receives every message at or above the threshold. Called from the thread that logs; a
/// sink used from several Rtabmap instances on several threads must be thread-safe itself.
using LogSink = std::function<void(LogLevel level, std::string_view message)>;

/// Installs `sink` (empty = silent, the default) and returns the previous sink.
ENGRAM_EXPORT LogSink setLogSink(LogSink sink);

/// Messages below `level` are dropped before formatting reaches the sink (default kInfo).
ENGRAM_EXPORT void setLogLevel(LogLevel level);
ENGRAM_EXPORT LogLevel logLevel();

/// A sink that writes "[engram LEVEL] message" lines to standard error, for tools.
ENGRAM_EXPORT LogSink makeStderrLogSink();

/// "debug", "info", "warning", "error".
ENGRAM_EXPORT std::string_view toString(LogLevel level);

/// Sends `message` to the sink when one is installed and `level` passes the threshold.
/// Exceptions thrown by the sink are swallowed: logging never changes control flow.
ENGRAM_EXPORT void log(LogLevel level, std::string_view message) noexcept;

}  // namespace engram
