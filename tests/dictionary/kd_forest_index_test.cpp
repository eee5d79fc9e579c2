// Tests of the seeded randomized kd-forest (src/dictionary/kd_forest_index.hpp): the trees
// themselves (not the exhaustive shortcut) against brute force, approximate accuracy, and
// reproducibility.
#include "kd_forest_index.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include <opencv2/core.hpp>

namespace engram::dictionary {
namespace {

// A search that may examine every point walks the trees until the bounds prove the result:
// with a valid lower bound per branch it is exact, whatever the tree shapes.
constexpr int kUnboundedChecks = 1 << 30;

cv::Mat randomRows(std::mt19937& random, const DescriptorFormat& format, int rows) {
  cv::Mat matrix(rows, format.length, format.cvType());
  cv::RNG stream(random());
  stream.fill(matrix, cv::RNG::UNIFORM, 0, format.binary ? 256 : 1);
  return matrix;
}

// Rows near a few centres, as descriptors of repeated scene structure are.
cv::Mat clusteredBinaryRows(std::mt19937& random, int rows, int clusters) {
  const DescriptorFormat format{true, 32};
  const cv::Mat centres = randomRows(random, format, clusters);
  cv::Mat matrix(rows, 32, CV_8UC1);
  std::uniform_int_distribution<int> pick(0, clusters - 1);
  std::uniform_int_distribution<int> bit(0, 255);
  for (int r = 0; r < rows; ++r) {
    centres.row(pick(random)).copyTo(matrix.row(r));
    for (int flip = 0; flip < 12; ++flip) {
      const int position = bit(random);
      matrix.at<unsigned char>(r, position / 8) ^= static_cast<unsigned char>(1U << (position % 8));
    }
  }
  return matrix;
}

std::vector<WordId> idsFrom(WordId first, int count) {
  std::vector<WordId> ids;
  for (int i = 0; i < count; ++i) ids.push_back(first + i);
  return ids;
}

class KdForestFormats : public ::testing::TestWithParam<DescriptorFormat> {};

TEST_P(KdForestFormats, TreesGiveTheExactAnswerWhenAllowedToCheckEverything) {
  const DescriptorFormat format = GetParam();
  std::mt19937 random(11);
  auto forest = makeKdForestIndex(format, 4, kUnboundedChecks, 2.0);
  auto exact = makeKdForestIndex(format, 4, 0, 2.0);  // exhaustive scan
  WordId next = 1;
  std::vector<WordId> live;
  for (int batch = 0; batch < 12; ++batch) {
    const cv::Mat rows = randomRows(random, format, 150);  // inserts split leaves and rebuild
    const std::vector<WordId> ids = idsFrom(next, rows.rows);
    next += rows.rows;
    forest->addAll(ids, rows);
    exact->addAll(ids, rows);
    live.insert(live.end(), ids.begin(), ids.end());
    for (int removal = 0; removal < 40; ++removal) {
      const std::size_t index = std::uniform_int_distribution<std::size_t>(0, live.size() - 1)(random);
      EXPECT_TRUE(forest->remove(live[index]));
      EXPECT_TRUE(exact->remove(live[index]));
      live.erase(live.begin() + static_cast<std::ptrdiff_t>(index));
    }
  }
  EXPECT_GT(forest->rebuildCount(), 2U);
  ASSERT_EQ(forest->size(), live.size());
  const cv::Mat queries = randomRows(random, format, 100);
  for (int q = 0; q < queries.rows; ++q) {
    EXPECT_EQ(forest->knn(queries.row(q), 2), exact->knn(queries.row(q), 2)) << "query " << q;
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, KdForestFormats,
                         ::testing::Values(DescriptorFormat{true, 32}, DescriptorFormat{false, 16}));

// Queries whose approximate nearest word is within 4 bits of the true nearest distance.
int nearHits(int checks) {
  std::mt19937 random(5);
  const cv::Mat words = clusteredBinaryRows(random, 5000, 400);
  auto forest = makeKdForestIndex(DescriptorFormat{true, 32}, 4, checks, 2.0);
  auto exact = makeKdForestIndex(DescriptorFormat{true, 32}, 4, 0, 2.0);
  forest->addAll(idsFrom(1, words.rows), words);
  exact->addAll(idsFrom(1, words.rows), words);
  const cv::Mat queries = clusteredBinaryRows(random, 300, 400);
  int hits = 0;
  for (int q = 0; q < queries.rows; ++q) {
    const double true_distance = exact->knn(queries.row(q), 1).at(0).second;
    const double found_distance = forest->knn(queries.row(q), 1).at(0).second;
    EXPECT_GE(found_distance, true_distance);
    hits += found_distance <= true_distance + 4.0 ? 1 : 0;
  }
  return hits;
}

TEST(KdForest, MoreChecksApproachTheExactSearch) {
  // Dense clusters of 256-bit rows are hard for trees over single bits: the default 128 checks
  // land near the true nearest word for about half of the queries here, 2048 for nearly all.
  const int default_hits = nearHits(128);
  const int many_hits = nearHits(2048);
  std::cout << default_hits << " (128 checks) and " << many_hits << " (2048 checks) of 300\n";
  EXPECT_GT(default_hits, 100);
  EXPECT_GE(many_hits, 270);
  EXPECT_GT(many_hits, default_hits);
}

TEST(KdForest, SameInsertionsGiveTheSameApproximateResults) {
  const auto run = [] {
    std::mt19937 random(3);
    auto forest = makeKdForestIndex(DescriptorFormat{true, 32}, 4, 16, 2.0);
    WordId next = 1;
    for (int batch = 0; batch < 6; ++batch) {
      const cv::Mat rows = clusteredBinaryRows(random, 300, 50);
      forest->addAll(idsFrom(next, rows.rows), rows);
      next += rows.rows;
    }
    std::vector<std::vector<Neighbor>> results;
    const cv::Mat queries = clusteredBinaryRows(random, 50, 50);
    for (int q = 0; q < queries.rows; ++q) results.push_back(forest->knn(queries.row(q), 2));
    return results;
  };
  EXPECT_EQ(run(), run());
}

TEST(KdForest, RemovedWordsAreNeverReturned) {
  std::mt19937 random(9);
  auto forest = makeKdForestIndex(DescriptorFormat{true, 32}, 4, 128, 2.0);
  const cv::Mat rows = randomRows(random, DescriptorFormat{true, 32}, 64);
  forest->addAll(idsFrom(1, rows.rows), rows);
  for (WordId id = 1; id <= 32; ++id) ASSERT_TRUE(forest->remove(id));
  EXPECT_FALSE(forest->remove(1));
  for (int q = 0; q < rows.rows; ++q) {
    for (const Neighbor& neighbor : forest->knn(rows.row(q), 5)) EXPECT_GT(neighbor.first, 32);
  }
}

}  // namespace
}  // namespace engram::dictionary

namespace engram::dictionary {
namespace {

TEST(KdForest, AdjacentFloatValuesDoNotSplitForever) {
  // Every dimension: 16 values 1.0f and one just above; the mean rounds to 1.0f, so a split at
  // it would put every point on one side.
  const DescriptorFormat format{false, 4};
  cv::Mat rows(17, 4, CV_32FC1, cv::Scalar(1.0F));
  rows.row(16).setTo(cv::Scalar(std::nextafter(1.0F, 2.0F)));
  auto forest = makeKdForestIndex(format, 4, 32, 2.0);
  forest->addAll(idsFrom(1, rows.rows), rows);
  EXPECT_EQ(forest->size(), 17U);
  EXPECT_EQ(forest->knn(rows.row(16), 1).at(0).first, 17);
}

}  // namespace
}  // namespace engram::dictionary
