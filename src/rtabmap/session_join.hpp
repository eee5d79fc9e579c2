// Joining two sessions' maps by a consensus of loop closures. Private to Rtabmap.
//
// Within a session, odometry checks every loop closure (the local map's graph test). Between
// two sessions nothing does: the first loop closure alone would fix their relative pose, and
// perceptual aliasing (identical doors, repeated posters) gives loop closures that pass
// geometric verification and are still wrong. So a join waits until enough loop closures
// agree with each other: pairwise consistency maximisation (PCM, Mangelson et al., ICRA 2018).
// Two loop closures a and b between the same two maps are consistent when the cycle
// a.from -> b.from (this map's links), b, b.to -> a.to (the other map's links), a^-1 closes
// within the k sigma test of the pose-graph optimizer; the join takes the largest set of
// mutually consistent loop closures once it holds `min_loop_closures` of them.
#pragma once

#include <map>
#include <set>
#include <utility>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/pose_graph.hpp"
#include "engram/graph/optimizer.hpp"
#include "engram/memory/memory.hpp"

namespace engram {

/// One side of a join: the nodes of a map's component in RAM and their poses in its frame.
struct MapSide {
  const std::set<NodeId>* nodes = nullptr;
  const std::map<NodeId, Transform>* poses = nullptr;
};

class SessionJoin {
 public:
  /// Proposes `loop_closure` (from a node of `local` to a node of `other`). Returns the
  /// largest set of mutually consistent loop closures proposed so far between the two sides
  /// that contains it, when it has at least `min_loop_closures` links; else an empty set, and
  /// the loop closure waits for others. Proposals whose nodes left RAM are forgotten.
  std::vector<Link> propose(const memory::Memory& memory, const Link& loop_closure,
                            const MapSide& local, const MapSide& other,
                            const graph::Optimizer& optimizer, GraphDimension dimension,
                            std::size_t min_loop_closures);

  /// Forgets a proposal (rejected by the join's optimisation).
  void forget(const Link& loop_closure);
  /// Forgets the proposals between `local` and `other` (joined now).
  void forgetBetween(const std::set<NodeId>& local, const std::set<NodeId>& other);

  /// Proposals waiting (for tests and statistics).
  std::size_t pending() const { return pending_.size(); }

 private:
  using Key = std::pair<NodeId, NodeId>;  // (from, to) of a proposal
  bool consistent(const memory::Memory& memory, const Link& a, const Link& b, const MapSide& local,
                  const MapSide& other, const graph::Optimizer& optimizer,
                  GraphDimension dimension);

  std::vector<Link> pending_;
  std::map<std::pair<Key, Key>, bool> consistency_;  // pairs tested, (older, newer)
};

}  // namespace engram
