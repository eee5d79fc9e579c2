// What a report draws, gathered from a storage once. Private to the report module.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/pose_graph.hpp"
#include "engram/graph/optimization_result.hpp"
#include "engram/storage/storage.hpp"

namespace engram::report {

struct NodeInfo {
  MapId map_id = 0;
  double stamp = 0.0;
  storage::MemoryLocation location = storage::MemoryLocation::kLongTerm;
  std::optional<Transform> ground_truth;  ///< T_world_robot stored with the sensor data
  bool has_scan = false;
  bool has_depth = false;
};

/// How a link is drawn and counted.
enum class LinkClass { kNeighbor, kIntraSession, kInterSession, kOther };

struct ReportData {
  PoseGraph graph;  ///< the stored graph, odometry poses
  graph::OptimizationResult optimized;
  std::map<NodeId, NodeInfo> nodes;
  std::vector<storage::FrameStatistics> statistics;
  std::vector<MapId> sessions;  ///< increasing
  /// The global map: the nodes joined to the newest one (the others keep their odometry poses,
  /// each session in its own frame).
  std::set<NodeId> joined;

  LinkClass classify(const Link& link) const;
  bool isLoopClosure(const Link& link) const {
    return link.kind == LinkKind::kGlobalLoopClosure ||
           link.kind == LinkKind::kProximityLoopClosure;
  }
};

}  // namespace engram::report
