#include "loop_closure_acceptor.hpp"

#include <limits>

namespace engram {

LoopClosureAcceptor::LoopClosureAcceptor(memory::Memory& memory, const LocalMapOptions& options,
                                         bool planar)
    : memory_(memory),
      dimension_(planar ? GraphDimension::k2D : GraphDimension::k3D),
      join_min_loop_closures_(static_cast<std::size_t>(options.join_min_loop_closures)) {}

LoopClosureDecision LoopClosureAcceptor::place(NodeId node, const std::optional<Link>& loop_closure,
                                               const graph::Optimizer& optimizer) {
  LoopClosureDecision decision;
  LocalMapUpdate placed = local_map_.update(memory_, node, loop_closure, optimizer, dimension_,
                                            join_min_loop_closures_);
  if (placed.join_retracted) {
    for (const Link& link : placed.retracted_loop_closures) {
      memory_.removeLoopClosure(link.from, link.to);
      decision.retracted.push_back(link);
    }
    placed = local_map_.update(memory_, node, loop_closure, optimizer, dimension_,
                               join_min_loop_closures_);
  }
  decision.node_pose = placed.pose;
  if (!loop_closure) return decision;
  if (placed.loop_closure_rejected) {
    decision.reason = placed.rejection_reason;
  } else if (placed.loop_closure_pending) {
    // Not rejected: it stays a proposal and may join the sessions with later ones.
    decision.pending = true;
    decision.reason = "waiting for " + std::to_string(join_min_loop_closures_) +
                      " consistent loop closures to join a part of the graph not joined yet";
  } else {
    for (const Link& link : placed.loop_closures) memory_.addLoopClosure(link);
    decision.accepted = true;
    decision.added = placed.loop_closures;
  }
  return decision;
}

std::optional<OdometryCorrection> LoopClosureAcceptor::correction(
    const LoopClosureDecision& decision, NodeId node, const SensorData& data) const {
  const std::optional<Transform>& node_odometry = memory_.node(node)->odometry_pose;
  if (!decision.node_pose || !node_odometry || !data.odometry) return std::nullopt;
  OdometryCorrection correction;
  correction.map_to_odometry = *decision.node_pose * node_odometry->inverse();
  correction.pose = correction.map_to_odometry * data.odometry->T_odom_robot;
  return correction;
}

std::set<NodeId> LoopClosureAcceptor::localMapNodes(NodeId node) const {
  std::set<NodeId> nodes;
  for (const auto& [id, depth] : memory_.neighborhood(node, std::numeric_limits<int>::max())) {
    if (memory_.node(id) != nullptr) nodes.insert(id);
  }
  return nodes;
}

std::map<NodeId, PlacedNode> LoopClosureAcceptor::placedNodes(NodeId node) const {
  std::map<NodeId, PlacedNode> placed;
  for (const NodeId id : localMapNodes(node)) {
    const auto pose = local_map_.poses().find(id);
    if (pose != local_map_.poses().end())
      placed.emplace(id, PlacedNode{pose->second, memory_.node(id)->map_id});
  }
  return placed;
}

}  // namespace engram
