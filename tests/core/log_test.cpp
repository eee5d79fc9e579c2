// Unit tests of engram/core/log.hpp.
#include "engram/core/log.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace engram {
namespace {

// Restores the library default (no sink, level kInfo) when a test ends, even on failure.
class DefaultLogStateOnExit {
 public:
  DefaultLogStateOnExit() = default;
  ~DefaultLogStateOnExit() {
    setLogSink(LogSink{});
    setLogLevel(LogLevel::kInfo);
  }
  DefaultLogStateOnExit(const DefaultLogStateOnExit&) = delete;
  DefaultLogStateOnExit& operator=(const DefaultLogStateOnExit&) = delete;
};

struct Record {
  LogLevel level;
  std::string message;
};

// A sink that appends to `records`.
LogSink recordingSink(std::vector<Record>& records) {
  return [&records](LogLevel level, std::string_view message) {
    records.push_back({level, std::string(message)});
  };
}

TEST(Log, SilentByDefault) {
  DefaultLogStateOnExit restore;
  EXPECT_EQ(logLevel(), LogLevel::kInfo);
  ::testing::internal::CaptureStderr();
  ::testing::internal::CaptureStdout();
  log(LogLevel::kError, "nobody listens");
  log(LogLevel::kInfo, "nobody listens");
  const std::string out = ::testing::internal::GetCapturedStdout();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
  // No sink is installed by default.
  const LogSink previous = setLogSink(LogSink{});
  EXPECT_FALSE(static_cast<bool>(previous));
}

TEST(Log, SinkReceivesMessagesAtTheDefaultLevelAndAbove) {
  DefaultLogStateOnExit restore;
  std::vector<Record> records;
  setLogSink(recordingSink(records));
  log(LogLevel::kDebug, "debug message");
  log(LogLevel::kInfo, "info message");
  log(LogLevel::kWarning, "warning message");
  log(LogLevel::kError, "error message");
  ASSERT_EQ(records.size(), 3U);
  EXPECT_EQ(records[0].level, LogLevel::kInfo);
  EXPECT_EQ(records[0].message, "info message");
  EXPECT_EQ(records[1].level, LogLevel::kWarning);
  EXPECT_EQ(records[1].message, "warning message");
  EXPECT_EQ(records[2].level, LogLevel::kError);
  EXPECT_EQ(records[2].message, "error message");
}

TEST(Log, LevelThresholdFiltersBelow) {
  DefaultLogStateOnExit restore;
  std::vector<Record> records;
  setLogSink(recordingSink(records));

  setLogLevel(LogLevel::kWarning);
  log(LogLevel::kDebug, "d");
  log(LogLevel::kInfo, "i");
  log(LogLevel::kWarning, "w");
  log(LogLevel::kError, "e");
  ASSERT_EQ(records.size(), 2U);
  EXPECT_EQ(records[0].message, "w");
  EXPECT_EQ(records[1].message, "e");

  records.clear();
  setLogLevel(LogLevel::kDebug);
  log(LogLevel::kDebug, "d");
  ASSERT_EQ(records.size(), 1U);
  EXPECT_EQ(records[0].level, LogLevel::kDebug);

  records.clear();
  setLogLevel(LogLevel::kError);
  log(LogLevel::kWarning, "w");
  log(LogLevel::kError, "e");
  ASSERT_EQ(records.size(), 1U);
  EXPECT_EQ(records[0].message, "e");
}

TEST(Log, SetLogLevelAndLogLevel) {
  DefaultLogStateOnExit restore;
  for (const LogLevel level : {LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarning, LogLevel::kError}) {
    setLogLevel(level);
    EXPECT_EQ(logLevel(), level) << toString(level);
  }
}

TEST(Log, MessageIsPassedUnchanged) {
  DefaultLogStateOnExit restore;
  std::vector<Record> records;
  setLogSink(recordingSink(records));
  const std::string with_nul("a\0b", 3);
  log(LogLevel::kInfo, "");
  log(LogLevel::kInfo, with_nul);
  log(LogLevel::kInfo, std::string(10000, 'x'));
  ASSERT_EQ(records.size(), 3U);
  EXPECT_EQ(records[0].message, "");
  EXPECT_EQ(records[1].message, with_nul);
  EXPECT_EQ(records[2].message.size(), 10000U);
}

TEST(Log, ThrowingSinkDoesNotPropagate) {
  DefaultLogStateOnExit restore;
  static_assert(noexcept(log(LogLevel::kInfo, "")), "log must be noexcept");
  int calls = 0;
  setLogSink([&calls](LogLevel, std::string_view) {
    ++calls;
    throw std::runtime_error("sink failure");
  });
  bool returned = false;
  EXPECT_NO_THROW({
    log(LogLevel::kError, "first");
    returned = true;
  });
  EXPECT_TRUE(returned);
  setLogSink([&calls](LogLevel, std::string_view) {
    ++calls;
    throw 42;  // Not even a std::exception.
  });
  EXPECT_NO_THROW(log(LogLevel::kError, "second"));
  EXPECT_EQ(calls, 2) << "the sink was called";

  // Logging still works after a sink threw (no lock left held, state intact).
  std::vector<Record> records;
  setLogSink(recordingSink(records));
  log(LogLevel::kInfo, "after");
  ASSERT_EQ(records.size(), 1U);
  EXPECT_EQ(records[0].message, "after");
}

TEST(Log, SetLogSinkReturnsThePreviousSink) {
  DefaultLogStateOnExit restore;
  std::vector<Record> first_records;
  std::vector<Record> second_records;
  const LogSink before = setLogSink(recordingSink(first_records));
  EXPECT_FALSE(static_cast<bool>(before));

  const LogSink first = setLogSink(recordingSink(second_records));
  ASSERT_TRUE(static_cast<bool>(first));
  first(LogLevel::kWarning, "via first");  // The returned sink is the first one installed.
  ASSERT_EQ(first_records.size(), 1U);
  EXPECT_EQ(first_records[0].message, "via first");
  EXPECT_TRUE(second_records.empty());

  log(LogLevel::kInfo, "to second");
  ASSERT_EQ(second_records.size(), 1U);
  EXPECT_EQ(first_records.size(), 1U);

  const LogSink second = setLogSink(LogSink{});
  ASSERT_TRUE(static_cast<bool>(second));
  second(LogLevel::kInfo, "via second");
  EXPECT_EQ(second_records.size(), 2U);

  log(LogLevel::kError, "silent again");
  EXPECT_EQ(first_records.size(), 1U);
  EXPECT_EQ(second_records.size(), 2U);
}

TEST(Log, ToStringLevels) {
  EXPECT_EQ(toString(LogLevel::kDebug), "debug");
  EXPECT_EQ(toString(LogLevel::kInfo), "info");
  EXPECT_EQ(toString(LogLevel::kWarning), "warning");
  EXPECT_EQ(toString(LogLevel::kError), "error");
}

TEST(Log, StderrSinkFormatsLines) {
  DefaultLogStateOnExit restore;
  const LogSink sink = makeStderrLogSink();
  ASSERT_TRUE(static_cast<bool>(sink));
  ::testing::internal::CaptureStderr();
  sink(LogLevel::kWarning, "disk almost full");
  setLogSink(sink);
  log(LogLevel::kError, "via log");
  log(LogLevel::kDebug, "dropped");
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "[engram warning] disk almost full\n[engram error] via log\n");
}

}  // namespace
}  // namespace engram
