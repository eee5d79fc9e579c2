#include "engram/registration/scan_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "engram/registration/branch_and_bound_matcher.hpp"
#include "engram/registration/scan_submap.hpp"
#include "correlation_grid.hpp"
#include "scan_points.hpp"

namespace engram::registration {
namespace {

// Scans only: the velocity of the constant-velocity prediction is measured over the registered
// poses of the last half second, and only over at least 50 ms.
constexpr double kVelocityWindow = 0.5;
constexpr double kMinimumVelocityBaseline = 0.05;
constexpr double kMaxPredictionInterval = 1.0;
constexpr double kPi = 3.14159265358979323846;
// Two poses whose scores are within this ratio are as good as each other: the score of a pose
// a quarter of a cell off the best, where a cell's kernel is exp(-d^2 / (2 r^2)):
// exp(-(r / 4)^2 / (2 r^2)) = 0.97. The scan cannot place itself finer than that.
constexpr double kRivalScoreRatio = 0.97;

// A still robot's odometry still errs by the encoders' resolution: a floor that keeps the
// covariance invertible (1 mm, 1 mrad, the plane constraint's).
constexpr double kMinimumDeviation = 1e-3;

// (x, y, yaw) of b in the frame of a.
Eigen::Vector3d planarDifference(const Transform& a, const Transform& b) {
  return toPlanarVector(a.inverse() * b);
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
  if (!(min_match_score > 0.0 && min_match_score <= 1.0))
    return optionViolation("ScanOdometryOptions::min_match_score", min_match_score, "in (0, 1]");
  if (!(recovery_linear_window >= 0.0) || !std::isfinite(recovery_linear_window)) {
    return optionViolation("ScanOdometryOptions::recovery_linear_window", recovery_linear_window,
                           ">= 0, finite");
  }
  if (!(recovery_angular_window >= 0.0) || !(recovery_angular_window <= 3.14159265358979323846)) {
    return optionViolation("ScanOdometryOptions::recovery_angular_window",
                           recovery_angular_window, "in [0, pi]");
  }
  if (submap_keyframes < 1)
    return optionViolation("ScanOdometryOptions::submap_keyframes", submap_keyframes, ">= 1");
  if (auto error = search.validate()) return error;
  return icp.validate();
}

struct ScanOdometry::Impl {
  ScanOdometryOptions options;
  std::deque<PlacedScan> keyframes;              // oldest first; empty before the first scan
  bool keyframe_usable = false;                      // enough returns to register anything against
  Transform keyframe_wheel = Transform::Identity();  // the wheel odometry at the newest keyframe
  // The submap in the newest keyframe's frame: its points and their correlation grid.
  std::vector<Eigen::Vector2f> submap_points;
  std::optional<CorrelationGrid> submap_grid;
  std::optional<BranchAndBoundMatcher> recovery;  // scans only, built when first needed
  // Scans only: the last scan's pose and stamp, the registered poses of the last
  // kVelocityWindow seconds (oldest first), and the velocity they give (x, y, yaw per second,
  // in the last scan's frame).
  Transform last_pose = Transform::Identity();
  double last_stamp = 0.0;
  Eigen::Vector3d last_step = Eigen::Vector3d::Zero();  // x, y, yaw: the last scan's motion
  std::deque<std::pair<double, Transform>> recent;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();

  // The velocity over the registered poses of the last kVelocityWindow seconds: over more than
  // two scans, so that a log clock that stamps two scans alike (the Intel log's repeats) or a
  // jittery one does not make a velocity out of a few milliseconds.
  void updateVelocity(double stamp, const Transform& pose) {
    recent.emplace_back(stamp, pose);
    while (recent.size() > 2 && stamp - recent[1].first >= kVelocityWindow) recent.pop_front();
    const double elapsed = stamp - recent.front().first;
    if (elapsed < kMinimumVelocityBaseline) return;  // keep the last estimate
    const Eigen::Vector3d moved = planarDifference(recent.front().second, pose);
    // From the oldest pose's frame to the newest's: the translation turned back by the yaw.
    const Eigen::Vector2d in_newest = Eigen::Rotation2Dd(-moved.z()) * moved.head<2>();
    velocity = Eigen::Vector3d(in_newest.x(), in_newest.y(), moved.z()) / elapsed;
  }

  const Transform& keyframePose() const { return keyframes.back().pose; }

  void addKeyframe(const LaserScan& scan, const Transform& pose, const Transform& wheel) {
    PlacedScan keyframe{pose, robotFramePoints(scan, "scan")};
    keyframe_usable = keyframe.points.size() >= 3;
    keyframe_wheel = wheel;
    keyframes.push_back(std::move(keyframe));
    while (keyframes.size() > static_cast<std::size_t>(options.submap_keyframes))
      keyframes.pop_front();
    rebuildSubmap();
  }

  // The keyframes' points in the newest one's frame, one per cell of the search grid
  // (mergeScans); a submap of one keyframe is its scan as it is.
  void rebuildSubmap() {
    submap_points = keyframes.size() == 1
                        ? keyframes.back().points
                        : mergeScans({keyframes.begin(), keyframes.end()}, keyframes.back().pose,
                                     options.search.resolution);
    submap_grid.reset();
    recovery.reset();
    const std::vector<Eigen::Vector2d> usable =
        usablePoints(submap_points, options.search.max_range);
    if (usable.size() >= 3) submap_grid.emplace(usable, options.search);
  }

  // The scan's registration against the submap, from `guess` (T_keyframe_scan).
  RegistrationResult registerToSubmap(const std::vector<Eigen::Vector2f>& points,
                                      const Transform& guess,
                                      std::optional<CorrelativeMatch>* found = nullptr) const {
    const std::vector<Eigen::Vector2d> usable = usablePoints(points, options.search.max_range);
    if (!submap_grid || usable.size() < 3) {
      RegistrationResult result;
      result.status = RegistrationStatus::kTooFewCorrespondences;
      result.message = "correlative search: the scan or the submap has fewer than 3 points "
                       "within max_range";
      return result;
    }
    const CorrelativeMatch match =
        searchCorrelationGrid(*submap_grid, usable, guess, options.search);
    if (found != nullptr) *found = match;
    return registerCropped(points, match.transform);
  }

  // Scans only, when the search around the prediction did not find the scan: the branch and
  // bound over the recovery window (its matcher built once per submap, when first needed).
  RegistrationResult recoverOnSubmap(const std::vector<Eigen::Vector2f>& points,
                                     const Transform& guess, const Transform& prior) {
    return recoverOnSubmap(points, guess, prior, options.recovery_linear_window,
                           options.recovery_angular_window);
  }

  RegistrationResult recoverOnSubmap(const std::vector<Eigen::Vector2f>& points,
                                     const Transform& guess, const Transform& prior,
                                     double linear_window, double angular_window) {
    RegistrationResult result;
    result.status = RegistrationStatus::kTooFewCorrespondences;
    result.message = "recovery search: no pose within the recovery window explains "
                     "min_correspondence_ratio of the scan";
    if (!submap_grid) return result;
    if (!recovery) {
      BranchAndBoundOptions search;
      // At twice the cell of the correlative search: a quarter of the cells and half the
      // rotations, and its pose only starts ICP (whose basin is wider than a cell).
      search.resolution = 2.0 * options.search.resolution;
      search.max_range = options.search.max_range;
      // The best pose of the window, however little of the scan it explains beyond ICP's own
      // bar (min_correspondence_ratio): ICP then accepts or rejects it.
      search.min_score = std::max(options.icp.min_correspondence_ratio, 1e-3);
      search.uniqueness_ratio = 0.0;  // the odometry needs the best pose, aliased or not
      recovery.emplace(submap_points, search);
    }
    // Of the poses the scan cannot tell apart from the best, the prediction's nearest.
    const std::optional<CorrelativeMatch> match =
        recovery->matchNearest(points, guess, linear_window, angular_window, prior,
                               kRivalScoreRatio);
    if (!match) return result;
    return registerCropped(points, match->transform);
  }

  // Whether the recovery's registration replaces the one around the prediction: when that one
  // failed, or when the recovery's pose explains clearly more of the scan. Within
  // kRivalScoreRatio of each other the scan cannot tell the two poses apart (a corridor that
  // looks the same a metre on, a room turned by 90 degrees): the prediction then decides.
  bool prefer(const RegistrationResult& recovered, const RegistrationResult& predicted,
              const std::vector<Eigen::Vector2f>& points) const {
    if (!recovered.accepted()) return false;
    if (!predicted.accepted()) return true;
    return fineScore(points, predicted.transform) <
           kRivalScoreRatio * fineScore(points, recovered.transform);
  }

  // The correlative score of the scan at `pose` on the submap's grid (0 without one): the same
  // measure for poses found by either search.
  double fineScore(const std::vector<Eigen::Vector2f>& points, const Transform& pose) const {
    if (!submap_grid) return 0.0;
    return scoreAt(*submap_grid, usablePoints(points, options.search.max_range), pose);
  }

  // ICP of the scan on the part of the submap it sees from `guess` (cropToScan: within the
  // search window's reach of its points).
  RegistrationResult registerCropped(const std::vector<Eigen::Vector2f>& points,
                                     const Transform& guess) const {
    const double reach = std::max(options.search.linear_window, options.search.resolution);
    return registerScans2d(cropToScan(submap_points, points, guess, reach), points, guess,
                           options.icp);
  }

  // Whether `found` lies within a step of the correlative search window's edge around `guess`.
  bool onWindowEdge(const Transform& guess, const Transform& found) const {
    const Eigen::Vector3d offset = planarDifference(guess, found);
    const double r = options.search.resolution;
    const double linear = options.search.linear_window - r;
    // The rotation step is at most one cell at the farthest point, and at least at max_range.
    const double angular = options.search.angular_window - r / options.search.max_range;
    return std::abs(offset.x()) >= linear || std::abs(offset.y()) >= linear ||
           std::abs(offset.z()) >= angular;
  }

  // The keyframe rule of ScanOdometryPose::keyframe, for a scan at `motion` from the newest
  // keyframe.
  bool isKeyframe(const Transform& motion, bool registered) const {
    const double distance = motion.translation().norm();
    const double turn = Eigen::AngleAxisd(motion.linear()).angle();
    const bool moved =
        distance >= options.keyframe_translation || turn >= options.keyframe_rotation;
    // A scan that did not register (too few returns, a crowd around the robot) would be a
    // poor reference for the next ones: it replaces the keyframe only once the robot is
    // farther from the keyframe than the search window's size (the scans then overlap less
    // and less), or when the keyframe itself has too few returns to register anything
    // against.
    const bool far =
        distance > options.search.linear_window || turn > options.search.angular_window;
    return !keyframe_usable || (moved && (registered || far));
  }
};

ScanOdometry::ScanOdometry(const ScanOdometryOptions& options) : impl_(std::make_unique<Impl>()) {
  requireValid(options);
  impl_->options = options;
}

ScanOdometry::~ScanOdometry() = default;
ScanOdometry::ScanOdometry(ScanOdometry&&) noexcept = default;
ScanOdometry& ScanOdometry::operator=(ScanOdometry&&) noexcept = default;

void ScanOdometry::reset() {
  impl_->keyframes.clear();
  impl_->submap_points.clear();
  impl_->submap_grid.reset();
  impl_->recovery.reset();
  impl_->recent.clear();
  impl_->velocity.setZero();
  impl_->last_step.setZero();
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
  if (odometry.keyframes.empty()) {
    odometry.addKeyframe(scan, wheel, wheel);
    result.pose = wheel;
    result.covariance = wheelCovariance(Transform::Identity());
    result.keyframe = true;
    return result;
  }
  const Transform wheel_motion = odometry.keyframe_wheel.inverse() * wheel;
  Transform motion = wheel_motion;
  result.covariance = wheelCovariance(wheel_motion);
  const std::vector<Eigen::Vector2f> points = robotFramePoints(scan, "scan");
  std::optional<CorrelativeMatch> match;
  RegistrationResult registration = odometry.registerToSubmap(points, wheel_motion, &match);
  const auto fuse = [&](const RegistrationResult& candidate) -> std::optional<FusedMotion> {
    if (!candidate.accepted()) return std::nullopt;
    return fuseMotion(wheel_motion, result.covariance, candidate,
                      odometry.options.consistency_gate);
  };
  std::optional<FusedMotion> fused = fuse(registration);
  // As without wheels, the wider search when the narrow one may have missed the scan (a poor
  // match, its best pose on the window's edge, a registration the wheels reject); its result
  // is gated by the wheels as well.
  bool overrules_wheels = false;
  if (!fused || !match || match->score < odometry.options.min_match_score ||
      odometry.onWindowEdge(wheel_motion, match->transform)) {
    RegistrationResult recovered = odometry.recoverOnSubmap(points, wheel_motion, wheel_motion);
    if (odometry.prefer(recovered, registration, points)) {
      // The recovery's pose explains clearly more of the scan than the narrow search's, which
      // the wheels' growing covariance may have let through the gate far from the scan.
      fused = fuse(recovered);
      registration = std::move(recovered);
    } else if (std::optional<FusedMotion> recovered_fused = fused ? std::nullopt : fuse(recovered)) {
      fused = recovered_fused;
      registration = std::move(recovered);
    }
    // The wheels err beyond their error model too (a log whose odometry counts reversing as
    // driving forward, a slip, a robot pushed): a registration they reject still stands when
    // the scan is clear about it. It must explain min_match_score of the scan, clearly more
    // than the wheels' pose does (kRivalScoreRatio), and ICP from the wheels' own pose must
    // neither agree with them (as well as the registration explains the scan) nor find the
    // motion unconstrained. Along a corridor that ICP is degenerate, and the wheels decide
    // what the searches' grids, whose points sample the walls from the keyframe's pose, would
    // slide back to the keyframe; a scan that explains little (a short-range laser in a
    // crowd: fr-clinic) never overrules them.
    if (!fused && registration.accepted()) {
      const double registered_score = odometry.fineScore(points, registration.transform);
      RegistrationResult from_wheels = odometry.registerCropped(points, wheel_motion);
      std::optional<FusedMotion> agreed = fuse(from_wheels);
      // ICP from the wheels' pose agrees with them only where its pose explains the scan as
      // well as the registration's (a rival), not in a local minimum next to a wrong pose.
      if (agreed && odometry.fineScore(points, from_wheels.transform) >=
                        kRivalScoreRatio * registered_score) {
        fused = agreed;
        registration = std::move(from_wheels);
      } else {
        overrules_wheels =
            from_wheels.status != RegistrationStatus::kDegenerate &&
            registered_score >= odometry.options.min_match_score &&
            odometry.fineScore(points, wheel_motion) < kRivalScoreRatio * registered_score;
      }
    }
  }
  if (registration.accepted()) {
    if (fused) {
      motion = fused->motion;
      result.covariance = fused->covariance;
      result.registered = true;
    } else if (overrules_wheels) {
      motion = registration.transform;
      result.covariance = registration.information.inverse();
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
  result.pose = odometry.keyframePose() * motion;
  result.keyframe = odometry.isKeyframe(motion, result.registered);
  if (result.keyframe) odometry.addKeyframe(scan, result.pose, wheel);
  return result;
}

ScanOdometryPose ScanOdometry::track(const LaserScan& scan, double stamp) {
  if (std::optional<std::string> error = scan.validate())
    throw DataError("ScanOdometry::track: " + *error);
  if (!std::isfinite(stamp)) throw DataError("ScanOdometry::track: the stamp is not finite");
  Impl& odometry = *impl_;
  ScanOdometryPose result;
  if (odometry.keyframes.empty()) {
    odometry.addKeyframe(scan, Transform::Identity(), Transform::Identity());
    odometry.last_pose = Transform::Identity();
    odometry.last_stamp = stamp;
    odometry.recent.assign(1, {stamp, Transform::Identity()});
    odometry.velocity.setZero();
    odometry.last_step.setZero();
    result.covariance = wheelCovariance(Transform::Identity());
    result.keyframe = true;
    return result;
  }
  // The constant-velocity prediction, over any gap: a robot keeps moving as it did (a log
  // subsampled to a scan per metre keeps stepping a metre). A log without a clock (every line
  // stamped alike, or a clock that runs backwards) has the scans for its clock: the motion
  // of the last scan, once per scan.
  const double elapsed = stamp - odometry.last_stamp;
  const bool clocked = elapsed > 0.0;
  const Eigen::Vector3d step = clocked ? Eigen::Vector3d(odometry.velocity * elapsed)
                                       : odometry.last_step;
  const Transform predicted = odometry.last_pose * makePlanarTransform(step.x(), step.y(), step.z());
  Transform motion = odometry.keyframePose().inverse() * predicted;
  result.covariance = wheelCovariance(motion);
  const std::vector<Eigen::Vector2f> points = robotFramePoints(scan, "scan");
  std::optional<CorrelativeMatch> match;
  RegistrationResult registration = odometry.registerToSubmap(points, motion, &match);
  // The wider search when the narrow one may have missed the scan: an uncertain prediction
  // (no clock, a gap over kMaxPredictionInterval), a poor match, or a best pose on the
  // window's edge (the optimum may lie beyond).
  const bool blind = !clocked || elapsed > kMaxPredictionInterval;
  const bool poor = !registration.accepted() || !match ||
                    match->score < odometry.options.min_match_score;
  if (blind || poor || (match && odometry.onWindowEdge(motion, match->transform))) {
    RegistrationResult recovered;
    if (!clocked) {
      // The robot may have gone on or stopped: the window holds the last pose and the
      // prediction (one scan's motion), with the recovery margin around each.
      const Transform centre = odometry.keyframePose().inverse() * odometry.last_pose *
                               makePlanarTransform(0.5 * step.x(), 0.5 * step.y(), 0.5 * step.z());
      recovered = odometry.recoverOnSubmap(
          points, centre, motion,
          odometry.options.recovery_linear_window + 0.5 * step.head<2>().norm(),
          std::min(kPi, odometry.options.recovery_angular_window + 0.5 * std::abs(step.z())));
    } else if (blind) {
      // Over a gap the prediction may be far off (the velocity times the gap, unbounded): the
      // window around the last pose, the prediction only choosing among the rivals.
      recovered = odometry.recoverOnSubmap(
          points, odometry.keyframePose().inverse() * odometry.last_pose, motion);
    } else {
      recovered = odometry.recoverOnSubmap(points, motion, motion);
    }
    if (odometry.prefer(recovered, registration, points)) registration = std::move(recovered);
  }
  if (registration.accepted()) {
    motion = registration.transform;
    result.covariance = registration.information.inverse();
    result.registered = true;
  } else {
    result.message = registration.message;
  }
  // Rebuilt from (x, y, yaw), as every pose of this odometry: the keyframe's inverse (a
  // transpose) is exact only for an orthonormal rotation, and the prediction goes through it
  // and back, so that a rounding error would double with every keyframe.
  result.pose = projectToPlane(odometry.keyframePose() * motion);
  if (result.registered) odometry.updateVelocity(stamp, result.pose);
  odometry.last_step = planarDifference(odometry.last_pose, result.pose);
  odometry.last_pose = result.pose;
  odometry.last_stamp = std::max(odometry.last_stamp, stamp);
  result.keyframe = odometry.isKeyframe(motion, result.registered);
  if (result.keyframe) odometry.addKeyframe(scan, result.pose, Transform::Identity());
  return result;
}

}  // namespace engram::registration
