// Synthetic laser scans for registration tests: a 2D laser ray-cast against wall segments.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"

namespace engram::testing {

struct Segment {
  Eigen::Vector2d a, b;
};

/// Range along the ray from `origin` with direction `direction` to the nearest wall, or +inf.
inline double castRay(const std::vector<Segment>& walls, const Eigen::Vector2d& origin,
                      const Eigen::Vector2d& direction) {
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& wall : walls) {
    const Eigen::Vector2d edge = wall.b - wall.a;
    const double denominator = direction.x() * edge.y() - direction.y() * edge.x();
    if (std::abs(denominator) < 1e-12) continue;
    const Eigen::Vector2d offset = wall.a - origin;
    const double range = (offset.x() * edge.y() - offset.y() * edge.x()) / denominator;
    const double along = (offset.x() * direction.y() - offset.y() * direction.x()) / denominator;
    if (range > 1e-9 && along >= 0.0 && along <= 1.0) best = std::min(best, range);
  }
  return best;
}

/// An L-shaped room (8 m x 3 m and 3 m x 7 m arms, one slanted corner) with two boxes and a
/// free-standing slanted wall: no symmetry, so x, y and yaw are fixed by the walls.
inline std::vector<Segment> lShapedRoom() {
  const std::vector<Eigen::Vector2d> corners = {{0.0, 0.0}, {8.0, 0.0}, {8.6, 1.4}, {8.0, 3.0},
                                                {3.0, 3.0}, {3.0, 7.0}, {0.0, 7.0}};
  std::vector<Segment> walls;
  for (std::size_t i = 0; i < corners.size(); ++i)
    walls.push_back({corners[i], corners[(i + 1) % corners.size()]});
  const auto box = [&walls](double x0, double y0, double x1, double y1) {
    walls.push_back({{x0, y0}, {x1, y0}});
    walls.push_back({{x1, y0}, {x1, y1}});
    walls.push_back({{x1, y1}, {x0, y1}});
    walls.push_back({{x0, y1}, {x0, y0}});
  };
  box(0.5, 4.0, 0.9, 4.4);
  box(5.0, 0.4, 5.5, 0.8);
  walls.push_back({{2.2, 5.5}, {2.7, 6.3}});
  return walls;
}

/// The ranges a 360-beam laser mounted at T_robot_laser on the robot at T_world_robot reads in
/// the L-shaped room, with Gaussian range noise (standard deviation `noise`, seeded); no return
/// reads 0.
inline LaserScan lShapedRoomScan(const Transform& T_world_robot, const Transform& T_robot_laser,
                                 double noise, std::uint32_t seed) {
  constexpr int kBeams = 360;
  LaserScan scan;
  scan.angle_min = static_cast<float>(-M_PI);
  scan.angle_increment = static_cast<float>(2.0 * M_PI / kBeams);
  scan.range_min = 0.05F;
  scan.range_max = 30.0F;
  scan.T_robot_laser = T_robot_laser;
  const std::vector<Segment> walls = lShapedRoom();
  std::mt19937 random(seed);
  std::normal_distribution<double> jitter(0.0, 1.0);
  const Eigen::Vector3d pose = toPlanarVector(T_world_robot * T_robot_laser);
  for (int i = 0; i < kBeams; ++i) {
    const double angle = scan.angle_min + i * static_cast<double>(scan.angle_increment);
    const double range =
        castRay(walls, pose.head<2>(),
                Eigen::Vector2d(std::cos(pose.z() + angle), std::sin(pose.z() + angle)));
    scan.ranges.push_back(std::isfinite(range) ? static_cast<float>(range + noise * jitter(random))
                                               : 0.0F);
  }
  return scan;
}

}  // namespace engram::testing
