// Trajectory error against ground truth: the absolute trajectory error after a rigid (or
// similarity) alignment, and the relative pose error over a delta of frames, seconds or
// metres, as the TUM RGB-D benchmark and KITTI define them.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/io/trajectory_io.hpp"

namespace engram::eval {

/// Statistics of a set of non-negative errors (the TUM tools' figures). `std` is the
/// population standard deviation; everything is 0 for an empty set.
struct ErrorStatistics {
  std::size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;  ///< The middle value, the mean of the two middle ones for an even count.
  double std = 0.0;
  double min = 0.0;
  double max = 0.0;
};

ENGRAM_EXPORT ErrorStatistics errorStatistics(std::vector<double> errors);

/// x -> scale * rotation * x + translation.
struct ENGRAM_EXPORT Similarity {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
};

/// The similarity (with_scale) or rigid motion that maps `source` onto `target` with the least
/// sum of squared distances, in closed form (Umeyama, PAMI 1991, which is Horn's method with
/// the reflection case handled). Preconditions (checked, DataError): the same number of points,
/// at least 3, and not all on one line (the rotation would not be unique).
ENGRAM_EXPORT Similarity alignPoints(const std::vector<Eigen::Vector3d>& source,
                                     const std::vector<Eigen::Vector3d>& target, bool with_scale);

struct ENGRAM_EXPORT AteOptions {
  /// Pairs a ground-truth pose with an estimated one (defaults: 0.02 s, no offset).
  io::AssociationOptions association;
  /// Align the estimate onto the ground truth before measuring (as the TUM tool does).
  bool align = true;
  /// Align with a scale too (for monocular estimates); needs `align`.
  bool with_scale = false;

  std::optional<std::string> validate() const;
};

struct AteResult {
  /// Associated (ground truth, estimate) index pairs, in ground-truth order.
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  /// Applied to the estimate's positions (identity when not aligned).
  Similarity alignment;
  /// |alignment(estimate position) - ground-truth position| per pair, metres.
  std::vector<double> errors;
  ErrorStatistics translation;
};

/// Absolute trajectory error (Sturm et al., IROS 2012): positions associated by stamp, the
/// estimate aligned onto the ground truth, then the distances between associated positions.
/// Throws InvalidOptionsError for invalid options, DataError when fewer than 3 pairs associate
/// (or the aligned points are degenerate).
ENGRAM_EXPORT AteResult absoluteTrajectoryError(const io::Trajectory& ground_truth,
                                                const io::Trajectory& estimate,
                                                const AteOptions& options = {});

/// What a delta of the relative pose error counts.
enum class DeltaUnit {
  kFrames,   ///< associated poses
  kSeconds,  ///< time between the estimate's stamps
  kMetres,   ///< distance travelled along the ground truth (not biased by the estimate's own
             ///< scale error); kittiOdometryError is KITTI's averaged metric
};

struct ENGRAM_EXPORT RpeOptions {
  io::AssociationOptions association;
  double delta = 1.0;  ///< > 0
  DeltaUnit unit = DeltaUnit::kFrames;

  std::optional<std::string> validate() const;
};

struct RpeResult {
  std::size_t pairs = 0;        ///< Estimated poses with a ground-truth pose within reach.
  ErrorStatistics translation;  ///< metres
  ErrorStatistics rotation;     ///< radians
};

/// Relative pose error (Sturm et al. 2012, as TUM's evaluate_rpe.py): each estimated pose k
/// (in stamp order) takes the ground-truth pose nearest to its stamp + offset, if within
/// max_difference; the first later estimated pose l at least `delta` away (in the estimate's
/// frames or seconds, or in metres along the ground truth) closes the pair, which is dropped
/// when l has no ground truth (gaps in the ground truth never make longer pairs). The error
/// E = (G_k^-1 G_l)^-1 (P_k^-1 P_l) gives its translation norm and rotation angle. No alignment
/// is needed: the error is invariant to a rigid motion of either trajectory. Throws
/// InvalidOptionsError for invalid options, DataError when no pair is found.
ENGRAM_EXPORT RpeResult relativePoseError(const io::Trajectory& ground_truth,
                                          const io::Trajectory& estimate,
                                          const RpeOptions& options = {});

/// KITTI's odometry metric (Geiger et al., CVPR 2012; the devkit's evaluate_odometry.cpp).
struct KittiOdometryError {
  std::size_t segments = 0;          ///< (first frame, length) pairs averaged.
  double translation_percent = 0.0;  ///< mean |t(E)| / length, percent
  double rotation_deg_per_m = 0.0;   ///< mean angle(E) / length, degrees per metre
};

/// The devkit's averages over segments of 100, 200, ..., 800 m along the ground truth, starting
/// at every 10th frame, with E = (P_f^-1 P_l)^-1 (G_f^-1 G_l). The poses are paired by index, as
/// in KITTI's files. Throws DataError when the sizes differ or no segment fits.
ENGRAM_EXPORT KittiOdometryError kittiOdometryError(const io::Trajectory& ground_truth,
                                                    const io::Trajectory& estimate);

}  // namespace engram::eval
