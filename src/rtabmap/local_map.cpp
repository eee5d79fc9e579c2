#include "local_map.hpp"

#include <deque>
#include <vector>

namespace engram {
namespace {

// The nodes in RAM that links join to `start` (merged-node traces excluded).
std::set<NodeId> componentOf(const memory::Memory& memory, NodeId start) {
  std::set<NodeId> reached{start};
  std::deque<NodeId> pending{start};
  while (!pending.empty()) {
    const NodeId id = pending.front();
    pending.pop_front();
    for (const auto& [other, link] : memory.node(id)->links) {
      if (link.kind == LinkKind::kMerged || memory.node(other) == nullptr) continue;
      if (reached.insert(other).second) pending.push_back(other);
    }
  }
  return reached;
}

// Poses for every node of `component`: the known ones, the others propagated along links
// breadth-first from them; when none is known, from `seed` at `seed_pose`.
std::map<NodeId, Transform> posesOf(const memory::Memory& memory, const std::set<NodeId>& component,
                                    const std::map<NodeId, Transform>& known, NodeId seed,
                                    const Transform& seed_pose) {
  std::map<NodeId, Transform> poses;
  std::deque<NodeId> pending;
  for (const NodeId id : component) {
    const auto it = known.find(id);
    if (it == known.end()) continue;
    poses.emplace(id, it->second);
    pending.push_back(id);
  }
  if (poses.empty()) {
    poses.emplace(seed, seed_pose);
    pending.push_back(seed);
  }
  while (!pending.empty()) {
    const NodeId id = pending.front();
    pending.pop_front();
    for (const auto& [other, link] : memory.node(id)->links) {
      if (link.kind == LinkKind::kMerged || !component.count(other) || poses.count(other)) continue;
      poses.emplace(other, poses.at(id) * link.transform);  // link.from == id: T_id_other
      pending.push_back(other);
    }
  }
  return poses;
}

}  // namespace

std::optional<MapId> LocalMap::frameOf(const std::set<NodeId>& component) const {
  for (const NodeId id : component) {
    const auto it = frames_.find(id);
    if (it != frames_.end()) return it->second;
  }
  return std::nullopt;
}

void LocalMap::store(const std::map<NodeId, Transform>& poses, const std::set<NodeId>& nodes,
                     MapId frame) {
  for (const NodeId id : nodes) {
    poses_[id] = poses.at(id);
    frames_[id] = frame;
  }
}

LocalMapUpdate LocalMap::update(const memory::Memory& memory, NodeId node,
                                const std::optional<Link>& loop_closure,
                                const graph::Optimizer& optimizer, GraphDimension dimension) {
  // Nodes that left RAM leave the local map (they come back with their links if retrieved).
  for (auto it = poses_.begin(); it != poses_.end();) {
    if (memory.node(it->first) != nullptr) {
      ++it;
      continue;
    }
    frames_.erase(it->first);
    it = poses_.erase(it);
  }
  LocalMapUpdate result;
  const memory::Node& newest = *memory.node(node);
  if (!newest.odometry_pose) return result;

  const std::set<NodeId> local = componentOf(memory, node);
  // A node of a new session starts at its odometry pose: that session's map frame (named by
  // its map id) until a loop closure joins it to another.
  const MapId frame = frameOf(local).value_or(newest.map_id);
  std::map<NodeId, Transform> poses = posesOf(memory, local, poses_, node, *newest.odometry_pose);
  result.nodes = local.size();
  if (!loop_closure) {
    store(poses, local, frame);
    result.pose = poses.at(node);
    return result;
  }

  // The other side of the loop closure: in the same map frame (a part of this map whose
  // connection runs through LTM) it keeps its poses; in another frame (a session not joined
  // yet) it is first moved rigidly onto the loop closure.
  const NodeId target = loop_closure->to;
  std::set<NodeId> nodes = local;
  if (!local.count(target)) {
    const std::set<NodeId> other = componentOf(memory, target);
    std::map<NodeId, Transform> other_poses =
        posesOf(memory, other, poses_, target, Transform::Identity());
    const bool same_frame = frameOf(other) == frame;
    const Transform correction =
        same_frame ? Transform::Identity()
                   : poses.at(node) * loop_closure->transform * other_poses.at(target).inverse();
    for (auto& [id, pose] : other_poses) poses.emplace(id, correction * pose);
    nodes.insert(other.begin(), other.end());
  }

  PoseGraph graph;
  graph.dimension = dimension;
  graph.poses = poses;
  for (const NodeId id : nodes) {
    for (const auto& [other, link] : memory.node(id)->links) {
      if (link.kind != LinkKind::kMerged && other > id && nodes.count(other))
        graph.links.push_back(link);
    }
  }
  graph.links.push_back(*loop_closure);
  const graph::OptimizationResult optimized =
      optimizer.optimize(graph, node, {graph.links.size() - 1});
  result.optimized = true;
  if (!optimized.rejected_links.empty()) {
    result.loop_closure_rejected = true;
    result.rejection_reason =
        "the optimised graph contradicts the loop closure (error above the rejection threshold)";
    store(poses, local, frame);
    result.pose = poses.at(node);
    return result;
  }
  // The optimum is defined up to a rigid motion: TORO fixes the newest node. The map frame
  // stays put instead: the oldest node of this map that was placed before keeps its pose, so
  // the correction shows in the newest node's pose (and in map_to_odometry) rather than
  // moving the whole map under the user's feet. The input poses come from the optimizer when
  // it moved them, else they stay.
  std::map<NodeId, Transform> placed = poses;
  for (const NodeId id : nodes) {
    const auto it = optimized.poses.find(id);
    if (it != optimized.poses.end()) placed[id] = it->second;
  }
  for (const NodeId id : local) {
    const auto before = poses_.find(id);
    if (before == poses_.end() || frames_.at(id) != frame) continue;
    const Transform anchor = before->second * placed.at(id).inverse();
    for (auto& [other, pose] : placed) pose = anchor * pose;
    break;
  }
  store(placed, nodes, frame);
  result.nodes = nodes.size();
  result.pose = poses_.at(node);
  return result;
}

}  // namespace engram
