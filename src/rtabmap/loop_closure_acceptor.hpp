// The one way a loop closure enters the map (notes section 6): whether it comes from the
// appearance hypothesis, the proximity search or the user (Rtabmap::addLoopClosure), it is
// checked against the local map (the optimised graph, the consensus of a session join),
// committed to the memory when accepted, and the odometry's correction follows from the
// node's new pose. Private to Rtabmap.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/graph/optimizer.hpp"
#include "engram/local_map/local_map_options.hpp"
#include "engram/memory/memory.hpp"
#include "local_map/local_map.hpp"
#include "local_map/proximity.hpp"

namespace engram {

/// What the local map decided about a node and, when one was given, its loop closure.
struct LoopClosureDecision {
  /// The loop closure (with the consensus it completed) is in the memory now: `added`.
  bool accepted = false;
  /// It joins a part of the graph not joined yet and waits for consistent others.
  bool pending = false;
  /// Why it was not accepted (rejected or pending).
  std::string reason;
  std::vector<Link> added;
  /// The loop closures of a session join it undid, removed from the memory.
  std::vector<Link> retracted;
  /// T_map_node of the node after the decision; absent without odometry.
  std::optional<Transform> node_pose;
};

/// The robot's pose in the map and the correction of its odometry (pose = map_to_odometry *
/// T_odom_robot).
struct OdometryCorrection {
  Transform map_to_odometry = Transform::Identity();
  Transform pose = Transform::Identity();
};

class LoopClosureAcceptor {
 public:
  LoopClosureAcceptor(memory::Memory& memory, const LocalMapOptions& options, bool planar);

  /// Places `node` (in RAM) in the local map and decides on `loop_closure` (from `node`'s local
  /// map to a node in RAM), optimised by `optimizer`. Without a loop closure the node's pose is
  /// predicted from its neighbour's. A loop closure that undoes a wrong session join has the
  /// join's links removed from the memory and is placed again, joining the sessions on the
  /// consensus that outnumbered them.
  LoopClosureDecision place(NodeId node, const std::optional<Link>& loop_closure,
                            const graph::Optimizer& optimizer);

  /// The correction that puts the frame's robot (`data`'s odometry) where `decision` placed
  /// its node; absent without a node pose or odometry. After a rehearsal merge the node is
  /// the previous place, not the robot: its own odometry pose relates the two.
  std::optional<OdometryCorrection> correction(const LoopClosureDecision& decision, NodeId node,
                                               const SensorData& data) const;

  /// The nodes in RAM that links join to `node` (neighbour and loop-closure links of any
  /// length; nodes in LTM cut the paths): the local map of the frame.
  std::set<NodeId> localMapNodes(NodeId node) const;
  /// The nodes of `node`'s local map that have a pose, with their session.
  std::map<NodeId, PlacedNode> placedNodes(NodeId node) const;
  /// Optimised T_map_node of the placed nodes in RAM.
  const std::map<NodeId, Transform>& poses() const { return local_map_.poses(); }

 private:
  memory::Memory& memory_;
  LocalMap local_map_;
  GraphDimension dimension_;
  std::size_t join_min_loop_closures_;
};

}  // namespace engram
