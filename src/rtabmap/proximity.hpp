// Proximity loop closures (algorithm notes section 5): the nodes of the local map near the new
// node, on another pass through the place, for 2D ICP of their laser scans. Private to Rtabmap.
#pragma once

#include <map>
#include <set>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/core/transform.hpp"
#include "engram/rtabmap.hpp"

namespace engram {

/// A node of the local map with its pose and session, for the candidate search.
struct PlacedNode {
  Transform pose;  ///< T_map_node in the local map.
  MapId map_id = 0;
};

/// The proximity candidates of `node` (a key of `nodes`): the nodes within
/// `options.proximity_radius` of it are cut into passes, runs of consecutive ids of one
/// session (ids grow along a session's trajectory); the pass that reaches `node` is the
/// current one and left out, as are the nodes of `excluded` (already linked to it). Each other
/// pass gives its nearest node whose heading is within `options.proximity_max_angle` of the
/// node's; the nearest `options.proximity_max_candidates` of those are returned, nearest first.
std::vector<NodeId> proximityCandidates(const std::map<NodeId, PlacedNode>& nodes, NodeId node,
                                        const std::set<NodeId>& excluded,
                                        const LocalMapOptions& options);

}  // namespace engram
