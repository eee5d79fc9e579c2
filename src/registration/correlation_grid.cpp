#include "correlation_grid.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "engram/core/check.hpp"

namespace engram::registration {
namespace {

// The kernel reaches 3 standard deviations (one cell each): exp(-4.5) beyond is negligible.
constexpr int kKernelCells = 3;

// A coarse block of translations at one rotation, with the upper bound of its scores.
struct Block {
  double bound = 0.0;
  int rotation = 0;
  int u = 0;  // first translation step of the block on x, from -n
  int v = 0;
};

}  // namespace

double scoreAt(const CorrelationGrid& grid, const std::vector<Eigen::Vector2d>& points,
               const Transform& pose) {
  if (points.empty()) return 0.0;
  const Eigen::Vector3d xyt = toPlanarVector(pose);
  const Eigen::Rotation2Dd rotation(xyt.z());
  double sum = 0.0;
  for (const Eigen::Vector2d& point : points) {
    const Eigen::Vector2d placed = rotation * point + xyt.head<2>();
    sum += grid.fine(grid.cellX(placed.x()), grid.cellY(placed.y()));
  }
  return sum / static_cast<double>(points.size());
}

ScanCells scanCells(const CorrelationGrid& grid, const std::vector<Eigen::Vector2d>& points,
                    const std::vector<double>& yaws, const Eigen::Vector2d& origin, int side) {
  ScanCells cells;
  cells.count = points.size();
  cells.x.resize(yaws.size() * points.size());
  cells.y.resize(yaws.size() * points.size());
  cells.inside.resize(yaws.size());
  cells.border.resize(yaws.size());
  const int width = grid.width(), height = grid.height();
  for (std::size_t k = 0; k < yaws.size(); ++k) {
    const Eigen::Rotation2Dd rotation(yaws[k]);
    for (std::size_t p = 0; p < points.size(); ++p) {
      const Eigen::Vector2d moved = rotation * points[p] + origin;
      const int x = grid.cellX(moved.x()), y = grid.cellY(moved.y());
      cells.x[k * points.size() + p] = x;
      cells.y[k * points.size() + p] = y;
      if (x >= 0 && y >= 0 && x + side <= width && y + side <= height) {
        cells.inside[k].push_back(static_cast<std::size_t>(y) * width + x);
      } else {
        cells.border[k].push_back(p);
      }
    }
  }
  return cells;
}

std::vector<Eigen::Vector2d> usablePoints(const std::vector<Eigen::Vector2f>& points,
                                          double max_range) {
  std::vector<Eigen::Vector2d> usable;
  usable.reserve(points.size());
  for (const Eigen::Vector2f& point : points) {
    if (point.allFinite() && point.norm() <= max_range) usable.push_back(point.cast<double>());
  }
  return usable;
}

CorrelationGrid::CorrelationGrid(const std::vector<Eigen::Vector2d>& points,
                                 const CorrelativeOptions& options)
    : CorrelationGrid(points, options.resolution, options.coarse_factor) {}

CorrelationGrid::CorrelationGrid(const std::vector<Eigen::Vector2d>& points, double resolution,
                                 int coarse_factor, bool with_coarse)
    : resolution_(resolution), coarse_factor_(coarse_factor) {
  ENGRAM_CHECK(!points.empty(), "CorrelationGrid: no points");
  ENGRAM_CHECK(coarse_factor >= 1, "CorrelationGrid: coarse_factor ", coarse_factor, " < 1");
  Eigen::Vector2d low = points.front(), high = points.front();
  for (const Eigen::Vector2d& point : points) {
    low = low.cwiseMin(point);
    high = high.cwiseMax(point);
  }
  // Zero cells around the points, wider than a coarse block: a block that starts outside
  // the grid covers only zero cells, so 0 outside is exact for the bound too.
  const int pad = kKernelCells + coarse_factor + 1;
  origin_ = low - Eigen::Vector2d::Constant(pad * resolution_);
  width_ = static_cast<int>(std::ceil((high.x() - low.x()) / resolution_)) + 2 * pad + 1;
  height_ = static_cast<int>(std::ceil((high.y() - low.y()) / resolution_)) + 2 * pad + 1;
  fine_.assign(static_cast<std::size_t>(width_) * height_, 0.0F);
  for (const Eigen::Vector2d& point : points) splat(point);
  if (with_coarse) coarse_ = blockMaximum(coarse_factor);
}

void CorrelationGrid::splat(const Eigen::Vector2d& point) {
  const int cx = cellX(point.x()), cy = cellY(point.y());
  for (int y = cy - kKernelCells; y <= cy + kKernelCells; ++y) {
    for (int x = cx - kKernelCells; x <= cx + kKernelCells; ++x) {
      const Eigen::Vector2d centre = origin_ + resolution_ * Eigen::Vector2d(x + 0.5, y + 0.5);
      const double d2 = (centre - point).squaredNorm() / (resolution_ * resolution_);
      if (d2 > kKernelCells * kKernelCells) continue;
      float& cell = fine_[static_cast<std::size_t>(y) * width_ + x];
      cell = std::max(cell, static_cast<float>(std::exp(-0.5 * d2)));
    }
  }
}

namespace {

// out[i] = max of in[i .. i + k - 1] (clipped at the end) along one line of `count` values
// `stride` apart: the monotonic-queue sliding maximum, O(count) whatever k.
void slidingMaximum(const float* in, float* out, int count, std::size_t stride, int k,
                    std::vector<int>& queue) {
  queue.clear();
  std::size_t head = 0;
  // Windows are [i, i + k): walk i from the end, pushing i and dropping indices >= i + k.
  for (int i = count - 1; i >= 0; --i) {
    const float value = in[static_cast<std::size_t>(i) * stride];
    while (queue.size() > head && in[static_cast<std::size_t>(queue.back()) * stride] <= value)
      queue.pop_back();
    queue.push_back(i);
    while (queue[head] >= i + k) ++head;
    out[static_cast<std::size_t>(i) * stride] = in[static_cast<std::size_t>(queue[head]) * stride];
  }
}

}  // namespace

std::vector<float> CorrelationGrid::blockMaximum(int k) const {
  ENGRAM_CHECK(k >= 1 && k <= coarse_factor_, "CorrelationGrid::blockMaximum: k = ", k,
               " outside [1, ", coarse_factor_, "]");
  std::vector<float> rows(fine_.size(), 0.0F), out(fine_.size(), 0.0F);
  std::vector<int> queue;
  queue.reserve(static_cast<std::size_t>(std::max(width_, height_)));
  for (int y = 0; y < height_; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * width_;
    slidingMaximum(fine_.data() + row, rows.data() + row, width_, 1, k, queue);
  }
  for (int x = 0; x < width_; ++x) {
    slidingMaximum(rows.data() + x, out.data() + x, height_, static_cast<std::size_t>(width_), k,
                   queue);
  }
  return out;
}

CorrelativeMatch searchCorrelationGrid(const CorrelationGrid& grid,
                                       const std::vector<Eigen::Vector2d>& to_points,
                                       const Transform& guess, const CorrelativeOptions& options) {
  ENGRAM_CHECK(grid.resolution() == options.resolution &&
                   grid.coarseFactor() == options.coarse_factor,
               "searchCorrelationGrid: the grid was built with other options");
  const double r = grid.resolution();
  const Eigen::Vector2d t_guess = guess.translation().head<2>();
  const double yaw_guess = yawOf(guess);
  double farthest = r;
  for (const Eigen::Vector2d& point : to_points) farthest = std::max(farthest, point.norm());
  const double step = std::acos(std::max(-1.0, 1.0 - r * r / (2.0 * farthest * farthest)));
  const int half_rotations =
      options.angular_window > 0.0 ? static_cast<int>(std::ceil(options.angular_window / step)) : 0;
  const int n = static_cast<int>(std::floor(options.linear_window / r));
  const int side = 2 * n + 1;  // translation steps per axis, u in [0, side) for -n .. n
  const int f = grid.coarseFactor();

  // Rotations in the order 0, -1, +1, -2, ... (the blocks are then visited by their bound).
  std::vector<double> yaws;
  for (int k = 0; k <= half_rotations; ++k) {
    const double offset = half_rotations > 0 ? k * options.angular_window / half_rotations : 0.0;
    yaws.push_back(yaw_guess - offset);
    if (k > 0) yaws.push_back(yaw_guess + offset);
  }
  // Cells of each point at each rotation, for the translation -n, -n on both axes.
  const std::size_t count = to_points.size();
  const int width = grid.width();
  const ScanCells cells =
      scanCells(grid, to_points, yaws, t_guess - Eigen::Vector2d::Constant(n * r), side);
  const std::vector<float>& coarse = grid.coarseCells();
  ENGRAM_CHECK(!coarse.empty(), "searchCorrelationGrid: the grid was built without its coarse cells");
  const std::vector<float>& fine = grid.fineCells();
  // The sum over the points of `cells` (coarse or fine) at translation step (u, v).
  const auto sum = [&](const std::vector<float>& values, bool is_coarse, std::size_t k, int u,
                       int v) {
    const std::size_t offset = static_cast<std::size_t>(v) * width + u;
    double total = 0.0;
    for (const std::size_t index : cells.inside[k]) total += values[index + offset];
    const std::size_t base = k * count;
    for (const std::size_t p : cells.border[k]) {
      const int x = cells.x[base + p] + u, y = cells.y[base + p] + v;
      total += is_coarse ? grid.coarse(x, y) : grid.fine(x, y);
    }
    return total;
  };
  std::vector<Block> blocks;
  for (std::size_t k = 0; k < yaws.size(); ++k) {
    for (int u = 0; u < side; u += f) {
      for (int v = 0; v < side; v += f)
        blocks.push_back({sum(coarse, true, k, u, v), static_cast<int>(k), u, v});
    }
  }
  std::stable_sort(blocks.begin(), blocks.end(),
                   [](const Block& a, const Block& b) { return a.bound > b.bound; });

  double best = -1.0;
  int best_rotation = 0, best_u = n, best_v = n;
  for (const Block& block : blocks) {
    if (block.bound <= best) break;  // no translation of this or any later block does better
    const std::size_t k = static_cast<std::size_t>(block.rotation);
    for (int u = block.u; u < std::min(side, block.u + f); ++u) {
      for (int v = block.v; v < std::min(side, block.v + f); ++v) {
        const double score = sum(fine, false, k, u, v);
        if (score > best) {
          best = score;
          best_rotation = block.rotation;
          best_u = u;
          best_v = v;
        }
      }
    }
  }
  CorrelativeMatch match;
  match.points = count;
  match.score = std::max(0.0, best) / static_cast<double>(count);
  const Eigen::Vector2d translation = t_guess + r * Eigen::Vector2d(best_u - n, best_v - n);
  match.transform = Transform::Identity();
  match.transform.linear() =
      Eigen::AngleAxisd(yaws[static_cast<std::size_t>(best_rotation)], Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  match.transform.translation() = Eigen::Vector3d(translation.x(), translation.y(), 0.0);
  return match;
}

}  // namespace engram::registration
