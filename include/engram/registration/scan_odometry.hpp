// Laser odometry: each scan registered against a local submap of the last keyframe scans
// (correlative search, then ICP), started from the wheel odometry's motion or, without wheels,
// from a constant-velocity prediction. Wheel odometry drifts within metres,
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
  /// The wheel odometry's error model, standard deviations growing with the motion (the
  /// odometry model of GMapping, whose defaults these are: srr, srt, str, stt). Translation
  /// error per metre travelled (>= 0; default 0.1) ...
  double translation_per_translation = 0.1;
  /// ... and per radian turned, metres (>= 0; default 0.2).
  double translation_per_rotation = 0.2;
  /// Rotation error per metre travelled, radians (>= 0; default 0.1) ...
  double rotation_per_translation = 0.1;
  /// ... and per radian turned (>= 0; default 0.2).
  double rotation_per_rotation = 0.2;
  /// A registration is fused with the wheel odometry when it agrees with it: the squared
  /// Mahalanobis distance of their difference (x, y, yaw), with the sum of both covariances,
  /// is at most this (> 0; default 16.27, the chi-square quantile of 3 degrees of freedom at
  /// 0.999). One that disagrees overrules the wheels only when the scan is clear about it:
  /// it explains min_match_score of the scan and clearly more than the wheels' pose does, and
  /// ICP from the wheels' pose neither agrees with them nor finds the motion unconstrained (a
  /// log whose odometry counts reversing as driving forward: fr079). Otherwise the wheels'
  /// motion stands: the slides of a corridor that the scans alone cannot see.
  double consistency_gate = 16.27;
  /// Scans are registered against the local submap: the points of the last this many
  /// keyframes, placed by their odometry poses in the frame of the newest (>= 1; default 10,
  /// about 5 m of trajectory at the default keyframe spacing). Registering against one
  /// keyframe adds one registration error per keyframe to the odometry, a random walk that
  /// bends a long corridor; against a submap (the local SLAM of Cartographer and Hector SLAM)
  /// the scans of the last metres agree with each other, and the error grows only as the
  /// submap moves on. 1: the last keyframe alone.
  int submap_keyframes = 10;
  /// A scan whose search around the prediction (or the wheels' motion) explains less than
  /// this share of it (the correlative match's score), whose best pose lies on the search
  /// window's edge, whose ICP fails, or whose prediction is uncertain (no clock, a gap over
  /// 1 s) is searched again by branch and bound over the recovery window ((0, 1]; default 0.6,
  /// as LocalMapOptions::scan_loop_min_score). Of the poses there that score within 3 % of the
  /// best (the scan cannot tell them apart: a corridor that looks the same a metre on), the
  /// one nearest to the prediction (or the wheels' motion) starts ICP; the recovered pose
  /// replaces the one found around the prediction only when it scores clearly (3 %) higher.
  /// Without wheels nothing bounds the motion between two scans: a handheld turn, a clock
  /// that stamps scans alike, or a log subsampled to about a metre and tens of degrees between
  /// scans (the benchmark's corrected logs).
  double min_match_score = 0.6;
  /// The recovery window, metres on x and y (>= 0; default 2): around the prediction; over a
  /// gap in the clock around the last pose (the robot may have stopped); without a clock
  /// around the last pose and the prediction both, half the predicted step wider ...
  double recovery_linear_window = 2.0;
  /// ... and radians ([0, pi]; default pi / 2).
  double recovery_angular_window = 1.5707963267948966;
  CorrelativeOptions search;
  IcpOptions icp;

  std::optional<std::string> validate() const;
};

/// One scan's odometry.
struct ENGRAM_EXPORT ScanOdometryPose {
  /// T_odom_robot: the newest keyframe's pose composed with the scan's registration against
  /// the submap (or, when it failed, with the wheel odometry's motion since the keyframe, or
  /// the constant-velocity prediction without wheels).
  Transform pose = Transform::Identity();
  /// Covariance of the motion from the previous keyframe to this scan (x, y, z, rx, ry, rz):
  /// of the registration fused with the wheel odometry (fuseMotion), or the wheel odometry's
  /// error model when the scan was placed by the wheel odometry. It is the covariance of
  /// SensorData's Odometry when the keyframes are the frames given to Rtabmap::process.
  Matrix6d covariance = Matrix6d::Identity();
  bool registered = false;  ///< The registration was accepted.
  /// The scan is the new keyframe: the first scan, then a registered scan that moved
  /// keyframe_translation or keyframe_rotation from the current one, or an unregistered one
  /// farther from it than the search window's size (linear_window, angular_window), or any
  /// scan when the current keyframe has fewer than 3 returns.
  bool keyframe = false;
  std::string message;  ///< Why the registration was rejected.
};

/// A motion measured by the odometry and by a registration, combined.
struct ENGRAM_EXPORT FusedMotion {
  Transform motion = Transform::Identity();
  Matrix6d covariance = Matrix6d::Identity();
  double distance2 = 0.0;  ///< Squared Mahalanobis distance between the two (x, y, yaw).
};

/// Combines the odometry's planar `motion` (with `covariance`, 6x6 in (x, y, z, rx, ry, rz))
/// with an accepted planar `registration` of the same motion: std::nullopt when they disagree
/// (their difference in x, y, yaw has a squared Mahalanobis distance, with the sum of both
/// covariances, above `gate`), else their product: the information-weighted mean in the plane
/// around the odometry's motion, so that a direction the scans constrain weakly (along a
/// corridor) keeps the odometry's estimate. The fused motion's z, roll and pitch are the
/// odometry's, their covariance the registration's (the plane constraint). Preconditions
/// (checked): the registration is accepted; the planar blocks (x, y, yaw) of `covariance` and
/// of the registration's information are positive definite.
ENGRAM_EXPORT std::optional<FusedMotion> fuseMotion(const Transform& motion,
                                                    const Matrix6d& covariance,
                                                    const RegistrationResult& registration,
                                                    double gate);

/// Not thread-safe; one object per laser.
class ENGRAM_EXPORT ScanOdometry {
 public:
  /// Throws InvalidOptionsError for invalid options.
  explicit ScanOdometry(const ScanOdometryOptions& options = {});
  ~ScanOdometry();
  ScanOdometry(ScanOdometry&&) noexcept;
  ScanOdometry& operator=(ScanOdometry&&) noexcept;

  /// Tracks `scan`, taken at the wheel odometry pose `wheel` (T_wheel_robot; its motion since
  /// the keyframe is the registration's guess). The first scan is placed at `wheel` (so that
  /// both odometries start together). Throws DataError when the scan is invalid
  /// (LaserScan::validate) or `wheel` is not finite.
  ScanOdometryPose track(const LaserScan& scan, const Transform& wheel);

  /// Tracks `scan` from the scans alone (a robot without wheel odometry: a handheld or legged
  /// lidar, or a log whose odometry is not the robot's), taken at `stamp` (seconds). The guess
  /// is the constant-velocity prediction: the motion of the last registered scans (over half
  /// a second), per second, over the time since the last one, however long (a log subsampled
  /// to a scan per metre keeps stepping a metre); without a clock (stamps alike or running
  /// backwards) the last scan's motion, once per scan. An accepted registration is kept as it is (nothing to gate
  /// it against; its covariance is the registration's); a rejected one leaves the scan at the
  /// prediction, with the covariance of the error model over the predicted motion. The first
  /// scan is placed at the identity. One object tracks with wheels or without, not both:
  /// reset() between. Throws DataError when the scan is invalid or `stamp` is not finite.
  ScanOdometryPose track(const LaserScan& scan, double stamp);
  /// The wheel odometry's covariance of `motion` (x, y, z, rx, ry, rz) by the error model of
  /// the options; z, roll and pitch get (1 mm, 1 mrad)^2, the plane constraint.
  Matrix6d wheelCovariance(const Transform& motion) const;
  /// Forgets the keyframe: the next scan starts again (an odometry reset).
  void reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::registration
