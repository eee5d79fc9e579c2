#include "engram/registration/correlative_scan_matcher.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Geometry>

#include "engram/core/check.hpp"
#include "engram/core/options.hpp"
#include "scan_points.hpp"

namespace engram::registration {

namespace {
constexpr int kMaxCoarseFactor = 64;
constexpr double kMaxCellsPerSide = 4096.0;
constexpr double kMaxTranslationSteps = 200.0;
constexpr double kPi = 3.14159265358979323846;
}  // namespace

std::optional<std::string> CorrelativeOptions::validate() const {
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    return optionViolation("CorrelativeOptions::resolution", resolution, "> 0, finite");
  if (!(linear_window >= 0.0) || !std::isfinite(linear_window))
    return optionViolation("CorrelativeOptions::linear_window", linear_window, ">= 0, finite");
  if (!(angular_window >= 0.0) || !std::isfinite(angular_window))
    return optionViolation("CorrelativeOptions::angular_window", angular_window, ">= 0, finite");
  if (!(max_range > 0.0) || !std::isfinite(max_range))
    return optionViolation("CorrelativeOptions::max_range", max_range, "> 0, finite");
  if (coarse_factor < 1 || coarse_factor > kMaxCoarseFactor) {
    return optionViolation("CorrelativeOptions::coarse_factor", coarse_factor, ">= 1 and <= 64");
  }
  // Bounds on the work and the memory of one search, so that no setting can exhaust them.
  if ((max_range + linear_window) / resolution > kMaxCellsPerSide / 2.0) {
    return optionViolation("CorrelativeOptions::resolution", resolution,
                           "(max_range + linear_window) / resolution <= 2048 (the grid's side)");
  }
  if (linear_window / resolution > kMaxTranslationSteps) {
    return optionViolation("CorrelativeOptions::linear_window", linear_window,
                           "linear_window / resolution <= 200 (translation steps per side)");
  }
  if (angular_window > kPi)
    return optionViolation("CorrelativeOptions::angular_window", angular_window, "<= pi");
  return std::nullopt;
}

namespace {

// The kernel reaches 3 standard deviations (one cell each): exp(-4.5) beyond is negligible.
constexpr int kKernelCells = 3;

std::vector<Eigen::Vector2d> usablePoints(const std::vector<Eigen::Vector2f>& points,
                                          double max_range) {
  std::vector<Eigen::Vector2d> usable;
  usable.reserve(points.size());
  for (const Eigen::Vector2f& point : points) {
    if (point.allFinite() && point.norm() <= max_range) usable.push_back(point.cast<double>());
  }
  return usable;
}

// Square cells over the `from` points with room around them: the kernel value of each cell's
// distance to the nearest point (`fine`), and for the search's bound the maximum of `fine`
// over the coarse_factor x coarse_factor cells from each cell up (`coarse`).
class CorrelationGrid {
 public:
  CorrelationGrid(const std::vector<Eigen::Vector2d>& from, const CorrelativeOptions& options)
      : resolution_(options.resolution) {
    Eigen::Vector2d low = from.front(), high = from.front();
    for (const Eigen::Vector2d& point : from) {
      low = low.cwiseMin(point);
      high = high.cwiseMax(point);
    }
    // Zero cells around the points, wider than a coarse block: a block that starts outside
    // the grid covers only zero cells, so 0 outside is exact for the bound too.
    const int pad = kKernelCells + options.coarse_factor + 1;
    origin_ = low - Eigen::Vector2d::Constant(pad * resolution_);
    width_ = static_cast<int>(std::ceil((high.x() - low.x()) / resolution_)) + 2 * pad + 1;
    height_ = static_cast<int>(std::ceil((high.y() - low.y()) / resolution_)) + 2 * pad + 1;
    fine_.assign(static_cast<std::size_t>(width_) * height_, 0.0F);
    for (const Eigen::Vector2d& point : from) splat(point);
    coarse_ = slidingMaximum(fine_, options.coarse_factor);
  }

  int cellX(double x) const {
    return static_cast<int>(std::floor((x - origin_.x()) / resolution_));
  }
  int cellY(double y) const {
    return static_cast<int>(std::floor((y - origin_.y()) / resolution_));
  }
  float fine(int x, int y) const { return at(fine_, x, y); }
  float coarse(int x, int y) const { return at(coarse_, x, y); }

 private:
  float at(const std::vector<float>& cells, int x, int y) const {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return 0.0F;
    return cells[static_cast<std::size_t>(y) * width_ + x];
  }

  void splat(const Eigen::Vector2d& point) {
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

  // out(x, y) = max of cells(x .. x + k - 1, y .. y + k - 1), separable.
  std::vector<float> slidingMaximum(const std::vector<float>& cells, int k) const {
    std::vector<float> rows(cells.size(), 0.0F), out(cells.size(), 0.0F);
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        float best = 0.0F;
        for (int i = x; i < std::min(width_, x + k); ++i)
          best = std::max(best, cells[static_cast<std::size_t>(y) * width_ + i]);
        rows[static_cast<std::size_t>(y) * width_ + x] = best;
      }
    }
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        float best = 0.0F;
        for (int j = y; j < std::min(height_, y + k); ++j)
          best = std::max(best, rows[static_cast<std::size_t>(j) * width_ + x]);
        out[static_cast<std::size_t>(y) * width_ + x] = best;
      }
    }
    return out;
  }

  double resolution_;
  Eigen::Vector2d origin_;
  int width_ = 0;
  int height_ = 0;
  std::vector<float> fine_;
  std::vector<float> coarse_;
};

// A coarse block of translations at one rotation, with the upper bound of its scores.
struct Block {
  double bound = 0.0;
  int rotation = 0;
  int u = 0;  // first translation step of the block on x, from -n
  int v = 0;
};

}  // namespace

std::optional<CorrelativeMatch> matchScansCorrelative(const std::vector<Eigen::Vector2f>& from,
                                                      const std::vector<Eigen::Vector2f>& to,
                                                      const Transform& guess,
                                                      const CorrelativeOptions& options) {
  requireValid(options);
  ENGRAM_CHECK(guess.matrix().allFinite(), "matchScansCorrelative: the guess is not finite");
  const std::vector<Eigen::Vector2d> from_points = usablePoints(from, options.max_range);
  const std::vector<Eigen::Vector2d> to_points = usablePoints(to, options.max_range);
  if (from_points.size() < 3 || to_points.size() < 3) return std::nullopt;
  const CorrelationGrid grid(from_points, options);

  const double r = options.resolution;
  const Eigen::Vector2d t_guess = guess.translation().head<2>();
  const double yaw_guess = std::atan2(guess.linear()(1, 0), guess.linear()(0, 0));
  double farthest = r;
  for (const Eigen::Vector2d& point : to_points) farthest = std::max(farthest, point.norm());
  const double step = std::acos(std::max(-1.0, 1.0 - r * r / (2.0 * farthest * farthest)));
  const int half_rotations =
      options.angular_window > 0.0 ? static_cast<int>(std::ceil(options.angular_window / step)) : 0;
  const int n = static_cast<int>(std::floor(options.linear_window / r));
  const int side = 2 * n + 1;  // translation steps per axis, u in [0, side) for -n .. n
  const int f = options.coarse_factor;

  // Rotations in the order 0, -1, +1, -2, ... (the blocks are then visited by their bound).
  std::vector<double> yaws;
  for (int k = 0; k <= half_rotations; ++k) {
    const double offset = half_rotations > 0 ? k * options.angular_window / half_rotations : 0.0;
    yaws.push_back(yaw_guess - offset);
    if (k > 0) yaws.push_back(yaw_guess + offset);
  }
  // Cells of each point at each rotation, for the translation -n, -n on both axes.
  const std::size_t count = to_points.size();
  std::vector<int> cell_x(yaws.size() * count), cell_y(yaws.size() * count);
  std::vector<Block> blocks;
  for (std::size_t k = 0; k < yaws.size(); ++k) {
    const Eigen::Rotation2Dd rotation(yaws[k]);
    for (std::size_t p = 0; p < count; ++p) {
      const Eigen::Vector2d moved =
          rotation * to_points[p] + t_guess - Eigen::Vector2d::Constant(n * r);
      cell_x[k * count + p] = grid.cellX(moved.x());
      cell_y[k * count + p] = grid.cellY(moved.y());
    }
    for (int u = 0; u < side; u += f) {
      for (int v = 0; v < side; v += f) {
        double bound = 0.0;
        for (std::size_t p = 0; p < count; ++p)
          bound += grid.coarse(cell_x[k * count + p] + u, cell_y[k * count + p] + v);
        blocks.push_back({bound, static_cast<int>(k), u, v});
      }
    }
  }
  std::stable_sort(blocks.begin(), blocks.end(),
                   [](const Block& a, const Block& b) { return a.bound > b.bound; });

  double best = -1.0;
  int best_rotation = 0, best_u = n, best_v = n;
  for (const Block& block : blocks) {
    if (block.bound <= best) break;  // no translation of this or any later block does better
    const std::size_t base = static_cast<std::size_t>(block.rotation) * count;
    for (int u = block.u; u < std::min(side, block.u + f); ++u) {
      for (int v = block.v; v < std::min(side, block.v + f); ++v) {
        double score = 0.0;
        for (std::size_t p = 0; p < count; ++p)
          score += grid.fine(cell_x[base + p] + u, cell_y[base + p] + v);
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

RegistrationResult registerScansSearched(const LaserScan& from, const LaserScan& to,
                                         const Transform& guess, const CorrelativeOptions& search,
                                         const IcpOptions& icp) {
  requireValid(search);
  requireValid(icp);
  const std::vector<Eigen::Vector2f> from_points = robotFramePoints(from, "from");
  const std::vector<Eigen::Vector2f> to_points = robotFramePoints(to, "to");
  const std::optional<CorrelativeMatch> match =
      matchScansCorrelative(from_points, to_points, guess, search);
  if (!match) {
    RegistrationResult result;
    result.status = RegistrationStatus::kTooFewCorrespondences;
    result.message = "correlative search: a scan has fewer than 3 points within max_range";
    return result;
  }
  return registerScans2d(from_points, to_points, match->transform, icp);
}

}  // namespace engram::registration
