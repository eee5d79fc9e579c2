// A submap of laser scans: the returns of several scans, placed by their poses in one frame and
// merged into one point per cell. What the scan odometry registers each scan against, and what
// the scan loop-closure search matches a scan on.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram::registration {

/// A scan's returns in its robot frame (x, y) and the robot's pose.
struct PlacedScan {
  Transform pose = Transform::Identity();
  std::vector<Eigen::Vector2f> points;
};

/// The points of `scans` in the frame `frame` (T_world_frame, the scans' poses being
/// T_world_robot), one per square cell of side `cell` metres (> 0): the mean of the points that
/// fall in it. A submap is a map of the walls, not a stack of scans: ICP's correspondence ratio
/// (over max(|from|, |to|)) then compares a scan with about one scan's worth of map. Cells in
/// row order, deterministic.
ENGRAM_EXPORT std::vector<Eigen::Vector2f> mergeScans(const std::vector<PlacedScan>& scans,
                                                      const Transform& frame, double cell);

/// The points of `submap` within about `radius` metres (> 0) of a point of `scan` placed by
/// T_submap_scan: those in the same or a neighbouring cell of side `radius`. What a scan is
/// registered against by ICP: the part of the submap it sees, so that ICP's correspondence
/// ratio (over max(|from|, |to|)) measures the scan's overlap, not the submap's size.
ENGRAM_EXPORT std::vector<Eigen::Vector2f> cropToScan(const std::vector<Eigen::Vector2f>& submap,
                                                      const std::vector<Eigen::Vector2f>& scan,
                                                      const Transform& T_submap_scan,
                                                      double radius);

}  // namespace engram::registration
