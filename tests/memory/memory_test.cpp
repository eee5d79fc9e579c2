#include "engram/memory/memory.hpp"

#include <gtest/gtest.h>

#include <random>

#include "engram/core/errors.hpp"

namespace engram::memory {
namespace {

constexpr int kWordsPerImage = 40;

// Distinct random binary descriptors: rows far apart in Hamming distance, so each row of an
// image becomes its own word and a repeated row maps back to it.
cv::Mat randomDescriptors(int rows, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  cv::Mat descriptors(rows, 32, CV_8UC1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < 32; ++c) descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(random));
  }
  return descriptors;
}

features::ImageFeatures featuresFrom(const cv::Mat& descriptors) {
  features::ImageFeatures features;
  features.descriptors = descriptors;
  for (int r = 0; r < descriptors.rows; ++r) features.keypoints.emplace_back(cv::Point2f(r, r), 31.0F);
  return features;
}

SensorData frame(std::int64_t id, std::optional<Transform> odometry = std::nullopt) {
  SensorData data;
  data.id = id;
  data.stamp = static_cast<double>(id);
  if (odometry) data.odometry = Odometry{*odometry, Matrix6d::Identity() * 1e-2};
  return data;
}

dictionary::DictionaryOptions exactDictionary() {
  dictionary::DictionaryOptions options;
  options.strategy = dictionary::NearestNeighborStrategy::kBruteForce;
  return options;
}

MemoryOptions smallStm(int size) {
  MemoryOptions options;
  options.stm_size = size;
  return options;
}

TEST(MemoryOptions, DefaultsAreValid) { EXPECT_EQ(MemoryOptions{}.validate(), std::nullopt); }

TEST(MemoryOptions, InvalidFieldsAreNamed) {
  MemoryOptions options;
  options.stm_size = 0;
  EXPECT_NE(options.validate()->find("MemoryOptions::stm_size = 0, violated: > 0"), std::string::npos);
  options = MemoryOptions{};
  options.bad_signature_ratio = 1.5;
  EXPECT_NE(options.validate()->find("MemoryOptions::bad_signature_ratio"), std::string::npos);
  options.bad_signature_ratio = 0.5;
  options.rehearsal_max_rotation = -1.0;
  EXPECT_NE(options.validate()->find("rehearsal_max_rotation"), std::string::npos);
  EXPECT_THROW(Memory(options, exactDictionary(), kWordsPerImage), InvalidOptionsError);
}

TEST(Memory, SimilarityOnAHandBuiltExample) {
  // a = {1:2, 2:1, 3:1} (4 words), b = {1:1, 3:2, 4:3} (6 words): shared = min(2,1) + min(1,2) = 2.
  const std::map<dictionary::WordId, int> a = {{1, 2}, {2, 1}, {3, 1}};
  const std::map<dictionary::WordId, int> b = {{1, 1}, {3, 2}, {4, 3}};
  EXPECT_DOUBLE_EQ(Memory::similarity(a, 4, b, 6), 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(Memory::similarity(a, 4, a, 4), 1.0);
  EXPECT_DOUBLE_EQ(Memory::similarity({}, 0, {}, 0), 0.0);
}

TEST(Memory, NewNodesEnterStmAndTheOldestMovesToWm) {
  Memory memory(smallStm(3), exactDictionary(), kWordsPerImage);
  for (int i = 1; i <= 5; ++i) {
    const UpdateResult result = memory.update(frame(i), featuresFrom(randomDescriptors(kWordsPerImage, i)));
    EXPECT_FALSE(result.merged);
    EXPECT_EQ(result.node_id, i);
    const std::vector<NodeId> expected_moved = i <= 3 ? std::vector<NodeId>{} : std::vector<NodeId>{i - 3};
    EXPECT_EQ(result.moved_to_working_memory, expected_moved);
  }
  EXPECT_EQ(memory.shortTermMemory(), (std::vector<NodeId>{3, 4, 5}));
  EXPECT_EQ(memory.workingMemory(), (std::vector<NodeId>{1, 2}));
  EXPECT_TRUE(memory.inWorkingMemory(1));
  EXPECT_FALSE(memory.inWorkingMemory(4));
  EXPECT_EQ(memory.size(), 5U);
  EXPECT_EQ(memory.lastNodeId(), 5);
  EXPECT_EQ(memory.dictionary().size(), 5U * kWordsPerImage);
}

TEST(Memory, ConsecutiveNodesAreLinkedAsNeighbours) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  memory.update(frame(1, makePlanarTransform(0, 0, 0)), featuresFrom(randomDescriptors(kWordsPerImage, 1)));
  memory.update(frame(2, makePlanarTransform(1, 0, 0.5)), featuresFrom(randomDescriptors(kWordsPerImage, 2)));
  const Node& first = *memory.node(1);
  const Node& second = *memory.node(2);
  ASSERT_EQ(first.links.count(2), 1U);
  ASSERT_EQ(second.links.count(1), 1U);
  EXPECT_EQ(first.links.at(2).kind, LinkKind::kNeighbor);
  EXPECT_TRUE(isApprox(first.links.at(2).transform, makePlanarTransform(1, 0, 0.5), 1e-12, 1e-12));
  EXPECT_TRUE(isApprox(second.links.at(1).transform, makePlanarTransform(1, 0, 0.5).inverse(), 1e-12, 1e-12));
  EXPECT_NEAR(first.links.at(2).information(0, 0), 100.0, 1e-9);  // inverse of the 1e-2 covariance
}

TEST(Memory, RehearsalMergesASimilarFrameWhenNotMoving) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  const cv::Mat descriptors = randomDescriptors(kWordsPerImage, 7);
  memory.update(frame(1), featuresFrom(descriptors));
  const std::size_t words_before = memory.dictionary().size();
  const UpdateResult result = memory.update(frame(2), featuresFrom(descriptors));
  EXPECT_TRUE(result.merged);
  EXPECT_EQ(result.node_id, 1);
  EXPECT_DOUBLE_EQ(result.rehearsal_similarity, 1.0);
  EXPECT_EQ(memory.size(), 1U);
  EXPECT_EQ(memory.node(2), nullptr);
  EXPECT_EQ(memory.node(1)->weight, 1);  // w_old + w_new + 1 = 0 + 0 + 1
  EXPECT_TRUE(memory.node(1)->links.empty());
  EXPECT_EQ(memory.dictionary().size(), words_before);
  // A third identical frame: weight 1 + 0 + 1.
  memory.update(frame(3), featuresFrom(descriptors));
  EXPECT_EQ(memory.node(1)->weight, 2);
}

TEST(Memory, RehearsalMovesTheWeightWhenTheRobotMoved) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  const cv::Mat descriptors = randomDescriptors(kWordsPerImage, 7);
  memory.update(frame(1, makePlanarTransform(0, 0, 0)), featuresFrom(descriptors));
  const UpdateResult result = memory.update(frame(2, makePlanarTransform(0.5, 0, 0)), featuresFrom(descriptors));
  EXPECT_FALSE(result.merged);
  EXPECT_EQ(memory.size(), 2U);
  EXPECT_EQ(memory.node(2)->weight, 1);
  EXPECT_EQ(memory.node(1)->weight, 0);
  // Within 0.1 m and 0.1 rad the robot has not moved: merge.
  const UpdateResult still = memory.update(frame(3, makePlanarTransform(0.55, 0.05, 0.05)), featuresFrom(descriptors));
  EXPECT_TRUE(still.merged);
  EXPECT_EQ(memory.node(2)->weight, 2);
}

TEST(Memory, DissimilarFramesAreNotRehearsed) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  const cv::Mat a = randomDescriptors(kWordsPerImage, 1);
  cv::Mat b = randomDescriptors(kWordsPerImage, 2);
  a.rowRange(0, 10).copyTo(b.rowRange(0, 10));  // 10 of 40 words shared: similarity 0.25 < 0.45
  memory.update(frame(1), featuresFrom(a));
  const UpdateResult result = memory.update(frame(2), featuresFrom(b));
  EXPECT_FALSE(result.merged);
  EXPECT_DOUBLE_EQ(result.rehearsal_similarity, 0.25);
  EXPECT_EQ(memory.node(1)->weight, 0);
  EXPECT_EQ(memory.node(2)->weight, 0);
}

TEST(Memory, FewWordsMakeABadSignature) {
  Memory memory(MemoryOptions{}, exactDictionary(), kWordsPerImage);  // bad below 0.25 * 40 = 10
  memory.update(frame(1), featuresFrom(randomDescriptors(9, 1)));
  memory.update(frame(2), featuresFrom(randomDescriptors(10, 2)));
  EXPECT_TRUE(memory.node(1)->bad);
  EXPECT_FALSE(memory.node(2)->bad);
}

TEST(Memory, OdometryResetStartsANewSessionWithoutNeighbourLink) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  memory.update(frame(1, makePlanarTransform(0, 0, 0)), featuresFrom(randomDescriptors(kWordsPerImage, 1)));
  memory.update(frame(2, makePlanarTransform(2, 0, 0)), featuresFrom(randomDescriptors(kWordsPerImage, 2)));
  const UpdateResult reset =
      memory.update(frame(3, Transform::Identity()), featuresFrom(randomDescriptors(kWordsPerImage, 3)));
  EXPECT_TRUE(reset.new_session);
  EXPECT_EQ(memory.currentMapId(), 1);
  EXPECT_EQ(memory.node(3)->map_id, 1);
  EXPECT_EQ(memory.node(2)->map_id, 0);
  EXPECT_TRUE(memory.node(3)->links.empty());
  EXPECT_EQ(reset.moved_to_working_memory, (std::vector<NodeId>{1, 2}));
  EXPECT_EQ(memory.workingMemory(), (std::vector<NodeId>{1, 2}));
}

TEST(Memory, LoopClosureMovesTheWeightToTheNewerNode) {
  Memory memory(smallStm(1), exactDictionary(), kWordsPerImage);
  const cv::Mat descriptors = randomDescriptors(kWordsPerImage, 1);
  memory.update(frame(1), featuresFrom(descriptors));
  memory.update(frame(2), featuresFrom(descriptors));  // merged: node 1 weight 1
  // A merged frame takes no id: frames 3 and 4 become nodes 2 and 3.
  EXPECT_EQ(memory.update(frame(3), featuresFrom(randomDescriptors(kWordsPerImage, 3))).node_id, 2);
  EXPECT_EQ(memory.update(frame(4), featuresFrom(randomDescriptors(kWordsPerImage, 4))).node_id, 3);
  Link link;
  link.from = 3;
  link.to = 1;
  link.kind = LinkKind::kGlobalLoopClosure;
  memory.takeChangedNodes();
  memory.addLoopClosure(link);
  EXPECT_EQ(memory.node(3)->weight, 1);
  EXPECT_EQ(memory.node(1)->weight, 0);
  EXPECT_EQ(memory.node(1)->links.at(3).kind, LinkKind::kGlobalLoopClosure);
  EXPECT_EQ(memory.takeChangedNodes(), (std::set<NodeId>{1, 3}));
  link.to = 99;
  EXPECT_THROW(memory.addLoopClosure(link), LogicError);
}

TEST(Memory, NeighbourhoodDepthsIgnoreLoopClosureHops) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  for (int i = 1; i <= 6; ++i) memory.update(frame(i), featuresFrom(randomDescriptors(kWordsPerImage, i)));
  Link link;
  link.from = 6;
  link.to = 2;
  link.kind = LinkKind::kGlobalLoopClosure;
  memory.addLoopClosure(link);
  const std::vector<std::pair<NodeId, int>> depths = memory.neighborhood(1, 2);
  // 1 -> 2 (1 hop) -> 3 (2 hops); 6 shares 2's place through the loop closure (depth 1),
  // so 5 is at depth 2. Sorted by node.
  EXPECT_EQ(depths, (std::vector<std::pair<NodeId, int>>{{1, 0}, {2, 1}, {3, 2}, {5, 2}, {6, 1}}));
  EXPECT_TRUE(memory.neighborhood(42, 3).empty());
  // Bounded to 3 nodes past depth 0: the walk ends with the depth at which it has 3 (1, then
  // 2 and 6); walking every depth up to 2 first, the bound does not stop it.
  EXPECT_EQ(memory.neighborhood(1, 2, 0, 3),
            (std::vector<std::pair<NodeId, int>>{{1, 0}, {2, 1}, {6, 1}}));
  EXPECT_EQ(memory.neighborhood(1, 2, 2, 3), depths);
}

TEST(Memory, SameInputGivesTheSameMemory) {
  const auto run = [] {
    Memory memory(smallStm(2), exactDictionary(), kWordsPerImage);
    std::vector<NodeId> ids;
    for (int i = 1; i <= 8; ++i) ids.push_back(memory.update(frame(i), featuresFrom(randomDescriptors(kWordsPerImage, i % 3))).node_id);
    return std::make_pair(ids, memory.workingMemory());
  };
  EXPECT_EQ(run(), run());
}

}  // namespace
}  // namespace engram::memory

namespace engram::memory {
namespace {

TEST(Memory, LoopClosureNeverReplacesALinkOrLinksANodeToItself) {
  Memory memory(smallStm(1), exactDictionary(), kWordsPerImage);
  memory.update(frame(1), featuresFrom(randomDescriptors(kWordsPerImage, 1)));
  memory.update(frame(2), featuresFrom(randomDescriptors(kWordsPerImage, 2)));  // 1 - 2 neighbours
  Link link;
  link.from = 2;
  link.to = 1;
  link.kind = LinkKind::kGlobalLoopClosure;
  EXPECT_THROW(memory.addLoopClosure(link), LogicError);
  EXPECT_EQ(memory.node(2)->links.at(1).kind, LinkKind::kNeighbor);
  link.to = 2;
  EXPECT_THROW(memory.addLoopClosure(link), LogicError);
}

TEST(Memory, OdometryOnOneSideOnlyIsNotStandingStill) {
  Memory memory(smallStm(10), exactDictionary(), kWordsPerImage);
  const cv::Mat descriptors = randomDescriptors(kWordsPerImage, 7);
  memory.update(frame(1), featuresFrom(descriptors));
  const UpdateResult result = memory.update(frame(2, makePlanarTransform(0, 0, 0)), featuresFrom(descriptors));
  EXPECT_FALSE(result.merged);  // similar, but the motion is unknown: the weight moves on
  EXPECT_EQ(memory.node(2)->weight, 1);
}

}  // namespace
}  // namespace engram::memory
