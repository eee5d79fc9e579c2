// Proximity loop closures (algorithm notes section 5): the nodes of the local map near the new
// node, on another pass through the place, for 2D ICP of their laser scans. Private to the
// local_map module.
#pragma once

#include <map>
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

}  // namespace engram
