#include "engram/registration/scan_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Geometry>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::registration {
namespace {

// A still robot's odometry still errs by the encoders' resolution: a floor that keeps the
// covariance invertible (1 mm, 1 mrad, the plane constraint's).
constexpr double kMinimumDeviation = 1e-3;

double yawOf(const Transform& transform) {
  return std::atan2(transform.linear()(1, 0), transform.linear()(0, 0));
}

Eigen::Vector3d planarDifference(const Transform& a, const Transform& b) {
  const Transform difference = a.inverse() * b;
  return {difference.translation().x(), difference.translation().y(), yawOf(difference)};
}

Eigen::Matrix3d planarBlock(const Matrix6d& matrix) {
  const int index[3] = {0, 1, 5};  // x, y, yaw in (x, y, z, rx, ry, rz)
  Eigen::Matrix3d block;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) block(r, c) = matrix(index[r], index[c]);
  }
  return block;
}

}  // namespace

std::optional<FusedMotion> fuseMotion(const Transform& motion, const Matrix6d& covariance,
                                      const RegistrationResult& registration, double gate) {
  ENGRAM_CHECK(registration.accepted(), "fuseMotion: the registration was rejected");
  const Eigen::Matrix3d odometry_covariance = planarBlock(covariance);
  const Eigen::Matrix3d scan_information = planarBlock(registration.information);
  ENGRAM_CHECK(odometry_covariance.allFinite() && scan_information.allFinite() &&
                   odometry_covariance.llt().info() == Eigen::Success &&
                   scan_information.llt().info() == Eigen::Success,
               "fuseMotion: the odometry covariance and the registration information (x, y, "
               "yaw) must be positive definite");
  const Eigen::Matrix3d scan_covariance = scan_information.inverse();
  FusedMotion fused;
  const Eigen::Vector3d difference = planarDifference(motion, registration.transform);
  fused.distance2 =
      difference.dot((odometry_covariance + scan_covariance).ldlt().solve(difference));
  if (!(fused.distance2 <= gate)) return std::nullopt;
  const Eigen::Matrix3d fused_covariance =
      (odometry_covariance.inverse() + scan_information).inverse();
  const Eigen::Vector3d step = fused_covariance * scan_information * difference;
  Transform increment = Transform::Identity();
  increment.linear() = Eigen::AngleAxisd(step.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  increment.translation() = Eigen::Vector3d(step.x(), step.y(), 0.0);
  fused.motion = motion * increment;
  fused.covariance = registration.information.inverse();
  const int index[3] = {0, 1, 5};  // x, y, yaw in (x, y, z, rx, ry, rz)
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) fused.covariance(index[r], index[c]) = fused_covariance(r, c);
  }
  return fused;
}

std::optional<std::string> ScanOdometryOptions::validate() const {
  const auto non_negative = [](double value) { return value >= 0.0 && std::isfinite(value); };
  if (!non_negative(keyframe_translation)) {
    return optionViolation("ScanOdometryOptions::keyframe_translation", keyframe_translation,
                           ">= 0, finite");
  }
  if (!non_negative(keyframe_rotation)) {
    return optionViolation("ScanOdometryOptions::keyframe_rotation", keyframe_rotation,
                           ">= 0, finite");
  }
  const std::pair<const char*, double> noise[] = {
      {"ScanOdometryOptions::translation_per_translation", translation_per_translation},
      {"ScanOdometryOptions::translation_per_rotation", translation_per_rotation},
      {"ScanOdometryOptions::rotation_per_translation", rotation_per_translation},
      {"ScanOdometryOptions::rotation_per_rotation", rotation_per_rotation}};
  for (const auto& [name, value] : noise) {
    if (!non_negative(value)) return optionViolation(name, value, ">= 0, finite");
  }
  if (!(consistency_gate > 0.0) || !std::isfinite(consistency_gate)) {
    return optionViolation("ScanOdometryOptions::consistency_gate", consistency_gate,
                           "> 0, finite");
  }
  if (auto error = search.validate()) return error;
  return icp.validate();
}

struct ScanOdometry::Impl {
  ScanOdometryOptions options;
  std::optional<LaserScan> keyframe_scan;
  bool keyframe_usable = false;                      // enough returns to register anything against
  Transform keyframe_pose = Transform::Identity();   // T_odom_keyframe
  Transform keyframe_wheel = Transform::Identity();  // the wheel odometry there
};

ScanOdometry::ScanOdometry(const ScanOdometryOptions& options) : impl_(std::make_unique<Impl>()) {
  requireValid(options);
  impl_->options = options;
}

ScanOdometry::~ScanOdometry() = default;
ScanOdometry::ScanOdometry(ScanOdometry&&) noexcept = default;
ScanOdometry& ScanOdometry::operator=(ScanOdometry&&) noexcept = default;

void ScanOdometry::reset() {
  impl_->keyframe_scan.reset();
}

Matrix6d ScanOdometry::wheelCovariance(const Transform& motion) const {
  const ScanOdometryOptions& options = impl_->options;
  const double distance = motion.translation().head<2>().norm();
  const double turn = std::abs(yawOf(motion));
  const double translation =
      std::max(kMinimumDeviation, options.translation_per_translation * distance +
                                      options.translation_per_rotation * turn);
  const double rotation = std::max(kMinimumDeviation, options.rotation_per_translation * distance +
                                                          options.rotation_per_rotation * turn);
  Matrix6d covariance = Matrix6d::Identity() * kMinimumDeviation * kMinimumDeviation;
  covariance(0, 0) = covariance(1, 1) = translation * translation;
  covariance(5, 5) = rotation * rotation;
  return covariance;
}

ScanOdometryPose ScanOdometry::track(const LaserScan& scan, const Transform& wheel) {
  if (std::optional<std::string> error = scan.validate())
    throw DataError("ScanOdometry::track: " + *error);
  if (!wheel.matrix().allFinite())
    throw DataError("ScanOdometry::track: the wheel odometry pose is not finite");
  Impl& odometry = *impl_;
  ScanOdometryPose result;
  if (!odometry.keyframe_scan) {
    odometry.keyframe_usable = scan.toPoints().size() >= 3;
    odometry.keyframe_scan = scan;
    odometry.keyframe_pose = wheel;
    odometry.keyframe_wheel = wheel;
    result.pose = wheel;
    result.covariance = wheelCovariance(Transform::Identity());
    result.keyframe = true;
    return result;
  }
  const Transform wheel_motion = odometry.keyframe_wheel.inverse() * wheel;
  Transform motion = wheel_motion;
  result.covariance = wheelCovariance(wheel_motion);
  const RegistrationResult registration = registerScansSearched(
      *odometry.keyframe_scan, scan, wheel_motion, odometry.options.search, odometry.options.icp);
  if (registration.accepted()) {
    const std::optional<FusedMotion> fused = fuseMotion(
        wheel_motion, result.covariance, registration, odometry.options.consistency_gate);
    if (fused) {
      motion = fused->motion;
      result.covariance = fused->covariance;
      result.registered = true;
    } else {
      result.message =
          "the registration disagrees with the wheel odometry (squared "
          "Mahalanobis distance above consistency_gate " +
          std::to_string(odometry.options.consistency_gate) + ")";
    }
  } else {
    result.message = registration.message;
  }
  result.pose = odometry.keyframe_pose * motion;
  const double distance = motion.translation().norm();
  const double turn = Eigen::AngleAxisd(motion.linear()).angle();
  const bool moved = distance >= odometry.options.keyframe_translation ||
                     turn >= odometry.options.keyframe_rotation;
  // A scan that did not register (too few returns, a crowd around the robot) would be a poor
  // reference for the next ones: it replaces the keyframe only once the robot is farther from
  // the keyframe than the search window's size (the scans then overlap less and less), or
  // when the keyframe itself has too few returns to register anything against.
  const bool far = distance > odometry.options.search.linear_window ||
                   turn > odometry.options.search.angular_window;
  result.keyframe = !odometry.keyframe_usable || (moved && (result.registered || far));
  if (result.keyframe) {
    odometry.keyframe_usable = scan.toPoints().size() >= 3;
    odometry.keyframe_scan = scan;
    odometry.keyframe_pose = result.pose;
    odometry.keyframe_wheel = wheel;
  }
  return result;
}

}  // namespace engram::registration
