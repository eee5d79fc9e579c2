#include "engram/io/loop_closure_ground_truth.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "mutation.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

constexpr const char* kSamplesGroundTruth = "lcd/rtabmap_samples/samples_GT.bmp";

/// A size x size matrix with 255 at each (query, match) of `loops`.
cv::Mat makeMatrix(int size, const std::vector<std::pair<int, int>>& loops) {
  cv::Mat matrix = cv::Mat::zeros(size, size, CV_8UC1);
  for (const auto& [query, match] : loops) matrix.at<std::uint8_t>(query, match) = 255;
  return matrix;
}

bool sameLoops(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && cv::countNonZero((a != 0) != (b != 0)) == 0;
}

template <typename Exception>
std::string messageOf(const std::string& path) {
  try {
    readLoopClosureGroundTruth(path);
  } catch (const Exception& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected an exception for " << path;
  return {};
}

// --- in memory -------------------------------------------------------------------------------

TEST(LoopClosureGroundTruth, QueriesOnASmallMatrix) {
  const LoopClosureGroundTruth ground_truth(makeMatrix(5, {{3, 0}, {4, 0}, {4, 2}}));
  EXPECT_EQ(ground_truth.frameCount(), 5U);
  EXPECT_TRUE(ground_truth.isLoopClosure(3, 0));
  EXPECT_FALSE(ground_truth.isLoopClosure(0, 3));
  EXPECT_FALSE(ground_truth.hasLoopClosure(2));
  EXPECT_TRUE(ground_truth.hasLoopClosure(4));
  EXPECT_EQ(ground_truth.matchesOf(4), (std::vector<std::size_t>{0, 2}));
  EXPECT_TRUE(ground_truth.matchesOf(1).empty());
  EXPECT_EQ(ground_truth.framesWithLoopClosure(), 2U);
}

TEST(LoopClosureGroundTruth, DefaultIsEmpty) {
  const LoopClosureGroundTruth ground_truth;
  EXPECT_EQ(ground_truth.frameCount(), 0U);
  EXPECT_EQ(ground_truth.framesWithLoopClosure(), 0U);
}

TEST(LoopClosureGroundTruth, ConstructorRejectsWrongTypesAndShapes) {
  EXPECT_THROW(LoopClosureGroundTruth(cv::Mat::zeros(4, 4, CV_16UC1)), DataError);
  EXPECT_THROW(LoopClosureGroundTruth(cv::Mat::zeros(4, 4, CV_8UC3)), DataError);
  EXPECT_THROW(LoopClosureGroundTruth(cv::Mat::zeros(4, 4, CV_32FC1)), DataError);
  try {
    const LoopClosureGroundTruth ground_truth(cv::Mat::zeros(4, 5, CV_8UC1));
    FAIL() << "expected DataError";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("5x4"), std::string::npos) << error.what();
  }
}

TEST(LoopClosureGroundTruth, OutOfRangeFramesAreLogicErrors) {
  const LoopClosureGroundTruth ground_truth(makeMatrix(3, {{2, 0}}));
  EXPECT_THROW(ground_truth.isLoopClosure(3, 0), LogicError);
  EXPECT_THROW(ground_truth.isLoopClosure(0, 3), LogicError);
  EXPECT_THROW(ground_truth.hasLoopClosure(3), LogicError);
  EXPECT_THROW(ground_truth.matchesOf(3), LogicError);
}

// --- the real ground truth -------------------------------------------------------------------

TEST(LoopClosureGroundTruthFile, SamplesGroundTruthHas44FramesWithLoopsBelowTheDiagonal) {
  ENGRAM_REQUIRE_DATA(path, kSamplesGroundTruth);
  const LoopClosureGroundTruth ground_truth = readLoopClosureGroundTruth(path.string());
  ASSERT_EQ(ground_truth.frameCount(), 84U);
  EXPECT_EQ(ground_truth.matrix().type(), CV_8UC1);
  EXPECT_EQ(ground_truth.framesWithLoopClosure(), 44U);
  for (std::size_t query = 0; query < 84; ++query) {
    // Rows 41..84 (1-based), i.e. 40..83 0-based, are the ones with a loop closure.
    EXPECT_EQ(ground_truth.hasLoopClosure(query), query >= 40) << "frame " << query + 1;
    const std::vector<std::size_t> matches = ground_truth.matchesOf(query);
    for (std::size_t match : matches) {
      EXPECT_LT(match, query) << "entry above the diagonal at " << query << ", " << match;
      EXPECT_TRUE(ground_truth.isLoopClosure(query, match));
    }
    EXPECT_EQ(matches.empty(), !ground_truth.hasLoopClosure(query));
  }
}

TEST(LoopClosureGroundTruthFile, SamplesGroundTruthWritesAndReadsBackExactly) {
  ENGRAM_REQUIRE_DATA(path, kSamplesGroundTruth);
  const LoopClosureGroundTruth original = readLoopClosureGroundTruth(path.string());
  testing::TemporaryDirectory folder;
  for (const char* name : {"gt.png", "gt.bmp", "gt.pgm"}) {
    writeLoopClosureGroundTruth(original, folder.file(name));
    const LoopClosureGroundTruth copy = readLoopClosureGroundTruth(folder.file(name));
    EXPECT_TRUE(sameLoops(copy.matrix(), original.matrix())) << name;
    EXPECT_EQ(copy.framesWithLoopClosure(), 44U) << name;
    // The file holds 0 / 255 only.
    const cv::Mat written = cv::imread(folder.file(name), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(cv::countNonZero(written != 0), cv::countNonZero(written == 255)) << name;
  }
}

// --- files of the wrong kind -----------------------------------------------------------------

TEST(LoopClosureGroundTruthFile, EqualChannelColourImageIsAccepted) {
  testing::TemporaryDirectory folder;
  const cv::Mat grey = makeMatrix(6, {{5, 1}, {4, 0}});
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{grey, grey, grey}, colour);
  ASSERT_TRUE(cv::imwrite(folder.file("colour.png"), colour));
  const LoopClosureGroundTruth ground_truth = readLoopClosureGroundTruth(folder.file("colour.png"));
  EXPECT_EQ(ground_truth.matrix().type(), CV_8UC1);
  EXPECT_TRUE(sameLoops(ground_truth.matrix(), grey));
}

TEST(LoopClosureGroundTruthFile, WrongImageTypesAreDataErrorsNamingFileAndType) {
  testing::TemporaryDirectory folder;
  const std::string deep = folder.file("deep.png");
  ASSERT_TRUE(cv::imwrite(deep, cv::Mat(6, 6, CV_16UC1, cv::Scalar(1000))));
  std::string message = messageOf<DataError>(deep);
  EXPECT_NE(message.find(deep), std::string::npos) << message;
  EXPECT_NE(message.find("wrong image type"), std::string::npos) << message;
  EXPECT_NE(message.find("CV_16UC1"), std::string::npos) << message;

  const std::string unequal = folder.file("unequal.png");
  ASSERT_TRUE(cv::imwrite(unequal, cv::Mat(6, 6, CV_8UC3, cv::Scalar(0, 255, 0))));
  message = messageOf<DataError>(unequal);
  EXPECT_NE(message.find("unequal.png"), std::string::npos) << message;
  EXPECT_NE(message.find("wrong image type"), std::string::npos) << message;

  const std::string alpha = folder.file("alpha.png");
  ASSERT_TRUE(cv::imwrite(alpha, cv::Mat(6, 6, CV_8UC4, cv::Scalar(9, 9, 9, 255))));
  EXPECT_NE(messageOf<DataError>(alpha).find("wrong image type"), std::string::npos);

  const std::string floating = folder.file("float.tiff");
  if (cv::imwrite(floating, cv::Mat(6, 6, CV_32FC1, cv::Scalar(0.5)))) {
    EXPECT_NE(messageOf<DataError>(floating).find("CV_32FC1"), std::string::npos);
  }
}

TEST(LoopClosureGroundTruthFile, NonSquareImageIsADataErrorNamingTheSize) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("wide.png");
  ASSERT_TRUE(cv::imwrite(path, cv::Mat::zeros(10, 12, CV_8UC1)));
  const std::string message = messageOf<DataError>(path);
  EXPECT_NE(message.find("wide.png"), std::string::npos) << message;
  EXPECT_NE(message.find("12x10"), std::string::npos) << message;
}

TEST(LoopClosureGroundTruthFile, MissingOrUndecodableFileIsAnIoError) {
  testing::TemporaryDirectory folder;
  const std::string missing = folder.file("missing.png");
  EXPECT_NE(messageOf<IoError>(missing).find(missing), std::string::npos);
  const std::string garbage = folder.file("garbage.bmp");
  std::ofstream(garbage, std::ios::binary) << "BM but not really a bitmap";
  EXPECT_NE(messageOf<IoError>(garbage).find(garbage), std::string::npos);
}

TEST(LoopClosureGroundTruthFile, WriteErrors) {
  testing::TemporaryDirectory folder;
  EXPECT_THROW(writeLoopClosureGroundTruth(LoopClosureGroundTruth(), folder.file("empty.png")),
               DataError);
  const LoopClosureGroundTruth ground_truth(makeMatrix(3, {{2, 1}}));
  EXPECT_THROW(writeLoopClosureGroundTruth(ground_truth, folder.file("no/such/folder/gt.png")),
               IoError);
  EXPECT_THROW(writeLoopClosureGroundTruth(ground_truth, folder.file("gt.unknown_extension")),
               IoError);
}

TEST(LoopClosureGroundTruthFile, MutatedCopiesEitherReadOrThrowEngramErrors) {
  ENGRAM_REQUIRE_DATA(path, kSamplesGroundTruth);
  testing::TemporaryDirectory folder;
  const auto copies = testing::writeMutatedCopies(path, folder.path(), 10, 12, 77U);
  ASSERT_EQ(copies.size(), 20U);
  for (const auto& copy : copies) {
    try {
      const LoopClosureGroundTruth ground_truth = readLoopClosureGroundTruth(copy.string());
      EXPECT_EQ(ground_truth.matrix().rows, ground_truth.matrix().cols) << copy;
    } catch (const Error&) {
      // Allowed: a typed error naming the file.
    } catch (const std::exception& error) {
      ADD_FAILURE() << copy << ": non-engram exception: " << error.what();
    } catch (...) {
      ADD_FAILURE() << copy << ": unknown exception";
    }
  }
}

}  // namespace
}  // namespace engram::io
