#include "local_map.hpp"

#include <deque>
#include <optional>
#include <vector>

namespace engram {
namespace {

// The nodes in RAM that links join to `start` (merged-node traces excluded).
std::set<NodeId> componentOf(const memory::Memory& memory, NodeId start,
                             const std::set<std::pair<NodeId, NodeId>>& without = {}) {
  std::set<NodeId> reached{start};
  std::deque<NodeId> pending{start};
  while (!pending.empty()) {
    const NodeId id = pending.front();
    pending.pop_front();
    for (const auto& [other, link] : memory.node(id)->links) {
      if (link.kind == LinkKind::kMerged || memory.node(other) == nullptr) continue;
      if (!without.empty() && without.count(std::minmax(id, other))) continue;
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

// A loop closure the joined graph rejected, between the two sides of this session's last join,
// is a rival of that join: when the rivals that agree with each other outnumber the loop
// closures that hold the join (a wrong join on an aliased place is followed by true loop
// closures that contradict it), the join is undone. The other side gets its frame back and
// the rivals become the proposals that join it again (LocalMapUpdate::join_retracted).
void LocalMap::challengeJoin(const memory::Memory& memory, const Link& loop_closure,
                             const std::set<NodeId>& local,
                             const std::map<NodeId, Transform>& poses,
                             const graph::Optimizer& optimizer, GraphDimension dimension,
                             std::size_t join_min_loop_closures, LocalMapUpdate& result) {
  const std::optional<SessionJoin::JoinRecord>& join = join_.lastJoin();
  const memory::Node& from = *memory.node(loop_closure.from);
  if (!join || join->session != from.map_id || !join->other.count(loop_closure.to) ||
      !local.count(loop_closure.to))
    return;
  std::set<NodeId> session, other;
  for (const NodeId id : local) {
    if (memory.node(id)->map_id == join->session) session.insert(id);
    if (join->other.count(id)) other.insert(id);
  }
  const std::vector<Link> rivals =
      join_.proposeRival(memory, loop_closure, MapSide{&session, &poses}, MapSide{&other, &poses},
                         optimizer, dimension);
  std::vector<Link> holding;  // the loop closures that hold the join now
  std::set<std::pair<NodeId, NodeId>> cut;
  for (const NodeId id : session) {
    for (const auto& [to, link] : memory.node(id)->links) {
      if (link.kind == LinkKind::kNeighbor || link.kind == LinkKind::kMerged) continue;
      // A join link with an end in LTM cannot be retracted from RAM: the join stays.
      if (join->other.count(to) && memory.node(to) == nullptr) return;
      if (!other.count(to)) continue;
      holding.push_back(link);
      cut.insert(std::minmax(id, to));
    }
  }
  if (holding.empty() || rivals.size() < join_min_loop_closures || rivals.size() <= holding.size())
    return;
  // Undone only when retracting those links separates the two sides (no other session or
  // link still joins them in RAM).
  if (componentOf(memory, loop_closure.from, cut).count(loop_closure.to)) return;
  for (const NodeId id : join->other) {
    if (frames_.count(id)) frames_[id] = join->other_frame;
  }
  join_.retractJoin(rivals);
  result.join_retracted = true;
  result.retracted_loop_closures = holding;
  result.rejection_reason = std::to_string(rivals.size()) +
                            " consistent loop closures contradict the " +
                            std::to_string(holding.size()) + " that joined this session: undone";
}

LocalMapUpdate LocalMap::update(const memory::Memory& memory, NodeId node,
                                const std::optional<Link>& loop_closure,
                                const graph::Optimizer& optimizer, GraphDimension dimension,
                                std::size_t join_min_loop_closures) {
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
  if (!newest.odometry_pose) {
    // Appearance-only mode: no poses to check a verified loop closure against; it is kept.
    if (loop_closure) result.loop_closures = {*loop_closure};
    return result;
  }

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

  if (!local.count(loop_closure->from)) {
    result.loop_closure_rejected = true;
    result.rejection_reason = "the loop closure does not start in the local map";
    store(poses, local, frame);
    result.pose = poses.at(node);
    return result;
  }
  // The other side of the loop closure, when links do not join it to this one yet: it joins
  // only on a consensus of loop closures (session_join.hpp). In the same map frame (a part of
  // this map whose connection runs through LTM) it keeps its poses; in another frame (a
  // session not joined yet) it is first moved rigidly onto the newest loop closure.
  const NodeId target = loop_closure->to;
  std::set<NodeId> nodes = local;
  std::vector<Link> loop_closures{*loop_closure};
  std::set<NodeId> other;
  std::optional<MapId> joined_frame;  // the other side's frame, when this joins it
  if (!local.count(target)) {
    other = componentOf(memory, target);
    std::map<NodeId, Transform> other_poses =
        posesOf(memory, other, poses_, target, Transform::Identity());
    const std::optional<MapId> other_frame = frameOf(other);  // none: never placed
    // Nothing but the loop closures links the two parts in the graph: one alone would be
    // satisfied exactly, whatever it says, so the join waits for a consensus, also for a part
    // of this map cut off by LTM.
    loop_closures =
        join_.propose(memory, *loop_closure, MapSide{&local, &poses}, MapSide{&other, &other_poses},
                      optimizer, dimension, join_min_loop_closures);
    if (loop_closures.empty()) {
      result.loop_closure_pending = true;
      store(poses, local, frame);
      result.pose = poses.at(node);
      return result;
    }
    if (other_frame != frame) {
      if (other_frame) joined_frame = *other_frame;
      const Transform correction =
          poses.at(loop_closure->from) * loop_closure->transform * other_poses.at(target).inverse();
      for (auto& [id, pose] : other_poses) pose = correction * pose;
    }
    poses.insert(other_poses.begin(), other_poses.end());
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
  std::vector<std::size_t> new_links;
  for (const Link& link : loop_closures) {
    new_links.push_back(graph.links.size());
    graph.links.push_back(link);
  }
  const graph::OptimizationResult optimized = optimizer.optimize(graph, node, new_links);
  result.optimized = true;
  if (!optimized.rejected_links.empty()) {
    join_.forget(*loop_closure);
    for (const std::size_t index : optimized.rejected_links) {  // the ones that broke it
      if (index >= new_links.front()) join_.forget(loop_closures[index - new_links.front()]);
    }
    result.loop_closure_rejected = true;
    result.rejection_reason =
        "the optimised graph contradicts the loop closure (error above the rejection threshold)";
    store(poses, local, frame);
    result.pose = poses.at(node);
    // After store(): an undone join gives the other side its frame back.
    challengeJoin(memory, *loop_closure, local, poses, optimizer, dimension, join_min_loop_closures,
                  result);
    return result;
  }
  if (!other.empty()) join_.forgetBetween(local, other);
  if (joined_frame) join_.recordJoin(newest.map_id, *joined_frame, other);
  result.loop_closures = loop_closures;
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
