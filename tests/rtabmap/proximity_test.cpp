// The candidates of proximity loop closures (src/rtabmap/proximity.hpp): the nearest node of
// each other pass through the neighbourhood, never the current pass.
#include "proximity.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include <Eigen/Geometry>

namespace engram {
namespace {

Transform planar(double x, double y, double yaw) {
  Transform pose = Transform::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, 0.0);
  return pose;
}

// A robot that drives east along y = 0 (nodes 1-20, 1 m apart), back west along y = 1.5
// (nodes 21-40), away (nodes 41-60, 30 m north) and east again along y = 0.2 (nodes 61-70).
std::map<NodeId, PlacedNode> threePasses() {
  std::map<NodeId, PlacedNode> nodes;
  for (NodeId id = 1; id <= 20; ++id) nodes[id] = {planar(id - 1.0, 0.0, 0.0), 1};
  for (NodeId id = 21; id <= 40; ++id) nodes[id] = {planar(40.0 - id, 1.5, M_PI), 1};
  for (NodeId id = 41; id <= 60; ++id) nodes[id] = {planar(id - 41.0, 30.0, 0.0), 1};
  for (NodeId id = 61; id <= 70; ++id) nodes[id] = {planar(id - 61.0, 0.2, 0.0), 1};
  return nodes;
}

TEST(ProximityCandidates, TheNearestNodeOfAnotherPassInTheSameHeading) {
  LocalMapOptions options;
  // Node 70 is at (9, 0.2): the current pass is 61-70; the first pass's node 10 at (9, 0) is
  // 0.2 m away; the return pass faces the other way.
  const std::vector<NodeId> candidates = proximityCandidates(threePasses(), 70, {}, options);
  ASSERT_EQ(candidates.size(), 1U);
  EXPECT_EQ(candidates.front(), 10);
}

TEST(ProximityCandidates, TheCurrentPassIsLeftOut) {
  LocalMapOptions options;
  std::map<NodeId, PlacedNode> nodes = threePasses();
  for (NodeId id = 1; id <= 40; ++id) nodes.erase(id);
  EXPECT_TRUE(proximityCandidates(nodes, 70, {}, options).empty())
      << "nodes 61-69 are the run that reaches node 70";
  // A U-turn: the way back is the same pass as long as it stays within the radius.
  std::map<NodeId, PlacedNode> u_turn;
  for (NodeId id = 1; id <= 5; ++id) u_turn[id] = {planar(id - 1.0, 0.0, 0.0), 1};
  for (NodeId id = 6; id <= 10; ++id) u_turn[id] = {planar(10.0 - id, 0.5, M_PI), 1};
  options.proximity_max_angle = 4.0;
  EXPECT_TRUE(proximityCandidates(u_turn, 10, {}, options).empty());
}

TEST(ProximityCandidates, TheAngleLimitAndTheRadiusApply) {
  LocalMapOptions options;
  options.proximity_max_angle = 4.0;  // more than pi: the return pass counts too
  options.proximity_max_candidates = 3;
  const std::vector<NodeId> both = proximityCandidates(threePasses(), 70, {}, options);
  ASSERT_EQ(both.size(), 2U);
  EXPECT_EQ(both[0], 10);  // 0.2 m
  EXPECT_EQ(both[1], 31);  // (9, 1.5): 1.3 m
  options.proximity_radius = 1.0;
  const std::vector<NodeId> near = proximityCandidates(threePasses(), 70, {}, options);
  ASSERT_EQ(near.size(), 1U);
  EXPECT_EQ(near.front(), 10);
}

TEST(ProximityCandidates, ExcludedNodesAndOtherSessionsSplitPasses) {
  LocalMapOptions options;
  // Node 10 already linked: the next nearest of the first pass, node 9 or 11 at 1.02 m.
  const std::vector<NodeId> without_10 = proximityCandidates(threePasses(), 70, {10}, options);
  ASSERT_EQ(without_10.size(), 1U);
  EXPECT_TRUE(without_10.front() == 9 || without_10.front() == 11) << without_10.front();
  // Consecutive ids of another session are another pass: nodes 61-65 in session 2.
  std::map<NodeId, PlacedNode> nodes = threePasses();
  for (NodeId id = 61; id <= 65; ++id) nodes[id].map_id = 2;
  for (NodeId id = 1; id <= 40; ++id) nodes.erase(id);
  const std::vector<NodeId> split = proximityCandidates(nodes, 70, {}, options);
  ASSERT_EQ(split.size(), 1U);
  EXPECT_EQ(split.front(), 65);
}

TEST(ProximityCandidates, AtMostMaxCandidatesNearestFirst) {
  LocalMapOptions options;
  options.proximity_max_angle = 4.0;
  options.proximity_max_candidates = 1;
  const std::vector<NodeId> one = proximityCandidates(threePasses(), 70, {}, options);
  ASSERT_EQ(one.size(), 1U);
  EXPECT_EQ(one.front(), 10);
}

}  // namespace
}  // namespace engram
