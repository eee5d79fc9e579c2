#include "engram/registration/scan_submap.hpp"

#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "engram/core/check.hpp"

namespace engram::registration {

std::vector<Eigen::Vector2f> mergeScans(const std::vector<PlacedScan>& scans,
                                        const Transform& frame, double cell) {
  ENGRAM_CHECK(cell > 0.0, "mergeScans: cell ", cell, " <= 0");
  const Transform to_frame = frame.inverse();
  std::map<std::pair<long, long>, std::pair<Eigen::Vector2d, int>> cells;
  for (const PlacedScan& scan : scans) {
    const Transform relative = to_frame * scan.pose;
    const Eigen::Matrix2d rotation = relative.linear().topLeftCorner<2, 2>();
    const Eigen::Vector2d translation = relative.translation().head<2>();
    for (const Eigen::Vector2f& point : scan.points) {
      const Eigen::Vector2d placed = rotation * point.cast<double>() + translation;
      auto& [sum, count] = cells[{static_cast<long>(std::floor(placed.y() / cell)),
                                  static_cast<long>(std::floor(placed.x() / cell))}];
      if (count == 0) sum.setZero();
      sum += placed;
      ++count;
    }
  }
  std::vector<Eigen::Vector2f> merged;
  merged.reserve(cells.size());
  for (const auto& [key, sum_count] : cells)
    merged.push_back((sum_count.first / sum_count.second).cast<float>());
  return merged;
}

std::vector<Eigen::Vector2f> cropToScan(const std::vector<Eigen::Vector2f>& submap,
                                        const std::vector<Eigen::Vector2f>& scan,
                                        const Transform& T_submap_scan, double radius) {
  ENGRAM_CHECK(radius > 0.0, "cropToScan: radius ", radius, " <= 0");
  const auto cellOf = [radius](const Eigen::Vector2d& point) {
    return std::make_pair(static_cast<long>(std::floor(point.x() / radius)),
                          static_cast<long>(std::floor(point.y() / radius)));
  };
  const Eigen::Matrix2d rotation = T_submap_scan.linear().topLeftCorner<2, 2>();
  const Eigen::Vector2d translation = T_submap_scan.translation().head<2>();
  std::set<std::pair<long, long>> seen;
  for (const Eigen::Vector2f& point : scan)
    seen.insert(cellOf(rotation * point.cast<double>() + translation));
  std::vector<Eigen::Vector2f> cropped;
  for (const Eigen::Vector2f& point : submap) {
    const auto [x, y] = cellOf(point.cast<double>());
    bool near = false;
    for (long dx = -1; dx <= 1 && !near; ++dx) {
      for (long dy = -1; dy <= 1 && !near; ++dy) near = seen.count({x + dx, y + dy}) > 0;
    }
    if (near) cropped.push_back(point);
  }
  return cropped;
}

}  // namespace engram::registration
