#include "engram/sim/ray_caster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace engram::sim {
namespace {

double cross(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}

// Ray o + t d against segment a + s (b - a): t >= 0 and s in [0, 1], else std::nullopt. The
// ends of s take a tolerance so that a ray through a corner where two walls meet hits one of
// them rather than slipping between two rounded intersections.
std::optional<std::pair<double, double>> intersect(const Eigen::Vector2d& o,
                                                   const Eigen::Vector2d& d,
                                                   const Eigen::Vector2d& a,
                                                   const Eigen::Vector2d& b) {
  const Eigen::Vector2d e = b - a;
  const double denominator = cross(d, e);
  if (std::abs(denominator) < 1e-12) return std::nullopt;  // parallel: grazing rays see nothing
  const Eigen::Vector2d ao = a - o;
  const double t = cross(ao, e) / denominator;
  const double s = cross(ao, d) / denominator;
  constexpr double kEndTolerance = 1e-9;
  if (t < 0.0 || s < -kEndTolerance || s > 1.0 + kEndTolerance) return std::nullopt;
  return std::make_pair(t, std::clamp(s, 0.0, 1.0));
}

}  // namespace

WallRayCaster::WallRayCaster(const FloorPlan& plan, double cell_size)
    : plan_(plan), cell_size_(cell_size) {
  Eigen::AlignedBox2d box = plan_.bounds();
  box.extend(box.min() - Eigen::Vector2d::Constant(cell_size_));
  box.extend(box.max() + Eigen::Vector2d::Constant(cell_size_));
  origin_ = box.min();
  columns_ = std::max(1, static_cast<int>(std::ceil(box.sizes().x() / cell_size_)));
  rows_ = std::max(1, static_cast<int>(std::ceil(box.sizes().y() / cell_size_)));
  cells_.assign(static_cast<std::size_t>(columns_) * static_cast<std::size_t>(rows_), {});
  for (std::size_t k = 0; k < plan_.walls.size(); ++k) {
    const WallSegment& wall = plan_.walls[k];
    const Eigen::Vector2d low = wall.a.cwiseMin(wall.b) - origin_;
    const Eigen::Vector2d high = wall.a.cwiseMax(wall.b) - origin_;
    // Every cell of the segment's bounding box (walls are mostly axis-aligned: few extra).
    const int c0 = std::clamp(static_cast<int>(std::floor(low.x() / cell_size_)), 0, columns_ - 1);
    const int c1 = std::clamp(static_cast<int>(std::floor(high.x() / cell_size_)), 0, columns_ - 1);
    const int r0 = std::clamp(static_cast<int>(std::floor(low.y() / cell_size_)), 0, rows_ - 1);
    const int r1 = std::clamp(static_cast<int>(std::floor(high.y() / cell_size_)), 0, rows_ - 1);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c)
        cells_[static_cast<std::size_t>(r * columns_ + c)].push_back(static_cast<int>(k));
    }
  }
}

std::optional<WallHit> WallRayCaster::cast(const Eigen::Vector2d& origin,
                                           const Eigen::Vector2d& direction,
                                           double max_distance) const {
  // Clip the ray to the grid (slab test), then walk its cells (Amanatides & Woo 1987).
  const Eigen::Vector2d grid_max = origin_ + Eigen::Vector2d(columns_, rows_) * cell_size_;
  double t_enter = 0.0;
  double t_leave = max_distance;
  for (int axis = 0; axis < 2; ++axis) {
    if (std::abs(direction(axis)) < 1e-15) {
      if (origin(axis) < origin_(axis) || origin(axis) > grid_max(axis)) return std::nullopt;
      continue;
    }
    double t0 = (origin_(axis) - origin(axis)) / direction(axis);
    double t1 = (grid_max(axis) - origin(axis)) / direction(axis);
    if (t0 > t1) std::swap(t0, t1);
    t_enter = std::max(t_enter, t0);
    t_leave = std::min(t_leave, t1);
  }
  if (t_enter > t_leave) return std::nullopt;

  const Eigen::Vector2d start = (origin + t_enter * direction - origin_) / cell_size_;
  int cell[2] = {std::clamp(static_cast<int>(std::floor(start.x())), 0, columns_ - 1),
                 std::clamp(static_cast<int>(std::floor(start.y())), 0, rows_ - 1)};
  int step[2];
  double t_next[2];
  double t_delta[2];
  for (int axis = 0; axis < 2; ++axis) {
    if (direction(axis) > 0.0) {
      step[axis] = 1;
      t_next[axis] =
          (origin_(axis) + (cell[axis] + 1) * cell_size_ - origin(axis)) / direction(axis);
      t_delta[axis] = cell_size_ / direction(axis);
    } else if (direction(axis) < 0.0) {
      step[axis] = -1;
      t_next[axis] = (origin_(axis) + cell[axis] * cell_size_ - origin(axis)) / direction(axis);
      t_delta[axis] = -cell_size_ / direction(axis);
    } else {
      step[axis] = 0;
      t_next[axis] = std::numeric_limits<double>::infinity();
      t_delta[axis] = std::numeric_limits<double>::infinity();
    }
  }

  std::optional<WallHit> best;
  while (true) {
    for (int index : cells_[static_cast<std::size_t>(cell[1] * columns_ + cell[0])]) {
      const WallSegment& wall = plan_.walls[static_cast<std::size_t>(index)];
      const auto hit = intersect(origin, direction, wall.a, wall.b);
      if (!hit || hit->first > max_distance || (best && hit->first >= best->distance)) continue;
      best = WallHit{hit->first, index, wall.u0 + hit->second * (wall.b - wall.a).norm()};
    }
    const int axis = t_next[0] < t_next[1] ? 0 : 1;
    const double t_exit = t_next[axis];
    // A hit before this cell's exit cannot be beaten by a later cell.
    if ((best && best->distance <= t_exit) || t_exit > t_leave) break;
    cell[axis] += step[axis];
    if (cell[axis] < 0 || cell[axis] >= (axis == 0 ? columns_ : rows_)) break;
    t_next[axis] += t_delta[axis];
  }
  return best;
}

LaserScan renderLaser(const WallRayCaster& caster, const Transform& T_world_robot,
                      const LaserModel& model, Random* random) {
  const Transform T_world_laser = T_world_robot * model.T_robot_laser;
  const Eigen::Vector2d origin = T_world_laser.translation().head<2>();
  const double heading = yawOf(T_world_laser);
  LaserScan scan;
  scan.angle_min = static_cast<float>(-model.field_of_view / 2.0);
  scan.angle_increment = static_cast<float>(model.field_of_view / std::max(1, model.beams - 1));
  scan.range_min = static_cast<float>(model.range_min);
  scan.range_max = static_cast<float>(model.range_max);
  scan.T_robot_laser = model.T_robot_laser;
  scan.ranges.resize(static_cast<std::size_t>(model.beams), 0.0F);
  for (int k = 0; k < model.beams; ++k) {
    const double angle = heading - model.field_of_view / 2.0 +
                         k * (model.field_of_view / std::max(1, model.beams - 1));
    const Eigen::Vector2d direction(std::cos(angle), std::sin(angle));
    const std::optional<WallHit> hit = caster.cast(origin, direction, model.range_max);
    if (!hit) continue;  // no return: 0, below range_min
    double range = hit->distance;
    if (model.range_noise > 0.0 && random != nullptr)
      range += model.range_noise * random->gaussian();
    if (range < model.range_min || range > model.range_max) continue;
    scan.ranges[static_cast<std::size_t>(k)] = static_cast<float>(range);
  }
  return scan;
}

}  // namespace engram::sim
