// Proximity loop closures (algorithm notes section 5): the nodes of the local map near the new
// node, on another pass through the place, for 2D ICP of their laser scans. Private to the
// local_map module.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/core/transform.hpp"
#include "engram/local_map/local_map_options.hpp"

namespace engram {

/// A node of the local map with its pose and session, for the candidate search.
struct PlacedNode {
  Transform pose;  ///< T_map_node in the local map.
  MapId map_id = 0;
};

/// The proximity candidates of `node` (a key of `nodes`, the placed nodes of its local map):
/// the nodes of its own session within `options.proximity_radius` of it, other than the
/// current pass (the trajectory walked back from `node` for twice the radius: a loop shorter
/// than that is not worth closing) and the nodes of `excluded` (already linked to it), are cut
/// into passes, runs of consecutive ids (ids grow along a session's trajectory). Each pass
/// gives its nearest node whose heading is within `options.proximity_max_angle` of the node's;
/// the nearest `options.proximity_max_candidates` of those are returned, nearest first. Other
/// sessions are left out: their relative pose comes from the loop closures that joined them,
/// which a larger consensus may still undo (LocalMapOptions::join_min_loop_closures), and a
/// proximity link would cement it.
std::vector<NodeId> proximityCandidates(const std::map<NodeId, PlacedNode>& nodes, NodeId node,
                                        const std::set<NodeId>& excluded,
                                        const LocalMapOptions& options);

/// A node of the local map to search the new node's scan on, and the window (half-widths,
/// metres on x and y, radians in yaw) around their relative pose in the local map.
struct ScanLoopCandidate {
  NodeId id = kInvalidNodeId;
  double linear_window = 0.0;
  double angular_window = 0.0;
};

/// The scan loop-closure candidate of `node` in its local map (LocalMapOptions::
/// scan_loop_closures): among the nodes outside its current pass (as proximityCandidates) and
/// `excluded`, the one that can be nearest: the window of each grows with the trajectory
/// between the two (scan_loop_window_per_metre times the path along the session, from
/// `min_linear_window` / `min_angular_window` up to scan_loop_max_window / pi; a node of
/// another joined session, whose path is not known, gets the largest), and a node qualifies when
/// its distance is within proximity_radius plus its window and its heading within
/// proximity_max_angle plus its angular window; the smallest distance less window wins, then
/// the nearest. Absent when none qualifies.
std::optional<ScanLoopCandidate> scanLoopCandidate(const std::map<NodeId, PlacedNode>& nodes,
                                                   NodeId node, const std::set<NodeId>& excluded,
                                                   const LocalMapOptions& options,
                                                   double min_linear_window,
                                                   double min_angular_window);

}  // namespace engram
