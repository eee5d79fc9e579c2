// Pose-graph files: g2o (2D and 3D) and TORO (2D and 3D) text formats, read and write.
#pragma once

#include <string>

#include "engram/core/pose_graph.hpp"
#include "engram/export.hpp"

namespace engram::io {

enum class PoseGraphFormat {
  kG2o,   ///< VERTEX_SE2 / EDGE_SE2, VERTEX_SE3:QUAT / EDGE_SE3:QUAT, FIX.
  kToro,  ///< VERTEX2 / EDGE2, VERTEX3 / EDGE3, EQUIV.
};

/// kToro for a ".graph" file name, kG2o otherwise.
ENGRAM_EXPORT PoseGraphFormat poseGraphFormatFromPath(const std::string& path);

/// Reads a pose graph; the format comes from the file name (see poseGraphFormatFromPath).
///
/// Conventions applied on reading, so that every graph in memory follows the g2o convention of
/// core/pose_graph.hpp:
/// - g2o information: upper triangle, row-major (2D: x y theta; 3D: x y z rx ry rz).
/// - TORO 2D information is given as xx xy yy tt xt yt in TORO's own error frame; it is rotated
///   into the g2o frame: Omega_g2o = R(dtheta)^T Omega_toro R(dtheta).
/// - TORO 3D (VERTEX3/EDGE3 x y z roll pitch yaw, 21 upper-triangle information values in the
///   order x y z roll pitch yaw) is taken as is.
/// - EQUIV lines (TORO) are counted as ignored, as the reference solvers do.
/// - Quaternions are normalised.
/// - A file with edges but no vertices gets poses from the odometry chain: the smallest id at
///   the identity, then each node from its predecessor through the edge i -> i+1 (or its
///   inverse), then any node still missing breadth-first through the other edges.
/// Bad input (missing file, truncated line, unknown tag, NaN, wrong column count, an edge to a
/// vertex that does not exist, mixed 2D and 3D records) throws ParseError or IoError naming
/// the file and the line.
ENGRAM_EXPORT PoseGraph readPoseGraph(const std::string& path);
ENGRAM_EXPORT PoseGraph readPoseGraph(const std::string& path, PoseGraphFormat format);

/// Writes `graph` in the given format (the inverse of readPoseGraph's conversions) with
/// 17 significant digits: reading it back gives the same ids, translations and (g2o)
/// information bit for bit; rotations, which pass through a quaternion or angles, agree to
/// 1e-14. Throws IoError when the file cannot be written.
ENGRAM_EXPORT void writePoseGraph(const PoseGraph& graph, const std::string& path);
ENGRAM_EXPORT void writePoseGraph(const PoseGraph& graph, const std::string& path,
                                  PoseGraphFormat format);

/// Fills the poses of nodes that have none from the odometry chain (see readPoseGraph). When
/// the graph has no pose at all, each connected component starts at the identity at its
/// smallest id; otherwise nodes not connected to a posed node stay without pose.
ENGRAM_EXPORT void initializeFromOdometryChain(PoseGraph& graph);

}  // namespace engram::io
