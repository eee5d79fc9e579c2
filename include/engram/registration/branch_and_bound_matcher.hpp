// Scan-to-submap matching over a large window by branch and bound (Hess et al., "Real-time loop
// closure in 2D LIDAR SLAM", ICRA 2016, section V.C): the exact best pose of a scan on a submap
// within metres and tens of degrees (or all headings) of a guess, in milliseconds. The submap's
// grid is precomputed once at several resolutions: the cell of level h holds the maximum of the
// finest cells over the 2^h x 2^h block from it, so that a coarse candidate's score bounds the
// score of every pose in its block, and whole blocks are pruned. What finds loop closures that
// the odometry has drifted far from (the correlative matcher's window is decimetres).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/registration/correlative_scan_matcher.hpp"

namespace engram::registration {

struct ENGRAM_EXPORT BranchAndBoundOptions {
  /// Cell size of the finest grid and translation step, metres (> 0; default 0.05, as the
  /// correlative search and Cartographer's 2D grids).
  double resolution = 0.05;
  /// Levels of the grid pyramid: the coarsest cell covers 2^(depth-1) cells per side ([1, 10];
  /// default 7, Cartographer's branch_and_bound_depth).
  int depth = 7;
  /// Submap and scan points farther than this from their origin are left out, metres (> 0;
  /// default 30: bounds the grid and makes the rotation step).
  double max_range = 30.0;
  /// A match is returned only when its score (the mean kernel value over the scan's points,
  /// CorrelativeMatch::score) reaches this ((0, 1]; default 0.6, Cartographer's
  /// global_localization_min_score). Every scan matches somewhere; only a match that explains
  /// most of the scan is evidence of the place.
  double min_score = 0.6;
  /// Uniqueness: the match is refused when a pose distinct from it (farther than
  /// distinct_translation, or turned more than distinct_rotation) scores at least this share
  /// of its score ([0, 1); 0: no test; default 0.9). A corridor that looks the same along its
  /// length or turned about, two identical rooms: a scan that fits two places is evidence of
  /// neither, and a wrong loop closure between sessions would join them wrongly.
  double uniqueness_ratio = 0.9;
  /// Distinct poses: this far apart, metres (>= 0; default 1, beyond the score's peak of a few
  /// cells and ICP's basin) ...
  double distinct_translation = 1.0;
  /// ... or turned this much, radians (>= 0; default 0.35, the correlative search's window).
  double distinct_rotation = 0.35;

  std::optional<std::string> validate() const;
};

/// A submap's points, their multi-resolution grid and the search. Immutable after
/// construction; thread-safe to search.
class ENGRAM_EXPORT BranchAndBoundMatcher {
 public:
  /// `points` (in the submap's frame) with at least 3 usable; throws InvalidOptionsError for
  /// invalid options and DataError for fewer usable points.
  BranchAndBoundMatcher(const std::vector<Eigen::Vector2f>& points,
                        const BranchAndBoundOptions& options = {});
  ~BranchAndBoundMatcher();
  BranchAndBoundMatcher(BranchAndBoundMatcher&&) noexcept;
  BranchAndBoundMatcher& operator=(BranchAndBoundMatcher&&) noexcept;

  /// The best pose T_submap_scan of `scan` (points in its own frame) within `linear_window`
  /// metres on x and y and `angular_window` radians (at most pi: every heading) of `guess`,
  /// when its score reaches min_score and no distinct pose rivals it (uniqueness_ratio);
  /// std::nullopt otherwise or when the scan has fewer than
  /// 3 usable points. Exact on the grid: no pose of the window scores higher. Throws
  /// InvalidOptionsError for a negative or non-finite window.
  std::optional<CorrelativeMatch> match(const std::vector<Eigen::Vector2f>& scan,
                                        const Transform& guess, double linear_window,
                                        double angular_window) const;

  /// The pose nearest to `prior` (T_submap_scan; a rotation counts distinct_translation per
  /// distinct_rotation) among the poses of the window that score at least `rival_ratio` of
  /// the best one, when that reaches min_score: the scan cannot tell such poses apart (a
  /// corridor that looks the same a metre on), so the prior decides; no uniqueness test.
  /// std::nullopt as match(). Throws InvalidOptionsError as match(), for `rival_ratio`
  /// outside (0, 1] and a prior that is not finite.
  std::optional<CorrelativeMatch> matchNearest(const std::vector<Eigen::Vector2f>& scan,
                                               const Transform& guess, double linear_window,
                                               double angular_window, const Transform& prior,
                                               double rival_ratio) const;

  /// Bytes held by the grid pyramid.
  std::size_t memoryBytes() const;

 private:
  std::optional<CorrelativeMatch> search(const std::vector<Eigen::Vector2f>& scan,
                                         const Transform& guess, double linear_window,
                                         double angular_window, const Transform* prior,
                                         double rival_ratio) const;

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::registration
