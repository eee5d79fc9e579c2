// The local map of online SLAM: poses predicted from the odometry, a consistent loop closure
// optimised into the map, a contradicting one rejected with the poses kept, and a loop closure
// to another session moving that session onto it, once enough consistent ones agree.
#include "local_map/local_map.hpp"

#include <gtest/gtest.h>

#include <random>

namespace engram {
namespace {

// A robot driving a 5 m square, 1 m per frame (20 nodes), its odometry turning 0.3 degrees too
// few at each corner; each frame with its own random words so that no frame merges.
class SquareDrive {
 public:
  SquareDrive() : memory_(memoryOptions(), dictionaryOptions(), 40) {}

  // Drives `count` more frames; returns the last node.
  NodeId drive(int count) {
    NodeId last = kInvalidNodeId;
    for (int k = 0; k < count; ++k) {
      const int step = steps_++;
      if (step > 0) {
        const bool corner = step % 5 == 0;
        truth_ = truth_ * makePlanarTransform(1.0, 0.0, corner ? M_PI / 2 : 0.0);
        odometry_ = odometry_ * makePlanarTransform(1.0, 0.0, corner ? M_PI / 2 - 0.005 : 0.0);
      }
      SensorData data;
      data.id = ++frame_;
      data.stamp = static_cast<double>(frame_);
      data.odometry = Odometry{odometry_, Matrix6d::Identity() * 1e-4};  // 1 cm, 0.01 rad
      last = memory_.update(data, features()).node_id;
      truths_[last] = truth_;
    }
    return last;
  }

  // The odometry is reset (a new session) and the robot is put at `start` (true pose).
  void newSession(const Transform& start) {
    odometry_ = Transform::Identity();
    truth_ = start;
    steps_ = 0;
  }

  // A loop closure from `from` to `to` as an exact registration would measure it (1 cm).
  Link loopClosure(NodeId from, NodeId to, const Transform& error = Transform::Identity()) const {
    Link link;
    link.from = from;
    link.to = to;
    link.kind = LinkKind::kGlobalLoopClosure;
    link.transform = truths_.at(from).inverse() * truths_.at(to) * error;
    link.information = Matrix6d::Identity() * 1e4;
    return link;
  }

  memory::Memory& memory() { return memory_; }
  const Transform& truthOf(NodeId id) const { return truths_.at(id); }

 private:
  static memory::MemoryOptions memoryOptions() {
    memory::MemoryOptions options;
    options.stm_size = 2;
    return options;
  }
  static dictionary::DictionaryOptions dictionaryOptions() {
    dictionary::DictionaryOptions options;
    options.strategy = dictionary::NearestNeighborStrategy::kBruteForce;
    return options;
  }
  features::ImageFeatures features() {
    features::ImageFeatures features;
    std::uniform_int_distribution<int> byte(0, 255);
    features.descriptors = cv::Mat(40, 32, CV_8UC1);
    for (int r = 0; r < 40; ++r) {
      for (int c = 0; c < 32; ++c)
        features.descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(random_));
      features.keypoints.emplace_back(cv::Point2f(static_cast<float>(r), 0.0F), 31.0F);
    }
    return features;
  }

  memory::Memory memory_;
  std::mt19937 random_{5};
  Transform truth_ = Transform::Identity();
  Transform odometry_ = Transform::Identity();
  std::map<NodeId, Transform> truths_;
  int steps_ = 0;
  std::int64_t frame_ = 0;
};

const graph::PoseGraphOptimizer kOptimizer;

double distance(const Transform& a, const Transform& b) {
  return (a.translation() - b.translation()).norm();
}

TEST(LocalMap, PlacesNodesByTheirOdometryUntilALoopClosure) {
  SquareDrive drive;
  LocalMap map;
  for (int k = 0; k < 20; ++k) {
    const NodeId node = drive.drive(1);
    const LocalMapUpdate placed =
        map.update(drive.memory(), node, std::nullopt, kOptimizer, GraphDimension::k2D, 1);
    ASSERT_TRUE(placed.pose);
    EXPECT_FALSE(placed.optimized);
    EXPECT_TRUE(isApprox(*placed.pose, *drive.memory().node(node)->odometry_pose, 1e-9, 1e-9))
        << "a session's map frame is its odometry frame: " << node;
  }
  EXPECT_EQ(map.poses().size(), 20u);
}

TEST(LocalMap, OptimisesAConsistentLoopClosureIntoTheMap) {
  SquareDrive drive;
  LocalMap map;
  NodeId node = kInvalidNodeId;
  for (int k = 0; k < 20; ++k) {
    node = drive.drive(1);
    map.update(drive.memory(), node, std::nullopt, kOptimizer, GraphDimension::k2D, 1);
  }
  node = drive.drive(1);  // back at the start: node 21 is where node 1 was
  const Link loop = drive.loopClosure(node, 1);
  const double before =
      distance(map.poses().at(1), drive.memory().node(node)->odometry_pose.value());
  const LocalMapUpdate placed =
      map.update(drive.memory(), node, loop, kOptimizer, GraphDimension::k2D, 1);
  ASSERT_FALSE(placed.loop_closure_rejected) << placed.rejection_reason;
  EXPECT_TRUE(placed.optimized);
  EXPECT_EQ(placed.nodes, 21u);
  // The map stays put: node 1, the oldest, keeps its pose; the newest node moves to where the
  // loop closure puts it relative to node 1, away from its odometry.
  EXPECT_GT(before, 0.05) << "the odometry drifted";
  EXPECT_TRUE(isApprox(map.poses().at(1), Transform::Identity(), 1e-9, 1e-9));
  EXPECT_LT(distance(map.poses().at(1), *placed.pose * loop.transform), 0.01);
  EXPECT_GT(distance(*placed.pose, drive.memory().node(node)->odometry_pose.value()), 0.05)
      << "the correction shows in the newest node's pose";
}

TEST(LocalMap, RejectsALoopClosureTheGraphContradictsAndKeepsThePoses) {
  SquareDrive drive;
  LocalMap map;
  NodeId node = kInvalidNodeId;
  for (int k = 0; k < 21; ++k) {
    node = drive.drive(1);
    map.update(drive.memory(), node, std::nullopt, kOptimizer, GraphDimension::k2D, 1);
  }
  const std::map<NodeId, Transform> before = map.poses();
  // Perceptual aliasing: the place looks like node 1, but is 2 m away from it.
  const Link wrong = drive.loopClosure(node, 1, makePlanarTransform(2.0, 0.0, 0.0));
  const LocalMapUpdate placed =
      map.update(drive.memory(), node, wrong, kOptimizer, GraphDimension::k2D, 1);
  EXPECT_TRUE(placed.loop_closure_rejected);
  EXPECT_FALSE(placed.rejection_reason.empty());
  for (const auto& [id, pose] : before)
    EXPECT_TRUE(isApprox(map.poses().at(id), pose, 1e-12, 1e-12)) << id;
}

TEST(LocalMap, ALoopClosureToAnotherSessionMovesItOntoTheMap) {
  SquareDrive drive;
  LocalMap map;
  for (int k = 0; k < 10; ++k)
    map.update(drive.memory(), drive.drive(1), std::nullopt, kOptimizer, GraphDimension::k2D, 1);
  // Session 2 starts elsewhere, in its own odometry frame, and sees node 3's place.
  drive.memory().startNewSession();
  drive.newSession(makePlanarTransform(1.0, 0.2, 0.0));
  NodeId node = kInvalidNodeId;
  for (int k = 0; k < 2; ++k) {
    node = drive.drive(1);
    map.update(drive.memory(), node, std::nullopt, kOptimizer, GraphDimension::k2D, 1);
  }
  const Transform old_pose = map.poses().at(3);
  const Link join = drive.loopClosure(node, 3);
  const LocalMapUpdate placed =
      map.update(drive.memory(), node, join, kOptimizer, GraphDimension::k2D, 1);
  ASSERT_FALSE(placed.loop_closure_rejected) << placed.rejection_reason;
  EXPECT_EQ(placed.nodes, 12u) << "both sessions";
  // Session 1 now stands in session 2's frame, where the loop closure puts it.
  EXPECT_LT(distance(map.poses().at(3), *placed.pose * join.transform), 1e-6);
  EXPECT_GT(distance(map.poses().at(3), old_pose), 0.5);
  // And the two sessions keep their true relative placement.
  const Transform truth_relative = drive.truthOf(node).inverse() * drive.truthOf(8);
  EXPECT_LT(distance(placed.pose->inverse() * map.poses().at(8), truth_relative), 0.05);
}

// Session 2 drives along session 1's first leg, 0.2 m to its left: its node k stands next to
// session 1's node k + 1.
struct TwoSessions {
  TwoSessions() {
    for (int k = 0; k < 10; ++k)
      map.update(drive.memory(), drive.drive(1), std::nullopt, kOptimizer, GraphDimension::k2D, 1);
    drive.memory().startNewSession();
    drive.newSession(makePlanarTransform(0.0, 0.2, 0.0));
  }
  // The next frame of session 2, with `loop` (from its node) when given.
  LocalMapUpdate step(std::size_t min_join, const std::optional<Transform>& loop_error = {}) {
    const NodeId node = drive.drive(1);
    std::optional<Link> loop;
    if (loop_error) loop = drive.loopClosure(node, node - 10, *loop_error);
    return map.update(drive.memory(), node, loop, kOptimizer, GraphDimension::k2D, min_join);
  }
  SquareDrive drive;
  LocalMap map;
};

TEST(LocalMap, AnotherSessionJoinsOnlyOnAConsensusOfLoopClosures) {
  TwoSessions sessions;
  const Transform session1_node3 = sessions.map.poses().at(3);
  const Transform exact = Transform::Identity();
  for (int k = 0; k < 2; ++k) {
    const LocalMapUpdate waiting = sessions.step(3, exact);
    EXPECT_TRUE(waiting.loop_closure_pending) << k;
    EXPECT_FALSE(waiting.loop_closure_rejected) << k;
    EXPECT_TRUE(waiting.loop_closures.empty()) << k;
    EXPECT_TRUE(isApprox(sessions.map.poses().at(3), session1_node3, 1e-12, 1e-12))
        << "a pending loop closure moves nothing";
  }
  const LocalMapUpdate joined = sessions.step(3, exact);
  EXPECT_FALSE(joined.loop_closure_pending);
  ASSERT_EQ(joined.loop_closures.size(), 3u) << "the consensus is added as a whole";
  EXPECT_EQ(joined.nodes, 13u) << "both sessions";
  // Session 2's node 11 stands 0.2 m left of session 1's node 1 (its truth).
  const Transform relative = sessions.map.poses().at(1).inverse() * sessions.map.poses().at(11);
  EXPECT_LT(distance(relative, makePlanarTransform(0.0, 0.2, 0.0)), 0.02);
}

TEST(LocalMap, ALoopClosureTheOthersContradictIsLeftOutOfTheJoin) {
  TwoSessions sessions;
  const Transform exact = Transform::Identity();
  // An aliased place: verified, but 2 m off along the corridor.
  const Transform aliased = makePlanarTransform(2.0, 0.0, 0.0);
  EXPECT_TRUE(sessions.step(3, exact).loop_closure_pending);
  EXPECT_TRUE(sessions.step(3, aliased).loop_closure_pending);
  EXPECT_TRUE(sessions.step(3, exact).loop_closure_pending) << "two consistent ones only";
  const LocalMapUpdate joined = sessions.step(3, exact);
  ASSERT_EQ(joined.loop_closures.size(), 3u);
  for (const Link& link : joined.loop_closures) EXPECT_NE(link.from, 12u) << "the aliased one";
  const Transform relative = sessions.map.poses().at(1).inverse() * sessions.map.poses().at(11);
  EXPECT_LT(distance(relative, makePlanarTransform(0.0, 0.2, 0.0)), 0.02);
}

TEST(LocalMap, AJoinOnAnAliasedPlaceIsUndoneWhenMoreLoopClosuresContradictIt) {
  TwoSessions sessions;
  // Three loop closures on an aliased place, 2 m off along the leg and consistent with each
  // other (as a corridor of repeated posters gives): they join the sessions, wrongly.
  const Transform aliased = makePlanarTransform(2.0, 0.0, 0.0);
  EXPECT_TRUE(sessions.step(3, aliased).loop_closure_pending);
  EXPECT_TRUE(sessions.step(3, aliased).loop_closure_pending);
  const LocalMapUpdate wrong = sessions.step(3, aliased);
  ASSERT_EQ(wrong.loop_closures.size(), 3u);
  for (const Link& link : wrong.loop_closures) sessions.drive.memory().addLoopClosure(link);
  // The true loop closures that follow contradict the join: rejected, they are its rivals.
  for (int k = 0; k < 2; ++k) {
    const LocalMapUpdate rival = sessions.step(3, Transform::Identity());
    EXPECT_TRUE(rival.loop_closure_rejected) << k;
    EXPECT_FALSE(rival.join_retracted) << k << ": fewer rivals than the join's 3";
  }
  const LocalMapUpdate tie = sessions.step(3, Transform::Identity());
  EXPECT_FALSE(tie.join_retracted) << "3 rivals against 3: the join stands";
  // The fourth outnumbers the join: undone.
  const NodeId node = sessions.drive.drive(1);
  const Link fourth = sessions.drive.loopClosure(node, node - 10);
  const LocalMapUpdate undone = sessions.map.update(sessions.drive.memory(), node, fourth,
                                                    kOptimizer, GraphDimension::k2D, 3);
  ASSERT_TRUE(undone.join_retracted) << undone.rejection_reason;
  ASSERT_EQ(undone.retracted_loop_closures.size(), 3u);
  for (const Link& link : undone.retracted_loop_closures) {
    EXPECT_TRUE(link.from >= 11 && link.from <= 13) << "the aliased ones: " << link.from;
    sessions.drive.memory().removeLoopClosure(link.from, link.to);
  }
  // Given again, the loop closure joins the sessions on the four that agree.
  const LocalMapUpdate rejoined = sessions.map.update(sessions.drive.memory(), node, fourth,
                                                      kOptimizer, GraphDimension::k2D, 3);
  ASSERT_FALSE(rejoined.loop_closure_rejected) << rejoined.rejection_reason;
  EXPECT_EQ(rejoined.loop_closures.size(), 4u);
  const Transform relative = sessions.map.poses().at(1).inverse() * sessions.map.poses().at(11);
  EXPECT_LT(distance(relative, makePlanarTransform(0.0, 0.2, 0.0)), 0.02);
}

TEST(LocalMap, JoinsOnTheFirstLoopClosureWhenOneIsEnough) {
  TwoSessions sessions;
  const LocalMapUpdate joined = sessions.step(1, Transform::Identity());
  EXPECT_FALSE(joined.loop_closure_pending);
  EXPECT_EQ(joined.loop_closures.size(), 1u);
}

TEST(LocalMap, GivesNoPoseWithoutOdometry) {
  memory::Memory memory(memory::MemoryOptions{}, dictionary::DictionaryOptions{}, 40);
  SensorData data;
  data.id = 1;
  features::ImageFeatures features;
  features.descriptors = cv::Mat(40, 32, CV_8UC1, cv::Scalar(7));
  for (int r = 0; r < 40; ++r) features.keypoints.emplace_back(cv::Point2f(r, 0.0F), 31.0F);
  const NodeId node = memory.update(data, features).node_id;
  LocalMap map;
  EXPECT_FALSE(map.update(memory, node, std::nullopt, kOptimizer, GraphDimension::k2D, 1).pose);
  EXPECT_TRUE(map.poses().empty());
}

}  // namespace
}  // namespace engram
