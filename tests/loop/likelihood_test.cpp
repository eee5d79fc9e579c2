// Unit tests of engram/loop/likelihood.hpp and engram/loop/loop_closure_options.hpp
// (algorithm notes section 4).
#include "engram/loop/likelihood.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "engram/loop/loop_closure_options.hpp"

namespace engram::loop {
namespace {

using dictionary::WordId;
using dictionary::WordReferences;

constexpr double kTolerance = 1e-12;

// A hand-built map of 3 WM nodes (1, 2, 3) and the new node z = 10 (in STM), over 6 words:
//   node 1: w1 x2, w2 x1, w3 x1          -> n_1 = 4
//   node 2: w1 x1, w4 x3, w6 x2          -> n_2 = 6
//   node 3: w3 x1, w5 x1                 -> n_3 = 2
//   z (10): w1 x1, w2 x2, w4 x1          -> |z| = 4
// N = 4 nodes in RAM (1, 2, 3, 10); the index lists z's own references too.
class HandBuiltMap {
 public:
  HandBuiltMap() {
    references_[1] = {{1, 2}, {2, 1}, {10, 1}};
    references_[2] = {{1, 1}, {10, 2}};
    references_[3] = {{1, 1}, {3, 1}};
    references_[4] = {{2, 3}, {10, 1}};
    references_[5] = {{3, 1}};
    references_[6] = {{2, 2}};
    word_counts_ = {{1, 4}, {2, 6}, {3, 2}, {10, 4}};
    query_ = {{1, 1}, {2, 2}, {4, 1}};
  }

  LikelihoodInput input(const std::vector<NodeId>& candidates) {
    candidates_ = candidates;
    LikelihoodInput input;
    input.query_words = &query_;
    input.candidates = &candidates_;
    input.references = [this](WordId word) -> const WordReferences& {
      auto found = references_.find(word);
      return found == references_.end() ? empty_ : found->second;
    };
    input.word_count = [this](NodeId node) {
      auto found = word_counts_.find(node);
      return found == word_counts_.end() ? 0 : found->second;
    };
    input.total_nodes = 4;
    return input;
  }

  std::map<WordId, int>& query() { return query_; }

 private:
  std::map<WordId, WordReferences> references_;
  std::map<NodeId, int> word_counts_;
  std::map<WordId, int> query_;
  std::vector<NodeId> candidates_;
  WordReferences empty_;
};

TEST(ComputeRawLikelihood, TfIdfMatchesHandComputedValues) {
  HandBuiltMap map;
  const std::map<NodeId, double> scores =
      computeRawLikelihood(LikelihoodType::kTfIdf, map.input({1, 2, 3}));
  ASSERT_EQ(scores.size(), 3U);
  // s_1 = (2/4) log10(4/3) [w1: n_w = 3] + (1/4) log10(4/2) [w2: n_w = 2]
  //     = 0.5 * 0.1249387366 + 0.25 * 0.3010299957 = 0.13772686722014527
  EXPECT_NEAR(scores.at(1), 0.13772686722014527, kTolerance);
  // s_2 = (1/6) log10(4/3) [w1] + (3/6) log10(4/2) [w4: n_w = 2]
  //     = 0.0208231228 + 0.1505149978 = 0.17133812060004058
  EXPECT_NEAR(scores.at(2), 0.17133812060004058, kTolerance);
  // Node 3 shares no word with z.
  EXPECT_EQ(scores.at(3), 0.0);
}

TEST(ComputeRawLikelihood, TfIdfCountsUniqueQueryWordsOnce) {
  HandBuiltMap map;
  map.query()[2] = 7;  // More occurrences of w2 in z change nothing: unique words of z.
  const std::map<NodeId, double> scores =
      computeRawLikelihood(LikelihoodType::kTfIdf, map.input({1}));
  EXPECT_NEAR(scores.at(1), 0.13772686722014527, kTolerance);
}

TEST(ComputeRawLikelihood, SimilarityMatchesHandComputedValues) {
  HandBuiltMap map;
  const std::map<NodeId, double> scores =
      computeRawLikelihood(LikelihoodType::kSimilarity, map.input({1, 2, 3}));
  ASSERT_EQ(scores.size(), 3U);
  // s_1 = (min(1, 2) [w1] + min(2, 1) [w2]) / max(4, 4) = 2 / 4
  EXPECT_NEAR(scores.at(1), 0.5, kTolerance);
  // s_2 = (min(1, 1) [w1] + min(1, 3) [w4]) / max(4, 6) = 2 / 6
  EXPECT_NEAR(scores.at(2), 1.0 / 3.0, kTolerance);
  EXPECT_EQ(scores.at(3), 0.0);
}

TEST(ComputeRawLikelihood, SimilarityUsesTheLargerOfTheTwoSizes) {
  HandBuiltMap map;
  map.query()[2] = 5;  // |z| = 1 + 5 + 1 = 7.
  const std::map<NodeId, double> scores =
      computeRawLikelihood(LikelihoodType::kSimilarity, map.input({1, 2}));
  // s_1 = (1 + min(5, 1)) / max(7, 4) = 2 / 7; s_2 = (1 + 1) / max(7, 6) = 2 / 7.
  EXPECT_NEAR(scores.at(1), 2.0 / 7.0, kTolerance);
  EXPECT_NEAR(scores.at(2), 2.0 / 7.0, kTolerance);
}

TEST(ComputeRawLikelihood, OnlyCandidatesAreScored) {
  HandBuiltMap map;
  // Node 2 shares words with z but is not a candidate; node 7 is unknown to the index.
  for (LikelihoodType type : {LikelihoodType::kTfIdf, LikelihoodType::kSimilarity}) {
    const std::map<NodeId, double> scores = computeRawLikelihood(type, map.input({1, 3, 7}));
    ASSERT_EQ(scores.size(), 3U) << toString(type);
    EXPECT_EQ(scores.count(2), 0U) << toString(type);
    EXPECT_EQ(scores.count(10), 0U) << toString(type);
    EXPECT_GT(scores.at(1), 0.0) << toString(type);
    EXPECT_EQ(scores.at(3), 0.0) << toString(type);
    EXPECT_EQ(scores.at(7), 0.0) << toString(type);
  }
  const std::map<NodeId, double> tf_idf =
      computeRawLikelihood(LikelihoodType::kTfIdf, map.input({1}));
  EXPECT_NEAR(tf_idf.at(1), 0.13772686722014527, kTolerance);
}

TEST(ComputeRawLikelihood, NoCandidatesOrNoQueryWordsGiveNoOrZeroScores) {
  HandBuiltMap map;
  EXPECT_TRUE(computeRawLikelihood(LikelihoodType::kTfIdf, map.input({})).empty());
  map.query().clear();
  const std::map<NodeId, double> scores =
      computeRawLikelihood(LikelihoodType::kSimilarity, map.input({1, 2}));
  EXPECT_EQ(scores, (std::map<NodeId, double>{{1, 0.0}, {2, 0.0}}));
}

TEST(ComputeRawLikelihood, MissingInputIsALogicError) {
  HandBuiltMap map;
  LikelihoodInput input = map.input({1});
  input.query_words = nullptr;
  EXPECT_THROW(computeRawLikelihood(LikelihoodType::kTfIdf, input), LogicError);
  input = map.input({1});
  input.candidates = nullptr;
  EXPECT_THROW(computeRawLikelihood(LikelihoodType::kTfIdf, input), LogicError);
  input = map.input({1});
  input.references = nullptr;
  EXPECT_THROW(computeRawLikelihood(LikelihoodType::kSimilarity, input), LogicError);
  input = map.input({1});
  input.total_nodes = 1;  // w1 is referenced by 3 nodes: N >= n_w is broken.
  EXPECT_THROW(computeRawLikelihood(LikelihoodType::kTfIdf, input), LogicError);
}

TEST(AdjustLikelihood, AppliesTheMeanAndDeviationFormula) {
  // Non-zero scores 1, 2, 3, 10: mu = 4, sigma = sqrt((9 + 4 + 1 + 36) / 4) = sqrt(12.5)
  // = 3.5355339059327378; mu + sigma = 7.54, so only node 5 is above it:
  // L_5 = (10 - 3.5355339059) / 4 = 1.6161165235168156; L_vp = 4 / 3.5355339059 + 1
  // = 2.131370849898476. Node 1 (score 0) and nodes below mu + sigma get 1.
  const std::map<NodeId, double> raw = {{1, 0.0}, {2, 1.0}, {3, 2.0}, {4, 3.0}, {5, 10.0}};
  const std::map<NodeId, double> adjusted = adjustLikelihood(raw);
  ASSERT_EQ(adjusted.size(), 6U);
  EXPECT_EQ(adjusted.at(1), 1.0);
  EXPECT_EQ(adjusted.at(2), 1.0);
  EXPECT_EQ(adjusted.at(3), 1.0);
  EXPECT_EQ(adjusted.at(4), 1.0);
  EXPECT_NEAR(adjusted.at(5), 1.6161165235168156, kTolerance);
  EXPECT_NEAR(adjusted.at(kVirtualPlaceId), 2.131370849898476, kTolerance);
}

TEST(AdjustLikelihood, SmallSetsMatchHandComputedValues) {
  // Non-zero scores 1 and 3: mu = 2, sigma = 1, mu + sigma = 3 -> L_2 = (3 - 1) / 2 = 1 (the
  // formula is continuous at the boundary), L_1 = 1 (below), L_vp = 2 / 1 + 1 = 3.
  const std::map<NodeId, double> adjusted = adjustLikelihood({{1, 1.0}, {2, 3.0}});
  EXPECT_NEAR(adjusted.at(2), 1.0, kTolerance);
  EXPECT_EQ(adjusted.at(1), 1.0);
  EXPECT_NEAR(adjusted.at(kVirtualPlaceId), 3.0, kTolerance);
  // With a third score at 5: mu = 3, sigma = sqrt(8/3) = 1.632993161855452; node 3 is above
  // mu + sigma = 4.63: L_3 = (5 - 1.632993161855452) / 3 = 1.1223356127148493.
  const std::map<NodeId, double> wider = adjustLikelihood({{1, 1.0}, {2, 3.0}, {3, 5.0}});
  EXPECT_EQ(wider.at(2), 1.0);
  EXPECT_NEAR(wider.at(3), 1.1223356127148493, kTolerance);
  EXPECT_NEAR(wider.at(kVirtualPlaceId), 3.0 / 1.632993161855452 + 1.0, kTolerance);
}

TEST(AdjustLikelihood, AllZeroScoresGiveOnesAndVirtualPlaceTwo) {
  const std::map<NodeId, double> adjusted = adjustLikelihood({{4, 0.0}, {9, 0.0}});
  EXPECT_EQ(adjusted, (std::map<NodeId, double>{{kVirtualPlaceId, 2.0}, {4, 1.0}, {9, 1.0}}));
  EXPECT_EQ(adjustLikelihood({}), (std::map<NodeId, double>{{kVirtualPlaceId, 2.0}}));
}

TEST(AdjustLikelihood, ZeroDeviationGivesVirtualPlaceTwo) {
  // Equal non-zero scores: mu = 0.3, sigma = 0 -> L_j = s_j / mu = 1, L_vp = 2.
  const std::map<NodeId, double> adjusted = adjustLikelihood({{1, 0.3}, {2, 0.3}, {3, 0.0}});
  EXPECT_NEAR(adjusted.at(1), 1.0, kTolerance);
  EXPECT_NEAR(adjusted.at(2), 1.0, kTolerance);
  EXPECT_EQ(adjusted.at(3), 1.0);
  EXPECT_EQ(adjusted.at(kVirtualPlaceId), 2.0);
  // A single non-zero score has sigma = 0 as well.
  EXPECT_EQ(adjustLikelihood({{1, 0.7}}).at(kVirtualPlaceId), 2.0);
}

TEST(AdjustLikelihood, NonFiniteScoreIsALogicError) {
  EXPECT_THROW(adjustLikelihood({{1, std::numeric_limits<double>::quiet_NaN()}}), LogicError);
}

TEST(LikelihoodType, StringsRoundTrip) {
  EXPECT_EQ(toString(LikelihoodType::kTfIdf), "tf_idf");
  EXPECT_EQ(toString(LikelihoodType::kSimilarity), "similarity");
  for (LikelihoodType type : {LikelihoodType::kTfIdf, LikelihoodType::kSimilarity}) {
    EXPECT_EQ(likelihoodTypeFromString(toString(type)), type);
  }
  EXPECT_EQ(likelihoodTypeFromString("TF_IDF"), std::nullopt);
  EXPECT_EQ(likelihoodTypeFromString(""), std::nullopt);
}

TEST(LoopClosureOptions, DefaultsAreValid) {
  const LoopClosureOptions options;
  EXPECT_EQ(options.validate(), std::nullopt);
  EXPECT_EQ(options.likelihood, LikelihoodType::kTfIdf);
  EXPECT_EQ(options.loop_threshold, 0.11);
  EXPECT_EQ(options.loop_ratio, 0.0);
}

// Expects `options.validate()` to fail with a message naming `field`.
void expectInvalid(const LoopClosureOptions& options, const std::string& field) {
  const std::optional<std::string> error = options.validate();
  ASSERT_TRUE(error.has_value()) << field;
  EXPECT_NE(error->find("LoopClosureOptions::" + field), std::string::npos) << *error;
  EXPECT_NE(error->find("violated"), std::string::npos) << *error;
}

TEST(LoopClosureOptions, InvalidFieldsAreNamed) {
  for (double threshold : {-0.01, 1.01, std::numeric_limits<double>::quiet_NaN()}) {
    LoopClosureOptions options;
    options.loop_threshold = threshold;
    expectInvalid(options, "loop_threshold");
  }
  for (double ratio : {-0.5, 1.5, std::numeric_limits<double>::infinity()}) {
    LoopClosureOptions options;
    options.loop_ratio = ratio;
    expectInvalid(options, "loop_ratio");
  }
  LoopClosureOptions options;
  options.likelihood = static_cast<LikelihoodType>(7);
  expectInvalid(options, "likelihood");
}

TEST(LoopClosureOptions, BoundsAreInclusive) {
  LoopClosureOptions options;
  options.loop_threshold = 1.0;
  options.loop_ratio = 1.0;
  EXPECT_EQ(options.validate(), std::nullopt);
  options.loop_threshold = 0.0;
  options.loop_ratio = 0.0;
  options.likelihood = LikelihoodType::kSimilarity;
  EXPECT_EQ(options.validate(), std::nullopt);
}

}  // namespace
}  // namespace engram::loop
