// The correlation grid of the correlative scan matcher (Olson, ICRA 2009) and its search, for
// the matchers that keep one grid for many scans (a submap). Private to the registration.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "engram/core/transform.hpp"
#include "engram/registration/correlative_scan_matcher.hpp"

namespace engram::registration {

/// Square cells over a set of points with room around them: the kernel value of each cell's
/// distance to the nearest point (`fine`: exp(-d^2 / (2 r^2)), 0 beyond 3 cells), and for the
/// search's bound the maximum of `fine` over the coarse_factor x coarse_factor cells from each
/// cell up (`coarse`).
class CorrelationGrid {
 public:
  /// Precondition: `points` is not empty.
  CorrelationGrid(const std::vector<Eigen::Vector2d>& points, const CorrelativeOptions& options);
  /// The same with `coarse_factor` cells per side of the coarse blocks, which may be larger
  /// than CorrelativeOptions allows (the branch and bound's coarsest level); without
  /// `with_coarse` only the padding is made for them (coarse() is then 0 everywhere).
  CorrelationGrid(const std::vector<Eigen::Vector2d>& points, double resolution,
                  int coarse_factor, bool with_coarse = true);

  int cellX(double x) const {
    return static_cast<int>(std::floor((x - origin_.x()) / resolution_));
  }
  int cellY(double y) const {
    return static_cast<int>(std::floor((y - origin_.y()) / resolution_));
  }
  float fine(int x, int y) const { return at(fine_, x, y); }
  float coarse(int x, int y) const { return coarse_.empty() ? 0.0F : at(coarse_, x, y); }
  int coarseFactor() const { return coarse_factor_; }
  double resolution() const { return resolution_; }
  int width() const { return width_; }
  int height() const { return height_; }
  /// The finest cells, row-major (y * width + x).
  const std::vector<float>& fineCells() const { return fine_; }
  /// The coarse cells, row-major; empty when built without them.
  const std::vector<float>& coarseCells() const { return coarse_; }
  /// out(x, y) = max of fine over the cells x .. x + k - 1, y .. y + k - 1 (1 <= k <=
  /// coarseFactor(): the padding makes 0 outside exact), row-major.
  std::vector<float> blockMaximum(int k) const;

 private:
  float at(const std::vector<float>& cells, int x, int y) const {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return 0.0F;
    return cells[static_cast<std::size_t>(y) * width_ + x];
  }
  void splat(const Eigen::Vector2d& point);

  double resolution_;
  int coarse_factor_;
  Eigen::Vector2d origin_;
  int width_ = 0;
  int height_ = 0;
  std::vector<float> fine_;
  std::vector<float> coarse_;
};

/// The cells of a scan's points on a grid at each rotation of a search, for its first
/// translation step; the search adds translation steps (u, v) in [0, side) to them. The points
/// whose cells stay within the grid for every step are kept by row-major index (summed
/// without bounds checks: most of them, the grid has room around its points), the others by
/// point (summed cell by cell, 0 outside).
struct ScanCells {
  std::size_t count = 0;                          ///< points
  std::vector<int> x, y;                          ///< [rotation * count + point]
  std::vector<std::vector<std::size_t>> inside;   ///< [rotation]: row-major cell indices
  std::vector<std::vector<std::size_t>> border;   ///< [rotation]: point indices
};

/// ScanCells of `points` turned by each of `yaws` and moved by `origin` (the pose of the
/// first translation step), for `side` translation steps per axis.
ScanCells scanCells(const CorrelationGrid& grid, const std::vector<Eigen::Vector2d>& points,
                    const std::vector<double>& yaws, const Eigen::Vector2d& origin, int side);

/// The finite points within `max_range` of the origin, in double.
std::vector<Eigen::Vector2d> usablePoints(const std::vector<Eigen::Vector2f>& points,
                                          double max_range);

/// The mean fine-cell value of `points` placed at `pose` (planar, T_grid_points): the score
/// of the correlative search at that pose (0 for no points).
double scoreAt(const CorrelationGrid& grid, const std::vector<Eigen::Vector2d>& points,
               const Transform& pose);

/// The best pose T_grid_to of the `to` points (usable, at least 3) on `grid` within the window
/// of `options` around `guess`; `grid` was built with the same resolution and coarse_factor.
CorrelativeMatch searchCorrelationGrid(const CorrelationGrid& grid,
                                       const std::vector<Eigen::Vector2d>& to_points,
                                       const Transform& guess, const CorrelativeOptions& options);

}  // namespace engram::registration
