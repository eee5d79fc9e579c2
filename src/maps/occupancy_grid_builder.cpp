#include "engram/maps/occupancy_grid_builder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::maps {
namespace {

// Cell keys are floor(coordinate / resolution) in 64 bits; beyond this magnitude the cast from
// double would overflow (and the double no longer resolves single cells anyway).
constexpr double kMaxKeyMagnitude = 1e15;

// A beam in the world plane, in cell units (metres / resolution).
struct PlanarBeam {
  Eigen::Vector2d start;
  Eigen::Vector2d end;
  bool hit = true;  // false when cut at max_range: the end is free space, not an obstacle
};

std::string scanText(std::size_t index) {
  return "scan " + std::to_string(index);
}

double logOdds(double probability) {
  return std::log(probability / (1.0 - probability));
}

std::int64_t floorKey(double cell_coordinate) {
  return static_cast<std::int64_t>(std::floor(cell_coordinate));
}

void checkScan(const PlacedScan& placed, std::size_t index) {
  if (placed.scan == nullptr) {
    throw DataError(scanText(index) + ": scan = null, violated: points to a LaserScan");
  }
  if (!isValidRigid(placed.T_world_robot)) {
    throw DataError(scanText(index) + ": T_world_robot, violated: finite rigid transform");
  }
  if (std::optional<std::string> error = placed.scan->validate()) {
    throw DataError(scanText(index) + ": " + *error);
  }
}

// The laser's position in the world plane, in cell units.
Eigen::Vector2d laserOrigin(const PlacedScan& placed, double resolution) {
  const Transform T_world_laser = placed.T_world_robot * placed.scan->T_robot_laser;
  return T_world_laser.translation().head<2>() / resolution;
}

// Calls visit(PlanarBeam) for every valid beam of `placed`. Both passes of the builder call
// this, so the bounds and the traced cells come from the very same floating-point values.
template <typename Visit>
void forEachBeam(const PlacedScan& placed, double max_range, double resolution, Visit&& visit) {
  const Transform T_world_laser = placed.T_world_robot * placed.scan->T_robot_laser;
  const Eigen::Vector3d origin = T_world_laser.translation();
  for (const Eigen::Vector2f& point : placed.scan->toPoints()) {
    Eigen::Vector3d end = T_world_laser * Eigen::Vector3d(point.x(), point.y(), 0.0);
    const double range = point.cast<double>().norm();
    bool hit = true;
    if (max_range > 0.0 && range > max_range) {
      end = origin + (end - origin) * (max_range / range);
      hit = false;
    }
    visit(PlanarBeam{origin.head<2>() / resolution, end.head<2>() / resolution, hit});
  }
}

// Calls visit(x, y) for each cell the segment a -> b (cell units) crosses, in order, from a's
// cell up to and excluding b's cell (Amanatides & Woo's traversal).
template <typename Visit>
void traverseCells(const Eigen::Vector2d& a, const Eigen::Vector2d& b, Visit&& visit) {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  std::int64_t x = floorKey(a.x());
  std::int64_t y = floorKey(a.y());
  const std::int64_t end_x = floorKey(b.x());
  const std::int64_t end_y = floorKey(b.y());
  const double dx = b.x() - a.x();
  const double dy = b.y() - a.y();
  const std::int64_t step_x = dx > 0.0 ? 1 : -1;
  const std::int64_t step_y = dy > 0.0 ? 1 : -1;
  // Segment parameter t in [0, 1] of the next vertical (x) and horizontal (y) cell border, and
  // the t between two borders of the same kind.
  double t_next_x = dx > 0.0   ? (static_cast<double>(x) + 1.0 - a.x()) / dx
                    : dx < 0.0 ? (a.x() - static_cast<double>(x)) / -dx
                               : kInfinity;
  double t_next_y = dy > 0.0   ? (static_cast<double>(y) + 1.0 - a.y()) / dy
                    : dy < 0.0 ? (a.y() - static_cast<double>(y)) / -dy
                               : kInfinity;
  const double t_delta_x = dx != 0.0 ? 1.0 / std::abs(dx) : kInfinity;
  const double t_delta_y = dy != 0.0 ? 1.0 / std::abs(dy) : kInfinity;
  // The walk takes exactly one step per border between the two cells. Rounding near a corner
  // may pick the wrong axis first; the guards keep every step towards the end cell, so the
  // walk always stops on it.
  for (std::int64_t steps = std::abs(end_x - x) + std::abs(end_y - y); steps > 0; --steps) {
    visit(x, y);
    const bool step_in_x = y == end_y || (x != end_x && t_next_x < t_next_y);
    if (step_in_x) {
      x += step_x;
      t_next_x += t_delta_x;
    } else {
      y += step_y;
      t_next_y += t_delta_y;
    }
  }
}

// The cell keys the grid covers, with the margin.
struct GridExtent {
  std::int64_t first_x = 0;
  std::int64_t first_y = 0;
  int cols = 1;
  int rows = 1;
};

// Bounds of the laser positions and beam ends in cell units, with the scans that set them (to
// name a culprit when the grid is too large).
struct Bounds {
  Eigen::Vector2d min = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d max = -Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  std::array<std::size_t, 2> min_scan = {0, 0};
  std::array<std::size_t, 2> max_scan = {0, 0};

  void add(const Eigen::Vector2d& point, std::size_t scan) {
    for (int axis = 0; axis < 2; ++axis) {
      // Written as !(a >= b) so that a NaN (from an overflowing pose) always takes the slot.
      if (!(point[axis] >= min[axis])) {
        min[axis] = point[axis];
        min_scan[axis] = scan;
      }
      if (!(point[axis] <= max[axis])) {
        max[axis] = point[axis];
        max_scan[axis] = scan;
      }
    }
  }
};

GridExtent gridExtent(const Bounds& bounds, const OccupancyGridOptions& options) {
  // 1e-9 absorbs the rounding of e.g. 0.5 / 0.05 = 10.000000000000002 (10 cells, not 11).
  const double margin_cells = std::ceil(options.margin / options.resolution - 1e-9);
  std::array<double, 2> first{};
  std::array<double, 2> sides{};
  bool fits = true;
  for (int axis = 0; axis < 2; ++axis) {
    first[axis] = std::floor(bounds.min[axis]) - margin_cells;
    const double last = std::floor(bounds.max[axis]) + margin_cells;
    sides[axis] = last - first[axis] + 1.0;
    fits = fits && sides[axis] <= kMaxOccupancyGridSide &&
           std::abs(first[axis]) <= kMaxKeyMagnitude && std::abs(last) <= kMaxKeyMagnitude;
  }
  if (!fits) {
    std::ostringstream message;
    message << "occupancy grid of " << sides[0] << " x " << sides[1] << " cells (x from "
            << scanText(bounds.min_scan[0]) << " to " << scanText(bounds.max_scan[0]) << ", y from "
            << scanText(bounds.min_scan[1]) << " to " << scanText(bounds.max_scan[1])
            << ", resolution " << options.resolution << " m), violated: at most "
            << kMaxOccupancyGridSide << " x " << kMaxOccupancyGridSide << " cells within +-"
            << kMaxKeyMagnitude << " cells of the world origin (is a pose wrong?)";
    throw DataError(message.str());
  }
  GridExtent extent;
  extent.first_x = static_cast<std::int64_t>(first[0]);
  extent.first_y = static_cast<std::int64_t>(first[1]);
  extent.cols = static_cast<int>(sides[0]);
  extent.rows = static_cast<int>(sides[1]);
  return extent;
}

void sortUnique(std::vector<std::size_t>& cells) {
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
}

}  // namespace

std::optional<std::string> OccupancyGridOptions::validate() const {
  if (!(resolution > 0.0 && std::isfinite(resolution))) {
    return optionViolation("OccupancyGridOptions::resolution", resolution, "> 0, finite");
  }
  if (!(hit_probability > 0.5 && hit_probability < 1.0)) {
    return optionViolation("OccupancyGridOptions::hit_probability", hit_probability, "in (0.5, 1)");
  }
  if (!(miss_probability > 0.0 && miss_probability < 0.5)) {
    return optionViolation("OccupancyGridOptions::miss_probability", miss_probability,
                           "in (0, 0.5)");
  }
  if (!(clamp_min_probability > 0.0 && clamp_min_probability < 1.0)) {
    return optionViolation("OccupancyGridOptions::clamp_min_probability", clamp_min_probability,
                           "in (0, 1)");
  }
  if (!(clamp_max_probability > clamp_min_probability && clamp_max_probability < 1.0)) {
    return optionViolation("OccupancyGridOptions::clamp_max_probability", clamp_max_probability,
                           "in (clamp_min_probability, 1)");
  }
  if (!(max_range >= 0.0 && std::isfinite(max_range))) {
    return optionViolation("OccupancyGridOptions::max_range", max_range, ">= 0, finite");
  }
  if (!(margin >= 0.0 && std::isfinite(margin))) {
    return optionViolation("OccupancyGridOptions::margin", margin, ">= 0, finite");
  }
  return std::nullopt;
}

io::OccupancyGrid buildOccupancyGrid(const std::vector<PlacedScan>& scans,
                                     const OccupancyGridOptions& options) {
  requireValid(options);
  io::OccupancyGrid grid;
  grid.resolution = options.resolution;
  if (scans.empty()) {
    grid.cells = cv::Mat(1, 1, CV_8SC1, cv::Scalar(-1));
    return grid;
  }

  // Pass 1: check the input and size the grid.
  Bounds bounds;
  for (std::size_t index = 0; index < scans.size(); ++index) {
    checkScan(scans[index], index);
    bounds.add(laserOrigin(scans[index], options.resolution), index);
    forEachBeam(scans[index], options.max_range, options.resolution,
                [&](const PlanarBeam& beam) { bounds.add(beam.end, index); });
  }
  const GridExtent extent = gridExtent(bounds, options);
  const auto cellIndex = [&extent](std::int64_t x, std::int64_t y) {
    return static_cast<std::size_t>(y - extent.first_y) * static_cast<std::size_t>(extent.cols) +
           static_cast<std::size_t>(x - extent.first_x);
  };

  // Pass 2: trace. NaN marks a cell no scan has observed yet (prior p = 0.5, log-odds 0).
  std::vector<float> log_odds(static_cast<std::size_t>(extent.cols) * extent.rows,
                              std::numeric_limits<float>::quiet_NaN());
  const double hit_update = logOdds(options.hit_probability);
  const double miss_update = logOdds(options.miss_probability);
  const double lowest = logOdds(options.clamp_min_probability);
  const double highest = logOdds(options.clamp_max_probability);
  const auto update = [&](std::size_t cell, double change) {
    const double previous = std::isnan(log_odds[cell]) ? 0.0 : log_odds[cell];
    log_odds[cell] = static_cast<float>(std::clamp(previous + change, lowest, highest));
  };
  std::vector<std::size_t> hits;
  std::vector<std::size_t> misses;
  for (const PlacedScan& placed : scans) {
    hits.clear();
    misses.clear();
    forEachBeam(placed, options.max_range, options.resolution, [&](const PlanarBeam& beam) {
      traverseCells(beam.start, beam.end,
                    [&](std::int64_t x, std::int64_t y) { misses.push_back(cellIndex(x, y)); });
      (beam.hit ? hits : misses)
          .push_back(cellIndex(floorKey(beam.end.x()), floorKey(beam.end.y())));
    });
    // One update per cell and scan, a hit winning over a miss (OctoMap's scan insertion).
    sortUnique(hits);
    sortUnique(misses);
    for (const std::size_t cell : hits) update(cell, hit_update);
    for (const std::size_t cell : misses) {
      if (!std::binary_search(hits.begin(), hits.end(), cell)) update(cell, miss_update);
    }
  }

  grid.cells.create(extent.rows, extent.cols, CV_8SC1);
  for (int row = 0; row < extent.rows; ++row) {
    auto* out = grid.cells.ptr<std::int8_t>(row);
    const float* in = log_odds.data() + static_cast<std::size_t>(row) * extent.cols;
    for (int col = 0; col < extent.cols; ++col) {
      if (std::isnan(in[col])) {
        out[col] = -1;
      } else {
        const double probability = 1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(in[col])));
        out[col] = static_cast<std::int8_t>(std::lround(100.0 * probability));
      }
    }
  }
  grid.origin_x = static_cast<double>(extent.first_x) * options.resolution;
  grid.origin_y = static_cast<double>(extent.first_y) * options.resolution;
  grid.origin_yaw = 0.0;
  return grid;
}

}  // namespace engram::maps
