// The offline global optimisation of the whole graph kept in a storage (storage::loadStoredGraph,
// then graph::optimizeGlobalGraph): two sessions, each in its own odometry frame, joined by one
// loop closure; nodes in LTM, WM and STM alike.
#include "engram/storage/stored_graph.hpp"

#include <gtest/gtest.h>

#include "engram/graph/components.hpp"
#include "engram/graph/global_graph.hpp"
#include "engram/storage/storage.hpp"
#include "stored_maps.hpp"
#include "synthetic_graphs.hpp"

namespace engram::graph {
namespace {

// The graph of a storage, optimised (what report::writeReport and optimizeGlobalMap do).
OptimizationResult optimizeStoredGraph(const storage::Storage& store, PoseGraph* graph = nullptr) {
  PoseGraph loaded = storage::loadStoredGraph(store);
  OptimizationResult result = optimizeGlobalGraph(loaded);
  if (graph != nullptr) *graph = std::move(loaded);
  return result;
}

TEST(OptimizeStoredGraph, JoinsTheSessionsOfAStorageThroughTheirLoopClosure) {
  storage::InMemoryStorage store;
  const std::map<NodeId, Transform> truth = testing::writeTwoSessionMap(store);

  const PoseGraph graph = storage::loadStoredGraph(store);
  EXPECT_EQ(graph.poses.size(), 12u);
  EXPECT_EQ(graph.links.size(), 12u) << "10 odometry links and two loop closures, each once";
  EXPECT_TRUE(graph.poses.at(7).isApprox(Transform::Identity()))
      << "session 2 in its own odometry frame";

  PoseGraph optimised_graph;
  const OptimizationResult result = optimizeStoredGraph(store, &optimised_graph);
  EXPECT_EQ(optimised_graph.links.size(), 12u);
  // From the poses chained along the tree, the 5 cm error of one odometry link is spread over
  // the loop 5 -> 8 -> 9 -> 10 -> 3 -> 4 -> 5.
  std::printf("chi2 %.6f -> %.6f, largest position error %.4f m\n", result.chi2_initial,
              result.chi2_final, testing::maxRelativeTranslationError(result.poses, truth, 12));
  // The chained guess (breadth-first tree from node 12) holds every link but the loop closure
  // 5 -> 8, which it misses by the 5 cm of the bad odometry: chi² = 100 * 0.05^2.
  EXPECT_NEAR(result.chi2_initial, 0.25, 1e-9);
  EXPECT_LT(result.chi2_final, 0.5 * result.chi2_initial);
  // Spread over the loop, the 5 cm error leaves every node closer to the truth than the guess.
  EXPECT_LT(testing::maxRelativeTranslationError(result.poses, truth, 12),
            testing::maxRelativeTranslationError(chainedPoses(graph, 12), truth, 12));
  EXPECT_TRUE(result.poses.at(12).matrix() == graph.poses.at(12).matrix())
      << "rooted at the newest node";
}

TEST(OptimizeStoredGraph, AnEmptyStorageGivesAnEmptyResult) {
  const storage::InMemoryStorage store;
  const OptimizationResult result = optimizeStoredGraph(store);
  EXPECT_TRUE(result.poses.empty());
  EXPECT_TRUE(result.converged);
}

}  // namespace
}  // namespace engram::graph
