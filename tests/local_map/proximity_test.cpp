// The candidates of proximity loop closures (src/local_map/proximity.hpp): the nearest node of
// each other pass through the neighbourhood, never the current pass.
#include "local_map/proximity.hpp"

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

TEST(ProximityCandidates, ExcludedNodesAndOtherSessionsAreLeftOut) {
  LocalMapOptions options;
  // Node 10 already linked: the next nearest of the first pass, node 9 or 11 at 1.02 m.
  const std::vector<NodeId> without_10 = proximityCandidates(threePasses(), 70, {10}, options);
  ASSERT_EQ(without_10.size(), 1U);
  EXPECT_TRUE(without_10.front() == 9 || without_10.front() == 11) << without_10.front();
  // The first two passes in another session: no candidate, however near.
  std::map<NodeId, PlacedNode> nodes = threePasses();
  for (NodeId id = 1; id <= 60; ++id) nodes[id].map_id = 2;
  EXPECT_TRUE(proximityCandidates(nodes, 70, {}, options).empty());
}

// A robot circling a room smaller than the radius: past twice the radius of trajectory its
// own earlier lap is another pass, even with consecutive ids; a node in LTM (an id missing)
// does not cut the current pass.
TEST(ProximityCandidates, ALongLoopWithinTheRadiusIsClosedAndALtmGapIsStepped) {
  LocalMapOptions options;
  std::map<NodeId, PlacedNode> circle;
  const double radius = 2.0;  // a 12.6 m lap, 0.5 m per node: 25 nodes a lap
  for (NodeId id = 1; id <= 60; ++id) {
    const double angle = (id - 1) * 0.5 / radius;
    circle[id] = {planar(radius * std::cos(angle), radius * std::sin(angle), angle + M_PI / 2), 1};
  }
  const std::vector<NodeId> candidates = proximityCandidates(circle, 60, {}, options);
  ASSERT_EQ(candidates.size(), 1U);
  // 20 m of trajectory back from node 60 is node 20; node 60 is at 29.5 m, the same place as
  // node 60 - 25.13 / 0.5 = node 9.7 on the first lap.
  EXPECT_LE(candidates.front(), 19);
  const Transform relative = circle.at(60).pose.inverse() * circle.at(candidates.front()).pose;
  EXPECT_LT(relative.translation().norm(), 0.3);
  // Nodes 50-55 in LTM: the current pass still reaches back across them (no candidate there).
  for (NodeId id = 50; id <= 55; ++id) circle.erase(id);
  for (const NodeId id : proximityCandidates(circle, 60, {}, options)) EXPECT_LT(id, 40);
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
