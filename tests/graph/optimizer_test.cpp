// The Optimizer: strategies, two sessions joined by one loop closure, the 3-sigma rejection of
// a corrupted loop closure, and the error in standard deviations it relies on.
#include "engram/graph/optimizer.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "engram/core/errors.hpp"
#include "engram/io/pose_graph_io.hpp"
#include "synthetic_graphs.hpp"
#include "test_data.hpp"

namespace engram::graph {
namespace {

std::map<NodeId, Transform> truthOf(const testing::SquareGraph& square) {
  std::map<NodeId, Transform> truth;
  for (std::size_t k = 0; k < square.truth.size(); ++k)
    truth[static_cast<NodeId>(k + 1)] = square.truth[k];
  return truth;
}

TEST(OptimizerStrategy, NamesRoundTrip) {
  for (OptimizerStrategy strategy : {OptimizerStrategy::kToro, OptimizerStrategy::kGaussNewton,
                                     OptimizerStrategy::kToroThenGaussNewton}) {
    EXPECT_EQ(optimizerStrategyFromString(toString(strategy)), strategy);
  }
  EXPECT_EQ(optimizerStrategyFromString("toro+gn"), OptimizerStrategy::kToroThenGaussNewton);
  EXPECT_FALSE(optimizerStrategyFromString("g2o").has_value());
}

TEST(PoseGraphOptimizer, RefusesInvalidOptionsAndBadArguments) {
  OptimizerOptions options;
  options.rejection_sigmas = -1.0;
  EXPECT_THROW(PoseGraphOptimizer{options}, InvalidOptionsError);
  options = {};
  options.gauss_newton.kernel_width = 0.0;
  EXPECT_THROW(PoseGraphOptimizer{options}, InvalidOptionsError);
  const PoseGraph graph = testing::squareGraph(GraphDimension::k2D, 0.1, 1).graph;
  const PoseGraphOptimizer optimizer;
  EXPECT_THROW(optimizer.optimize(graph, 99, {}), LogicError);
  EXPECT_THROW(optimizer.optimize(graph, 1, {graph.links.size()}), LogicError);
}

TEST(PoseGraphOptimizer, EveryStrategyReachesTheOptimumOfANoisySquare) {
  for (const GraphDimension dimension : {GraphDimension::k2D, GraphDimension::k3D}) {
    const testing::SquareGraph square = testing::squareGraph(dimension, 0.2, 13);
    for (OptimizerStrategy strategy : {OptimizerStrategy::kToro, OptimizerStrategy::kGaussNewton,
                                       OptimizerStrategy::kToroThenGaussNewton}) {
      OptimizerOptions options;
      options.strategy = strategy;
      const OptimizationResult result = PoseGraphOptimizer(options).optimize(square.graph, 8, {});
      const double error = testing::maxRelativeTranslationError(result.poses, truthOf(square), 8);
      std::printf("%s %s: chi2 %.6g -> %.6g, %d iterations, largest position error %.2e m\n",
                  dimension == GraphDimension::k2D ? "2D" : "3D",
                  std::string(toString(strategy)).c_str(), result.chi2_initial, result.chi2_final,
                  result.iterations, error);
      // TORO alone converges slowly near the optimum; the exact refinement reaches it.
      EXPECT_LT(error, strategy == OptimizerStrategy::kToro ? 0.05 : 1e-6);
      EXPECT_TRUE(result.poses.at(8).matrix() == square.graph.poses.at(8).matrix())
          << "the root keeps its pose exactly";
    }
  }
}

// Session 2 starts at the origin of its own odometry frame, somewhere unknown in session 1's
// map; one loop closure joins them. Optimised from the newest node, both sessions take their
// true relative places.
TEST(PoseGraphOptimizer, JoinsTwoSessionsThroughOneLoopClosure) {
  for (const GraphDimension dimension : {GraphDimension::k2D, GraphDimension::k3D}) {
    PoseGraph graph;
    graph.dimension = dimension;
    std::map<NodeId, Transform> truth;
    for (int k = 0; k < 10; ++k) {
      const double a = 0.4 * k;
      truth[k + 1] = makePlanarTransform(5.0 * std::cos(a), 5.0 * std::sin(a), a + M_PI / 2.0);
      // Session 2 drives the same circle the other way round, 0.5 m outside.
      truth[k + 11] = makePlanarTransform(5.5 * std::cos(3.0 - 0.4 * k),
                                          5.5 * std::sin(3.0 - 0.4 * k), 1.0 - 0.4 * k);
    }
    for (int session = 0; session < 2; ++session) {
      const NodeId first = session == 0 ? 1 : 11;
      // Odometry frame of the session: its first pose is the identity.
      const Transform T_odom_world = truth.at(first).inverse();
      for (NodeId id = first; id < first + 10; ++id) {
        graph.poses[id] = T_odom_world * truth.at(id);
        if (id > first)
          graph.links.push_back(testing::exactLink(id - 1, id, truth.at(id - 1), truth.at(id)));
      }
    }
    graph.links.push_back(
        testing::exactLink(4, 17, truth.at(4), truth.at(17), 100.0, LinkKind::kGlobalLoopClosure));
    const std::size_t loop_closure = graph.links.size() - 1;

    const OptimizationResult result = PoseGraphOptimizer().optimize(graph, 20, {loop_closure});
    const double error = testing::maxRelativeTranslationError(result.poses, truth, 20);
    std::printf("two sessions (%s): chi2 %.3f -> %.3g, largest position error %.2e m\n",
                dimension == GraphDimension::k2D ? "2D" : "3D", result.chi2_initial,
                result.chi2_final, error);
    EXPECT_GT(result.chi2_initial, 1000.0);
    EXPECT_LT(result.chi2_final, 1e-10);
    EXPECT_LT(error, 1e-6);
    EXPECT_TRUE(result.rejected_links.empty());
    EXPECT_TRUE(result.poses.at(20).matrix() == graph.poses.at(20).matrix())
        << "the root (newest node) stays";
  }
}

TEST(PoseGraphOptimizer, RejectsACorruptedLoopClosureAndKeepsThePreviousPoses) {
  for (const GraphDimension dimension : {GraphDimension::k2D, GraphDimension::k3D}) {
    testing::SquareGraph square = testing::squareGraph(dimension, 0.0, 1);
    PoseGraph& graph = square.graph;
    for (std::size_t k = 0; k < square.truth.size(); ++k)
      graph.poses[static_cast<NodeId>(k + 1)] = square.truth[k];
    // A loop closure 1.5 m (15 sigma) off, between nodes on opposite sides of the square.
    Link corrupted = testing::exactLink(2, 7, square.truth[1], square.truth[6], 100.0,
                                        LinkKind::kGlobalLoopClosure);
    corrupted.transform = corrupted.transform * makePlanarTransform(1.5, 0.0, 0.0);
    graph.links.push_back(corrupted);
    const std::size_t corrupted_index = graph.links.size() - 1;
    // A good loop closure added in the same frame, measured with 0.5 sigma of error.
    Link good = testing::exactLink(3, 6, square.truth[2], square.truth[5], 100.0,
                                   LinkKind::kGlobalLoopClosure);
    good.transform = good.transform * makePlanarTransform(0.05, 0.0, 0.0);
    graph.links.push_back(good);
    const std::size_t good_index = graph.links.size() - 1;

    const OptimizationResult result =
        PoseGraphOptimizer().optimize(graph, 8, {corrupted_index, good_index});
    std::printf("corrupted loop closure (%s): %s\n", dimension == GraphDimension::k2D ? "2D" : "3D",
                result.message.c_str());
    ASSERT_EQ(result.rejected_links, std::vector<std::size_t>{corrupted_index});
    for (const auto& [id, pose] : graph.poses)
      EXPECT_TRUE(result.poses.at(id).isApprox(pose)) << id;

    // Without the corrupted link, the good one is kept and the poses move to honour it.
    graph.links.erase(graph.links.begin() + static_cast<std::ptrdiff_t>(corrupted_index));
    const OptimizationResult clean = PoseGraphOptimizer().optimize(graph, 8, {corrupted_index});
    EXPECT_TRUE(clean.rejected_links.empty());
    EXPECT_GT(clean.chi2_initial, clean.chi2_final);

    // With the rejection off, the corrupted link stays and bends the map.
    graph.links.push_back(corrupted);
    OptimizerOptions no_rejection;
    no_rejection.rejection_sigmas = 0.0;
    const OptimizationResult bent =
        PoseGraphOptimizer(no_rejection).optimize(graph, 8, {graph.links.size() - 1});
    EXPECT_TRUE(bent.rejected_links.empty());
    EXPECT_GT(testing::maxRelativeTranslationError(bent.poses, truthOf(square), 8), 0.2);
  }
}

TEST(PoseGraphOptimizer, RefusesBadLinksNamingThem) {
  for (const char* field : {"nan", "negative", "asymmetric"}) {
    PoseGraph graph = testing::squareGraph(GraphDimension::k2D, 0.1, 1).graph;
    Matrix6d& omega = graph.links[3].information;
    if (std::string(field) == "nan") omega(1, 1) = std::nan("");
    if (std::string(field) == "negative") omega(5, 5) = -1.0;
    if (std::string(field) == "asymmetric") omega(0, 1) = 5.0;
    try {
      PoseGraphOptimizer().optimize(graph, 8, {});
      ADD_FAILURE() << field << ": no error";
    } catch (const DataError& error) {
      EXPECT_NE(std::string(error.what()).find("link 3 (4 -> 5): information"), std::string::npos)
          << error.what();
    }
  }
}

TEST(PoseGraphOptimizer, ToleratesSelfLoopsParallelLinksAndLinksToUnknownNodes) {
  testing::SquareGraph square = testing::squareGraph(GraphDimension::k3D, 0.2, 21);
  PoseGraph& graph = square.graph;
  graph.links.push_back(graph.links[2]);  // parallel to an existing link
  graph.links.push_back(testing::exactLink(3, 3, square.truth[2], square.truth[2]));
  graph.links.push_back(
      testing::exactLink(3, 77, square.truth[2], square.truth[0]));  // 77 has no pose
  graph.poses[50] = makeTransform(9.0, 9.0, 9.0, 0.0, 0.0, 0.0);     // a node without links
  for (OptimizerStrategy strategy : {OptimizerStrategy::kToro, OptimizerStrategy::kGaussNewton,
                                     OptimizerStrategy::kToroThenGaussNewton}) {
    OptimizerOptions options;
    options.strategy = strategy;
    const OptimizationResult result = PoseGraphOptimizer(options).optimize(graph, 8, {});
    EXPECT_EQ(result.poses.size(), graph.poses.size());
    EXPECT_LT(result.chi2_final, result.chi2_initial) << toString(strategy);
    EXPECT_TRUE(result.poses.at(50).matrix() == graph.poses.at(50).matrix());
    // Rooted at the lone node: nothing moves.
    const OptimizationResult lone = PoseGraphOptimizer(options).optimize(graph, 50, {});
    for (const auto& [id, pose] : graph.poses)
      EXPECT_TRUE(lone.poses.at(id).matrix() == pose.matrix()) << id;
  }
}

TEST(LinkErrorInSigmas, UsesTheMarginalStandardDeviationOfEachAxis) {
  Link link;
  link.from = 1;
  link.to = 2;
  link.transform = Transform::Identity();
  link.information = Matrix6d::Zero();
  link.information(0, 0) = 100.0;  // sigma_x = 0.1
  link.information(1, 1) = 4.0;    // sigma_y = 0.5
  link.information(5, 5) = 400.0;  // sigma_theta = 0.05
  const Transform from = Transform::Identity();
  EXPECT_NEAR(
      linkErrorInSigmas(GraphDimension::k2D, from, makePlanarTransform(0.3, 0.0, 0.0), link), 3.0,
      1e-9);
  EXPECT_NEAR(
      linkErrorInSigmas(GraphDimension::k2D, from, makePlanarTransform(0.0, 1.0, 0.0), link), 2.0,
      1e-9);
  EXPECT_NEAR(
      linkErrorInSigmas(GraphDimension::k2D, from, makePlanarTransform(0.0, 0.0, 0.2), link), 4.0,
      1e-9);
  // Correlated x and y: the marginal deviation comes from the covariance, not 1 / sqrt(Omega_xx).
  link.information(0, 1) = link.information(1, 0) = 15.0;
  const double sigma_x = std::sqrt(4.0 / (100.0 * 4.0 - 15.0 * 15.0));
  EXPECT_NEAR(
      linkErrorInSigmas(GraphDimension::k2D, from, makePlanarTransform(0.3, 0.0, 0.0), link),
      std::max(0.3 / sigma_x, 0.0), 1e-9);
}

TEST(PoseGraphOptimizer, ToroThenLevenbergMarquardtReachesTheBestKnownOptimumOnRealGraphs) {
  ENGRAM_REQUIRE_DATA(folder, "posegraphs");
  // REFERENCE.md's best known chi² (MIT is a local-minimum trap for a local solver alone).
  const std::vector<std::pair<const char*, double>> files = {{"MIT.g2o", 41.163269},
                                                             {"w100.graph", 1.137825},
                                                             {"intel.g2o", 45.004696},
                                                             {"smallGrid3D.g2o", 458.153784}};
  for (const auto& [name, best] : files) {
    const PoseGraph graph = io::readPoseGraph((folder / name).string());
    const OptimizationResult result =
        PoseGraphOptimizer().optimize(graph, graph.poses.rbegin()->first, {});
    std::printf("%s: chi2 %.6f -> %.6f (best known %.6f), %d iterations\n", name,
                result.chi2_initial, result.chi2_final, best, result.iterations);
    EXPECT_LT(result.chi2_final, best * 1.001) << name;
  }
}

TEST(PoseGraphOptimizer, RejectsATightLoopClosureThatBendsTheOdometry) {
  // Ten nodes 1 m apart, odometry links of 1 cm, and a loop closure that says the ends are
  // 10 m apart instead of 9, with 0.1 mm of claimed precision. The optimum honours it almost
  // exactly (its own error is 0.1 sigma) and pushes 11 cm into every odometry link (11 sigma):
  // the new link made the graph inconsistent and is rejected all the same.
  for (const GraphDimension dimension : {GraphDimension::k2D, GraphDimension::k3D}) {
    PoseGraph graph;
    graph.dimension = dimension;
    std::vector<Transform> truth;
    for (int k = 0; k < 10; ++k) {
      truth.push_back(makePlanarTransform(k, 0.0, 0.0));
      graph.poses[k + 1] = truth.back();
    }
    for (NodeId k = 1; k < 10; ++k)
      graph.links.push_back(testing::exactLink(k, k + 1, truth[static_cast<std::size_t>(k - 1)],
                                               truth[static_cast<std::size_t>(k)], 1e4));
    Link loop = testing::exactLink(10, 1, truth[9], truth[0], 1e8, LinkKind::kGlobalLoopClosure);
    loop.transform = makePlanarTransform(-10.0, 0.0, 0.0);
    graph.links.push_back(loop);
    const OptimizationResult result = PoseGraphOptimizer().optimize(graph, 10, {9});
    EXPECT_EQ(result.rejected_links, std::vector<std::size_t>{9});
    for (const auto& [id, pose] : graph.poses)
      EXPECT_TRUE(result.poses.at(id).isApprox(pose)) << "previous poses kept: " << id;
  }
}

TEST(PoseGraphOptimizer, AcceptsTrueLoopClosuresOfHonestlyNoisyOdometry) {
  // A 100-node circle driven with odometry noise drawn from its own covariance (1 cm, 0.01 rad),
  // closed by an exact loop closure: the added chi2 follows chi2(3), so at 3 sigma nearly every
  // run keeps it. 100 links with 3 axes each: a test on the largest single error would reject
  // many of them by chance.
  std::mt19937 random(17);
  std::normal_distribution<double> noise(0.0, 0.01);
  int accepted = 0;
  constexpr int kRuns = 40;
  for (int run = 0; run < kRuns; ++run) {
    PoseGraph graph;
    graph.dimension = GraphDimension::k2D;
    const Transform step = makePlanarTransform(2.0 * M_PI * 10.0 / 100.0, 0.0, 2.0 * M_PI / 100.0);
    Transform truth = Transform::Identity(), odometry = Transform::Identity();
    std::vector<Transform> truths = {truth};
    graph.poses[1] = odometry;
    for (NodeId k = 1; k < 100; ++k) {
      truth = truth * step;
      truths.push_back(truth);
      Link link;
      link.from = k;
      link.to = k + 1;
      link.transform = step * makePlanarTransform(noise(random), noise(random), noise(random));
      link.information = Matrix6d::Identity() * 1e4;
      odometry = odometry * link.transform;
      graph.poses[k + 1] = odometry;
      graph.links.push_back(link);
    }
    graph.links.push_back(
        testing::exactLink(100, 1, truths[99], truths[0], 1e4, LinkKind::kGlobalLoopClosure));
    const OptimizationResult result =
        PoseGraphOptimizer().optimize(graph, 100, {graph.links.size() - 1});
    accepted += result.rejected_links.empty() ? 1 : 0;
  }
  EXPECT_GE(accepted, kRuns - 2) << accepted << " of " << kRuns << " true loop closures kept";
}

}  // namespace
}  // namespace engram::graph
