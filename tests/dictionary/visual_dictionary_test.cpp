// Tests of VisualDictionary: NNDR quantisation, new words of one image, references,
// removal of unreferenced words, format checks, options.
#include "engram/dictionary/visual_dictionary.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <ostream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"

namespace engram::dictionary {

// Found by argument-dependent lookup when gtest prints a parameter.
void PrintTo(NearestNeighborStrategy strategy, std::ostream* stream) {
  *stream << toString(strategy);
}

namespace {

std::string strategyName(const ::testing::TestParamInfo<NearestNeighborStrategy>& info) {
  return std::string(toString(info.param));
}

constexpr int kBytes = 32;

DictionaryOptions optionsFor(NearestNeighborStrategy strategy, double nndr_ratio = 0.8) {
  DictionaryOptions options;
  options.strategy = strategy;
  options.nndr_ratio = nndr_ratio;
  return options;
}

// Float rows of 4 values.
cv::Mat floatRows(const std::vector<std::vector<float>>& rows) {
  cv::Mat descriptors(static_cast<int>(rows.size()), 4, CV_32FC1, cv::Scalar(0));
  for (std::size_t row = 0; row < rows.size(); ++row) {
    for (std::size_t column = 0; column < rows[row].size(); ++column) {
      descriptors.at<float>(static_cast<int>(row), static_cast<int>(column)) = rows[row][column];
    }
  }
  return descriptors;
}

// Binary rows of kBytes bytes, each with the listed bits set.
cv::Mat binaryRows(const std::vector<std::vector<int>>& set_bits) {
  cv::Mat descriptors(static_cast<int>(set_bits.size()), kBytes, CV_8UC1, cv::Scalar(0));
  for (std::size_t row = 0; row < set_bits.size(); ++row) {
    for (int bit : set_bits[row]) {
      descriptors.at<unsigned char>(static_cast<int>(row), bit / 8) |=
          static_cast<unsigned char>(1U << (bit % 8));
    }
  }
  return descriptors;
}

std::vector<int> bitRange(int first, int last) {
  std::vector<int> bits;
  for (int bit = first; bit <= last; ++bit) bits.push_back(bit);
  return bits;
}

// Uniform random rows: bytes in [0, 255] or floats in [0, 1), from a stream seeded by `rng`.
cv::Mat randomMatrix(std::mt19937& rng, int rows, int columns, int type) {
  cv::Mat descriptors(rows, columns, type);
  cv::RNG stream(rng());
  stream.fill(descriptors, cv::RNG::UNIFORM, 0, type == CV_8UC1 ? 256 : 1);
  return descriptors;
}

cv::Mat randomBinary(std::mt19937& rng, int rows) {
  return randomMatrix(rng, rows, kBytes, CV_8UC1);
}

cv::Mat randomFloat(std::mt19937& rng, int rows, int dimension) {
  return randomMatrix(rng, rows, dimension, CV_32FC1);
}

std::vector<WordId> ids(std::initializer_list<WordId> values) {
  return std::vector<WordId>(values);
}

// NNDR and in-image matching with the exact strategies (a kd-tree with 2-3 words finds the
// true neighbours; LSH may miss the second one, see the LSH tests).
class ExactNndr : public ::testing::TestWithParam<NearestNeighborStrategy> {};

TEST_P(ExactNndr, FloatAcceptsAClearlyNearerWord) {
  VisualDictionary dictionary(optionsFor(GetParam()));
  // A = 0 and B = (4, 1): the second has one candidate only, so both are words.
  EXPECT_EQ(dictionary.quantize(floatRows({{0, 0}, {4, 1}})), ids({1, 2}));
  // Squared distances 0.25 and 13.25.
  EXPECT_EQ(dictionary.quantize(floatRows({{0.5F, 0}})), ids({1}));
  EXPECT_EQ(dictionary.size(), 2U);
}

TEST_P(ExactNndr, FloatRejectsAnEquidistantDescriptor) {
  VisualDictionary dictionary(optionsFor(GetParam()));
  dictionary.quantize(floatRows({{0, 0}, {4, 1}}));
  // The midpoint: squared distance 4.25 to both words.
  EXPECT_EQ(dictionary.quantize(floatRows({{2, 0.5F}})), ids({3}));
  EXPECT_EQ(dictionary.size(), 3U);
}

TEST_P(ExactNndr, FloatAcceptsExactlyAtTheRatio) {
  // (2, 0): squared distances 4 and 5, and 4 <= 0.8 * 5 holds with equality.
  VisualDictionary at_ratio(optionsFor(GetParam(), 0.8));
  at_ratio.quantize(floatRows({{0, 0}, {4, 1}}));
  EXPECT_EQ(at_ratio.quantize(floatRows({{2, 0}})), ids({1}));
  VisualDictionary below_ratio(optionsFor(GetParam(), 0.79));
  below_ratio.quantize(floatRows({{0, 0}, {4, 1}}));
  EXPECT_EQ(below_ratio.quantize(floatRows({{2, 0}})), ids({3}));
}

TEST_P(ExactNndr, BinaryUsesHammingDistances) {
  // A = no bit, B = bits 0..8 (9 bits), C = bits 0..7 (8 bits).
  VisualDictionary clear(optionsFor(GetParam()));
  clear.quantize(binaryRows({{}, bitRange(0, 8)}));
  EXPECT_EQ(clear.quantize(binaryRows({{0}})), ids({1}));  // distances 1 and 8
  // Bits 0..3: distances 4 and 5, accepted at 0.8 (4 <= 4), rejected at 0.79.
  EXPECT_EQ(clear.quantize(binaryRows({bitRange(0, 3)})), ids({1}));
  VisualDictionary strict(optionsFor(GetParam(), 0.79));
  strict.quantize(binaryRows({{}, bitRange(0, 8)}));
  EXPECT_EQ(strict.quantize(binaryRows({bitRange(0, 3)})), ids({3}));
  // Bits 0..3 are at distance 4 of both A and C.
  VisualDictionary equidistant(optionsFor(GetParam()));
  equidistant.quantize(binaryRows({{}, bitRange(0, 7)}));
  EXPECT_EQ(equidistant.quantize(binaryRows({bitRange(0, 3)})), ids({3}));
}

TEST_P(ExactNndr, NewWordsOfOneImageAreMatchedAgainstEachOther) {
  const std::vector<int> far = bitRange(0, 200);
  const std::vector<int> near = {250};
  // In one call: the second copy of `near` has the first copy (a word of this call, not yet
  // in the index) at distance 0 and `far` as second candidate.
  VisualDictionary one_call(optionsFor(GetParam()));
  EXPECT_EQ(one_call.quantize(binaryRows({far, near, near})), ids({1, 2, 2}));
  EXPECT_EQ(one_call.size(), 2U);
  // The far word already in the index gives the second candidate.
  VisualDictionary two_calls(optionsFor(GetParam()));
  EXPECT_EQ(two_calls.quantize(binaryRows({far})), ids({1}));
  EXPECT_EQ(two_calls.quantize(binaryRows({near, near})), ids({2, 2}));
  EXPECT_EQ(two_calls.nearest(binaryRows({near}), 5).size(), 2U);
}

TEST_P(ExactNndr, ASingleCandidateMakesANewWord) {
  VisualDictionary dictionary(optionsFor(GetParam()));
  EXPECT_EQ(dictionary.quantize(binaryRows({{3}, {3}})), ids({1, 2}));
  EXPECT_EQ(dictionary.size(), 2U);
  // Two identical words at distance 0: 0 <= 0.8 * 0 accepts, the smaller id first.
  EXPECT_EQ(dictionary.quantize(binaryRows({{3}})), ids({1}));
}

INSTANTIATE_TEST_SUITE_P(Strategies, ExactNndr,
                         ::testing::Values(NearestNeighborStrategy::kKdTree,
                                           NearestNeighborStrategy::kBruteForce),
                         strategyName);

// Descriptors of `images` images, each a noisy copy of the same 40 cluster centres.
std::vector<cv::Mat> clusteredImages(int images) {
  std::mt19937 rng(21);
  const cv::Mat centres = randomBinary(rng, 40);
  std::uniform_int_distribution<int> bit(0, 8 * kBytes - 1);
  std::vector<cv::Mat> result;
  for (int image = 0; image < images; ++image) {
    cv::Mat descriptors = centres.clone();
    for (int row = 0; row < descriptors.rows; ++row) {
      for (int flip = 0; flip < 4; ++flip) {
        const int position = bit(rng);
        descriptors.at<unsigned char>(row, position / 8) ^=
            static_cast<unsigned char>(1U << (position % 8));
      }
    }
    result.push_back(descriptors);
  }
  return result;
}

TEST(VisualDictionary, SameInputGivesSameIds) {
  for (NearestNeighborStrategy strategy :
       {NearestNeighborStrategy::kBruteForce, NearestNeighborStrategy::kKdTree}) {
    DictionaryOptions options = optionsFor(strategy);
    // The default, approximate search: the seeded forest gives the same trees every time.
    VisualDictionary first(options);
    VisualDictionary second(options);
    std::vector<WordId> first_image_ids;
    for (const cv::Mat& image : clusteredImages(5)) {
      const std::vector<WordId> first_ids = first.quantize(image);
      EXPECT_EQ(first_ids, second.quantize(image)) << toString(strategy);
      if (first_image_ids.empty()) first_image_ids = first_ids;
    }
    // The first image creates words 1..40 in row order; later images mostly reuse them.
    std::vector<WordId> one_to_forty(40);
    for (std::size_t i = 0; i < one_to_forty.size(); ++i)
      one_to_forty[i] = static_cast<WordId>(i + 1);
    EXPECT_EQ(first_image_ids, one_to_forty);
    EXPECT_LT(first.size(), 5U * 40U);
  }
}

TEST(VisualDictionary, NewWordsTakeIncreasingIdsFromOne) {
  std::mt19937 rng(22);
  VisualDictionary dictionary(optionsFor(NearestNeighborStrategy::kBruteForce));
  EXPECT_EQ(dictionary.quantize(randomBinary(rng, 5)), ids({1, 2, 3, 4, 5}));
  EXPECT_EQ(dictionary.quantize(randomBinary(rng, 2)), ids({6, 7}));
}

// Realistic check with ORB-like descriptors: a second image with the same 300 descriptors
// maps every row to the word of the first image.
class RepeatedImage : public ::testing::TestWithParam<NearestNeighborStrategy> {};

TEST_P(RepeatedImage, MapsEveryRowToTheWordsOfTheFirstImage) {
  std::mt19937 rng(23);
  VisualDictionary dictionary(optionsFor(GetParam()));
  const cv::Mat binary = randomBinary(rng, 300);
  const std::vector<WordId> first = dictionary.quantize(binary);
  EXPECT_EQ(first, dictionary.quantize(binary));
  EXPECT_EQ(dictionary.size(), std::set<WordId>(first.begin(), first.end()).size());
  EXPECT_GE(dictionary.size(), 290U);  // random 256-bit strings seldom pass the NNDR test

  VisualDictionary float_dictionary(optionsFor(GetParam()));  // SIFT-like
  const cv::Mat values = randomFloat(rng, 300, 128);
  const std::vector<WordId> float_first = float_dictionary.quantize(values);
  EXPECT_EQ(float_first, float_dictionary.quantize(values));
}

INSTANTIATE_TEST_SUITE_P(Strategies, RepeatedImage,
                         ::testing::Values(NearestNeighborStrategy::kKdTree,
                                           NearestNeighborStrategy::kBruteForce),
                         strategyName);

TEST(VisualDictionary, LshFindsRepeatedDescriptorsAndNeverAWrongWord) {
  std::mt19937 rng(24);
  VisualDictionary dictionary(optionsFor(NearestNeighborStrategy::kLsh));
  const cv::Mat first_image = randomBinary(rng, 300);
  const std::vector<WordId> first = dictionary.quantize(first_image);
  ASSERT_EQ(first.size(), 300U);
  const WordId last_first_word = *std::max_element(first.begin(), first.end());
  // An exact copy hashes to the same buckets in every table: LSH always finds it.
  for (int row = 0; row < first_image.rows; ++row) {
    const std::vector<std::pair<WordId, double>> nearest =
        dictionary.nearest(first_image.row(row), 1);
    ASSERT_EQ(nearest.size(), 1U);
    EXPECT_EQ(nearest[0], (std::pair<WordId, double>{first[static_cast<std::size_t>(row)], 0.0}));
  }
  // Twins with 2 bits flipped: each row maps to its twin, or becomes a new word when LSH
  // finds no second candidate (the NNDR rule needs two); never to another word.
  cv::Mat second_image = first_image.clone();
  for (int row = 0; row < second_image.rows; ++row) {
    second_image.at<unsigned char>(row, row % kBytes) ^= static_cast<unsigned char>(0x81);
  }
  const std::vector<WordId> second = dictionary.quantize(second_image);
  ASSERT_EQ(second.size(), first.size());
  int twins = 0;
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_TRUE(second[i] == first[i] || second[i] > last_first_word) << "row " << i;
    twins += second[i] == first[i] ? 1 : 0;
  }
  // From row 1 on, the words of this call give a second candidate even when LSH finds only
  // the twin (row 0 may lack one: FLANN draws its hash keys from std::random_device).
  EXPECT_GE(twins, 290) << "of " << first.size();
}

TEST(VisualDictionary, RejectsADescriptorTypeOrLengthDifferentFromTheFirstCall) {
  VisualDictionary dictionary;
  dictionary.quantize(binaryRows({{1}}));
  try {
    dictionary.quantize(cv::Mat(1, kBytes, CV_32FC1, cv::Scalar(0)));
    FAIL() << "float descriptors accepted after binary ones";
  } catch (const DataError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("CV_8UC1"), std::string::npos) << message;
    EXPECT_NE(message.find("CV_32FC1"), std::string::npos) << message;
  }
  try {
    dictionary.quantize(cv::Mat(1, 16, CV_8UC1, cv::Scalar(0)));
    FAIL() << "16-byte descriptors accepted after 32-byte ones";
  } catch (const DataError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("32 columns"), std::string::npos) << message;
    EXPECT_NE(message.find("16 columns"), std::string::npos) << message;
  }
  EXPECT_THROW(dictionary.quantize(cv::Mat(1, kBytes, CV_16UC1, cv::Scalar(0))), DataError);
  EXPECT_THROW(dictionary.quantize(cv::Mat(1, kBytes, CV_8UC3, cv::Scalar(0))), DataError);
  EXPECT_THROW(dictionary.nearest(cv::Mat(1, kBytes, CV_32FC1, cv::Scalar(0)), 1), DataError);
  EXPECT_THROW(dictionary.nearest(binaryRows({{1}, {2}}), 1), DataError);
  EXPECT_EQ(dictionary.size(), 1U);
}

TEST(VisualDictionary, RejectsNonFiniteFloatDescriptors) {
  VisualDictionary dictionary;
  cv::Mat descriptors = floatRows({{1, 2}, {3, 4}});
  descriptors.at<float>(1, 2) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(dictionary.quantize(descriptors), DataError);
  EXPECT_EQ(dictionary.size(), 0U);
}

TEST(VisualDictionary, LshWithFloatDescriptorsFailsAtTheFirstQuantize) {
  VisualDictionary dictionary(optionsFor(NearestNeighborStrategy::kLsh));
  try {
    dictionary.quantize(floatRows({{1, 2}}));
    FAIL() << "LSH accepted float descriptors";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("lsh"), std::string::npos) << error.what();
  }
  // Nothing was fixed by the failed call: binary descriptors are still welcome.
  EXPECT_EQ(dictionary.quantize(binaryRows({{1}})), ids({1}));
}

TEST(VisualDictionary, EmptyDescriptorsGiveNoWordAndFixNoFormat) {
  VisualDictionary dictionary;
  EXPECT_TRUE(dictionary.quantize(cv::Mat()).empty());
  EXPECT_TRUE(dictionary.quantize(cv::Mat(0, kBytes, CV_8UC1)).empty());
  EXPECT_TRUE(dictionary.nearest(floatRows({{1}}), 3).empty());
  EXPECT_EQ(dictionary.rebuildCount(), 0U);
  EXPECT_EQ(dictionary.quantize(floatRows({{1}})), ids({1}));
  EXPECT_EQ(dictionary.size(), 1U);
}

TEST(VisualDictionary, KeepsReferencesPerNode) {
  VisualDictionary dictionary(optionsFor(NearestNeighborStrategy::kBruteForce));
  dictionary.quantize(binaryRows({{1}, bitRange(0, 100)}));
  dictionary.addReference(1, 7, 2);
  dictionary.addReference(1, 8);
  dictionary.addReference(1, 7);
  EXPECT_EQ(dictionary.references(1), (WordReferences{{7, 3}, {8, 1}}));
  EXPECT_TRUE(dictionary.references(2).empty());
  EXPECT_TRUE(dictionary.references(99).empty());
  dictionary.removeReferences(1, 7);
  EXPECT_EQ(dictionary.references(1), (WordReferences{{8, 1}}));
  dictionary.removeReferences(1, 42);  // a node without occurrence: nothing to remove
  EXPECT_EQ(dictionary.references(1), (WordReferences{{8, 1}}));
  EXPECT_THROW(dictionary.addReference(99, 7), LogicError);
  EXPECT_THROW(dictionary.addReference(1, 7, 0), LogicError);
  EXPECT_THROW(dictionary.removeReferences(99, 7), LogicError);
  dictionary.removeReferences(1, 8);
  EXPECT_EQ(dictionary.removeUnreferenced(), 2U);
  EXPECT_EQ(dictionary.size(), 0U);
}

class RemoveUnreferenced : public ::testing::TestWithParam<NearestNeighborStrategy> {};

TEST_P(RemoveUnreferenced, RemovesOnlyUnreferencedWordsAndNeverReturnsThem) {
  std::mt19937 rng(25);
  VisualDictionary dictionary(optionsFor(GetParam()));
  const cv::Mat descriptors = randomBinary(rng, 10);
  EXPECT_EQ(dictionary.quantize(descriptors), ids({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}));
  for (WordId word : {1, 3, 5}) dictionary.addReference(word, 100);
  EXPECT_EQ(dictionary.removeUnreferenced(), 7U);
  EXPECT_EQ(dictionary.size(), 3U);
  EXPECT_TRUE(dictionary.contains(3));
  EXPECT_FALSE(dictionary.contains(2));
  EXPECT_THROW(dictionary.descriptor(2), LogicError);
  for (int row = 0; row < descriptors.rows; ++row) {
    for (const auto& [word, distance] : dictionary.nearest(descriptors.row(row), 10)) {
      EXPECT_TRUE(word == 1 || word == 3 || word == 5) << "removed word " << word << " returned";
    }
  }
  // A removed word's descriptor comes back as a new word: ids are never reused.
  const std::vector<WordId> again = dictionary.quantize(descriptors.row(1));
  ASSERT_EQ(again.size(), 1U);
  EXPECT_GT(again[0], 10);
  EXPECT_EQ(dictionary.removeUnreferenced(), 1U);
  EXPECT_EQ(dictionary.removeUnreferenced(), 0U);
  EXPECT_EQ(dictionary.size(), 3U);
}

INSTANTIATE_TEST_SUITE_P(Strategies, RemoveUnreferenced,
                         ::testing::Values(NearestNeighborStrategy::kKdTree,
                                           NearestNeighborStrategy::kLsh,
                                           NearestNeighborStrategy::kBruteForce),
                         strategyName);

TEST(VisualDictionary, DescriptorIsACopyOfTheWordRow) {
  VisualDictionary dictionary;
  const cv::Mat rows = floatRows({{1, 2, 3, 4}, {9, 9, 9, 9}});
  dictionary.quantize(rows);
  cv::Mat copy = dictionary.descriptor(2);
  ASSERT_EQ(copy.rows, 1);
  EXPECT_EQ(cv::norm(copy, rows.row(1), cv::NORM_INF), 0.0);
  copy.setTo(cv::Scalar(0));
  EXPECT_EQ(cv::norm(dictionary.descriptor(2), rows.row(1), cv::NORM_INF), 0.0);
}

TEST(VisualDictionary, NearestReturnsWordsWithDistances) {
  VisualDictionary dictionary(optionsFor(NearestNeighborStrategy::kBruteForce));
  dictionary.quantize(floatRows({{0, 0}, {4, 1}}));
  const auto nearest = dictionary.nearest(floatRows({{2, 0}}), 5);
  ASSERT_EQ(nearest.size(), 2U);
  EXPECT_EQ(nearest[0], (std::pair<WordId, double>{1, 4.0}));
  EXPECT_EQ(nearest[1], (std::pair<WordId, double>{2, 5.0}));
  EXPECT_TRUE(dictionary.nearest(floatRows({{2, 0}}), 0).empty());
  EXPECT_THROW(dictionary.nearest(floatRows({{2, 0}}), -1), LogicError);
}

TEST(VisualDictionary, RebuildCountFollowsTheIndex) {
  std::mt19937 rng(26);
  VisualDictionary dictionary;  // kd-tree
  dictionary.quantize(randomBinary(rng, 100));
  ASSERT_EQ(dictionary.size(), 100U);
  EXPECT_EQ(dictionary.rebuildCount(), 1U);
  dictionary.quantize(randomBinary(rng, 99));
  ASSERT_EQ(dictionary.size(), 199U);
  EXPECT_EQ(dictionary.rebuildCount(), 1U);
  dictionary.quantize(randomBinary(rng, 1));
  ASSERT_EQ(dictionary.size(), 200U);
  EXPECT_EQ(dictionary.rebuildCount(), 2U);
}

TEST(VisualDictionary, RejectsInvalidOptions) {
  DictionaryOptions options;
  options.nndr_ratio = 0.0;
  EXPECT_THROW(VisualDictionary{options}, InvalidOptionsError);
  EXPECT_EQ(VisualDictionary().options().nndr_ratio, 0.8);
}

TEST(DictionaryOptions, DefaultsAreValid) {
  const DictionaryOptions options;
  EXPECT_EQ(options.validate(), std::nullopt);
  EXPECT_EQ(options.strategy, NearestNeighborStrategy::kKdTree);
  EXPECT_EQ(options.nndr_ratio, 0.8);
}

TEST(DictionaryOptions, InvalidFieldsAreNamed) {
  struct Case {
    const char* field;
    std::function<void(DictionaryOptions&)> mutate;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"nndr_ratio", [](DictionaryOptions& o) { o.nndr_ratio = 0.0; }},
      {"nndr_ratio", [](DictionaryOptions& o) { o.nndr_ratio = 1.01; }},
      {"nndr_ratio", [nan](DictionaryOptions& o) { o.nndr_ratio = nan; }},
      {"strategy",
       [](DictionaryOptions& o) { o.strategy = static_cast<NearestNeighborStrategy>(7); }},
      {"kdtree_trees", [](DictionaryOptions& o) { o.kdtree_trees = 0; }},
      {"kdtree_checks", [](DictionaryOptions& o) { o.kdtree_checks = -1; }},
      {"lsh_tables", [](DictionaryOptions& o) { o.lsh_tables = 0; }},
      {"lsh_key_bits", [](DictionaryOptions& o) { o.lsh_key_bits = 0; }},
      {"lsh_key_bits", [](DictionaryOptions& o) { o.lsh_key_bits = 33; }},
      {"lsh_multi_probe_level", [](DictionaryOptions& o) { o.lsh_multi_probe_level = -1; }},
      {"rebuild_factor", [](DictionaryOptions& o) { o.rebuild_factor = 1.0; }},
      {"rebuild_factor",
       [](DictionaryOptions& o) { o.rebuild_factor = std::numeric_limits<double>::infinity(); }},
  };
  for (const Case& test_case : cases) {
    DictionaryOptions options;
    test_case.mutate(options);
    const std::optional<std::string> error = options.validate();
    ASSERT_TRUE(error.has_value()) << test_case.field;
    EXPECT_NE(error->find(std::string("DictionaryOptions::") + test_case.field), std::string::npos)
        << *error;
  }
  // The boundaries that are allowed.
  DictionaryOptions boundaries;
  boundaries.nndr_ratio = 1.0;
  boundaries.kdtree_checks = 0;
  boundaries.lsh_key_bits = 32;
  boundaries.lsh_multi_probe_level = 0;
  boundaries.rebuild_factor = 1.01;
  EXPECT_EQ(boundaries.validate(), std::nullopt);
}

TEST(NearestNeighborStrategy, NamesRoundTrip) {
  for (NearestNeighborStrategy strategy :
       {NearestNeighborStrategy::kKdTree, NearestNeighborStrategy::kLsh,
        NearestNeighborStrategy::kBruteForce}) {
    EXPECT_EQ(nearestNeighborStrategyFromString(toString(strategy)), strategy);
  }
  EXPECT_EQ(toString(NearestNeighborStrategy::kKdTree), "kdtree");
  EXPECT_EQ(toString(NearestNeighborStrategy::kLsh), "lsh");
  EXPECT_EQ(toString(NearestNeighborStrategy::kBruteForce), "brute_force");
  EXPECT_EQ(nearestNeighborStrategyFromString("KdTree"), std::nullopt);
  EXPECT_EQ(nearestNeighborStrategyFromString(""), std::nullopt);
}

}  // namespace
}  // namespace engram::dictionary
