#include "engram/registration/branch_and_bound_matcher.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Geometry>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "correlation_grid.hpp"

namespace engram::registration {
namespace {

constexpr int kMaxDepth = 10;
constexpr double kPi = 3.14159265358979323846;

// A block of 2^height x 2^height translations at one rotation, from (u, v) up, with the upper
// bound of its scores (the exact score at height 0).
struct Candidate {
  float score = 0.0F;
  int rotation = 0;
  int u = 0;
  int v = 0;
};

bool byScore(const Candidate& a, const Candidate& b) { return a.score > b.score; }

}  // namespace

std::optional<std::string> BranchAndBoundOptions::validate() const {
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    return optionViolation("BranchAndBoundOptions::resolution", resolution, "> 0, finite");
  if (depth < 1 || depth > kMaxDepth)
    return optionViolation("BranchAndBoundOptions::depth", depth, ">= 1 and <= 10");
  if (!(max_range > 0.0) || !std::isfinite(max_range))
    return optionViolation("BranchAndBoundOptions::max_range", max_range, "> 0, finite");
  // The grid covers the submap's points within max_range: bound its side.
  if (2.0 * max_range / resolution > 8192.0) {
    return optionViolation("BranchAndBoundOptions::resolution", resolution,
                           "2 max_range / resolution <= 8192 (the grid's side)");
  }
  if (!(min_score > 0.0 && min_score <= 1.0))
    return optionViolation("BranchAndBoundOptions::min_score", min_score, "in (0, 1]");
  if (!(uniqueness_ratio >= 0.0 && uniqueness_ratio < 1.0)) {
    return optionViolation("BranchAndBoundOptions::uniqueness_ratio", uniqueness_ratio,
                           "in [0, 1)");
  }
  if (!(distinct_translation >= 0.0) || !std::isfinite(distinct_translation)) {
    return optionViolation("BranchAndBoundOptions::distinct_translation", distinct_translation,
                           ">= 0, finite");
  }
  if (!(distinct_rotation >= 0.0) || !std::isfinite(distinct_rotation)) {
    return optionViolation("BranchAndBoundOptions::distinct_rotation", distinct_rotation,
                           ">= 0, finite");
  }
  return std::nullopt;
}

struct BranchAndBoundMatcher::Impl {
  BranchAndBoundOptions options;
  std::optional<CorrelationGrid> grid;
  // levels[h]: the maximum of the finest cells over the 2^h x 2^h block from each cell.
  std::vector<std::vector<float>> levels;

  float at(int height, int x, int y) const {
    if (x < 0 || y < 0 || x >= grid->width() || y >= grid->height()) return 0.0F;
    return levels[static_cast<std::size_t>(height)]
                 [static_cast<std::size_t>(y) * grid->width() + x];
  }

  // The scan's score at height `height` for the translation steps (u, v) of `rotation`.
  float score(int height, const ScanCells& cells, const Candidate& candidate) const {
    const std::vector<float>& level = levels[static_cast<std::size_t>(height)];
    const std::size_t k = static_cast<std::size_t>(candidate.rotation);
    const std::size_t offset =
        static_cast<std::size_t>(candidate.v) * grid->width() + candidate.u;
    float sum = 0.0F;
    for (const std::size_t index : cells.inside[k]) sum += level[index + offset];
    const std::size_t base = k * cells.count;
    for (const std::size_t p : cells.border[k])
      sum += at(height, cells.x[base + p] + candidate.u, cells.y[base + p] + candidate.v);
    return sum;
  }
};

BranchAndBoundMatcher::BranchAndBoundMatcher(const std::vector<Eigen::Vector2f>& points,
                                             const BranchAndBoundOptions& options)
    : impl_(std::make_unique<Impl>()) {
  requireValid(options);
  impl_->options = options;
  const std::vector<Eigen::Vector2d> usable = usablePoints(points, options.max_range);
  if (usable.size() < 3) {
    throw DataError("BranchAndBoundMatcher: the submap has " + std::to_string(usable.size()) +
                    " points within max_range, violated: at least 3");
  }
  const int coarsest = 1 << (options.depth - 1);
  impl_->grid.emplace(usable, options.resolution, coarsest, /*with_coarse=*/false);
  // Level h from level h - 1: a block of 2^h cells is four blocks of 2^(h-1), so one pass of
  // four lookups per cell (out of the grid is 0: the padding covers the coarsest block).
  const int width = impl_->grid->width(), height_cells = impl_->grid->height();
  impl_->levels.push_back(impl_->grid->fineCells());
  for (int height = 1; height < options.depth; ++height) {
    const std::vector<float>& finer = impl_->levels.back();
    const int shift = 1 << (height - 1);
    std::vector<float> level(finer.size(), 0.0F);
    const auto at = [&](int x, int y) {
      return x < width && y < height_cells ? finer[static_cast<std::size_t>(y) * width + x] : 0.0F;
    };
    for (int y = 0; y < height_cells; ++y) {
      for (int x = 0; x < width; ++x) {
        level[static_cast<std::size_t>(y) * width + x] = std::max(
            std::max(at(x, y), at(x + shift, y)), std::max(at(x, y + shift), at(x + shift, y + shift)));
      }
    }
    impl_->levels.push_back(std::move(level));
  }
}

BranchAndBoundMatcher::~BranchAndBoundMatcher() = default;
BranchAndBoundMatcher::BranchAndBoundMatcher(BranchAndBoundMatcher&&) noexcept = default;
BranchAndBoundMatcher& BranchAndBoundMatcher::operator=(BranchAndBoundMatcher&&) noexcept =
    default;

std::size_t BranchAndBoundMatcher::memoryBytes() const {
  std::size_t bytes = 0;
  for (const std::vector<float>& level : impl_->levels) bytes += level.size() * sizeof(float);
  return bytes;
}

std::optional<CorrelativeMatch> BranchAndBoundMatcher::match(
    const std::vector<Eigen::Vector2f>& scan, const Transform& guess, double linear_window,
    double angular_window) const {
  return search(scan, guess, linear_window, angular_window, nullptr, 0.0);
}

std::optional<CorrelativeMatch> BranchAndBoundMatcher::matchNearest(
    const std::vector<Eigen::Vector2f>& scan, const Transform& guess, double linear_window,
    double angular_window, const Transform& prior, double rival_ratio) const {
  if (!(rival_ratio > 0.0 && rival_ratio <= 1.0)) {
    throw InvalidOptionsError("BranchAndBoundMatcher::matchNearest: rival_ratio " +
                              std::to_string(rival_ratio) + " violated: in (0, 1]");
  }
  if (!prior.matrix().allFinite())
    throw InvalidOptionsError("BranchAndBoundMatcher::matchNearest: the prior is not finite");
  return search(scan, guess, linear_window, angular_window, &prior, rival_ratio);
}

std::optional<CorrelativeMatch> BranchAndBoundMatcher::search(
    const std::vector<Eigen::Vector2f>& scan, const Transform& guess, double linear_window,
    double angular_window, const Transform* prior, double rival_ratio) const {
  if (!(linear_window >= 0.0) || !std::isfinite(linear_window) || !(angular_window >= 0.0) ||
      !std::isfinite(angular_window)) {
    throw InvalidOptionsError("BranchAndBoundMatcher::match: window " +
                              std::to_string(linear_window) + " m, " +
                              std::to_string(angular_window) +
                              " rad, violated: >= 0, finite");
  }
  if (!guess.matrix().allFinite())
    throw InvalidOptionsError("BranchAndBoundMatcher::match: the guess is not finite");
  const Impl& matcher = *impl_;
  const std::vector<Eigen::Vector2d> points = usablePoints(scan, matcher.options.max_range);
  if (points.size() < 3) return std::nullopt;
  const double r = matcher.options.resolution;
  const Eigen::Vector2d t_guess = guess.translation().head<2>();
  const double yaw_guess = yawOf(guess);
  double farthest = r;
  for (const Eigen::Vector2d& point : points) farthest = std::max(farthest, point.norm());
  // The rotation step moves the farthest point by one cell (Olson 2009).
  const double step = std::acos(std::max(-1.0, 1.0 - r * r / (2.0 * farthest * farthest)));
  std::vector<double> yaws;
  if (angular_window >= kPi) {
    const int count = static_cast<int>(std::ceil(2.0 * kPi / step));
    for (int k = 0; k < count; ++k) yaws.push_back(yaw_guess + 2.0 * kPi * k / count);
  } else {
    const int half = angular_window > 0.0 ? static_cast<int>(std::ceil(angular_window / step)) : 0;
    for (int k = -half; k <= half; ++k)
      yaws.push_back(yaw_guess + (half > 0 ? angular_window * k / half : 0.0));
  }
  const int n = static_cast<int>(std::floor(linear_window / r));
  const int side = 2 * n + 1;  // translation steps per axis, u in [0, side) for -n .. n
  const std::size_t count = points.size();
  const ScanCells cells =
      scanCells(*matcher.grid, points, yaws, t_guess - Eigen::Vector2d::Constant(n * r), side);
  // The coarsest candidates, then depth first, best bound first (Hess et al. 2016, Alg. 3).
  const int top = matcher.options.depth - 1;
  const int block = 1 << top;
  std::vector<Candidate> candidates;
  for (std::size_t k = 0; k < yaws.size(); ++k) {
    for (int u = 0; u < side; u += block) {
      for (int v = 0; v < side; v += block) {
        Candidate candidate{0.0F, static_cast<int>(k), u, v};
        candidate.score = matcher.score(top, cells, candidate);
        candidates.push_back(candidate);
      }
    }
  }
  std::sort(candidates.begin(), candidates.end(), byScore);
  // Only a pose at min_score or better is of use: it prunes from the start.
  float best = static_cast<float>(matcher.options.min_score * static_cast<double>(count)) -
               1e-4F * static_cast<float>(count);
  std::optional<Candidate> found;
  // The second pass (uniqueness): a leaf counts only when distinct from the match, and a block
  // that holds only poses near it is skipped.
  std::optional<Candidate> rival;
  const auto yawOffset = [&](const Candidate& a, const Candidate& b) {
    return std::abs(std::remainder(yaws[static_cast<std::size_t>(a.rotation)] -
                                       yaws[static_cast<std::size_t>(b.rotation)],
                                   2.0 * kPi));
  };
  const auto nearMatch = [&](const Candidate& candidate, int height) {
    if (yawOffset(candidate, *found) > matcher.options.distinct_rotation) return false;
    const double extent = r * ((1 << height) - 1);
    const Eigen::Vector2d offset(r * (candidate.u - found->u), r * (candidate.v - found->v));
    // The farthest corner of the block from the match.
    const double far_x = std::max(std::abs(offset.x()), std::abs(offset.x() + extent));
    const double far_y = std::max(std::abs(offset.y()), std::abs(offset.y() + extent));
    return std::hypot(far_x, far_y) <= matcher.options.distinct_translation;
  };
  // The nearest pass: the distance of a candidate's block to the prior (its nearest corner;
  // a rotation counts as distinct_translation per distinct_rotation), and the nearest leaf so
  // far at the rival score.
  Eigen::Vector2d prior_uv = Eigen::Vector2d::Zero();
  double prior_yaw = 0.0;
  if (prior != nullptr) {
    prior_uv = (prior->translation().head<2>() - t_guess) / r + Eigen::Vector2d::Constant(n);
    prior_yaw = yawOf(*prior);
  }
  const double metres_per_radian =
      matcher.options.distinct_rotation > 0.0
          ? matcher.options.distinct_translation / matcher.options.distinct_rotation
          : 1.0;
  const auto priorDistance2 = [&](const Candidate& candidate, int height) {
    const double extent = (1 << height) - 1;
    const double du = std::max({0.0, candidate.u - prior_uv.x(), prior_uv.x() - candidate.u - extent});
    const double dv = std::max({0.0, candidate.v - prior_uv.y(), prior_uv.y() - candidate.v - extent});
    const double turn = metres_per_radian *
                        std::remainder(yaws[static_cast<std::size_t>(candidate.rotation)] -
                                           prior_yaw, 2.0 * kPi);
    return r * r * (du * du + dv * dv) + turn * turn;
  };
  double nearest = std::numeric_limits<double>::infinity();
  enum class Pass { kBest, kRival, kNearest } pass = Pass::kBest;
  const auto search = [&](const auto& self, const std::vector<Candidate>& level,
                          int height) -> void {
    for (const Candidate& candidate : level) {
      if (rival || candidate.score <= best) return;  // sorted: no later one does better
      if (pass == Pass::kRival && nearMatch(candidate, height)) continue;
      if (pass == Pass::kNearest) {
        const double distance2 = priorDistance2(candidate, height);
        if (distance2 >= nearest) continue;
        if (height == 0) {
          nearest = distance2;
          found = candidate;
          continue;
        }
      } else if (height == 0) {
        best = candidate.score;
        (pass == Pass::kRival ? rival : found) = candidate;
        if (pass == Pass::kRival) return;  // one distinct rival is enough
        continue;
      }
      const int half = 1 << (height - 1);
      std::vector<Candidate> children;
      for (const int du : {0, half}) {
        for (const int dv : {0, half}) {
          Candidate child{0.0F, candidate.rotation, candidate.u + du, candidate.v + dv};
          if (child.u >= side || child.v >= side) continue;
          child.score = matcher.score(height - 1, cells, child);
          children.push_back(child);
        }
      }
      std::sort(children.begin(), children.end(), byScore);
      self(self, children, height - 1);
    }
  };
  search(search, candidates, top);
  if (!found) return std::nullopt;
  if (prior != nullptr) {
    // Every pose that scores at least rival_ratio of the best is as good an explanation of
    // the scan (a corridor a metre on): the one nearest to the prior.
    pass = Pass::kNearest;
    best = static_cast<float>(rival_ratio) * found->score - 1e-4F;
    search(search, candidates, top);
  } else if (matcher.options.uniqueness_ratio > 0.0) {
    // Aliasing (a symmetric corridor, two identical rooms): another pose, distinct from the
    // match, that explains the scan nearly as well makes the match no evidence of the place.
    pass = Pass::kRival;
    const float match_score = best;
    best = static_cast<float>(matcher.options.uniqueness_ratio) * match_score;
    search(search, candidates, top);
    if (rival) return std::nullopt;
    best = match_score;
  }
  CorrelativeMatch match;
  match.points = count;
  match.score = static_cast<double>(found->score) / static_cast<double>(count);
  const Eigen::Vector2d translation = t_guess + r * Eigen::Vector2d(found->u - n, found->v - n);
  match.transform = Transform::Identity();
  match.transform.linear() =
      Eigen::AngleAxisd(yaws[static_cast<std::size_t>(found->rotation)], Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  match.transform.translation() = Eigen::Vector3d(translation.x(), translation.y(), 0.0);
  return match;
}

}  // namespace engram::registration
