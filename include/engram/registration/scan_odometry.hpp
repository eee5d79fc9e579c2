// Laser odometry: each scan registered against the last keyframe scan (correlative search,
// then ICP), started from the wheel odometry's motion. Wheel odometry drifts within metres,
// above all in rotation (the Intel Research Lab log errs by 3.6 degrees per 0.7 m); consecutive
// scans of the same walls do not. The odometry a laser-only map is built on (RTAB-Map's
// OdometryICP plays this part in the reference implementation).
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/registration/correlative_scan_matcher.hpp"
#include "engram/registration/icp.hpp"

namespace engram::registration {

struct ENGRAM_EXPORT ScanOdometryOptions {
  /// A scan becomes the new keyframe when it is this far from the current one, metres
  /// (>= 0; default 0.5: slam_toolbox's minimum_travel_distance) ...
  double keyframe_translation = 0.5;
  /// ... or turned this much, radians (>= 0; default 0.5, slam_toolbox's
  /// minimum_travel_heading). Nearer keyframes add up more registration errors per metre,
  /// farther ones overlap less.
  double keyframe_rotation = 0.5;
  CorrelativeOptions search;
  IcpOptions icp;

  std::optional<std::string> validate() const;
};

/// One scan's odometry.
struct ENGRAM_EXPORT ScanOdometryPose {
  /// T_odom_robot: the keyframe's pose composed with the scan's registration (or, when it
  /// failed, with the wheel odometry's motion since the keyframe).
  Transform pose = Transform::Identity();
  /// Covariance of the motion from the previous keyframe to this scan (x, y, z, rx, ry, rz):
  /// the inverse of the registration's information, or `wheel_covariance` when the scan was
  /// placed by the wheel odometry. It is the covariance of SensorData's Odometry when the
  /// keyframes are the frames given to Rtabmap::process.
  Matrix6d covariance = Matrix6d::Identity();
  bool registered = false;  ///< The registration was accepted.
  bool keyframe = false;    ///< The scan is the new keyframe (the first scan is one).
  std::string message;      ///< Why the registration was rejected.
};

/// Not thread-safe; one object per laser.
class ENGRAM_EXPORT ScanOdometry {
 public:
  /// Throws InvalidOptionsError for invalid options.
  explicit ScanOdometry(const ScanOdometryOptions& options = {});
  ~ScanOdometry();
  ScanOdometry(ScanOdometry&&) noexcept;
  ScanOdometry& operator=(ScanOdometry&&) noexcept;

  /// Tracks `scan`, taken at the wheel odometry pose `wheel` (T_wheel_robot; its motion since
  /// the keyframe is the registration's guess) whose increments have `wheel_covariance`. The
  /// first scan is placed at `wheel` (so that both odometries start together). Throws
  /// DataError when the scan is invalid (LaserScan::validate).
  ScanOdometryPose track(const LaserScan& scan, const Transform& wheel,
                         const Matrix6d& wheel_covariance);
  /// Forgets the keyframe: the next scan starts again (an odometry reset).
  void reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::registration
