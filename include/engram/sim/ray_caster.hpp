// Ray casting against the walls of a floor plan (issue 7): the geometry behind the simulated
// laser and depth camera. Walls are vertical planes; the floor (z = 0) and the ceiling
// (z = height) are horizontal.
#pragma once

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/sim/export.hpp"
#include "engram/sim/floor_plan.hpp"
#include "engram/sim/random.hpp"

namespace engram::sim {

/// Where a ray meets a wall.
struct ENGRAM_SIM_EXPORT WallHit {
  double distance = 0.0;  ///< Along the ray's (unit) direction on the plan, metres.
  int segment = -1;       ///< Index in FloorPlan::walls.
  double u = 0.0;  ///< Position along the hit wall from its start, metres (texture coordinate).
};

/// Casts 2D rays against the plan's wall segments through a uniform grid (cells of
/// `cell_size` metres), so that a ray tests only the segments of the cells it crosses.
class ENGRAM_SIM_EXPORT WallRayCaster {
 public:
  explicit WallRayCaster(const FloorPlan& plan, double cell_size = 1.0);

  /// The nearest wall within `max_distance` along the ray from `origin` in the unit
  /// `direction`, or std::nullopt.
  std::optional<WallHit> cast(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction,
                              double max_distance) const;

  const FloorPlan& plan() const { return plan_; }

 private:
  FloorPlan plan_;
  double cell_size_;
  Eigen::Vector2d origin_;  // corner of cell (0, 0)
  int columns_ = 0;
  int rows_ = 0;
  std::vector<std::vector<int>> cells_;  // segment indices per cell, row-major
};

/// A planar laser range finder. Defaults: the paper's Hokuyo URG-04LX (240 degrees, 683
/// beams, 5.6 m), readings beyond range_max reported as 0 (no return).
struct ENGRAM_SIM_EXPORT LaserModel {
  double field_of_view = 4.18879020478639;  ///< radians (240 degrees)
  int beams = 683;
  double range_min = 0.02;   ///< metres
  double range_max = 5.6;    ///< metres
  double range_noise = 0.0;  ///< standard deviation, metres (0: exact)
  Transform T_robot_laser = Transform::Identity();
};

/// The scan the laser at T_world_robot sees: `ranges` from angle -fov/2 counter-clockwise,
/// exact when range_noise is 0 (then `random` may be null).
ENGRAM_SIM_EXPORT LaserScan renderLaser(const WallRayCaster& caster, const Transform& T_world_robot,
                                        const LaserModel& model, Random* random);

}  // namespace engram::sim
