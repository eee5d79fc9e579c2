// A 2D occupancy grid built from laser scans placed at (optimised) robot poses: log-odds
// ray tracing of every beam, OctoMap's sensor model (Hornung et al., Autonomous Robots 2013).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/io/occupancy_grid_io.hpp"

namespace engram::maps {

/// The largest grid side, in cells, buildOccupancyGrid() accepts (1 km at 5 cm). A wrong pose
/// far away would otherwise make it allocate gigabytes; the log-odds take 4 bytes a cell.
inline constexpr int kMaxOccupancyGridSide = 20000;

struct ENGRAM_EXPORT OccupancyGridOptions {
  /// Metres per cell (> 0, finite). Default 0.05.
  double resolution = 0.05;
  /// Probability of an update on the end cell of a beam, (0.5, 1). Default 0.7 (OctoMap).
  double hit_probability = 0.7;
  /// Probability of an update on a cell a beam crosses, (0, 0.5). Default 0.4 (OctoMap).
  double miss_probability = 0.4;
  /// The occupancy of a cell is kept in [clamp_min_probability, clamp_max_probability], so that
  /// a few contrary observations can still change it: 0 < min < max < 1. Defaults 0.12 and
  /// 0.97 (OctoMap).
  double clamp_min_probability = 0.12;
  double clamp_max_probability = 0.97;
  /// Metres (>= 0, finite; 0 = no limit). A beam longer than this, measured in the laser
  /// frame, is cut to max_range and gives free space only: its end is not a hit. Default 0.
  double max_range = 0.0;
  /// Metres (>= 0, finite) of unknown border around the observed area, rounded up to whole
  /// cells. Default 0.5.
  double margin = 0.5;

  /// Empty when valid, else "OccupancyGridOptions::field = value, violated: constraint".
  std::optional<std::string> validate() const;
};

/// One scan at the pose of the robot that took it. The scan is not owned; it must outlive the
/// call.
struct PlacedScan {
  Transform T_world_robot = Transform::Identity();
  const LaserScan* scan = nullptr;
};

/// Builds the occupancy grid of `scans`. Every valid beam (LaserScan::toPoints(): readings
/// with no return are skipped) is traced in the plane from the laser's position
/// T_world_robot * T_robot_laser to its end point, both projected on the world xy plane, over
/// the integer cells it crosses (exact grid traversal, Amanatides & Woo 1987). Per scan, as in
/// OctoMap's scan insertion, a cell is updated at most once: a hit when some beam of the scan
/// ends in it, otherwise a miss when some beam crosses it; so a beam's end cell is never also
/// counted free, and beams grazing a wall cell another beam hits do not erase it.
///
/// Cells never observed are -1, the others round(100 * p) with p their occupancy probability
/// (so in [round(100 * clamp_min), round(100 * clamp_max)]). The grid is axis-aligned
/// (origin_yaw = 0), covers every laser position and beam end plus `margin`, and its origin is
/// a multiple of the resolution: the world point (x, y) is in the cell of row
/// floor(y / resolution) - floor(origin_y / resolution) and column likewise (up to rounding on
/// cell borders). Without scans the result is one unknown cell with its corner at (0, 0);
/// scans without a valid beam still make the unknown area around the laser.
///
/// Throws InvalidOptionsError for invalid options; DataError naming the scan index and field
/// for a null scan, a pose or T_robot_laser that is not a finite rigid transform, an invalid
/// scan (LaserScan::validate()), or a grid side above kMaxOccupancyGridSide (the message gives
/// the size). Time O(cells crossed by the beams + grid size); memory O(grid size).
ENGRAM_EXPORT io::OccupancyGrid buildOccupancyGrid(const std::vector<PlacedScan>& scans,
                                                   const OccupancyGridOptions& options = {});

}  // namespace engram::maps
