// Transfer to LTM, retrieval from it, word deactivation and re-activation, and resuming a
// stored map (algorithm notes section 2), on the in-memory storage.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "engram/core/errors.hpp"
#include "engram/memory/memory.hpp"
#include "engram/storage/storage.hpp"

namespace engram::memory {
namespace {

constexpr int kWordsPerImage = 40;

// Distinct random binary descriptors: each row of an image becomes its own word.
cv::Mat randomDescriptors(std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  cv::Mat descriptors(kWordsPerImage, 32, CV_8UC1);
  for (int r = 0; r < descriptors.rows; ++r) {
    for (int c = 0; c < 32; ++c)
      descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(random));
  }
  return descriptors;
}

features::ImageFeatures featuresFrom(const cv::Mat& descriptors) {
  features::ImageFeatures features;
  features.descriptors = descriptors;
  for (int r = 0; r < descriptors.rows; ++r)
    features.keypoints.emplace_back(cv::Point2f(r, r), 31.0F);
  return features;
}

dictionary::DictionaryOptions exactDictionary() {
  dictionary::DictionaryOptions options;
  options.strategy = dictionary::NearestNeighborStrategy::kBruteForce;
  return options;
}

// STM of one node so that nodes reach WM at once; no transfer protection by the recent-WM
// rule unless a test closes a loop.
MemoryOptions ltmOptions() {
  MemoryOptions options;
  options.stm_size = 1;
  options.keep_one_node_per_session = false;
  return options;
}

// Feeds frames (no odometry: appearance-only) to a memory over its own storage.
class LongTermMemoryTest : public ::testing::Test {
 protected:
  void open(const MemoryOptions& options) {
    memory_ = std::make_unique<Memory>(options, exactDictionary(), kWordsPerImage, &storage_);
  }

  // A new place seen `views` times in a row: rehearsal merges the repeats, so its weight is
  // views - 1. Returns its node id.
  NodeId place(std::uint32_t seed, int views = 1) {
    NodeId id = kInvalidNodeId;
    for (int view = 0; view < views; ++view) {
      SensorData data;
      data.id = ++frame_;
      id = memory_->update(data, featuresFrom(randomDescriptors(seed))).node_id;
    }
    memory_->commitFrame();
    return id;
  }

  void closeLoop(NodeId newer, NodeId older) {
    Link link;
    link.from = newer;
    link.to = older;
    link.kind = LinkKind::kGlobalLoopClosure;
    memory_->addLoopClosure(link);
  }

  storage::InMemoryStorage storage_;
  std::unique_ptr<Memory> memory_;
  std::int64_t frame_ = 0;
};

TEST_F(LongTermMemoryTest, EveryNodeIsStoredWhenCommittedAndStaysUpToDate) {
  open(ltmOptions());
  const NodeId a = place(1, 3);
  const NodeId b = place(2);
  EXPECT_EQ(storage_.nodeCount(), 2);
  const storage::NodeRecord stored_a = *storage_.loadNode(a);
  EXPECT_EQ(stored_a.weight, 2);
  EXPECT_EQ(stored_a.location, storage::MemoryLocation::kWorking);
  EXPECT_EQ(storage_.loadNode(b)->location, storage::MemoryLocation::kShortTerm);
  EXPECT_EQ(stored_a.words, memory_->node(a)->words);
  ASSERT_EQ(storage_.loadLinks(b).size(), 1U);
  EXPECT_EQ(storage_.loadLinks(b)[0].to, a);
  // Every word a stored node references is stored.
  std::vector<storage::WordId> words = stored_a.words;
  EXPECT_EQ(storage_.loadWords(words).size(), words.size());
  ASSERT_EQ(storage_.sessions().size(), 1U);
  EXPECT_EQ(storage_.sessions()[0].map_id, 0);
}

// The neighbour link a frame made takes a measured motion (scan registration) before the
// frame is written: both directions in RAM and the stored link carry it; once written, or for
// any other link, it is refused.
TEST_F(LongTermMemoryTest, ARefinedNeighbourLinkIsWhatIsStored) {
  open(ltmOptions());
  const NodeId a = place(1);
  SensorData data;
  data.id = ++frame_;
  data.odometry = Odometry{};
  data.odometry->T_odom_robot.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  const NodeId b = memory_->update(data, featuresFrom(randomDescriptors(2))).node_id;
  Transform measured = Transform::Identity();
  measured.translation() = Eigen::Vector3d(0.9, 0.05, 0.0);
  const Matrix6d information = Matrix6d::Identity() * 400.0;
  EXPECT_THROW(memory_->refineNeighborLink(a, b, measured, Matrix6d::Constant(NAN)), LogicError)
      << "not finite";
  EXPECT_THROW(memory_->refineNeighborLink(b, a, measured, information), LogicError)
      << "the link goes from a to b";
  memory_->refineNeighborLink(a, b, measured, information);
  EXPECT_TRUE(memory_->node(a)->links.at(b).transform.isApprox(measured));
  EXPECT_TRUE(memory_->node(b)->links.at(a).transform.isApprox(measured.inverse()));
  EXPECT_EQ(memory_->node(a)->links.at(b).information, information);
  memory_->commitFrame();
  const std::vector<Link> stored = storage_.loadLinks(b);
  ASSERT_EQ(stored.size(), 1U);
  const Link forward = stored[0].from == a ? stored[0] : stored[0].inverse();
  EXPECT_TRUE(forward.transform.isApprox(measured, 1e-12));
  EXPECT_EQ(forward.kind, LinkKind::kNeighbor);
  EXPECT_THROW(memory_->refineNeighborLink(a, b, measured, information), LogicError)
      << "already written";
  const NodeId c = place(3);
  EXPECT_THROW(memory_->refineNeighborLink(a, c, measured, information), LogicError)
      << "not neighbours";
}

TEST_F(LongTermMemoryTest, ARemovedLoopClosureLeavesTheGraphAndTheStorage) {
  open(ltmOptions());
  const NodeId a = place(1);
  place(2);
  const NodeId c = place(3);
  closeLoop(c, a);
  memory_->commitFrame();
  ASSERT_EQ(storage_.loadLinks(a).size(), 2U) << "neighbour and loop closure";
  memory_->takeChangedNodes();
  memory_->removeLoopClosure(a, c);  // either orientation
  EXPECT_EQ(memory_->node(a)->links.count(c), 0U);
  EXPECT_EQ(memory_->node(c)->links.count(a), 0U);
  EXPECT_EQ(memory_->takeChangedNodes(), (std::set<NodeId>{a, c})) << "the posterior's graph";
  for (const auto& [node, depth] : memory_->neighborhood(c, 1)) EXPECT_NE(node, a);
  memory_->commitFrame();
  EXPECT_EQ(storage_.loadLinks(a).size(), 1U) << "removed with the frame's batch";
  // Added and removed before the frame is written: nothing reaches the storage.
  closeLoop(c, a);
  memory_->removeLoopClosure(c, a);
  memory_->commitFrame();
  EXPECT_EQ(storage_.loadLinks(a).size(), 1U);
  EXPECT_THROW(memory_->removeLoopClosure(a, c), LogicError) << "no loop closure left";
  EXPECT_THROW(memory_->removeLoopClosure(a, a + 1), LogicError) << "a neighbour link";
}

TEST_F(LongTermMemoryTest, TransferTakesLowestWeightThenOldestAndSkipsNodesLinkedToStm) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 3;
  open(options);
  const NodeId n1 = place(1);
  const NodeId n2 = place(2, 3);  // weight 2
  const NodeId n3 = place(3);
  const NodeId n4 = place(4, 2);  // weight 1
  const NodeId n5 = place(5);
  const NodeId n6 = place(6);  // linked to the STM node: protected
  place(7);                    // STM
  ASSERT_EQ(memory_->workingMemory(), (std::vector<NodeId>{n1, n2, n3, n4, n5, n6}));
  const std::vector<NodeId> transferred = memory_->transfer(0.0);
  EXPECT_EQ(transferred, (std::vector<NodeId>{n1, n3, n5}));
  EXPECT_EQ(memory_->workingMemory(), (std::vector<NodeId>{n2, n4, n6}));
  EXPECT_EQ(memory_->node(n1), nullptr);
  EXPECT_EQ(memory_->longTermMemorySize(), 3U);
  memory_->commitFrame();
  EXPECT_EQ(storage_.nodesIn(storage::MemoryLocation::kLongTerm),
            (std::vector<NodeId>{n1, n3, n5}));
  // Within budget now: nothing more moves.
  EXPECT_TRUE(memory_->transfer(0.0).empty());
}

TEST_F(LongTermMemoryTest, TimeLimitMovesAddedPlusRetrievedPlusOneNodes) {
  MemoryOptions options = ltmOptions();
  options.time_limit_ms = 100.0;
  open(options);
  for (std::uint32_t seed = 1; seed <= 6; ++seed) place(seed);
  SensorData data;
  data.id = 99;
  memory_->update(data, featuresFrom(randomDescriptors(99)));  // one node added this frame
  EXPECT_TRUE(memory_->transfer(100.0).empty());               // not over T
  EXPECT_EQ(memory_->transfer(100.5), (std::vector<NodeId>{1, 2}));
}

// Frames costing 20 ms plus 2 ms per WM node under T = 100 ms: WM settles at (100 - 20) / 2
// = 40 nodes under the time budget, where the paper's count lets every frame run over T.
TEST(LongTermMemory, TheTimeBudgetHoldsWorkingMemoryAtTheSizeThatFitsT) {
  for (const TransferPolicy policy : {TransferPolicy::kTimeBudget, TransferPolicy::kPaper}) {
    MemoryOptions options = ltmOptions();
    options.time_limit_ms = 100.0;
    options.transfer_policy = policy;
    storage::InMemoryStorage storage;
    Memory memory(options, exactDictionary(), kWordsPerImage, &storage);
    int over = 0;
    std::size_t scored = 0;  // the WM size the frame's stages ran on
    for (std::uint32_t seed = 1; seed <= 80; ++seed) {
      SensorData data;
      data.id = seed;
      memory.update(data, featuresFrom(randomDescriptors(seed)));
      scored = memory.workingMemory().size();
      const double scaling = 2.0 * static_cast<double>(scored);
      over += seed > 50 && 20.0 + scaling > 100.0;
      memory.transfer(FrameCost{20.0 + scaling, scaling});
      memory.commitFrame();
    }
    if (policy == TransferPolicy::kTimeBudget) {
      // 40, or 39 when the fixed part's quantile estimate is a step (1 ms) above 20 ms.
      EXPECT_GE(scored, 39U);
      EXPECT_LE(scored, 40U);
      EXPECT_EQ(over, 0);
    } else {
      // One node added, two transferred after a frame over T: WM hovers at the limit and every
      // other frame is over.
      EXPECT_GT(over, 10);
    }
  }
}

TEST_F(LongTermMemoryTest, LastLoopClosureAndRecentNodesAreProtected) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 1;
  options.recent_wm_ratio = 0.5;
  open(options);
  std::vector<NodeId> ids;
  for (std::uint32_t seed = 1; seed <= 10; ++seed) ids.push_back(place(seed));
  // WM = 1..9, STM = 10. A loop closure 10 -> 7: node 7 is protected, and 8, 9 (2 nodes newer
  // than it, under 0.5 * 9) too; 9 is also linked to STM.
  closeLoop(ids[9], ids[6]);
  const std::vector<NodeId> transferred = memory_->transfer(0.0);
  EXPECT_EQ(transferred, (std::vector<NodeId>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(memory_->workingMemory(), (std::vector<NodeId>{7, 8, 9}));
  EXPECT_EQ(memory_->lastLoopClosureId(), 7);
}

TEST_F(LongTermMemoryTest, RecentNodesAreNotProtectedOnceTheyAreAMajority) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 1;
  options.recent_wm_ratio = 0.2;
  open(options);
  std::vector<NodeId> ids;
  for (std::uint32_t seed = 1; seed <= 10; ++seed) ids.push_back(place(seed));
  closeLoop(ids[9], ids[2]);  // 6 WM nodes newer than node 3: more than 0.2 * 9
  EXPECT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{1, 2, 4, 5, 6, 7, 8}));
  EXPECT_EQ(memory_->workingMemory(), (std::vector<NodeId>{3, 9}));
}

TEST_F(LongTermMemoryTest, OneNodeOfEverySessionStaysInWorkingMemory) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 1;
  options.keep_one_node_per_session = true;
  open(options);
  place(1);
  place(2);
  place(3);
  memory_->startNewSession();  // STM (node 3) flushed into WM
  place(4);
  place(5);
  place(6);
  // WM: 1, 2, 3 (map 0), 4, 5 (map 1); STM: 6. Node 5 is linked to STM.
  const std::vector<NodeId> transferred = memory_->transfer(0.0);
  EXPECT_EQ(transferred, (std::vector<NodeId>{1, 2, 4}));
  EXPECT_EQ(memory_->workingMemory(), (std::vector<NodeId>{3, 5}));
  EXPECT_EQ(memory_->node(3)->map_id, 0);
}

TEST_F(LongTermMemoryTest, TransferredWordsLeaveTheDictionaryAndStayStored) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 1;
  open(options);
  const NodeId first = place(1);
  place(2);
  place(3);
  const std::vector<dictionary::WordId> words = memory_->node(first)->words;
  ASSERT_TRUE(memory_->dictionary().contains(words[0]));
  memory_->transfer(0.0);
  memory_->commitFrame();
  ASSERT_EQ(memory_->node(first), nullptr);
  EXPECT_EQ(memory_->dictionary().size(), 2U * kWordsPerImage);
  for (dictionary::WordId word : words) EXPECT_FALSE(memory_->dictionary().contains(word));
  EXPECT_EQ(storage_.loadWords(std::vector<storage::WordId>(words.begin(), words.end())).size(),
            words.size());
}

// Chain 1-...-8 with a loop closure 6 -> 3; nodes 1, 2, 4, 5, 6 moved to LTM (3 is the last
// loop-closure node, 7 is linked to the STM node 8).
class RetrievalTest : public LongTermMemoryTest {
 protected:
  void build(MemoryOptions options) {
    options.working_memory_budget = 2;
    options.recent_wm_ratio = 0.0;
    open(options);
    for (std::uint32_t seed = 1; seed <= 8; ++seed) place(seed);
    closeLoop(6, 3);
    ASSERT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{1, 2, 4, 5, 6}));
    memory_->commitFrame();
    ASSERT_EQ(memory_->workingMemory(), (std::vector<NodeId>{3, 7}));
  }
};

TEST_F(RetrievalTest, NearestFirstAndMostRecentFirstAtEqualDepth) {
  build(ltmOptions());
  // Around 3: 2, 4 (neighbours) and 6 (loop closure) all at depth 1; the two most recent.
  const RetrievalResult result = memory_->retrieve(3);
  EXPECT_EQ(result.retrieved, (std::vector<NodeId>{6, 4}));
  EXPECT_EQ(memory_->workingMemory(), (std::vector<NodeId>{3, 7, 6, 4}));
  EXPECT_EQ(result.words_reactivated, 2U * kWordsPerImage);
  EXPECT_EQ(result.words_merged, 0U);
  for (dictionary::WordId word : memory_->node(6)->words) {
    EXPECT_EQ(memory_->dictionary().references(word).count(6), 1U);
  }
  memory_->commitFrame();
  EXPECT_EQ(storage_.loadNode(6)->location, storage::MemoryLocation::kWorking);
  EXPECT_GT(storage_.loadNode(6)->wm_order, storage_.loadNode(7)->wm_order);
}

TEST_F(RetrievalTest, NearerNodesComeBeforeMoreRecentOnes) {
  MemoryOptions options = ltmOptions();
  options.max_retrieved = 4;
  build(options);
  // Around 3: depth 1 holds 2, 4, 6; depth 2 holds 1 and 5 (7 is in WM). Nearest first, then
  // most recent first: 6, 4, 2, then 5 (a "most recent first" order alone would put 5 second).
  EXPECT_EQ(memory_->retrieve(3).retrieved, (std::vector<NodeId>{6, 4, 2, 5}));
}

TEST_F(RetrievalTest, SearchWalksThroughLtmNodesUpToTheLimit) {
  build(ltmOptions());
  // Around 7: 6 at depth 1 (8 is in STM), then 5 at depth 2 through 6.
  EXPECT_EQ(memory_->retrieve(7).retrieved, (std::vector<NodeId>{6, 5}));
}

TEST_F(RetrievalTest, DepthAndCountLimits) {
  MemoryOptions options = ltmOptions();
  options.retrieval_max_depth = 1;
  build(options);
  EXPECT_EQ(memory_->retrieve(7).retrieved, (std::vector<NodeId>{6}));
}

TEST_F(RetrievalTest, NoRetrievalWhenMaxRetrievedIsZero) {
  MemoryOptions options = ltmOptions();
  options.max_retrieved = 0;
  build(options);
  EXPECT_TRUE(memory_->retrieve(3).retrieved.empty());
  EXPECT_TRUE(memory_->retrieve(kInvalidNodeId).retrieved.empty());
}

TEST_F(LongTermMemoryTest, WmNodesWalkedByRetrievalAreImmunizedForThisFrame) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 6;
  options.max_retrieved = 1;
  open(options);
  for (std::uint32_t seed = 1; seed <= 10; ++seed) place(seed);
  ASSERT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{1, 2, 3}));
  memory_->commitFrame();
  // Reopened (STM flushed: WM 4..10), the search around 6 walks through the WM nodes 5, 7
  // (depth 1), 4, 8 (depth 2) and 9 (depth 3), where it finds 3 in LTM and stops.
  options.working_memory_budget = 1;
  open(options);
  ASSERT_EQ(memory_->workingMemory(), (std::vector<NodeId>{4, 5, 6, 7, 8, 9, 10}));
  ASSERT_EQ(memory_->retrieve(6).retrieved, (std::vector<NodeId>{3}));
  // A budget of 1 asks for 7 nodes; all but 10 (depth 4, not walked) are immunized.
  EXPECT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{10}));
  memory_->commitFrame();  // Next frame: the immunity is over; 3 entered WM last.
  EXPECT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(memory_->workingMemory(), (std::vector<NodeId>{3}));
}

TEST_F(RetrievalTest, TheTimeLimitCountsRetrievedNodes) {
  MemoryOptions options = ltmOptions();
  options.time_limit_ms = 10.0;
  build(options);
  SensorData data;
  data.id = 100;
  memory_->update(data, featuresFrom(randomDescriptors(100)));  // added: 1 (8 moves to WM)
  ASSERT_EQ(memory_->retrieve(3).retrieved.size(), 2U);         // retrieved: 2
  // (1 + 2) + 1 = 4 nodes, among those not immunized or linked to STM: WM is 3, 7, 6, 4, 8.
  // 3, 6, 4 are immunized (hypothesis, retrieved), 8 is linked to the STM node: only 7 remains.
  EXPECT_EQ(memory_->transfer(11.0), (std::vector<NodeId>{7}));
}

TEST_F(RetrievalTest, RetrievedAndWalkedNodesAreImmunizedForThisFrame) {
  build(ltmOptions());
  memory_->retrieve(3);  // WM: 3, 7, 6, 4; 3 is the hypothesis
  // Budget 2: the excess is 2 but every WM node is immunized or linked to STM.
  EXPECT_TRUE(memory_->transfer(0.0).empty());
  memory_->commitFrame();  // next frame: the immunity is over
  EXPECT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{6, 4}));
}

TEST_F(RetrievalTest, AReturningWordMatchingAnActiveWordMergesIntoIt) {
  build(ltmOptions());
  // Node 6's place is seen again while 6 is in LTM: its view gets new words.
  const NodeId again = place(6);
  ASSERT_EQ(again, 9);
  const std::vector<storage::WordId> stored_words = storage_.loadNode(6)->words;
  for (storage::WordId word : stored_words) EXPECT_FALSE(memory_->dictionary().contains(word));

  const RetrievalResult result = memory_->retrieve(7);  // 6 (depth 1), 5 (depth 2)
  ASSERT_EQ(result.retrieved, (std::vector<NodeId>{6, 5}));
  EXPECT_EQ(result.words_merged, static_cast<std::size_t>(kWordsPerImage));       // node 6's
  EXPECT_EQ(result.words_reactivated, static_cast<std::size_t>(kWordsPerImage));  // node 5's
  EXPECT_EQ(memory_->node(6)->words, memory_->node(again)->words);
  for (storage::WordId word : stored_words) EXPECT_FALSE(memory_->dictionary().contains(word));
  memory_->commitFrame();
  EXPECT_EQ(storage_.loadNode(6)->words, memory_->node(again)->words);
}

TEST_F(LongTermMemoryTest, NodesSharingWordsComeBackTogether) {
  MemoryOptions options = ltmOptions();
  options.working_memory_budget = 2;
  options.max_retrieved = 3;
  open(options);
  const NodeId first = place(1);
  place(2);
  const NodeId again = place(1);  // the place of `first` again: the same words
  ASSERT_EQ(memory_->node(again)->words, memory_->node(first)->words);
  place(4);
  place(5);
  place(6);
  ASSERT_EQ(memory_->transfer(0.0), (std::vector<NodeId>{1, 2, 3}));
  memory_->commitFrame();
  const RetrievalResult result = memory_->retrieve(4);  // 3, then 2, then 1
  ASSERT_EQ(result.retrieved, (std::vector<NodeId>{3, 2, 1}));
  EXPECT_EQ(result.words_reactivated, 2U * kWordsPerImage);  // each shared word once
  EXPECT_EQ(memory_->node(first)->words, memory_->node(again)->words);
  EXPECT_EQ(memory_->dictionary().references(memory_->node(first)->words[0]).size(), 2U);
}

TEST_F(LongTermMemoryTest, ResumingAStoredMapRestoresWorkingMemoryWordsAndWeights) {
  MemoryOptions options = ltmOptions();
  options.stm_size = 2;
  options.working_memory_budget = 3;
  open(options);
  for (std::uint32_t seed = 1; seed <= 6; ++seed) place(seed, seed % 2 == 0 ? 2 : 1);
  closeLoop(memory_->lastNodeId(), memory_->workingMemory().back());
  memory_->transfer(0.0);
  storage::ResumeState state;
  state.last_loop_closure_id = memory_->lastLoopClosureId();
  memory_->close(state);

  const std::vector<NodeId> working = memory_->workingMemory();
  const std::vector<NodeId> short_term = memory_->shortTermMemory();
  std::map<NodeId, int> weights;
  std::set<dictionary::WordId> words;
  for (NodeId id : working) weights[id] = memory_->node(id)->weight;
  for (NodeId id : short_term) weights[id] = memory_->node(id)->weight;
  for (const auto& [id, weight] : weights) {
    for (dictionary::WordId word : memory_->node(id)->words) words.insert(word);
  }
  const std::size_t ltm_size = memory_->longTermMemorySize();
  const NodeId last_loop_closure = memory_->lastLoopClosureId();
  const std::size_t dictionary_size = memory_->dictionary().size();

  memory_.reset();
  open(options);
  EXPECT_TRUE(memory_->resumed());
  EXPECT_EQ(memory_->currentMapId(), 1);
  std::vector<NodeId> expected = working;  // STM flushed into WM, after it
  expected.insert(expected.end(), short_term.begin(), short_term.end());
  EXPECT_EQ(memory_->workingMemory(), expected);
  EXPECT_TRUE(memory_->shortTermMemory().empty());
  for (const auto& [id, weight] : weights) EXPECT_EQ(memory_->node(id)->weight, weight) << id;
  EXPECT_EQ(memory_->dictionary().size(), dictionary_size);
  for (dictionary::WordId word : words) EXPECT_TRUE(memory_->dictionary().contains(word));
  EXPECT_EQ(memory_->longTermMemorySize(), ltm_size);
  EXPECT_EQ(memory_->lastLoopClosureId(), last_loop_closure);
  for (NodeId id : expected) {
    std::set<NodeId> linked;
    for (const auto& [other, link] : memory_->node(id)->links) linked.insert(other);
    std::set<NodeId> stored;
    for (const Link& link : storage_.loadLinks(id)) stored.insert(link.to);
    EXPECT_EQ(linked, stored) << id;
  }
  const storage::WordId max_stored_word = storage_.maxWordId();
  // New ids above every stored one; the new session is written with the first frame.
  const NodeId next = place(50);
  EXPECT_GT(next, *std::max_element(expected.begin(), expected.end()));
  EXPECT_EQ(memory_->node(next)->map_id, 1);
  EXPECT_TRUE(memory_->node(next)->links.empty());  // no neighbour link across sessions
  EXPECT_EQ(storage_.sessions().size(), 2U);
  for (dictionary::WordId word : memory_->node(next)->words) EXPECT_GT(word, max_stored_word);
}

TEST_F(LongTermMemoryTest, AMapClosedWithoutFramesLeavesNoEmptySession) {
  open(ltmOptions());
  memory_->close(storage::ResumeState{});
  EXPECT_TRUE(storage_.sessions().empty());
  open(ltmOptions());
  EXPECT_FALSE(memory_->resumed());
  EXPECT_EQ(memory_->currentMapId(), 0);
  place(1);
  ASSERT_EQ(storage_.sessions().size(), 1U);
  memory_->close(storage::ResumeState{});
  open(ltmOptions());  // resumed, closed again without frames: map 1 stays free
  EXPECT_EQ(memory_->currentMapId(), 1);
  memory_->close(storage::ResumeState{});
  open(ltmOptions());
  EXPECT_EQ(memory_->currentMapId(), 1);
  place(2);
  EXPECT_EQ(storage_.sessions().size(), 2U);
}

TEST_F(LongTermMemoryTest, ASessionThatDiesWithoutClosingDoesNotLeaveAnOlderResumeState) {
  open(ltmOptions());
  place(1);
  place(2);
  storage::ResumeState state;
  state.last_loop_closure_id = 1;
  state.posterior = {{-1, 0.5}, {1, 0.5}};
  memory_->close(state);
  open(ltmOptions());
  EXPECT_EQ(memory_->lastLoopClosureId(), 1);
  place(3);         // the new session's first batch
  memory_.reset();  // dies without close()
  ASSERT_TRUE(storage_.resumeState());
  EXPECT_TRUE(storage_.resumeState()->posterior.empty());
  open(ltmOptions());
  EXPECT_EQ(memory_->lastLoopClosureId(), kInvalidNodeId);
}

// Forwards to an InMemoryStorage until `failures_after` writes, then throws IoError.
class FailingStorage final : public storage::Storage {
 public:
  explicit FailingStorage(int failures_after) : writes_left_(failures_after) {}
  void write(const storage::FrameBatch& batch) override {
    if (writes_left_-- <= 0) throw IoError("failing.db", "disk full");
    backend_.write(batch);
  }
  std::optional<storage::NodeRecord> loadNode(NodeId id) const override {
    return backend_.loadNode(id);
  }
  std::optional<SensorData> loadSensorData(NodeId id) const override {
    return backend_.loadSensorData(id);
  }
  std::vector<Link> loadLinks(NodeId id) const override { return backend_.loadLinks(id); }
  std::vector<storage::WordRecord> loadWords(
      const std::vector<storage::WordId>& ids) const override {
    return backend_.loadWords(ids);
  }
  std::vector<NodeId> nodesIn(storage::MemoryLocation location) const override {
    return backend_.nodesIn(location);
  }
  std::int64_t nodeCount() const override { return backend_.nodeCount(); }
  std::int64_t wordCount() const override { return backend_.wordCount(); }
  NodeId maxNodeId() const override { return backend_.maxNodeId(); }
  storage::WordId maxWordId() const override { return backend_.maxWordId(); }
  std::vector<storage::SessionRecord> sessions() const override { return backend_.sessions(); }
  std::vector<storage::FrameStatistics> statistics() const override {
    return backend_.statistics();
  }
  std::optional<storage::ResumeState> resumeState() const override {
    return backend_.resumeState();
  }
  std::string describe() const override { return "failing.db"; }

 private:
  int writes_left_;
  storage::InMemoryStorage backend_;
};

TEST(LongTermMemory, AFailedWriteStopsTheMemoryAndKeepsTheStoredMapConsistent) {
  FailingStorage storage(3);
  Memory memory(ltmOptions(), exactDictionary(), kWordsPerImage, &storage);
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    SensorData data;
    data.id = seed;
    memory.update(data, featuresFrom(randomDescriptors(seed)));
    memory.commitFrame();
  }
  SensorData data;
  data.id = 4;
  memory.update(data, featuresFrom(randomDescriptors(4)));
  EXPECT_THROW(memory.commitFrame(), IoError);
  ASSERT_TRUE(memory.failure());
  EXPECT_NE(memory.failure()->find("disk full"), std::string::npos);
  data.id = 5;
  try {
    memory.update(data, featuresFrom(randomDescriptors(5)));
    FAIL() << "no error";
  } catch (const LogicError& error) {
    EXPECT_NE(std::string(error.what()).find("failing.db failed earlier"), std::string::npos)
        << error.what();
  }
  EXPECT_THROW(memory.retrieve(1), LogicError);
  EXPECT_THROW(memory.transfer(0.0), LogicError);
  memory.close(storage::ResumeState{});  // writes nothing more, does not throw
  // The storage holds frames 1-3, whole: the third's link to node 2 has both ends.
  EXPECT_EQ(storage.nodeCount(), 3);
  EXPECT_EQ(storage.loadLinks(3).size(), 1U);
  EXPECT_FALSE(storage.resumeState() && !storage.resumeState()->posterior.empty());
}

TEST(LongTermMemory, AStoredNodeReferencingAMissingWordIsADataError) {
  storage::InMemoryStorage storage;
  storage::FrameBatch batch;
  storage::FrameBatch::NewNode node;
  node.record.id = 1;
  node.record.location = storage::MemoryLocation::kWorking;
  node.record.words = {5};
  node.record.keypoints.resize(1);
  batch.new_nodes.push_back(node);
  storage.write(batch);
  try {
    Memory memory(MemoryOptions{}, exactDictionary(), kWordsPerImage, &storage);
    FAIL() << "no error";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("node 1 references word 5"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace engram::memory
