// What a registration (visual RANSAC, ICP) says about a pair of nodes (algorithm notes section 5).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram::registration {

enum class RegistrationStatus {
  kAccepted,               ///< The transform is trusted.
  kTooFewCorrespondences,  ///< Not enough matched points to estimate anything.
  kDegenerate,             ///< The points do not constrain every degree of freedom (collinear...).
  kTooFewInliers,          ///< The best model explains too few correspondences.
  kCorrectionTooLarge,     ///< The result moved farther from the initial guess than allowed (ICP).
  kNotConverged,           ///< The iterations ended before the estimate settled (ICP).
};

/// "accepted", "too_few_correspondences", "degenerate", "too_few_inliers",
/// "correction_too_large", "not_converged".
ENGRAM_EXPORT std::string_view toString(RegistrationStatus status);

/// The outcome of registering node `from` against node `to`: `transform` is T_from_to, which maps
/// points of `to` into the frame of `from` (the convention of Link::transform).
struct ENGRAM_EXPORT RegistrationResult {
  RegistrationStatus status = RegistrationStatus::kTooFewCorrespondences;
  Transform transform = Transform::Identity();
  int inliers = 0;
  /// Root mean square of the inlier residuals: metres for 3D->3D and ICP, pixels for 3D->2D.
  double inlier_rmse = 0.0;
  /// 6x6 inverse covariance of T_from_to (x, y, z, rx, ry, rz), from the inlier residuals:
  /// identity / variance for 3D->3D; for 3D->2D (for a right perturbation of T_from_to) and
  /// ICP (x, y, yaw, with the plane constraint on z, roll, pitch), the Gauss-Newton J^T J
  /// averaged over the residuals, / their variance: the information of one residual, with the
  /// shape of the geometry. Neighbouring residuals are correlated, so the sqrt(N) certainty of
  /// N independent ones would be overconfident (see registerScans2d).
  Matrix6d information = Matrix6d::Identity();
  /// Indices of the inliers: into the correspondences given (visual), into the `to` points (ICP).
  std::vector<int> inlier_indices;
  std::string message;  ///< Why the pair was rejected (empty when accepted).

  bool accepted() const { return status == RegistrationStatus::kAccepted; }
};

}  // namespace engram::registration
