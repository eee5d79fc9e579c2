#include "pnp_registration.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace engram::registration::internal {
namespace {

using Matrix26d = Eigen::Matrix<double, 2, 6>;

// T * exp(delta) to first order in the rotation: translation delta(0..2), rotation vector
// delta(3..5). Gauss-Newton iterates, so the first-order step is enough.
Transform rightStep(const Transform& T, const Vector6d& delta) {
  Transform step = Transform::Identity();
  step.translation() = delta.head<3>();
  const double angle = delta.tail<3>().norm();
  if (angle > 0.0)
    step.linear() = Eigen::AngleAxisd(angle, delta.tail<3>() / angle).toRotationMatrix();
  return T * step;
}

// One reprojection residual: a 3D point of one node seen at a pixel of the other.
struct Observation {
  Eigen::Vector3d point;  // robot frame of the node that has the depth
  Eigen::Vector2d pixel;  // in the image of the other node
  bool forward = true;    // true: point of `to`, pixel of `from`; false: the reverse
};

class ReprojectionProblem {
 public:
  ReprojectionProblem(const CameraModel& camera_from, const std::optional<CameraModel>& camera_to)
      : camera_from_(camera_from), camera_to_(camera_to) {}

  // Residual (pixels) and its Jacobian with respect to a right perturbation of T_from_to;
  // false when the point is behind the camera.
  bool evaluate(const Transform& T_from_to, const Observation& observation,
                Eigen::Vector2d& residual, Matrix26d* jacobian) const {
    const CameraModel& camera = observation.forward ? camera_from_ : *camera_to_;
    Eigen::Matrix<double, 3, 6> d_robot;  // d(point in the observing robot frame)/d(delta)
    Eigen::Vector3d in_robot;
    if (observation.forward) {  // q = T p, dq = R [I, -[p]x]
      in_robot = T_from_to * observation.point;
      d_robot << T_from_to.linear(), -T_from_to.linear() * skew(observation.point);
    } else {  // s = T^-1 p, (T exp(d))^-1 p = exp(-d) s: ds = [-I, [s]x]
      in_robot = T_from_to.inverse() * observation.point;
      d_robot << -Eigen::Matrix3d::Identity(), skew(in_robot);
    }
    const Transform T_camera_robot = camera.T_robot_camera.inverse();
    const Eigen::Vector3d c = T_camera_robot * in_robot;
    if (!(c.z() > 1e-6)) return false;
    const Eigen::Vector2d projected(camera.fx * c.x() / c.z() + camera.cx,
                                    camera.fy * c.y() / c.z() + camera.cy);
    residual = projected - observation.pixel;
    if (jacobian != nullptr) {
      Eigen::Matrix<double, 2, 3> d_projection;
      d_projection << camera.fx / c.z(), 0.0, -camera.fx * c.x() / (c.z() * c.z()), 0.0,
          camera.fy / c.z(), -camera.fy * c.y() / (c.z() * c.z());
      *jacobian = d_projection * T_camera_robot.linear() * d_robot;
    }
    return true;
  }

 private:
  const CameraModel& camera_from_;
  const std::optional<CameraModel>& camera_to_;
};

struct Refinement {
  Transform transform;
  std::vector<bool> forward_inlier;  // per forward observation
  int used = 0;                      // residuals in the last solve
  double squared_sum = 0.0;          // of those residuals (pixels^2)
  Matrix6d hessian = Matrix6d::Zero();
};

// Selects the residuals within the threshold under the current transform, takes Gauss-Newton
// steps on them, and repeats while the selection changes (notes section 5: refit on the
// inliers, a few rounds).
Refinement refine(const ReprojectionProblem& problem, const std::vector<Observation>& observations,
                  Transform T_from_to, double threshold, int rounds) {
  Refinement result;
  std::vector<bool> selected(observations.size(), false);
  for (int round = 0; round <= rounds; ++round) {
    std::vector<bool> now(observations.size(), false);
    for (std::size_t k = 0; k < observations.size(); ++k) {
      Eigen::Vector2d residual;
      now[k] = problem.evaluate(T_from_to, observations[k], residual, nullptr) &&
               residual.norm() <= threshold;
    }
    if (round > 0 && now == selected) break;
    selected = std::move(now);
    for (int step = 0; step < 10; ++step) {
      Matrix6d hessian = Matrix6d::Zero();
      Vector6d gradient = Vector6d::Zero();
      int used = 0;
      for (std::size_t k = 0; k < observations.size(); ++k) {
        if (!selected[k]) continue;
        Eigen::Vector2d residual;
        Matrix26d jacobian;
        if (!problem.evaluate(T_from_to, observations[k], residual, &jacobian)) continue;
        hessian += jacobian.transpose() * jacobian;
        gradient += jacobian.transpose() * residual;
        ++used;
      }
      if (used < 3) break;
      const Eigen::LDLT<Matrix6d> solver(hessian);
      if (solver.info() != Eigen::Success) break;
      const Vector6d delta = solver.solve(-gradient);
      if (!delta.allFinite()) break;
      T_from_to = rightStep(T_from_to, delta);
      if (delta.head<3>().norm() < 1e-7 && delta.tail<3>().norm() < 1e-8) break;
    }
  }
  result.transform = T_from_to;
  for (std::size_t k = 0; k < observations.size(); ++k) {
    Eigen::Vector2d residual;
    Matrix26d jacobian;
    const bool inlier = problem.evaluate(T_from_to, observations[k], residual, &jacobian) &&
                        residual.norm() <= threshold;
    if (observations[k].forward) result.forward_inlier.push_back(inlier);
    if (!inlier) continue;
    result.hessian += jacobian.transpose() * jacobian;
    result.squared_sum += residual.squaredNorm();
    ++result.used;
  }
  return result;
}

// The weakest direction of J^T J must be constrained by at least this fraction of the
// strongest: 1e-6 is a thousand times weaker in standard deviation, i.e. free up to noise
// (30 collinear points with 1 mm noise give ~1e-8; real scenes 1e-3 and more).
constexpr double kWeakDirectionRatio = 1e-6;

// Smallest over largest eigenvalue of J^T J with the translation columns scaled by the RMS
// distance of the forward points from the camera, so that a metre and a radian compare as what they
// move in the image. 0 when the matrix is zero or not finite.
double weakestDirectionRatio(const Matrix6d& hessian, const std::vector<Observation>& observations,
                             const Transform& T_from_to, const CameraModel& camera) {
  double squared_depth = 0.0;
  int count = 0;
  const Transform T_camera_to = camera.T_robot_camera.inverse() * T_from_to;
  for (const Observation& observation : observations) {
    if (!observation.forward) continue;
    squared_depth += (T_camera_to * observation.point).squaredNorm();
    ++count;
  }
  const double depth = count > 0 ? std::sqrt(squared_depth / count) : 1.0;
  Vector6d scale;
  scale << depth, depth, depth, 1.0, 1.0, 1.0;
  const Matrix6d scaled = scale.asDiagonal() * hessian * scale.asDiagonal();
  if (!scaled.allFinite()) return 0.0;
  const Vector6d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Matrix6d>(scaled, Eigen::EigenvaluesOnly).eigenvalues();
  return eigenvalues(5) > 0.0 ? eigenvalues(0) / eigenvalues(5) : 0.0;
}

RegistrationResult rejected(RegistrationStatus status, std::string message, int inliers = 0) {
  RegistrationResult result;
  result.status = status;
  result.message = std::move(message);
  result.inliers = inliers;
  return result;
}

}  // namespace

RegistrationResult registerPnp(const VisualFrame& from, const VisualFrame& to,
                               const std::vector<std::pair<int, int>>& pairs,
                               const VisualRegistrationOptions& options) {
  const CameraModel& camera = *from.camera;
  // PnP needs at least 4 points; fewer than I can never be accepted anyway.
  const int needed = std::max(4, options.min_inliers);
  if (static_cast<int>(pairs.size()) < needed) {
    return rejected(RegistrationStatus::kTooFewCorrespondences,
                    std::to_string(pairs.size()) + " correspondences with a 3D point, " +
                        std::to_string(needed) + " needed");
  }
  // OpenCV solves for the pose of the `to` robot frame in the `from` camera frame. The samples
  // are solved by AP3P (Ke & Roumeliotis 2017), a minimal 3-point solver (OpenCV draws a 4th
  // point to choose among its solutions): 3x faster than the iterative solver per RANSAC draw,
  // and the refinement below makes the final fit anyway.
  std::vector<cv::Point3f> object_points;
  std::vector<cv::Point2f> image_points;
  for (const auto& [i, j] : pairs) {
    const Eigen::Vector3f& p = to.points[static_cast<std::size_t>(j)];
    object_points.emplace_back(p.x(), p.y(), p.z());
    image_points.emplace_back(from.pixels[static_cast<std::size_t>(i)].x(),
                              from.pixels[static_cast<std::size_t>(i)].y());
  }
  const cv::Matx33d K(camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0);
  cv::Mat rvec;
  cv::Mat tvec;
  std::vector<int> ransac_inliers;
  bool found = false;
  try {
    found = cv::solvePnPRansac(object_points, image_points, K, cv::noArray(), rvec, tvec, false,
                               options.iterations, static_cast<float>(options.reprojection_error),
                               options.confidence, ransac_inliers, cv::SOLVEPNP_AP3P);
  } catch (const cv::Exception& error) {  // OpenCV's own checks: report, never escape process()
    return rejected(RegistrationStatus::kDegenerate, std::string("PnP failed: ") + error.what());
  }
  if (!found || ransac_inliers.size() < 4) {
    return rejected(RegistrationStatus::kTooFewInliers,
                    "PnP RANSAC found no pose explaining 4 of " + std::to_string(pairs.size()) +
                        " correspondences",
                    static_cast<int>(ransac_inliers.size()));
  }
  cv::Mat rotation;
  cv::Rodrigues(rvec, rotation);
  Transform T_camera_to = Transform::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T_camera_to.linear()(r, c) = rotation.at<double>(r, c);
    T_camera_to.translation()(r) = tvec.at<double>(r);
  }
  const Transform initial = camera.T_robot_camera * T_camera_to;

  // Residuals: every correspondence's `to` point in the `from` image and, when `to` has a
  // camera, every `from` point in the `to` image. Using both depths averages their errors.
  std::vector<Observation> observations;
  for (const auto& [i, j] : pairs) {
    const auto ui = static_cast<std::size_t>(i);
    const auto uj = static_cast<std::size_t>(j);
    observations.push_back({to.points[uj].cast<double>(), from.pixels[ui].cast<double>(), true});
  }
  const bool symmetric = to.camera.has_value() && !from.points.empty();
  if (symmetric) {
    for (const auto& [i, j] : pairs) {
      const auto ui = static_cast<std::size_t>(i);
      if (!from.points[ui].allFinite()) continue;
      observations.push_back({from.points[ui].cast<double>(),
                              to.pixels[static_cast<std::size_t>(j)].cast<double>(), false});
    }
  }
  const ReprojectionProblem problem(camera, to.camera);
  const Refinement refined =
      refine(problem, observations, initial, options.reprojection_error, options.refine_iterations);

  // Inliers are the correspondences whose `to` point reprojects in front of the `from`
  // camera within the threshold: a pose behind the camera (a mirror solution that
  // projectPoints accepts) keeps none.
  RegistrationResult result;
  for (std::size_t k = 0; k < refined.forward_inlier.size(); ++k) {
    if (refined.forward_inlier[k]) result.inlier_indices.push_back(static_cast<int>(k));
  }
  result.inliers = static_cast<int>(result.inlier_indices.size());
  if (result.inliers < options.min_inliers) {
    return rejected(RegistrationStatus::kTooFewInliers,
                    std::to_string(result.inliers) + " inliers of " + std::to_string(pairs.size()) +
                        " within " + std::to_string(options.reprojection_error) + " px, " +
                        std::to_string(options.min_inliers) + " needed",
                    result.inliers);
  }
  if (const double ratio =
          weakestDirectionRatio(refined.hessian, observations, refined.transform, camera);
      !(ratio >= kWeakDirectionRatio)) {
    return rejected(RegistrationStatus::kDegenerate,
                    "the inliers constrain one direction " + std::to_string(ratio) +
                        " times as much as the strongest, below " +
                        std::to_string(kWeakDirectionRatio) +
                        " (points on a line?): the rotation about it is not determined",
                    result.inliers);
  }
  result.status = RegistrationStatus::kAccepted;
  result.transform = refined.transform;
  // Pixels: the reprojection residuals of the inliers, per image axis.
  const double variance = refined.squared_sum / (2.0 * refined.used);
  result.inlier_rmse = std::sqrt(2.0 * variance);
  // The shape of the Gauss-Newton information J^T J / sigma^2, for a right perturbation of
  // T_from_to, averaged over the residuals: neighbouring keypoints' errors are correlated, so
  // the information of N independent residuals would be overconfident (see icp_2d.cpp). A floor
  // of (0.1 px)^2 keeps exact synthetic data from claiming infinite certainty.
  result.information =
      refined.hessian / (static_cast<double>(refined.used) * std::max(variance, 1e-2));
  return result;
}

}  // namespace engram::registration::internal
