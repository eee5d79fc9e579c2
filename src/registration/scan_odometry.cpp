#include "engram/registration/scan_odometry.hpp"

#include <cmath>
#include <utility>

#include <Eigen/Geometry>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::registration {

std::optional<std::string> ScanOdometryOptions::validate() const {
  if (!(keyframe_translation >= 0.0) || !std::isfinite(keyframe_translation)) {
    return optionViolation("ScanOdometryOptions::keyframe_translation", keyframe_translation,
                           ">= 0, finite");
  }
  if (!(keyframe_rotation >= 0.0) || !std::isfinite(keyframe_rotation)) {
    return optionViolation("ScanOdometryOptions::keyframe_rotation", keyframe_rotation,
                           ">= 0, finite");
  }
  if (auto error = search.validate()) return error;
  return icp.validate();
}

struct ScanOdometry::Impl {
  ScanOdometryOptions options;
  std::optional<LaserScan> keyframe_scan;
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

ScanOdometryPose ScanOdometry::track(const LaserScan& scan, const Transform& wheel,
                                     const Matrix6d& wheel_covariance) {
  if (std::optional<std::string> error = scan.validate())
    throw DataError("ScanOdometry::track: " + *error);
  Impl& odometry = *impl_;
  ScanOdometryPose result;
  result.covariance = wheel_covariance;
  if (!odometry.keyframe_scan) {
    odometry.keyframe_scan = scan;
    odometry.keyframe_pose = wheel;
    odometry.keyframe_wheel = wheel;
    result.pose = wheel;
    result.keyframe = true;
    return result;
  }
  const Transform wheel_motion = odometry.keyframe_wheel.inverse() * wheel;
  Transform motion = wheel_motion;
  const RegistrationResult registration = registerScansSearched(
      *odometry.keyframe_scan, scan, wheel_motion, odometry.options.search, odometry.options.icp);
  if (registration.accepted()) {
    motion = registration.transform;
    result.covariance = registration.information.inverse();
    result.registered = true;
  } else {
    result.message = registration.message;
  }
  result.pose = odometry.keyframe_pose * motion;
  result.keyframe =
      motion.translation().norm() >= odometry.options.keyframe_translation ||
      Eigen::AngleAxisd(motion.linear()).angle() >= odometry.options.keyframe_rotation;
  if (result.keyframe) {
    odometry.keyframe_scan = scan;
    odometry.keyframe_pose = result.pose;
    odometry.keyframe_wheel = wheel;
  }
  return result;
}

}  // namespace engram::registration
