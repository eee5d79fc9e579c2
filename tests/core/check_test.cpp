// Unit tests of engram/core/check.hpp: ENGRAM_CHECK and the replaceable failure handler.
#include "engram/core/check.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <string>
#include <utility>

#include "engram/core/errors.hpp"
#include "engram/core/transform.hpp"

namespace engram {
namespace {

// What a custom handler saw, thrown as a non-library exception type.
struct CustomFailure {
  std::string expression;
  std::string file;
  int line = 0;
  std::string message;
};

void throwCustomFailure(const char* expression, const char* file, int line, const std::string& message) {
  throw CustomFailure{expression, file, line, message};
}

// Installs a handler for the scope of a test and restores the previous one, even on failure.
class ScopedHandler {
 public:
  explicit ScopedHandler(CheckFailureHandler handler) : previous_(setCheckFailureHandler(std::move(handler))) {}
  ~ScopedHandler() { setCheckFailureHandler(std::move(previous_)); }
  ScopedHandler(const ScopedHandler&) = delete;
  ScopedHandler& operator=(const ScopedHandler&) = delete;

 private:
  CheckFailureHandler previous_;
};

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

void checkPositive(int value) { ENGRAM_CHECK(value > 0, "value = ", value); }

TEST(Check, PassesSilentlyWhenTrue) {
  EXPECT_NO_THROW(ENGRAM_CHECK(1 + 1 == 2, "arithmetic"));
  EXPECT_NO_THROW(checkPositive(5));
  // Also with a handler installed: it must not be called.
  int calls = 0;
  ScopedHandler handler([&calls](const char*, const char*, int, const std::string&) {
    ++calls;
    throw CustomFailure{};
  });
  EXPECT_NO_THROW(checkPositive(1));
  EXPECT_EQ(calls, 0);
}

TEST(Check, ThrowsLogicErrorWithLocationExpressionAndMessage) {
  const int value = 3;
  const int line = __LINE__ + 2;
  try {
    ENGRAM_CHECK(value > 10, "value = ", value, ", limit = ", 10);
    FAIL() << "ENGRAM_CHECK(false) did not throw";
  } catch (const LogicError& error) {
    const std::string what = error.what();
    EXPECT_TRUE(contains(what, __FILE__)) << what;
    EXPECT_TRUE(contains(what, "check_test.cpp:" + std::to_string(line))) << what;
    EXPECT_TRUE(contains(what, "value > 10")) << what;
    EXPECT_TRUE(contains(what, "value = 3, limit = 10")) << what;
  }
}

TEST(Check, LogicErrorIsAStdLogicError) {
  EXPECT_THROW(checkPositive(0), LogicError);
  EXPECT_THROW(checkPositive(-1), std::logic_error);
}

TEST(Check, DefaultHandlerIsEmpty) {
  const CheckFailureHandler previous = setCheckFailureHandler(throwCustomFailure);
  const CheckFailureHandler mine = setCheckFailureHandler(previous);
  EXPECT_FALSE(static_cast<bool>(previous)) << "the default is the empty handler";
  EXPECT_TRUE(static_cast<bool>(mine)) << "setCheckFailureHandler returns the installed handler";
}

TEST(Check, CustomHandlerReceivesExpressionFileLineAndMessage) {
  ScopedHandler handler(throwCustomFailure);
  const double ratio = 1.5;
  const int line = __LINE__ + 2;
  try {
    ENGRAM_CHECK(ratio < 1.0, "ratio = ", ratio);
    FAIL() << "the handler did not throw";
  } catch (const CustomFailure& failure) {
    EXPECT_EQ(failure.expression, "ratio < 1.0");
    EXPECT_EQ(failure.file, __FILE__);
    EXPECT_EQ(failure.line, line);
    EXPECT_EQ(failure.message, "ratio = 1.5");
  } catch (const LogicError& error) {
    FAIL() << "the default handler ran instead of the custom one: " << error.what();
  }
}

TEST(Check, RestoringTheDefaultThrowsLogicErrorAgain) {
  const CheckFailureHandler original = setCheckFailureHandler(throwCustomFailure);
  EXPECT_THROW(checkPositive(0), CustomFailure);
  const CheckFailureHandler replaced = setCheckFailureHandler(CheckFailureHandler{});
  EXPECT_TRUE(static_cast<bool>(replaced));
  EXPECT_THROW(checkPositive(0), LogicError);
  setCheckFailureHandler(original);
  EXPECT_THROW(checkPositive(0), LogicError);
}

TEST(Check, LibraryChecksUseTheHandler) {
  // A check inside the library (makeTransformFromQuaternion's norm check) reaches the handler.
  ScopedHandler handler(throwCustomFailure);
  try {
    makeTransformFromQuaternion(0, 0, 0, 0, 0, 0, 0);
    FAIL() << "the handler did not throw";
  } catch (const CustomFailure& failure) {
    EXPECT_TRUE(contains(failure.file, "transform.cpp")) << failure.file;
    EXPECT_GT(failure.line, 0);
    EXPECT_TRUE(contains(failure.message, "quaternion norm")) << failure.message;
  }
}

TEST(Check, EvaluatesTheConditionExactlyOnce) {
  int evaluations = 0;
  const auto passing = [&evaluations] {
    ++evaluations;
    return true;
  };
  const auto failing = [&evaluations] {
    ++evaluations;
    return false;
  };
  ENGRAM_CHECK(passing(), "passing");
  EXPECT_EQ(evaluations, 1);
  EXPECT_THROW(ENGRAM_CHECK(failing(), "failing"), LogicError);
  EXPECT_EQ(evaluations, 2);
  int counter = 0;
  EXPECT_THROW(ENGRAM_CHECK(++counter > 5, "counter = ", counter), LogicError);
  EXPECT_EQ(counter, 1);
}

TEST(Check, WorksInAnUnbracedIfElse) {
  const auto run = [](bool take_first_branch) {
    int branch = 0;
    if (take_first_branch)
      ENGRAM_CHECK(true, "first");
    else
      ENGRAM_CHECK(false, "second");
    branch = 1;
    return branch;
  };
  EXPECT_EQ(run(true), 1);
  EXPECT_THROW(run(false), LogicError);

  // The else must bind to the outer if, not to the macro's own if.
  int taken = 0;
  const bool outer = false;
  if (outer)
    ENGRAM_CHECK(false, "never evaluated");
  else
    taken = 2;
  EXPECT_EQ(taken, 2);
}

TEST(Check, MessagePartsAreConcatenated) {
  ScopedHandler handler(throwCustomFailure);
  try {
    ENGRAM_CHECK(false, "a = ", 1, ", b = ", 2.5, ", c = ", std::string("text"), ", d = ", 'x');
    FAIL() << "the handler did not throw";
  } catch (const CustomFailure& failure) {
    EXPECT_EQ(failure.message, "a = 1, b = 2.5, c = text, d = x");
    EXPECT_EQ(failure.expression, "false");
  }
}

TEST(CheckDeathTest, HandlerThatReturnsAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  // Continuing past a failed check is not allowed: checkFailed aborts instead.
  EXPECT_EXIT(
      {
        setCheckFailureHandler([](const char*, const char*, int, const std::string&) {});
        checkPositive(0);
      },
      ::testing::KilledBySignal(SIGABRT), "");
}

}  // namespace
}  // namespace engram
