#include "engram/storage/stored_graph.hpp"

#include <set>

#include "engram/storage/storage.hpp"

namespace engram::storage {

PoseGraph loadStoredGraph(const Storage& storage) {
  PoseGraph graph;
  graph.dimension = GraphDimension::k3D;
  std::set<NodeId> ids;
  for (MemoryLocation location :
       {MemoryLocation::kLongTerm, MemoryLocation::kWorking, MemoryLocation::kShortTerm}) {
    for (NodeId id : storage.nodesIn(location)) ids.insert(id);
  }
  for (NodeId id : ids) {
    const std::optional<NodeRecord> node = storage.loadNode(id);
    if (!node) continue;
    graph.poses[id] = node->odometry_pose.value_or(Transform::Identity());
  }
  for (NodeId id : ids) {
    for (const Link& link : storage.loadLinks(id)) {
      // loadLinks orients each link from `id`: keep each pair once, from its smaller id.
      if (link.to > id && graph.poses.count(link.to)) graph.links.push_back(link);
    }
  }
  return graph;
}

}  // namespace engram::storage
