// 2D ICP between two laser scans, 3 DoF (x, y, yaw): the optional refinement of a loop-closure
// transform when the robot moves on a plane (algorithm notes section 5).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/registration/registration_result.hpp"

namespace engram::registration {

/// What each ICP iteration minimises over the matched pairs (q of `from`, p of `to`).
enum class IcpErrorMetric {
  /// |T p - q|^2, closed-form update (Besl & McKay 1992; the 2D case of Horn / Umeyama).
  kPointToPoint,
  /// (n_q . (T p - q))^2 with n_q the normal of the `from` scan at q, fitted to its neighbours:
  /// linearised least squares (Chen & Medioni 1992; Low 2004). Points slide along walls, so
  /// it converges in a few iterations where point-to-point needs tens (Censi, PLICP 2008).
  kPointToLine,
};

struct ENGRAM_EXPORT IcpOptions {
  /// Error metric (default kPointToLine: indoor laser scans are mostly walls, on which
  /// point-to-line converges faster and is not biased by the two scans sampling a wall at
  /// different places; RTAB-Map's default with libpointmatcher, Icp/PointToPlane = true).
  IcpErrorMetric metric = IcpErrorMetric::kPointToLine;
  /// A pair is used only when its points are at most this far apart, metres (> 0, finite;
  /// default 0.1, the notes' ~0.1 m and RTAB-Map's Icp/MaxCorrespondenceDistance).
  double max_correspondence_distance = 0.1;
  /// Iterations at most (>= 1; default 30, the notes' and RTAB-Map's Icp/Iterations).
  int max_iterations = 30;
  /// Converged when an iteration moves the estimate by less than this translation, metres,
  /// and less than convergence_rotation (>= 0; default 1e-3 m: a tenth of the ~1 cm range
  /// noise of the lasers and of libpointmatcher's minDiffTransErr, 0.01 m; an update below it
  /// changes nothing measurable, while matching can cycle between neighbour sets with updates
  /// of a few tenths of a millimetre and would never settle below a smaller threshold).
  double convergence_translation = 1e-3;
  /// ... and less than this rotation, radians (>= 0; default 1e-3 rad, libpointmatcher's
  /// minDiffRotErr).
  double convergence_rotation = 1e-3;
  /// Trimmed ICP (Chetverikov et al. 2002): each iteration uses at most this fraction of the
  /// `to` points, those of smallest residual, on top of the distance gate; it discards the
  /// points that see what the other scan does not (partial overlap, moving people).
  /// (0, 1]; default 0.85, libpointmatcher's TrimmedDistOutlierFilter ratio, which RTAB-Map
  /// uses (Icp/OutlierRatio). 1 disables trimming. Trimming assumes partial overlap: on two
  /// scans that overlap fully it drops the pairs that pull point-to-point out of a slide, so
  /// point-to-point can stop short there (point-to-line is not affected).
  double trim_ratio = 0.85;
  /// Point-to-line: the normal at a `from` point is fitted to this many nearest points of the
  /// `from` scan, itself included (>= 2; default 5, RTAB-Map's Icp/PointToPlaneK).
  int normal_neighbors = 5;
  /// Accepted only when the result differs from the guess by at most this translation,
  /// metres (> 0; default 0.2, the notes' and RTAB-Map's Icp/MaxTranslation).
  double max_translation_correction = 0.2;
  /// ... and at most this rotation, radians (> 0; default 0.78, the notes' and RTAB-Map's
  /// Icp/MaxRotation).
  double max_rotation_correction = 0.78;
  /// Accepted only when at least this fraction of max(|from|, |to|) points have a
  /// correspondence within max_correspondence_distance at the result ([0, 1]; default 0.1,
  /// RTAB-Map's Icp/CorrespondenceRatio and its definition of the ratio). A low bar: it
  /// rejects alignments with almost no overlap, but ICP stuck near a guess that is wrong by
  /// 10 degrees or more can still reach 0.1-0.5 (examples/benchmark_registration/README.md).
  double min_correspondence_ratio = 0.1;

  /// std::nullopt when usable, else "IcpOptions::field = value, violated: constraint".
  std::optional<std::string> validate() const;
};

/// Registers scan `to` against scan `from`: finds T_from_to, with from_points ~= T_from_to *
/// to_points, starting from `guess` (e.g. odometry or a visual transform). Both point sets are
/// 2D (x, y, metres) in their own frame; the result is planar (x, y, yaw embedded in SE(3):
/// z, roll and pitch are 0), and the guess is projected onto the plane first.
///
/// Iterates: nearest `from` point of each transformed `to` point (a kd-tree on `from`, built
/// once per call), pairs farther than max_correspondence_distance dropped, trimmed to the
/// trim_ratio best, update by the chosen metric, until the update is below the convergence
/// thresholds or max_iterations is reached.
///
/// Non-finite points are ignored. Accepted results carry: `inliers` and `inlier_indices`
/// (positions in `to` of the pairs of the last iteration), `inlier_rmse` (RMS of their
/// residuals at the result: point-to-line distances or point distances, metres) and
/// `information` in (x, y, z, rx, ry, rz) for a right perturbation of T_from_to: on x, y, yaw
/// the Gauss-Newton J^T J of the final pairs averaged over them, / s2 (s2 their residual
/// variance per component, floored at (1 mm)^2 as the visual registration does): the
/// information of one pair, since neighbouring beams' errors are correlated, with the shape of
/// the geometry, so that a direction the scans constrain weakly, such as along a corridor,
/// gets little information; 1e6 on z, roll and
/// pitch states the plane constraint (within 1 mm / 1 mrad) without making the matrix
/// singular.
///
/// Rejections (transform left at identity; `message` says why, with the numbers):
///  - kTooFewCorrespondences: a scan has fewer than 3 finite points, or fewer than 3 pairs
///    remain within max_correspondence_distance during the iterations;
///  - kDegenerate: the points of a scan coincide, or the matched geometry leaves a degree of
///    freedom free (one straight wall, the parallel walls of a corridor: the slide along them),
///    or constrains its weakest direction less than 1e-3 times its strongest (eigenvalues of
///    J^T J with yaw scaled by the RMS radius). Point-to-point sees a slide only through the
///    latter test, which its J^T J does not reveal: prefer point-to-line in corridors;
///  - kTooFewInliers: the correspondence ratio at the result is below min_correspondence_ratio;
///  - kCorrectionTooLarge: the result is farther from the guess than the max_*_correction;
///  - kNotConverged: max_iterations were used and the last update was still above the
///    convergence thresholds.
///
/// Throws InvalidOptionsError for invalid options. Precondition: `guess` is finite (checked).
/// Complexity: O(n log n) to build the tree on the n `from` points, O(iterations * m log n)
/// to match the m `to` points. Thread-safe: no shared state.
ENGRAM_EXPORT RegistrationResult registerScans2d(const std::vector<Eigen::Vector2f>& from,
                                                 const std::vector<Eigen::Vector2f>& to,
                                                 const Transform& guess,
                                                 const IcpOptions& options = {});

/// The same on two laser scans: their valid returns (LaserScan::toPoints()) are first mapped
/// into each scan's robot frame with T_robot_laser (keeping x, y), so `guess` and the result
/// are T_robot_from_robot_to, robot frame to robot frame. Throws DataError when a scan's
/// T_robot_laser is not a finite rigid transform.
ENGRAM_EXPORT RegistrationResult registerScans2d(const LaserScan& from, const LaserScan& to,
                                                 const Transform& guess,
                                                 const IcpOptions& options = {});

}  // namespace engram::registration
