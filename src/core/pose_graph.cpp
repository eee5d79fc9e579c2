#include "engram/core/pose_graph.hpp"

namespace engram {
namespace {
// Rows and columns of the 6x6 information that a planar (x, y, theta) link uses.
constexpr int kPlanarIndices[3] = {0, 1, 5};
}  // namespace

Vector6d linkError(GraphDimension dimension, const Transform& T_world_from,
                   const Transform& T_world_to, const Transform& measurement) {
  const Transform error_transform = measurement.inverse() * T_world_from.inverse() * T_world_to;
  Vector6d error = Vector6d::Zero();
  if (dimension == GraphDimension::k2D) {
    const Eigen::Vector3d planar = toPlanarVector(error_transform);
    error(0) = planar.x();
    error(1) = planar.y();
    error(5) = normalizeAngle(planar.z());
    return error;
  }
  Eigen::Quaterniond q(error_transform.linear());
  q.normalize();
  if (q.w() < 0.0) q.coeffs() *= -1.0;
  error.head<3>() = error_transform.translation();
  error.tail<3>() = q.vec();
  return error;
}

double chi2(const PoseGraph& graph) {
  double total = 0.0;
  for (const Link& link : graph.links) {
    const auto from = graph.poses.find(link.from);
    const auto to = graph.poses.find(link.to);
    if (from == graph.poses.end() || to == graph.poses.end()) continue;
    const Vector6d e = linkError(graph.dimension, from->second, to->second, link.transform);
    if (graph.dimension == GraphDimension::k2D) {
      for (int r : kPlanarIndices) {
        for (int c : kPlanarIndices) total += e(r) * link.information(r, c) * e(c);
      }
    } else {
      total += e.dot(link.information * e);
    }
  }
  return total;
}

}  // namespace engram
