// 2D ICP (notes section 5): nearest neighbours from a kd-tree on the reference scan, a distance
// gate, trimming, and a point-to-point or point-to-line update, on planar poses.
#include "engram/registration/icp.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "point_kd_tree_2d.hpp"
#include "scan_points.hpp"

namespace engram::registration {

std::optional<std::string> IcpOptions::validate() const {
  const auto finite_positive = [](double value) { return std::isfinite(value) && value > 0.0; };
  const auto finite_non_negative = [](double value) {
    return std::isfinite(value) && value >= 0.0;
  };
  if (!finite_positive(max_correspondence_distance)) {
    return optionViolation("IcpOptions::max_correspondence_distance", max_correspondence_distance,
                           "> 0, finite");
  }
  if (max_iterations < 1)
    return optionViolation("IcpOptions::max_iterations", max_iterations, ">= 1");
  if (!finite_non_negative(convergence_translation)) {
    return optionViolation("IcpOptions::convergence_translation", convergence_translation,
                           ">= 0, finite");
  }
  if (!finite_non_negative(convergence_rotation)) {
    return optionViolation("IcpOptions::convergence_rotation", convergence_rotation,
                           ">= 0, finite");
  }
  if (!(trim_ratio > 0.0 && trim_ratio <= 1.0)) {
    return optionViolation("IcpOptions::trim_ratio", trim_ratio, "in (0, 1]");
  }
  if (normal_neighbors < 2) {
    return optionViolation("IcpOptions::normal_neighbors", normal_neighbors, ">= 2");
  }
  if (!finite_positive(max_translation_correction)) {
    return optionViolation("IcpOptions::max_translation_correction", max_translation_correction,
                           "> 0, finite");
  }
  if (!finite_positive(max_rotation_correction)) {
    return optionViolation("IcpOptions::max_rotation_correction", max_rotation_correction,
                           "> 0, finite");
  }
  if (!(min_correspondence_ratio >= 0.0 && min_correspondence_ratio <= 1.0)) {
    return optionViolation("IcpOptions::min_correspondence_ratio", min_correspondence_ratio,
                           "in [0, 1]");
  }
  return std::nullopt;
}

namespace {

// Three points are the fewest that fix a planar rigid motion (and a point-to-line system).
constexpr std::size_t kMinimumPoints = 3;
// Points whose spread is below this (metres) are one point: the rotation is undetermined.
constexpr double kCoincidentSpread = 1e-6;
// An eigenvalue ratio below this is zero up to float rounding (relative 1e-7, squared): the
// points are collinear or the system is singular. Real scans of one wall are noisier than
// that and pass; max_*_correction then bounds their slide.
constexpr double kSingularEigenvalueRatio = 1e-10;
// (1 mm)^2: the residual variance floor of the visual registration, so that a noise-free fit
// does not claim infinite certainty.
constexpr double kResidualVarianceFloor = 1e-6;
// The weakest direction of the final alignment must be constrained by at least this fraction
// of the strongest (eigenvalues of J^T J, the yaw column scaled by the RMS radius): below it,
// the matched geometry is one wall or a featureless corridor and the slide along it is
// decided by noise. 1e-3 is a constraint 30 times weaker in standard deviation.
constexpr double kWeakDirectionRatio = 1e-3;
// Information of z, roll and pitch: the motion is planar by construction. (1 mm, 1 mrad)^-2,
// large against the x, y, yaw entries of real scans (~1e4) but finite, so that the matrix
// stays invertible and the optimiser well conditioned.
constexpr double kPlanarInformation = 1e6;

std::string formatted(const char* format, double a, double b = 0.0, double c = 0.0,
                      double d = 0.0) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), format, a, b, c, d);
  return buffer;
}

RegistrationResult rejected(RegistrationStatus status, std::string message) {
  RegistrationResult result;
  result.status = status;
  result.message = std::move(message);
  return result;
}

// A planar pose as rotation matrix and translation, applied to float scan points.
struct Pose2d {
  double yaw = 0.0;
  Eigen::Matrix2d rotation = Eigen::Matrix2d::Identity();
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();

  static Pose2d fromPlanar(double x, double y, double yaw) {
    Pose2d pose;
    pose.yaw = yaw;
    pose.rotation = Eigen::Rotation2Dd(yaw).toRotationMatrix();
    pose.translation = Eigen::Vector2d(x, y);
    return pose;
  }
  Eigen::Vector2d apply(const Eigen::Vector2f& point) const {
    return rotation * point.cast<double>() + translation;
  }
  // this <- increment * this, with the increment (dx, dy, dyaw) in the `from` frame. The yaw
  // is accumulated and the matrix rebuilt from it, so no drift away from a rotation.
  void leftMultiply(double dx, double dy, double dyaw) {
    const Eigen::Matrix2d step = Eigen::Rotation2Dd(dyaw).toRotationMatrix();
    translation = step * translation + Eigen::Vector2d(dx, dy);
    yaw = normalizeAngle(yaw + dyaw);
    rotation = Eigen::Rotation2Dd(yaw).toRotationMatrix();
  }
};

struct Pair {
  int to_index = 0;
  int from_index = 0;
  float squared_distance = 0.0F;
};

// Everything the iterations touch, allocated once per call so that the loop allocates nothing.
struct Workspace {
  std::vector<Eigen::Vector2f> from;
  std::vector<Eigen::Vector2f> to;
  std::vector<int> to_positions;          // index in the caller's `to` of each finite point
  std::vector<Eigen::Vector2d> normals;   // point-to-line: unit normal per `from` point
  std::vector<unsigned char> has_normal;  // 0 where the neighbours give no line
  std::vector<Pair> pairs;
  std::size_t gated = 0;  // pairs within the gate, before trimming
};

std::vector<Eigen::Vector2f> finitePoints(const std::vector<Eigen::Vector2f>& points,
                                          std::vector<int>* positions) {
  std::vector<Eigen::Vector2f> finite;
  finite.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    finite.push_back(points[i]);
    if (positions != nullptr) positions->push_back(static_cast<int>(i));
  }
  return finite;
}

// Why a scan cannot be registered at all, or std::nullopt.
std::optional<RegistrationResult> checkScan(const std::vector<Eigen::Vector2f>& finite,
                                            std::size_t given, const char* name) {
  if (finite.size() < kMinimumPoints) {
    return rejected(RegistrationStatus::kTooFewCorrespondences,
                    "scan `" + std::string(name) + "` has " + std::to_string(finite.size()) +
                        " finite points (of " + std::to_string(given) + "), " +
                        std::to_string(kMinimumPoints) + " needed");
  }
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2f& point : finite) mean += point.cast<double>();
  mean /= static_cast<double>(finite.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2f& point : finite) {
    const Eigen::Vector2d centred = point.cast<double>() - mean;
    scatter += centred * centred.transpose();
  }
  scatter /= static_cast<double>(finite.size());
  const Eigen::Vector2d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter).eigenvalues();
  if (eigenvalues(1) <= kCoincidentSpread * kCoincidentSpread) {
    return rejected(RegistrationStatus::kDegenerate, "the " + std::to_string(finite.size()) +
                                                         " points of scan `" + name + "` coincide");
  }
  if (eigenvalues(0) <= kSingularEigenvalueRatio * eigenvalues(1)) {
    return rejected(RegistrationStatus::kDegenerate,
                    "the points of scan `" + std::string(name) +
                        "` are collinear: the slide along their line is free");
  }
  return std::nullopt;
}

// Normal of each `from` point: the direction of least spread of its normal_neighbors nearest
// points (the 2D case of PCA normals, as RTAB-Map / PCL estimate them).
void estimateNormals(const PointKdTree2d& tree, int neighbors, Workspace& workspace) {
  const std::size_t count = workspace.from.size();
  workspace.normals.assign(count, Eigen::Vector2d::Zero());
  workspace.has_normal.assign(count, 0);
  std::vector<int> indices(static_cast<std::size_t>(neighbors));
  std::vector<float> distances(static_cast<std::size_t>(neighbors));
  for (std::size_t i = 0; i < count; ++i) {
    const int found = tree.nearestK(workspace.from[i], neighbors, indices.data(), distances.data());
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int k = 0; k < found; ++k)
      mean += workspace.from[static_cast<std::size_t>(indices[k])].cast<double>();
    mean /= static_cast<double>(found);
    double xx = 0.0, xy = 0.0, yy = 0.0;
    for (int k = 0; k < found; ++k) {
      const Eigen::Vector2d d =
          workspace.from[static_cast<std::size_t>(indices[k])].cast<double>() - mean;
      xx += d.x() * d.x();
      xy += d.x() * d.y();
      yy += d.y() * d.y();
    }
    // Coincident neighbours (an isolated point repeated) define no line.
    if (xx + yy <= kCoincidentSpread * kCoincidentSpread) continue;
    // The eigenvector of the smaller eigenvalue of [[xx, xy], [xy, yy]], in closed form: of
    // the two expressions of it, the one of larger norm is the well-conditioned one.
    const double smaller = 0.5 * (xx + yy) - std::hypot(0.5 * (xx - yy), xy);
    const Eigen::Vector2d first(xy, smaller - xx);
    const Eigen::Vector2d second(smaller - yy, xy);
    const Eigen::Vector2d& normal = first.squaredNorm() >= second.squaredNorm() ? first : second;
    if (!(normal.squaredNorm() > 0.0)) {
      // Isotropic neighbours (xx == yy, xy == 0): any direction is as good.
      workspace.normals[i] = Eigen::Vector2d(1.0, 0.0);
    } else {
      workspace.normals[i] = normal.normalized();
    }
    workspace.has_normal[i] = 1;
  }
}

// Pairs each transformed `to` point with its nearest `from` point within the gate, then keeps
// at most trim_ratio of the `to` points, those of smallest distance.
void associate(const PointKdTree2d& tree, const Pose2d& pose, const IcpOptions& options,
               bool need_normals, Workspace& workspace) {
  const auto gate =
      static_cast<float>(options.max_correspondence_distance * options.max_correspondence_distance);
  workspace.pairs.clear();
  workspace.gated = 0;
  for (std::size_t j = 0; j < workspace.to.size(); ++j) {
    const Eigen::Vector2f query = pose.apply(workspace.to[j]).cast<float>();
    float squared_distance = 0.0F;
    const int nearest = tree.nearestWithin(query, gate, &squared_distance);
    if (nearest < 0) continue;
    ++workspace.gated;
    if (need_normals && workspace.has_normal[static_cast<std::size_t>(nearest)] == 0) continue;
    workspace.pairs.push_back({static_cast<int>(j), nearest, squared_distance});
  }
  const auto kept = static_cast<std::size_t>(
      std::ceil(options.trim_ratio * static_cast<double>(workspace.to.size())));
  if (workspace.pairs.size() > kept) {
    // Ties keep a deterministic order: nth_element is deterministic for the same input.
    std::nth_element(workspace.pairs.begin(),
                     workspace.pairs.begin() + static_cast<std::ptrdiff_t>(kept),
                     workspace.pairs.end(), [](const Pair& a, const Pair& b) {
                       return a.squared_distance < b.squared_distance ||
                              (a.squared_distance == b.squared_distance && a.to_index < b.to_index);
                     });
    workspace.pairs.resize(kept);
  }
}

// The increment (dx, dy, dyaw) mapping the transformed `to` points onto their `from` points.
struct Increment {
  double dx = 0.0, dy = 0.0, dyaw = 0.0;
};

// Point-to-point: the closed-form least-squares rigid motion in 2D (the rotation angle from
// the centred cross terms, Horn / Umeyama reduced to the plane). std::nullopt when the matched
// `to` points coincide, which leaves the rotation free.
std::optional<Increment> pointToPointIncrement(const Pose2d& pose, const Workspace& workspace) {
  Eigen::Vector2d mean_p = Eigen::Vector2d::Zero();
  Eigen::Vector2d mean_q = Eigen::Vector2d::Zero();
  for (const Pair& pair : workspace.pairs) {
    mean_p += pose.apply(workspace.to[static_cast<std::size_t>(pair.to_index)]);
    mean_q += workspace.from[static_cast<std::size_t>(pair.from_index)].cast<double>();
  }
  const auto count = static_cast<double>(workspace.pairs.size());
  mean_p /= count;
  mean_q /= count;
  double dot = 0.0, cross = 0.0, spread = 0.0;
  for (const Pair& pair : workspace.pairs) {
    const Eigen::Vector2d p =
        pose.apply(workspace.to[static_cast<std::size_t>(pair.to_index)]) - mean_p;
    const Eigen::Vector2d q =
        workspace.from[static_cast<std::size_t>(pair.from_index)].cast<double>() - mean_q;
    dot += p.dot(q);
    cross += p.x() * q.y() - p.y() * q.x();
    spread += p.squaredNorm();
  }
  if (spread / count <= kCoincidentSpread * kCoincidentSpread) return std::nullopt;
  Increment increment;
  increment.dyaw = std::atan2(cross, dot);
  const Eigen::Vector2d t = mean_q - Eigen::Rotation2Dd(increment.dyaw).toRotationMatrix() * mean_p;
  increment.dx = t.x();
  increment.dy = t.y();
  return increment;
}

// Point-to-line: one Gauss-Newton step on sum (n . (p - q))^2, linearised in the increment
// (Low 2004): p -> p + (dx, dy) + dyaw (-p_y, p_x), so each pair gives the row
// [n_x, n_y, p_x n_y - p_y n_x]. std::nullopt when the normal equations are singular (all
// normals parallel: the slide along the wall is free).
std::optional<Increment> pointToLineIncrement(const Pose2d& pose, const Workspace& workspace) {
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
  double squared_radius = 0.0;
  for (const Pair& pair : workspace.pairs) {
    const Eigen::Vector2d p = pose.apply(workspace.to[static_cast<std::size_t>(pair.to_index)]);
    const Eigen::Vector2d q =
        workspace.from[static_cast<std::size_t>(pair.from_index)].cast<double>();
    const Eigen::Vector2d& n = workspace.normals[static_cast<std::size_t>(pair.from_index)];
    const Eigen::Vector3d row(n.x(), n.y(), p.x() * n.y() - p.y() * n.x());
    const double error = n.dot(p - q);
    hessian.noalias() += row * row.transpose();
    gradient.noalias() += row * error;
    squared_radius += p.squaredNorm();
  }
  // The yaw column is in metres (lever arms): scale it by the RMS radius so that the
  // eigenvalue ratio compares like with like.
  const double radius = std::sqrt(squared_radius / static_cast<double>(workspace.pairs.size()));
  const Eigen::Vector3d scale(1.0, 1.0, radius > 0.0 ? 1.0 / radius : 1.0);
  const Eigen::Matrix3d scaled = scale.asDiagonal() * hessian * scale.asDiagonal();
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scaled, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(eigenvalues(2) > 0.0) || eigenvalues(0) <= kSingularEigenvalueRatio * eigenvalues(2)) {
    return std::nullopt;
  }
  const Eigen::Vector3d step = hessian.ldlt().solve(-gradient);
  if (!step.allFinite()) return std::nullopt;
  return Increment{step(0), step(1), step(2)};
}

double residualOf(const Pair& pair, const Pose2d& pose, const Workspace& workspace,
                  bool point_to_line) {
  const Eigen::Vector2d p = pose.apply(workspace.to[static_cast<std::size_t>(pair.to_index)]);
  const Eigen::Vector2d q =
      workspace.from[static_cast<std::size_t>(pair.from_index)].cast<double>();
  if (point_to_line) return workspace.normals[static_cast<std::size_t>(pair.from_index)].dot(p - q);
  return (p - q).norm();
}

// The accepted result at `pose`, or the rejection for a low correspondence ratio or a large
// correction from the guess.
RegistrationResult finish(const Pose2d& pose, const Pose2d& guess, const IcpOptions& options,
                          Workspace& workspace) {
  const Transform T_from_to =
      makePlanarTransform(pose.translation.x(), pose.translation.y(), pose.yaw);
  const Transform correction =
      makePlanarTransform(guess.translation.x(), guess.translation.y(), guess.yaw).inverse() *
      T_from_to;
  const double correction_translation = correction.translation().norm();
  const double correction_rotation = std::abs(yawOf(correction));
  if (correction_translation > options.max_translation_correction ||
      correction_rotation > options.max_rotation_correction) {
    return rejected(RegistrationStatus::kCorrectionTooLarge,
                    formatted("correction from the guess %.3f m, %.3f rad exceeds "
                              "IcpOptions::max_translation_correction %.3f m or "
                              "max_rotation_correction %.3f rad",
                              correction_translation, correction_rotation,
                              options.max_translation_correction, options.max_rotation_correction));
  }
  const double denominator =
      static_cast<double>(std::max(workspace.from.size(), workspace.to.size()));
  const double ratio = static_cast<double>(workspace.gated) / denominator;
  if (ratio < options.min_correspondence_ratio) {
    RegistrationResult result = rejected(
        RegistrationStatus::kTooFewInliers,
        formatted(
            "correspondence ratio %.3f (%.0f of max(|from|, |to|) = %.0f points within %.3f m) is "
            "below IcpOptions::min_correspondence_ratio ",
            ratio, static_cast<double>(workspace.gated), denominator,
            options.max_correspondence_distance) +
            formatted("%.3f", options.min_correspondence_ratio));
    result.inliers = static_cast<int>(workspace.pairs.size());
    return result;
  }

  const bool point_to_line = options.metric == IcpErrorMetric::kPointToLine;
  // Gauss-Newton at the result: J^T J over the final pairs, for an increment (dx, dy, dyaw)
  // applied on the left (in the `from` frame), as the iterations do.
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();
  double squared_sum = 0.0;
  double squared_radius = 0.0;
  for (const Pair& pair : workspace.pairs) {
    const Eigen::Vector2d p = pose.apply(workspace.to[static_cast<std::size_t>(pair.to_index)]);
    if (point_to_line) {
      const Eigen::Vector2d& n = workspace.normals[static_cast<std::size_t>(pair.from_index)];
      const Eigen::Vector3d row(n.x(), n.y(), p.x() * n.y() - p.y() * n.x());
      hessian.noalias() += row * row.transpose();
    } else {
      Eigen::Matrix<double, 2, 3> jacobian;
      jacobian << 1.0, 0.0, -p.y(), 0.0, 1.0, p.x();
      hessian.noalias() += jacobian.transpose() * jacobian;
    }
    const double residual = residualOf(pair, pose, workspace, point_to_line);
    squared_sum += residual * residual;
    squared_radius += p.squaredNorm();
  }
  const auto count = static_cast<double>(workspace.pairs.size());
  const double radius = std::sqrt(squared_radius / count);
  const Eigen::Vector3d scale(1.0, 1.0, radius > 0.0 ? 1.0 / radius : 1.0);
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(
          scale.asDiagonal() * hessian * scale.asDiagonal(), Eigen::EigenvaluesOnly)
          .eigenvalues();
  if (!(eigenvalues(2) > 0.0) || eigenvalues(0) < kWeakDirectionRatio * eigenvalues(2)) {
    return rejected(
        RegistrationStatus::kDegenerate,
        formatted("the matched points constrain one direction %.2g times less than "
                  "the strongest (one wall or a corridor?): the slide along it is "
                  "not determined",
                  eigenvalues(2) > 0.0 ? eigenvalues(2) / std::max(eigenvalues(0), 1e-300) : 0.0));
  }

  RegistrationResult result;
  result.status = RegistrationStatus::kAccepted;
  result.transform = T_from_to;
  result.inliers = static_cast<int>(workspace.pairs.size());
  result.inlier_indices.reserve(workspace.pairs.size());
  for (const Pair& pair : workspace.pairs) {
    result.inlier_indices.push_back(
        workspace.to_positions[static_cast<std::size_t>(pair.to_index)]);
  }
  std::sort(result.inlier_indices.begin(), result.inlier_indices.end());
  // Point-to-point residuals are 2D: their variance per axis is half the mean squared norm.
  const double variance = squared_sum / (point_to_line ? count : 2.0 * count);
  result.inlier_rmse = std::sqrt(squared_sum / count);
  // Notes section 5: information from the inlier residual variance, with the shape of J^T J
  // on the three planar degrees of freedom, so that a weakly constrained direction says so; z,
  // roll and pitch are fixed by the plane. J^T J is averaged over the pairs: the residuals of
  // neighbouring beams are not independent (a wall's rounding, its correspondences), so the
  // Gauss-Newton sigma^2 (J^T J)^-1 of N independent residuals claims sqrt(N) times too much
  // (on simulated corridors 1 mm against errors of 1-2 cm). The result is the information of
  // one residual, as the reference implementation's 1 / variance.
  const Eigen::Matrix3d planar = hessian / (count * std::max(variance, kResidualVarianceFloor));
  Matrix6d left = Matrix6d::Identity() * kPlanarInformation;
  const std::array<int, 3> index = {0, 1, 5};  // x, y, yaw in (x, y, z, rx, ry, rz)
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) left(index[r], index[c]) = planar(r, c);
  }
  // From the left increment of the iterations to a right perturbation of T_from_to, the
  // convention of every RegistrationResult: T exp(d) = exp(Ad(T) d) T.
  result.information = adjoint(T_from_to).transpose() * left * adjoint(T_from_to);
  return result;
}

}  // namespace

RegistrationResult registerScans2d(const std::vector<Eigen::Vector2f>& from,
                                   const std::vector<Eigen::Vector2f>& to, const Transform& guess,
                                   const IcpOptions& options) {
  requireValid(options);
  // Only x, y and yaw of the guess are used, so only finiteness is required of it.
  ENGRAM_CHECK(guess.matrix().allFinite(), "registerScans2d: the guess is not finite");
  Workspace workspace;
  workspace.from = finitePoints(from, nullptr);
  workspace.to = finitePoints(to, &workspace.to_positions);
  if (auto rejection = checkScan(workspace.from, from.size(), "from")) return *rejection;
  if (auto rejection = checkScan(workspace.to, to.size(), "to")) return *rejection;

  const PointKdTree2d tree(workspace.from);
  const bool point_to_line = options.metric == IcpErrorMetric::kPointToLine;
  if (point_to_line) estimateNormals(tree, options.normal_neighbors, workspace);
  workspace.pairs.reserve(workspace.to.size());

  const Eigen::Vector3d planar_guess = toPlanarVector(guess);
  const Pose2d initial = Pose2d::fromPlanar(planar_guess.x(), planar_guess.y(), planar_guess.z());
  Pose2d pose = initial;
  bool converged = false;
  Increment last;
  int iteration = 0;
  for (; iteration < options.max_iterations && !converged; ++iteration) {
    associate(tree, pose, options, point_to_line, workspace);
    if (workspace.pairs.size() < kMinimumPoints) {
      return rejected(RegistrationStatus::kTooFewCorrespondences,
                      std::to_string(workspace.pairs.size()) + " of " +
                          std::to_string(workspace.to.size()) +
                          " `to` points have a usable `from` point within " +
                          formatted("%.3f m", options.max_correspondence_distance) +
                          " at iteration " + std::to_string(iteration + 1) + ", 3 needed");
    }
    const std::optional<Increment> increment = point_to_line
                                                   ? pointToLineIncrement(pose, workspace)
                                                   : pointToPointIncrement(pose, workspace);
    if (!increment) {
      return rejected(
          RegistrationStatus::kDegenerate,
          "the matched points leave a degree of freedom free at iteration " +
              std::to_string(iteration + 1) +
              " (one straight wall, the parallel walls of a corridor, or coincident points)");
    }
    pose.leftMultiply(increment->dx, increment->dy, increment->dyaw);
    last = *increment;
    converged = std::hypot(last.dx, last.dy) < options.convergence_translation &&
                std::abs(last.dyaw) < options.convergence_rotation;
  }
  if (!converged) {
    return rejected(
        RegistrationStatus::kNotConverged,
        formatted("not converged in %.0f iterations: the last update, %.2g m and %.2g rad, "
                  "is above IcpOptions::convergence_translation / convergence_rotation",
                  static_cast<double>(options.max_iterations), std::hypot(last.dx, last.dy),
                  std::abs(last.dyaw)));
  }
  // The ratio, the residuals and the inliers come from the pairs of the last iteration: the
  // pose has moved by less than the convergence thresholds since, and matching again would
  // cost one more iteration.
  return finish(pose, initial, options, workspace);
}

std::vector<Eigen::Vector2f> robotFramePoints(const LaserScan& scan, const char* name) {
  if (!isValidRigid(scan.T_robot_laser, 1e-6)) {
    throw DataError(std::string("registerScans2d: scan `") + name +
                    "`: T_robot_laser, violated: finite rigid transform");
  }
  const std::vector<Eigen::Vector2f> laser_points = scan.toPoints();
  std::vector<Eigen::Vector2f> robot_points;
  robot_points.reserve(laser_points.size());
  for (const Eigen::Vector2f& point : laser_points) {
    const Eigen::Vector3d robot = scan.T_robot_laser * Eigen::Vector3d(point.x(), point.y(), 0.0);
    robot_points.emplace_back(static_cast<float>(robot.x()), static_cast<float>(robot.y()));
  }
  return robot_points;
}

RegistrationResult registerScans2d(const LaserScan& from, const LaserScan& to,
                                   const Transform& guess, const IcpOptions& options) {
  return registerScans2d(robotFramePoints(from, "from"), robotFramePoints(to, "to"), guess,
                         options);
}

}  // namespace engram::registration
