// PoseGraph: node poses and the links between them, and its chi² in the g2o convention.
#pragma once

#include <map>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/core/link.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram {

/// Whether a graph's poses and links are planar (x, y, theta) or full 6-DoF.
enum class GraphDimension { k2D, k3D };

/// A pose graph: `poses` holds T_world_node per node id; `links` the constraints between them.
/// In a 2D graph every pose and link transform is planar and only the (x, y, rz) rows and
/// columns (indices 0, 1, 5) of the information matrices are meaningful.
struct ENGRAM_EXPORT PoseGraph {
  GraphDimension dimension = GraphDimension::k3D;
  std::map<NodeId, Transform> poses;
  std::vector<Link> links;
  /// Nodes held fixed by the source (g2o FIX lines); informative for optimizers.
  std::vector<NodeId> fixed;
};

/// The error vector of one link at the given poses, g2o convention, with E = Z^-1 Xi^-1 Xj:
/// 2D: (x, y, normalised theta) of E, placed at indices 0, 1, 5 (others 0);
/// 3D: translation of E and the vector part of its unit quaternion taken with w >= 0.
ENGRAM_EXPORT Vector6d linkError(GraphDimension dimension, const Transform& T_world_from,
                                 const Transform& T_world_to, const Transform& measurement);

/// chi² = sum over links of e^T Omega e (g2o convention, see linkError). Links whose nodes have
/// no pose are skipped.
ENGRAM_EXPORT double chi2(const PoseGraph& graph);

}  // namespace engram
