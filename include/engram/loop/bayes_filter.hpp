// The discrete Bayes filter over loop-closure hypotheses (algorithm notes section 4).
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/export.hpp"
#include "engram/loop/likelihood.hpp"

namespace engram::loop {

struct ENGRAM_EXPORT BayesFilterOptions {
  /// Transition coefficients: the first is P(vp | place), the second P(self | place), then
  /// P(neighbour at graph depth d | place) for d = 1, 2, ... (the reference implementation's
  /// values, notes section 4). At least 2 values, all >= 0.
  std::vector<double> prediction_coefficients = {
      0.1,     0.36,    0.30,    0.16,    0.062,   0.0151,  0.00255, 0.000324, 2.5e-05,
      1.3e-06, 4.8e-08, 1.2e-09, 1.9e-11, 2.2e-13, 1.7e-15, 8.5e-18, 2.9e-20,  6.9e-23};
  /// P(vp | vp): the virtual place keeps this mass; the rest is spread evenly over the
  /// places, (0, 1) (default 0.9).
  double virtual_place_prior = 0.9;
  /// A place's prediction column holds about this many nodes at most (>= 0, 0 = no bound).
  /// Where loop closures join many passes through a place, the exact column grows with the
  /// passes (30 passes: ~1000 nodes), and the posterior's cost per WM node with it, both to
  /// predict and to rebuild the columns a new loop closure touches. Bounded, the neighbourhood
  /// is walked to the depth beyond which the coefficients hold under 1 % of a chain's column
  /// (depth 4 with the defaults), and further only while it holds fewer nodes than this; every
  /// depth walked keeps the same fraction of its nodes, the most recent, each carrying the
  /// coefficient of the nodes of its depth left out, so that each depth's share is exact up
  /// to the depth walked. Default 132 = four passes of the chain of 2 * 16 + 1 nodes the
  /// coefficients reach: a place seen up to four times is predicted exactly as the notes say.
  int max_column_size = 132;

  std::optional<std::string> validate() const;
};

/// The graph neighbourhood of a place: (node, depth) pairs sorted by node id, depth 0 for the
/// node itself, for every node reachable within `max_depth` hops through neighbour links, where
/// loop-closure links join nodes at the same depth. It lists nodes outside the working memory
/// too (their mass goes to the diagonal). A sorted vector, not a map: the filter asks for one
/// per rebuilt prediction column, and in loop-dense maps thousands per frame.
using Neighborhood = std::vector<std::pair<NodeId, int>>;
/// The function walks every depth up to `full_depth`, and may stop after any later depth at
/// which it has listed `max_nodes` nodes (the filter's column bound).
using NeighborhoodFunction = std::function<Neighborhood(NodeId node, int max_depth, int full_depth,
                                                        std::size_t max_nodes)>;

/// The loop-closure hypothesis of one frame.
struct Hypothesis {
  NodeId id = kInvalidNodeId;  ///< Place with the highest posterior (kInvalidNodeId if none).
  double value = 0.0;          ///< 1 - posterior of the virtual place: sum over places.
  double posterior = 0.0;      ///< Posterior of `id` alone.
};

/// p_t = eta * L (.) (P * p_{t-1}) over the working memory plus the virtual place.
/// Prediction columns are cached and rebuilt only for places whose neighbourhood changed.
/// Not thread-safe.
class ENGRAM_EXPORT BayesFilter {
 public:
  /// Throws InvalidOptionsError when `options.validate()` fails.
  explicit BayesFilter(const BayesFilterOptions& options = {});
  ~BayesFilter();
  BayesFilter(const BayesFilter&) = delete;
  BayesFilter& operator=(const BayesFilter&) = delete;

  /// One filter step. `working_memory` are the places (the candidates); places new to the
  /// filter start at probability 0, places no longer listed are dropped. `likelihood` is
  /// adjustLikelihood's output (a place missing from it has likelihood 1). `changed` are the
  /// nodes whose links or memory state changed since the last update: every cached column
  /// whose neighbourhood reached one of them is rebuilt. Returns the normalised posterior,
  /// with the virtual place under kVirtualPlaceId.
  const std::map<NodeId, double>& update(const std::vector<NodeId>& working_memory,
                                         const std::map<NodeId, double>& likelihood,
                                         const NeighborhoodFunction& neighborhood,
                                         const std::set<NodeId>& changed);

  /// The posterior of the last update (virtual place 1 before the first).
  const std::map<NodeId, double>& posterior() const;

  /// The prediction column of `place` as last built (node -> P(node | place), the virtual
  /// place under kVirtualPlaceId); empty if not cached. For tests and statistics.
  std::map<NodeId, double> predictionColumn(NodeId place) const;
  /// Columns rebuilt by the last update (for tests and statistics).
  std::size_t columnsRebuiltLastUpdate() const;

  /// Forgets every place: back to the virtual place alone.
  void reset();

  /// Continues from a posterior saved earlier (a map reopened): the next update() starts from
  /// it as if it had computed it, every prediction column rebuilt. Negative or non-finite
  /// entries are refused (DataError); an empty or all-zero one means the virtual place alone.
  void restore(const std::map<NodeId, double>& posterior);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The hypothesis of a posterior: the place with the highest probability (smallest id on a
/// tie) and value = 1 - posterior(vp).
ENGRAM_EXPORT Hypothesis selectHypothesis(const std::map<NodeId, double>& posterior);

}  // namespace engram::loop
