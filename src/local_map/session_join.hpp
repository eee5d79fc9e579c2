// Joining two sessions' maps by a consensus of loop closures. Private to the local_map module.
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
#include <optional>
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

  /// The last join of a session: the other side as it was then, and its map frame.
  struct JoinRecord {
    MapId session = 0;
    MapId other_frame = 0;
    std::set<NodeId> other;
  };
  /// Records that `session` joined `other` (whose frame was `other_frame`) just now.
  void recordJoin(MapId session, MapId other_frame, std::set<NodeId> other);
  const std::optional<JoinRecord>& lastJoin() const { return join_; }
  /// Proposes a loop closure between the two sides of the last join that the joined graph
  /// rejected: a rival of the join. Returns the largest mutually consistent set of rivals
  /// that holds it (the caller undoes the join when it outnumbers the join's links).
  std::vector<Link> proposeRival(const memory::Memory& memory, const Link& loop_closure,
                                 const MapSide& session, const MapSide& other,
                                 const graph::Optimizer& optimizer, GraphDimension dimension);
  /// Forgets the last join (undone) and makes `rival_set` the proposals that join again.
  void retractJoin(const std::vector<Link>& rival_set);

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

  void forgetVerdicts(const Key& proposal);
  std::vector<Link> largestConsistentSet(std::vector<Link>& proposals, const memory::Memory& memory,
                                         const Link& proposal, const MapSide& local,
                                         const MapSide& other, const graph::Optimizer& optimizer,
                                         GraphDimension dimension);

  std::vector<Link> pending_;
  std::optional<JoinRecord> join_;
  std::vector<Link> rivals_;
  std::map<std::pair<Key, Key>, bool> consistency_;  // pairs tested, (older, newer)
};

}  // namespace engram
