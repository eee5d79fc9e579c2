// The local map of online SLAM (notes section 6): the nodes in RAM joined to the newest node,
// their optimised poses, and the graph check of a new loop closure. Private to the local_map
// module.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/pose_graph.hpp"
#include "engram/graph/optimizer.hpp"
#include "engram/memory/memory.hpp"
#include "session_join.hpp"

namespace engram {

/// What placing one frame's node did.
struct LocalMapUpdate {
  /// T_map_robot of the node; absent without odometry (appearance-only mode).
  std::optional<Transform> pose;
  /// The loop closure given was contradicted by the optimised graph (error > k sigma).
  bool loop_closure_rejected = false;
  std::string rejection_reason;
  /// The loop closure joins another session's map and waits for a consensus (SessionJoin).
  bool loop_closure_pending = false;
  /// The loop closures accepted: the one given and, when it completed a join, the earlier
  /// ones of the consensus.
  std::vector<Link> loop_closures;
  /// The loop closure was rejected, and with the consistent rivals before it outnumbers the
  /// loop closures that joined this session to another: the join is undone. The caller removes
  /// `retracted_loop_closures` from the memory and gives the loop closure again (it then joins
  /// the sessions on the rivals).
  bool join_retracted = false;
  std::vector<Link> retracted_loop_closures;
  std::size_t nodes = 0;  ///< Of the local map (with the loop closure's side when accepted).
  bool optimized = false;
};

class LocalMap {
 public:
  /// Places `node` (the frame's node, in RAM, with an odometry pose) in the map. Without a loop
  /// closure its pose is predicted from its neighbour's (a new leaf leaves the optimum as it
  /// was). With `loop_closure` (from `node` to a WM node, verified geometrically), the local map
  /// and the loop closure's side of the graph are optimised by `optimizer`, rooted at `node`
  /// (the notes' root: the newest node), with the loop closure as the new link: when the
  /// optimizer rejects it, the poses stay as they were. When the loop closure joins a part of
  /// the graph that was not connected to `node` (another session), that part is first moved
  /// rigidly onto the loop closure: each session has its own odometry frame. Such a join waits
  /// until `join_min_loop_closures` mutually consistent loop closures between the two maps
  /// have been given (SessionJoin), then adds them all.
  LocalMapUpdate update(const memory::Memory& memory, NodeId node,
                        const std::optional<Link>& loop_closure, const graph::Optimizer& optimizer,
                        GraphDimension dimension, std::size_t join_min_loop_closures);

  /// Optimised T_map_node of the nodes placed so far that are still in RAM.
  const std::map<NodeId, Transform>& poses() const { return poses_; }

 private:
  // The map frame of a component's placed nodes (they share one), named by the map id of the
  // session that started it.
  std::optional<MapId> frameOf(const std::set<NodeId>& component) const;
  void store(const std::map<NodeId, Transform>& poses, const std::set<NodeId>& nodes, MapId frame);
  void challengeJoin(const memory::Memory& memory, const Link& loop_closure,
                     const std::set<NodeId>& local, const std::map<NodeId, Transform>& poses,
                     const graph::Optimizer& optimizer, GraphDimension dimension,
                     std::size_t join_min_loop_closures, LocalMapUpdate& result);

  std::map<NodeId, Transform> poses_;
  std::map<NodeId, MapId> frames_;
  SessionJoin join_;
};

}  // namespace engram
