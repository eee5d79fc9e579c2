// End to end on the simulated building: its first two sessions in full, mapped online through
// Rtabmap::process. Labelled end_to_end (not run again under the sanitizers: 454 RGB-D frames).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>

#include "engram/eval/trajectory_evaluation.hpp"
#include "engram/graph/components.hpp"
#include "engram/io/tum_rgbd.hpp"
#include "engram/rtabmap.hpp"
#include "engram/sim/world.hpp"
#include "test_data.hpp"

namespace engram {
namespace {

// The built-in building's first two sessions in full (454 frames at 320x240): mapped online
// into one database, they are joined by inter-session loop closures, none of them false, and
// the global map stays close to the ground truth.
TEST(SimulatedSessions, TwoSessionsAreJoinedWithoutFalseLoopClosures) {
  const testing::TemporaryDirectory folder;
  sim::WorldOptions world;
  world.sessions = 2;
  world.camera = sim::cameraOfSize(sim::defaultCamera(), cv::Size(320, 240));
  sim::writeWorld(sim::defaultFloorPlan(), world, folder.path().string());
  RtabmapOptions options;
  options.registration.planar = true;
  options.storage.database_path = folder.file("map.db");
  Rtabmap rtabmap(options);
  std::map<NodeId, Transform> truth;
  std::map<NodeId, double> stamp;
  for (const char* name : {"session_1", "session_2"}) {
    const io::TumRgbdDataset session((folder.path() / name).string());
    rtabmap.startNewSession();
    for (std::size_t k = 0; k < session.size(); ++k) {
      const SensorData frame = session.frame(k);
      const NodeId node = rtabmap.process(frame).node_id;
      if (!truth.count(node)) {  // a merged frame stands for its node's place
        truth[node] = *frame.ground_truth;
        stamp[node] = frame.stamp;
      }
    }
  }
  PoseGraph graph;
  const graph::OptimizationResult optimized = rtabmap.optimizeGlobalMap(&graph);
  std::size_t inter = 0;
  for (const Link& link : graph.links) {
    if (link.kind != LinkKind::kGlobalLoopClosure && link.kind != LinkKind::kProximityLoopClosure)
      continue;
    const Transform error =
        (truth.at(link.from).inverse() * truth.at(link.to)).inverse() * link.transform;
    EXPECT_LT(error.translation().norm(), 1.0)
        << "false loop closure " << link.from << " -> " << link.to;
    inter += rtabmap.storage().loadNode(link.from)->map_id !=
             rtabmap.storage().loadNode(link.to)->map_id;
  }
  EXPECT_GT(inter, 0u) << "the sessions are joined";
  io::Trajectory estimate, ground_truth;
  for (const auto& [node, pose] : optimized.poses) {
    estimate.push_back({stamp.at(node), pose});
    ground_truth.push_back({stamp.at(node), truth.at(node)});
  }
  std::sort(estimate.begin(), estimate.end(), [](auto& a, auto& b) { return a.stamp < b.stamp; });
  std::sort(ground_truth.begin(), ground_truth.end(),
            [](auto& a, auto& b) { return a.stamp < b.stamp; });
  const eval::AteResult ate = eval::absoluteTrajectoryError(ground_truth, estimate);
  EXPECT_EQ(graph::connectedComponent(graph, graph::newestNode(graph)).size(), truth.size())
      << "one global map";
  EXPECT_EQ(ate.pairs.size(), optimized.poses.size());
  // Session 1 never revisits its own places, so its odometry drift stays in the map (0.55 m
  // measured); the bound is the loop-closure criteria's 1 m.
  EXPECT_LT(ate.translation.rmse, 1.0);
  std::printf("two sessions: %zu nodes, %zu inter-session loop closures, ATE %.3f m\n",
              optimized.poses.size(), inter, ate.translation.rmse);
}

}  // namespace
}  // namespace engram
