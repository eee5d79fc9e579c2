#include "engram/core/log.hpp"

#include <atomic>
#include <iostream>
#include <mutex>
#include <string>
#include <utility>

namespace engram {
namespace {
struct LogState {
  std::mutex mutex;
  LogSink sink;  // guarded by mutex
  std::atomic<LogLevel> level{LogLevel::kInfo};
};

LogState& state() {
  static LogState instance;
  return instance;
}
}  // namespace

LogSink setLogSink(LogSink sink) {
  std::lock_guard<std::mutex> lock(state().mutex);
  return std::exchange(state().sink, std::move(sink));
}

void setLogLevel(LogLevel level) { state().level.store(level); }

LogLevel logLevel() { return state().level.load(); }

std::string_view toString(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarning: return "warning";
    case LogLevel::kError: return "error";
  }
  return "unknown";
}

LogSink makeStderrLogSink() {
  return [](LogLevel level, std::string_view message) {
    std::cerr << "[engram " << toString(level) << "] " << message << '\n';
  };
}

void log(LogLevel level, std::string_view message) noexcept {
  if (static_cast<int>(level) < static_cast<int>(logLevel())) return;
  try {
    LogSink sink;
    {
      std::lock_guard<std::mutex> lock(state().mutex);
      sink = state().sink;
    }
    if (sink) sink(level, message);
  } catch (...) {
    // A failing sink must not change the library's control flow.
  }
}

}  // namespace engram
