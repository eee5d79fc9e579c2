// Unit tests of engram/loop/bayes_filter.hpp (algorithm notes section 4).
#include "engram/loop/bayes_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <deque>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "engram/loop/likelihood.hpp"

namespace engram::loop {
namespace {

constexpr double kTolerance = 1e-12;

// A small graph with neighbour links (one hop each) and loop-closure links (same depth), and
// the neighbourhood function the filter expects (a 0-1 breadth-first search). It counts the
// calls per node so that tests can see which columns were built.
class TestGraph {
 public:
  static TestGraph chain(NodeId first, NodeId last) {
    TestGraph graph;
    for (NodeId node = first; node < last; ++node) graph.addNeighborLink(node, node + 1);
    return graph;
  }

  void addNeighborLink(NodeId a, NodeId b) {
    neighbors_[a].insert(b);
    neighbors_[b].insert(a);
  }
  void addLoopClosureLink(NodeId a, NodeId b) {
    loop_closures_[a].insert(b);
    loop_closures_[b].insert(a);
  }

  std::map<NodeId, int> neighborhood(NodeId start, int max_depth) {
    ++calls_[start];
    last_max_depth_ = max_depth;
    std::map<NodeId, int> depths{{start, 0}};
    std::deque<NodeId> queue{start};
    while (!queue.empty()) {
      const NodeId node = queue.front();
      queue.pop_front();
      const int depth = depths.at(node);
      for (NodeId next : linked(loop_closures_, node)) {
        if (relax(depths, next, depth)) queue.push_front(next);
      }
      if (depth == max_depth) continue;
      for (NodeId next : linked(neighbors_, node)) {
        if (relax(depths, next, depth + 1)) queue.push_back(next);
      }
    }
    return depths;
  }

  NeighborhoodFunction function() {
    return [this](NodeId node, int max_depth, int /*full_depth*/, std::size_t /*max_nodes*/) {
      const std::map<NodeId, int> depths = neighborhood(node, max_depth);
      return Neighborhood(depths.begin(), depths.end());
    };
  }

  // Nodes whose neighbourhood was asked since the last call, then forgets them.
  std::set<NodeId> takeCalledNodes() {
    std::set<NodeId> nodes;
    for (const auto& entry : calls_) nodes.insert(entry.first);
    calls_.clear();
    return nodes;
  }
  int lastMaxDepth() const { return last_max_depth_; }

 private:
  static std::set<NodeId> linked(const std::map<NodeId, std::set<NodeId>>& links, NodeId node) {
    auto found = links.find(node);
    return found == links.end() ? std::set<NodeId>{} : found->second;
  }
  static bool relax(std::map<NodeId, int>& depths, NodeId node, int depth) {
    auto found = depths.find(node);
    if (found != depths.end() && found->second <= depth) return false;
    depths[node] = depth;
    return true;
  }

  std::map<NodeId, std::set<NodeId>> neighbors_;
  std::map<NodeId, std::set<NodeId>> loop_closures_;
  std::map<NodeId, int> calls_;
  int last_max_depth_ = -1;
};

std::vector<NodeId> range(NodeId first, NodeId last) {
  std::vector<NodeId> nodes;
  for (NodeId node = first; node <= last; ++node) nodes.push_back(node);
  return nodes;
}

double sumOf(const std::map<NodeId, double>& distribution) {
  double sum = 0.0;
  for (const auto& entry : distribution) sum += entry.second;
  return sum;
}

std::set<NodeId> keysOf(const std::map<NodeId, double>& distribution) {
  std::set<NodeId> keys;
  for (const auto& entry : distribution) keys.insert(entry.first);
  return keys;
}

// --- Options -------------------------------------------------------------------------------

TEST(BayesFilterOptions, DefaultsAreValid) {
  const BayesFilterOptions options;
  EXPECT_EQ(options.validate(), std::nullopt);
  ASSERT_EQ(options.prediction_coefficients.size(), 18U);
  EXPECT_EQ(options.prediction_coefficients[0], 0.1);
  EXPECT_EQ(options.prediction_coefficients[1], 0.36);
  EXPECT_EQ(options.virtual_place_prior, 0.9);
  EXPECT_EQ(options.max_column_size, 132);
}

// Expects `options.validate()` to fail with a message naming `field`.
void expectInvalid(const BayesFilterOptions& options, const std::string& field) {
  const std::optional<std::string> error = options.validate();
  ASSERT_TRUE(error.has_value()) << field;
  EXPECT_NE(error->find("BayesFilterOptions::" + field), std::string::npos) << *error;
  EXPECT_NE(error->find("violated"), std::string::npos) << *error;
}

TEST(BayesFilterOptions, InvalidFieldsAreNamed) {
  for (double prior : {0.0, 1.0, -0.2, std::numeric_limits<double>::quiet_NaN()}) {
    BayesFilterOptions options;
    options.virtual_place_prior = prior;
    expectInvalid(options, "virtual_place_prior");
  }
  BayesFilterOptions options;
  options.prediction_coefficients = {0.1};
  expectInvalid(options, "prediction_coefficients.size()");
  options.prediction_coefficients = {0.1, 0.5, -0.01};
  expectInvalid(options, "prediction_coefficients[2]");
  options.prediction_coefficients = {0.1, std::numeric_limits<double>::infinity()};
  expectInvalid(options, "prediction_coefficients[1]");
  options.prediction_coefficients = {1.0, 0.5};
  expectInvalid(options, "prediction_coefficients[0]");
  options.prediction_coefficients = {0.0, 0.5};
  EXPECT_EQ(options.validate(), std::nullopt);
}

TEST(BayesFilter, ConstructorRejectsInvalidOptions) {
  BayesFilterOptions options;
  options.virtual_place_prior = 1.5;
  EXPECT_THROW(BayesFilter{options}, InvalidOptionsError);
}

// --- Prediction columns --------------------------------------------------------------------

TEST(BayesFilter, PosteriorIsVirtualPlaceBeforeFirstUpdate) {
  BayesFilter filter;
  EXPECT_EQ(filter.posterior(), (std::map<NodeId, double>{{kVirtualPlaceId, 1.0}}));
  EXPECT_TRUE(filter.predictionColumn(3).empty());
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 0U);
}

TEST(BayesFilter, ChainColumnFollowsCoefficientsByDepth) {
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter;
  filter.update(range(1, 6), {}, graph.function(), {});
  EXPECT_EQ(graph.lastMaxDepth(), 16);  // 18 coefficients: vp, self, then depths 1..16.
  // Column of 3: self 0.36, depth 1 (2, 4) 0.30, depth 2 (1, 5) 0.16, depth 3 (6) 0.062;
  // sum 1.342, rescaled by 0.9 / 1.342 so that the places sum to 0.9.
  const std::map<NodeId, double> column = filter.predictionColumn(3);
  ASSERT_EQ(keysOf(column), (std::set<NodeId>{kVirtualPlaceId, 1, 2, 3, 4, 5, 6}));
  EXPECT_NEAR(column.at(kVirtualPlaceId), 0.1, kTolerance);
  EXPECT_NEAR(column.at(3), 0.24143070044709392, kTolerance);  // 0.36 * 0.9 / 1.342
  EXPECT_NEAR(column.at(2), 0.20119225037257826, kTolerance);  // 0.30 * 0.9 / 1.342
  EXPECT_NEAR(column.at(4), 0.20119225037257826, kTolerance);
  EXPECT_NEAR(column.at(1), 0.10730253353204175, kTolerance);  // 0.16 * 0.9 / 1.342
  EXPECT_NEAR(column.at(5), 0.10730253353204175, kTolerance);
  EXPECT_NEAR(column.at(6), 0.04157973174366618, kTolerance);  // 0.062 * 0.9 / 1.342
  EXPECT_NEAR(sumOf(column), 1.0, kTolerance);
  for (NodeId place : range(1, 6)) EXPECT_NEAR(sumOf(filter.predictionColumn(place)), 1.0, 1e-12);
}

TEST(BayesFilter, NeighbourOutsideWorkingMemoryGivesMassToDiagonal) {
  TestGraph graph = TestGraph::chain(1, 6);  // 6 is in the graph but not in WM (e.g. in STM).
  BayesFilter filter;
  filter.update(range(1, 5), {}, graph.function(), {});
  // Column of 3: 6's 0.062 joins the self 0.36: (0.36 + 0.062) * 0.9 / 1.342.
  const std::map<NodeId, double> column = filter.predictionColumn(3);
  ASSERT_EQ(keysOf(column), (std::set<NodeId>{kVirtualPlaceId, 1, 2, 3, 4, 5}));
  EXPECT_NEAR(column.at(3), 0.28301043219076005, kTolerance);
  EXPECT_NEAR(column.at(2), 0.20119225037257826, kTolerance);
  EXPECT_NEAR(column.at(5), 0.10730253353204175, kTolerance);
  EXPECT_NEAR(sumOf(column), 1.0, kTolerance);
}

TEST(BayesFilter, LoopClosureLinkKeepsTheDepth) {
  TestGraph graph = TestGraph::chain(1, 6);
  graph.addLoopClosureLink(3, 6);
  BayesFilter filter;
  filter.update(range(1, 6), {}, graph.function(), {});
  // From 3: 3 and 6 at depth 0 (0.36 each), 2, 4, 5 at depth 1 (0.30), 1 at depth 2 (0.16);
  // sum 1.78, scale 0.9 / 1.78.
  const std::map<NodeId, double> column = filter.predictionColumn(3);
  EXPECT_NEAR(column.at(3), 0.18202247191011237, kTolerance);
  EXPECT_NEAR(column.at(6), 0.18202247191011237, kTolerance);
  EXPECT_NEAR(column.at(2), 0.15168539325842698, kTolerance);
  EXPECT_NEAR(column.at(4), 0.15168539325842698, kTolerance);
  EXPECT_NEAR(column.at(5), 0.15168539325842698, kTolerance);
  EXPECT_NEAR(column.at(1), 0.08089887640449439, kTolerance);
  EXPECT_NEAR(column.at(kVirtualPlaceId), 0.1, kTolerance);
}

TEST(BayesFilter, ShortCoefficientsLimitTheDepth) {
  BayesFilterOptions options;
  options.prediction_coefficients = {0.2, 0.5, 0.3};
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter(options);
  filter.update(range(1, 6), {}, graph.function(), {});
  EXPECT_EQ(graph.lastMaxDepth(), 1);
  // From 3: self 0.5, 2 and 4 0.3; sum 1.1, scale 0.8 / 1.1.
  const std::map<NodeId, double> column = filter.predictionColumn(3);
  ASSERT_EQ(keysOf(column), (std::set<NodeId>{kVirtualPlaceId, 2, 3, 4}));
  EXPECT_NEAR(column.at(3), 0.36363636363636365, kTolerance);
  EXPECT_NEAR(column.at(2), 0.21818181818181817, kTolerance);
  EXPECT_NEAR(column.at(kVirtualPlaceId), 0.2, kTolerance);
}

TEST(BayesFilter, VirtualPlaceColumnSpreadsEvenly) {
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter;
  EXPECT_TRUE(filter.predictionColumn(kVirtualPlaceId).empty());
  filter.update({1, 2, 3, 4}, {}, graph.function(), {});
  // P(vp | vp) = 0.9, P(j | vp) = 0.1 / 4.
  const std::map<NodeId, double> column = filter.predictionColumn(kVirtualPlaceId);
  ASSERT_EQ(keysOf(column), (std::set<NodeId>{kVirtualPlaceId, 1, 2, 3, 4}));
  EXPECT_NEAR(column.at(kVirtualPlaceId), 0.9, kTolerance);
  for (NodeId place : {1, 2, 3, 4}) EXPECT_NEAR(column.at(place), 0.025, kTolerance);
}

// --- Posterior -----------------------------------------------------------------------------

TEST(BayesFilter, FirstUpdatesMatchHandComputedPosterior) {
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter;
  // From {vp: 1}: predicted vp 0.9, each place 0.1 / 6; L_3 = 4: total 0.9 + 5/60 + 4/60 = 1.05.
  const std::map<NodeId, double> first =
      filter.update(range(1, 6), {{3, 4.0}, {kVirtualPlaceId, 1.0}}, graph.function(), {});
  EXPECT_NEAR(first.at(kVirtualPlaceId), 0.9 / 1.05, kTolerance);  // 0.857142857142857
  EXPECT_NEAR(first.at(3), (4.0 / 60.0) / 1.05, kTolerance);       // 0.063492063492063
  EXPECT_NEAR(first.at(1), (1.0 / 60.0) / 1.05, kTolerance);       // 0.015873015873016
  EXPECT_NEAR(sumOf(first), 1.0, kTolerance);
  // Flat step: vp = 0.1 * (1 - 6/7) + 0.9 * 6/7 = 5.5 / 7 (columns of places send 0.1 to vp).
  const std::map<NodeId, double> second =
      filter.update(range(1, 6), {{kVirtualPlaceId, 1.0}}, graph.function(), {});
  EXPECT_NEAR(second.at(kVirtualPlaceId), 5.5 / 7.0, kTolerance);  // 0.785714285714286
  EXPECT_GT(second.at(3), second.at(2));
  EXPECT_GT(second.at(2), second.at(1));
  EXPECT_NEAR(sumOf(second), 1.0, kTolerance);
  EXPECT_EQ(filter.posterior(), second);
}

// The adjusted likelihood of a frame that sees place 5 again (raw scores: 5 high, its
// neighbours 4 and 6 medium, the others low).
std::map<NodeId, double> revisitLikelihood() {
  std::map<NodeId, double> raw;
  for (NodeId place : range(1, 20)) raw[place] = 0.02;
  raw[5] = 0.4;
  raw[4] = 0.15;
  raw[6] = 0.15;
  return adjustLikelihood(raw);
}

// Equal raw scores everywhere: L = 1 for places and 2 for vp (sigma = 0).
std::map<NodeId, double> flatLikelihood() {
  std::map<NodeId, double> raw;
  for (NodeId place : range(1, 20)) raw[place] = 0.05;
  return adjustLikelihood(raw);
}

TEST(BayesFilter, RevisitConcentratesThePosteriorOnThePlace) {
  TestGraph graph = TestGraph::chain(1, 20);
  BayesFilter filter;
  for (int frame = 0; frame < 5; ++frame) {
    filter.update(range(1, 20), flatLikelihood(), graph.function(), {});
  }
  EXPECT_LT(selectHypothesis(filter.posterior()).value, 0.11);
  for (int frame = 0; frame < 4; ++frame) {
    filter.update(range(1, 20), revisitLikelihood(), graph.function(), {});
  }
  const std::map<NodeId, double>& posterior = filter.posterior();
  const Hypothesis hypothesis = selectHypothesis(posterior);
  EXPECT_EQ(hypothesis.id, 5);
  EXPECT_GT(hypothesis.value, 0.11);
  EXPECT_NEAR(hypothesis.posterior, posterior.at(5), 0.0);
  // Most of the place mass is around 5 (places 3..7; the rest is the even spread of vp's
  // column), and 5 stands well above any place two hops away or more.
  double around = 0.0;
  for (NodeId place : range(3, 7)) around += posterior.at(place);
  EXPECT_GT(around, 0.5 * hypothesis.value);
  for (NodeId place : range(1, 20)) {
    if (std::abs(place - 5) < 2) continue;
    EXPECT_GT(posterior.at(5), 4.0 * posterior.at(place)) << place;
  }
  EXPECT_NEAR(sumOf(posterior), 1.0, 1e-12);
}

TEST(BayesFilter, FlatLikelihoodKeepsTheValueLow) {
  TestGraph graph = TestGraph::chain(1, 20);
  BayesFilter filter;
  for (int frame = 0; frame < 40; ++frame) {
    filter.update(range(1, 20), flatLikelihood(), graph.function(), {});
    EXPECT_LT(selectHypothesis(filter.posterior()).value, 0.11) << "frame " << frame;
  }
  // p(vp) follows p' = 2 (0.1 + 0.8 p) / (2 (0.1 + 0.8 p) + 0.9 - 0.8 p), whose fixed point
  // solves 0.8 p^2 - 0.5 p - 0.2 = 0: p = (0.5 + sqrt(0.89)) / 1.6 = 0.9021236...
  EXPECT_NEAR(filter.posterior().at(kVirtualPlaceId), (0.5 + std::sqrt(0.89)) / 1.6, 1e-9);
}

TEST(BayesFilter, NewPlacesStartAtZero) {
  TestGraph graph = TestGraph::chain(1, 3);  // Place 4 has no link.
  BayesFilter filter;
  filter.update({1, 2, 3}, {{kVirtualPlaceId, 1.0}}, graph.function(), {});
  const std::map<NodeId, double> posterior =
      filter.update({1, 2, 3, 4}, {{kVirtualPlaceId, 1.0}}, graph.function(), {});
  // 4 started at 0 and is linked to nobody: it only receives P(4 | vp) p(vp) = 0.1 / 4 * 0.9.
  EXPECT_NEAR(posterior.at(4), 0.0225, kTolerance);
  EXPECT_NEAR(posterior.at(kVirtualPlaceId), 0.1 * 0.1 + 0.9 * 0.9, kTolerance);
  EXPECT_NEAR(sumOf(posterior), 1.0, kTolerance);
}

TEST(BayesFilter, RemovedPlaceKeepsANormalisedPosterior) {
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter;
  filter.update(range(1, 6), {{3, 4.0}, {kVirtualPlaceId, 1.0}}, graph.function(), {});
  const std::map<NodeId, double> posterior =
      filter.update({1, 2, 4, 5, 6}, {{kVirtualPlaceId, 1.0}}, graph.function(), {});
  EXPECT_EQ(keysOf(posterior), (std::set<NodeId>{kVirtualPlaceId, 1, 2, 4, 5, 6}));
  EXPECT_NEAR(sumOf(posterior), 1.0, kTolerance);
  // Without 3 (mass 4/63), p(vp) renormalises to 0.9 / (1.05 - 4/60) = 0.915254237288; then
  // a flat step gives 0.1 + 0.8 * 0.915254237288 = 0.832203389831.
  EXPECT_NEAR(posterior.at(kVirtualPlaceId), 0.1 + 0.8 * (0.9 / (1.05 - 4.0 / 60.0)), kTolerance);
  EXPECT_TRUE(filter.predictionColumn(3).empty());
  EXPECT_EQ(filter.predictionColumn(2).count(3), 0U);  // 3's mass went to 2's diagonal.
}

TEST(BayesFilter, EmptyWorkingMemoryGivesTheVirtualPlace) {
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter;
  filter.update(range(1, 6), {{3, 4.0}}, graph.function(), {});
  EXPECT_EQ(filter.update({}, {{3, 4.0}}, graph.function(), {}),
            (std::map<NodeId, double>{{kVirtualPlaceId, 1.0}}));
  EXPECT_TRUE(filter.predictionColumn(3).empty());
  EXPECT_TRUE(filter.predictionColumn(kVirtualPlaceId).empty());
}

TEST(BayesFilter, LikelihoodOfUnknownNodesIsIgnoredAndMissingPlacesCountAsOne) {
  TestGraph graph = TestGraph::chain(1, 4);
  BayesFilter with_extra;
  BayesFilter without_extra;
  const std::map<NodeId, double> extra =
      with_extra.update({1, 2, 3, 4}, {{2, 3.0}, {99, 50.0}}, graph.function(), {});
  const std::map<NodeId, double> plain =
      without_extra.update({1, 2, 3, 4}, {{1, 1.0}, {2, 3.0}}, graph.function(), {});
  EXPECT_EQ(extra, plain);
  EXPECT_EQ(extra.count(99), 0U);
}

TEST(BayesFilter, NegativeLikelihoodIsALogicError) {
  TestGraph graph = TestGraph::chain(1, 4);
  BayesFilter filter;
  EXPECT_THROW(filter.update({1, 2}, {{1, -1.0}}, graph.function(), {}), LogicError);
}

// --- Column cache --------------------------------------------------------------------------

// Depth at most 2 (4 coefficients) on a chain 1..10 so that neighbourhoods stay small:
// column 1 visits 1..3, column 2 visits 1..4, column 3 visits 1..5, column 8 visits 6..10.
BayesFilterOptions shallowOptions() {
  BayesFilterOptions options;
  options.prediction_coefficients = {0.1, 0.5, 0.3, 0.2};
  return options;
}

TEST(BayesFilter, UnchangedUpdateRebuildsOnlyNewColumns) {
  TestGraph graph = TestGraph::chain(1, 10);
  BayesFilter filter(shallowOptions());
  filter.update({1, 2, 3}, {}, graph.function(), {});
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 3U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{1, 2, 3}));
  filter.update({1, 2, 3}, {}, graph.function(), {});
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 0U);
  EXPECT_TRUE(graph.takeCalledNodes().empty());
  filter.update({1, 2, 3, 8}, {}, graph.function(), {});  // No cached column reaches 8.
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 1U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{8}));
}

TEST(BayesFilter, ChangedNodeRebuildsExactlyTheColumnsThatReachIt) {
  TestGraph graph = TestGraph::chain(1, 10);
  BayesFilter filter(shallowOptions());
  filter.update({1, 2, 3, 8}, {}, graph.function(), {});
  graph.takeCalledNodes();
  filter.update({1, 2, 3, 8}, {}, graph.function(), {4});  // 4 (not in WM) is reached by 2, 3.
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 2U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{2, 3}));
  filter.update({1, 2, 3, 8}, {}, graph.function(), {1});  // Reached by 1 itself, 2 and 3.
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 3U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{1, 2, 3}));
  filter.update({1, 2, 3, 8}, {}, graph.function(), {7});  // Reached by 8 only.
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 1U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{8}));
  filter.update({1, 2, 3, 8}, {}, graph.function(), {42});  // Reached by nobody.
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 0U);
}

TEST(BayesFilter, RebuiltColumnSeesANewLink) {
  TestGraph graph = TestGraph::chain(1, 10);
  BayesFilter filter(shallowOptions());
  filter.update({1, 2, 3, 8}, {}, graph.function(), {});
  EXPECT_EQ(filter.predictionColumn(3).count(8), 0U);
  graph.addLoopClosureLink(3, 8);
  filter.update({1, 2, 3, 8}, {}, graph.function(), {3, 8});
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 4U);  // 1, 2, 3 reach 3; 8 is 8.
  // From 3: depth 0: 3, 8 (0.5 each); depth 1: 2 (0.3), and 4, 7, 9 outside WM (0.3 each, to
  // the diagonal); depth 2: 1 (0.2), and 5, 6, 10 outside WM (0.2 each, to the diagonal).
  // Diagonal 0.5 + 0.9 + 0.6 = 2.0; sum 3.0; scale 0.9 / 3.0 = 0.3.
  const std::map<NodeId, double> column = filter.predictionColumn(3);
  EXPECT_EQ(keysOf(column), (std::set<NodeId>{kVirtualPlaceId, 1, 2, 3, 8}));
  EXPECT_NEAR(column.at(3), 0.6, kTolerance);
  EXPECT_NEAR(column.at(8), 0.15, kTolerance);
  EXPECT_NEAR(column.at(2), 0.09, kTolerance);
  EXPECT_NEAR(column.at(1), 0.06, kTolerance);
}

TEST(BayesFilter, MembershipChangeRebuildsTheColumnsThatReachTheNode) {
  TestGraph graph = TestGraph::chain(1, 10);
  BayesFilter filter(shallowOptions());
  filter.update({1, 2, 3, 8}, {}, graph.function(), {});
  graph.takeCalledNodes();
  // 5 enters WM without being listed in `changed`: its own column and column 3 (which gave
  // 5's mass to its diagonal) are rebuilt.
  filter.update({1, 2, 3, 5, 8}, {}, graph.function(), {});
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 2U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{3, 5}));
  // Column 3: self 0.5 + 4's 0.3 (outside WM), 2: 0.3, 1 and 5: 0.2; sum 1.5, scale 0.6.
  EXPECT_EQ(keysOf(filter.predictionColumn(3)), (std::set<NodeId>{kVirtualPlaceId, 1, 2, 3, 5}));
  EXPECT_NEAR(filter.predictionColumn(3).at(3), 0.48, kTolerance);
  EXPECT_NEAR(filter.predictionColumn(3).at(2), 0.18, kTolerance);
  EXPECT_NEAR(filter.predictionColumn(3).at(5), 0.12, kTolerance);
  // 3 and 5 leave: columns 3 and 5 are dropped, columns 1 and 2 (reaching 3) rebuilt.
  filter.update({1, 2, 8}, {}, graph.function(), {});
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 2U);
  EXPECT_EQ(graph.takeCalledNodes(), (std::set<NodeId>{1, 2}));
  EXPECT_TRUE(filter.predictionColumn(3).empty());
  EXPECT_TRUE(filter.predictionColumn(5).empty());
}

// `passes` passes of `length` nodes through the same places: pass p's node i (id
// p * length + i + 1) follows the pass's previous node and is loop-closed to node i of every
// earlier pass (a stream that revisits the same route, issue 20's hubs).
TestGraph repeatedPasses(int passes, int length) {
  TestGraph graph;
  for (int pass = 0; pass < passes; ++pass) {
    for (int i = 0; i < length; ++i) {
      const NodeId node = pass * length + i + 1;
      if (i > 0) graph.addNeighborLink(node - 1, node);
      for (int earlier = 0; earlier < pass; ++earlier)
        graph.addLoopClosureLink(node, earlier * length + i + 1);
    }
  }
  return graph;
}

std::size_t largestColumn(const BayesFilter& filter, const std::vector<NodeId>& places) {
  std::size_t largest = 0;
  for (NodeId place : places) largest = std::max(largest, filter.predictionColumn(place).size());
  return largest;
}

TEST(BayesFilter, TheColumnBoundLeavesAChainOrAFewPassesExact) {
  for (const int passes : {1, 4}) {
    TestGraph graph = repeatedPasses(passes, 60);
    const std::vector<NodeId> places = range(1, passes * 60);
    BayesFilter bounded;  // default bound: 132 nodes
    BayesFilterOptions unbounded_options;
    unbounded_options.max_column_size = 0;
    BayesFilter unbounded(unbounded_options);
    for (int frame = 0; frame < 4; ++frame) {  // past the first: the columns carry the prior
      bounded.update(places, revisitLikelihood(), graph.function(), {});
      unbounded.update(places, revisitLikelihood(), graph.function(), {});
    }
    for (NodeId place : places) {
      EXPECT_EQ(bounded.predictionColumn(place), unbounded.predictionColumn(place))
          << passes << " passes, place " << place;
    }
    EXPECT_EQ(bounded.posterior(), unbounded.posterior()) << passes << " passes";
  }
}

TEST(BayesFilter, TheColumnBoundKeepsTheCostPerPlaceConstantAndEveryDepthsShare) {
  for (const int passes : {10, 30}) {
    TestGraph graph = repeatedPasses(passes, 40);
    const std::vector<NodeId> places = range(1, passes * 40);
    BayesFilter bounded;
    BayesFilterOptions unbounded_options;
    unbounded_options.max_column_size = 0;
    BayesFilter unbounded(unbounded_options);
    // A revisit of place 4 (node 4 of every pass), seen a little in its neighbours.
    std::map<NodeId, double> likelihood;
    for (NodeId node : places) {
      const int index = static_cast<int>((node - 1) % 40);
      likelihood[node] = index == 4 ? 3.0 : (index == 3 || index == 5 ? 1.5 : 1.0);
    }
    for (int frame = 0; frame < 4; ++frame) {
      bounded.update(places, likelihood, graph.function(), {});
      unbounded.update(places, likelihood, graph.function(), {});
    }
    // About 132 nodes (each of the 17 depths rounded up), and the virtual place.
    EXPECT_LE(largestColumn(bounded, places), 132U + 17U + 1U) << passes << " passes";
    EXPECT_GT(largestColumn(unbounded, places), static_cast<std::size_t>(passes) * 20U);
    // Every depth's share of the column is the exact one, carried by its most recent nodes.
    const NodeId middle = (passes - 1) * 40 + 20;  // node 19 of the last pass
    const std::map<NodeId, int> depths = graph.neighborhood(middle, 16);
    const std::map<NodeId, double> column = bounded.predictionColumn(middle);
    const std::map<NodeId, double> exact = unbounded.predictionColumn(middle);
    std::map<int, double> bounded_share, exact_share;
    for (const auto& [node, probability] : column) {
      if (node != kVirtualPlaceId) bounded_share[depths.at(node)] += probability;
    }
    for (const auto& [node, probability] : exact) {
      if (node != kVirtualPlaceId) exact_share[depths.at(node)] += probability;
    }
    ASSERT_EQ(bounded_share.size(), exact_share.size());
    for (const auto& [depth, share] : exact_share)
      EXPECT_NEAR(bounded_share.at(depth), share, 1e-12) << "depth " << depth;
    EXPECT_EQ(column.count(middle), 1U);
    EXPECT_EQ(column.count(middle - 40), 1U);  // the same place, the pass before
    EXPECT_EQ(column.count(20), 0U);           // ... and not the first pass's
    EXPECT_NEAR(sumOf(column), 1.0, kTolerance);
    // The posterior concentrates on the revisited place as the unbounded one does.
    const NodeId bounded_id = selectHypothesis(bounded.posterior()).id;
    const NodeId exact_id = selectHypothesis(unbounded.posterior()).id;
    EXPECT_EQ((exact_id - 1) % 40, 4) << exact_id;
    EXPECT_EQ((bounded_id - 1) % 40, 4) << bounded_id;
    EXPECT_NEAR(selectHypothesis(bounded.posterior()).value,
                selectHypothesis(unbounded.posterior()).value, 0.01);
    // Same input, same output.
    BayesFilter again;
    for (int frame = 0; frame < 4; ++frame) again.update(places, likelihood, graph.function(), {});
    EXPECT_EQ(again.posterior(), bounded.posterior());
  }
}

TEST(BayesFilter, ADepthZeroClusterBeyondTheBoundKeepsThePlaceItself) {
  TestGraph graph;
  for (NodeId node = 2; node <= 10; ++node) graph.addLoopClosureLink(1, node);
  BayesFilterOptions options;
  options.max_column_size = 3;
  BayesFilter filter(options);
  filter.update(range(1, 10), {}, graph.function(), {});
  // Three of the ten: the place 1 itself and the two most recent, each carrying 10 / 3 of the
  // coefficient: 0.9 / 3 each.
  const std::map<NodeId, double> column = filter.predictionColumn(1);
  EXPECT_EQ(keysOf(column), (std::set<NodeId>{kVirtualPlaceId, 1, 9, 10}));
  for (NodeId node : {1, 9, 10}) EXPECT_NEAR(column.at(node), 0.3, kTolerance) << node;
  EXPECT_NEAR(sumOf(column), 1.0, kTolerance);
}

TEST(BayesFilter, IsDeterministic) {
  TestGraph graph = TestGraph::chain(1, 20);
  graph.addLoopClosureLink(2, 17);
  BayesFilter first;
  BayesFilter second;
  for (int frame = 0; frame < 6; ++frame) {
    const std::vector<NodeId> working_memory = range(1, 14 + frame);
    const std::map<NodeId, double> likelihood = frame < 3 ? flatLikelihood() : revisitLikelihood();
    const std::set<NodeId> changed{static_cast<NodeId>(13 + frame)};
    const std::map<NodeId, double> a =
        first.update(working_memory, likelihood, graph.function(), changed);
    const std::map<NodeId, double> b =
        second.update(working_memory, likelihood, graph.function(), changed);
    EXPECT_EQ(a, b) << "frame " << frame;
    EXPECT_EQ(first.columnsRebuiltLastUpdate(), second.columnsRebuiltLastUpdate());
  }
}

TEST(BayesFilter, ResetForgetsEverything) {
  TestGraph graph = TestGraph::chain(1, 6);
  BayesFilter filter;
  filter.update(range(1, 6), {{3, 4.0}}, graph.function(), {});
  filter.reset();
  EXPECT_EQ(filter.posterior(), (std::map<NodeId, double>{{kVirtualPlaceId, 1.0}}));
  EXPECT_TRUE(filter.predictionColumn(3).empty());
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 0U);
  filter.update(range(1, 6), {}, graph.function(), {});
  EXPECT_EQ(filter.columnsRebuiltLastUpdate(), 6U);  // Every place is new again.
}

// --- Hypothesis ----------------------------------------------------------------------------

TEST(SelectHypothesis, TakesTheArgmaxAndOneMinusTheVirtualPlace) {
  const Hypothesis hypothesis =
      selectHypothesis({{kVirtualPlaceId, 0.6}, {2, 0.1}, {5, 0.25}, {9, 0.05}});
  EXPECT_EQ(hypothesis.id, 5);
  EXPECT_NEAR(hypothesis.value, 0.4, kTolerance);
  EXPECT_EQ(hypothesis.posterior, 0.25);
}

TEST(SelectHypothesis, TieGoesToTheSmallestId) {
  const Hypothesis hypothesis = selectHypothesis({{kVirtualPlaceId, 0.4}, {7, 0.3}, {3, 0.3}});
  EXPECT_EQ(hypothesis.id, 3);
  EXPECT_NEAR(hypothesis.value, 0.6, kTolerance);
}

TEST(SelectHypothesis, NoPlaceGivesNoHypothesis) {
  const Hypothesis only_virtual = selectHypothesis({{kVirtualPlaceId, 1.0}});
  EXPECT_EQ(only_virtual.id, kInvalidNodeId);
  EXPECT_EQ(only_virtual.value, 0.0);
  EXPECT_EQ(only_virtual.posterior, 0.0);
  const Hypothesis empty = selectHypothesis({});
  EXPECT_EQ(empty.id, kInvalidNodeId);
  EXPECT_EQ(empty.value, 0.0);
}

TEST(SelectHypothesis, MissingVirtualPlaceGivesValueOne) {
  const Hypothesis hypothesis = selectHypothesis({{4, 0.7}, {8, 0.3}});
  EXPECT_EQ(hypothesis.id, 4);
  EXPECT_EQ(hypothesis.value, 1.0);
}

}  // namespace
}  // namespace engram::loop
