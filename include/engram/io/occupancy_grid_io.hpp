// Occupancy grids as PGM + YAML, the ROS map_server convention.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "engram/export.hpp"

namespace engram::io {

/// An occupancy grid: `cells` is CV_8SC1, row 0 at the lowest y (world frame), values -1
/// (unknown), or 0..100 (occupancy probability in percent). `resolution` is metres per cell;
/// `origin_x/y/yaw` the world pose of the lower-left corner of cell (row 0, column 0).
struct OccupancyGrid {
  cv::Mat cells;
  double resolution = 0.05;
  double origin_x = 0.0;
  double origin_y = 0.0;
  double origin_yaw = 0.0;
};

/// Thresholds of the map_server convention, stored in the YAML.
struct ENGRAM_EXPORT OccupancyGridFileOptions {
  double occupied_thresh = 0.65;  ///< Occupancy above which a cell is written occupied (0, 1).
  double free_thresh = 0.196;     ///< Occupancy below which a cell is written free (0, occupied_thresh).
  std::optional<std::string> validate() const;
};

/// Writes `<base>.pgm` (P5, 254 = free, 0 = occupied, 205 = unknown, first image row = highest
/// y, trinary mode) and `<base>.yaml` (image, resolution, origin [x, y, yaw], negate 0,
/// occupied_thresh, free_thresh). Throws DataError for a grid of the wrong type, IoError on write.
ENGRAM_EXPORT void writeOccupancyGrid(const OccupancyGrid& grid, const std::string& base_path,
                                      const OccupancyGridFileOptions& options = {});

/// Reads a map_server YAML and its image; cells become 100 (occupied), 0 (free) or -1
/// (unknown) by the thresholds, so writing a trinary grid and reading it back is exact.
/// Throws ParseError naming the YAML file and key, IoError for a missing image.
ENGRAM_EXPORT OccupancyGrid readOccupancyGrid(const std::string& yaml_path);

}  // namespace engram::io
