#include "text_fields.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "engram/core/errors.hpp"

namespace engram::io {
namespace {

const std::string kPath = "some/file.txt";

std::string messageOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const ParseError& error) {
    EXPECT_EQ(error.path(), kPath);
    return error.what();
  }
  ADD_FAILURE() << "no ParseError";
  return {};
}

TEST(TextFields, SplitsOnSpacesAndTabs) {
  const TextFields fields(" TAG\t1  2.5 \t", kPath, 3);
  ASSERT_EQ(fields.size(), 3U);
  EXPECT_EQ(fields[0], "TAG");
  EXPECT_EQ(fields.integer(1, "TAG"), 1);
  EXPECT_DOUBLE_EQ(fields.finiteDouble(2, "TAG"), 2.5);
}

TEST(TextFields, ErrorsNameFileLineRecordAndField) {
  const TextFields fields("TAG 1 x nan inf 1e999", kPath, 7);
  EXPECT_EQ(messageOf([&] { fields.finiteDouble(2, "TAG"); }),
            "some/file.txt:7: TAG: field 3 'x' is not a number");
  EXPECT_EQ(messageOf([&] { fields.finiteDouble(3, "TAG"); }),
            "some/file.txt:7: TAG: field 4 'nan' is not finite");
  EXPECT_EQ(messageOf([&] { fields.finiteDouble(4, "TAG"); }),
            "some/file.txt:7: TAG: field 5 'inf' is not finite");
  EXPECT_EQ(messageOf([&] { fields.anyDouble(5, "TAG"); }),
            "some/file.txt:7: TAG: field 6 '1e999' is out of range");
  EXPECT_EQ(messageOf([&] { fields.integer(9, "TAG"); }), "some/file.txt:7: TAG: field 10 is missing");
  EXPECT_EQ(messageOf([&] { fields.requireCount(4, "TAG"); }),
            "some/file.txt:7: TAG: expected 4 fields, found 6");
  EXPECT_EQ(messageOf([&] { fields.requireAtLeast(8, "TAG"); }),
            "some/file.txt:7: TAG: expected at least 8 fields, found 6");
}

TEST(TextFields, AnyDoubleAcceptsInfinityAndNan) {
  const TextFields fields("inf nan", kPath, 1);
  EXPECT_TRUE(std::isinf(fields.anyDouble(0, "X")));
  EXPECT_TRUE(std::isnan(fields.anyDouble(1, "X")));
}

TEST(TextFields, IntegersRejectFractionsAndOverflow) {
  const TextFields fields("1.5 99999999999999999999999 -12", kPath, 2);
  EXPECT_THROW(fields.integer(0, "X"), ParseError);
  EXPECT_THROW(fields.integer(1, "X"), ParseError);
  EXPECT_EQ(fields.integer(2, "X"), -12);
}

TEST(TextFields, BlankAndCommentLines) {
  EXPECT_TRUE(isBlankOrComment(""));
  EXPECT_TRUE(isBlankOrComment("  \t\r"));
  EXPECT_TRUE(isBlankOrComment("  # comment"));
  EXPECT_FALSE(isBlankOrComment(" VERTEX2 0 0 0 0"));
}

}  // namespace
}  // namespace engram::io
