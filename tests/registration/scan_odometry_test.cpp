// Laser odometry on synthetic scans of an asymmetric room along a path, with wheel odometry
// corrupted by a rotational bias.
#include "engram/registration/scan_odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>

#include <Eigen/Eigenvalues>

#include "engram/core/errors.hpp"
#include "synthetic_room.hpp"

namespace engram::registration {
namespace {

constexpr double kDegree = M_PI / 180.0;

// The ranges of a 360-beam laser at the robot pose T_world_robot, with 1 cm range noise; the
// laser sits 20 cm ahead of the robot centre.
LaserScan laserScan(const Transform& T_world_robot, std::uint32_t seed, double noise = 0.01) {
  return testing::lShapedRoomScan(T_world_robot, makePlanarTransform(0.2, 0.0, 0.0), noise, seed);
}

// The robot's path: down the long arm of the L (3.2 m), a left turn of radius 0.8 m, then
// along the short arm (4 m), a pose every `step` metres (8.5 m in all).
std::vector<Transform> path(double step = 0.1) {
  std::vector<Transform> poses;
  const double straight = 3.2, radius = 0.8, arc = 0.5 * M_PI * radius, last = 4.0;
  const double length = straight + arc + last;
  for (double s = 0.0; s <= length + 1e-9; s += step) {
    if (s <= straight) {
      poses.push_back(makePlanarTransform(1.5, 6.0 - s, -0.5 * M_PI));
    } else if (s <= straight + arc) {
      const double turned = (s - straight) / radius;  // counter-clockwise about (2.3, 2.8)
      poses.push_back(makePlanarTransform(2.3 - radius * std::cos(turned),
                                          2.8 - radius * std::sin(turned), -0.5 * M_PI + turned));
    } else {
      poses.push_back(makePlanarTransform(2.3 + (s - straight - arc), 2.0, 0.0));
    }
  }
  return poses;
}

// Wheel odometry along `truth`, starting at its first pose: each increment turned by
// `bias_per_metre` times its length (a wheel-radius mismatch).
std::vector<Transform> wheelOdometry(const std::vector<Transform>& truth, double bias_per_metre) {
  std::vector<Transform> wheel = {truth.front()};
  for (std::size_t k = 1; k < truth.size(); ++k) {
    const Transform increment = truth[k - 1].inverse() * truth[k];
    const double yaw_error = bias_per_metre * increment.translation().norm();
    wheel.push_back(wheel.back() * increment * makePlanarTransform(0.0, 0.0, yaw_error));
  }
  return wheel;
}

bool isPositiveDefinite(const Matrix6d& matrix) {
  return matrix.allFinite() && matrix.isApprox(matrix.transpose(), 1e-9) &&
         Eigen::SelfAdjointEigenSolver<Matrix6d>(matrix).eigenvalues().minCoeff() > 0.0;
}

TEST(ScanOdometryOptions, DefaultsAreValid) {
  EXPECT_EQ(ScanOdometryOptions().validate(), std::nullopt);
  ScanOdometryOptions options;
  options.keyframe_translation = 0.0;  // every scan a keyframe
  options.keyframe_rotation = 0.0;
  EXPECT_EQ(options.validate(), std::nullopt);
}

TEST(ScanOdometryOptions, ValidateNamesTheViolatedField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto expectNamed = [](const ScanOdometryOptions& options, const std::string& field) {
    const std::optional<std::string> error = options.validate();
    ASSERT_TRUE(error.has_value()) << field << " accepted";
    EXPECT_NE(error->find(field), std::string::npos) << *error;
    EXPECT_THROW(ScanOdometry{options}, InvalidOptionsError) << field;
  };
  for (const double value : {-0.1, nan, std::numeric_limits<double>::infinity()}) {
    ScanOdometryOptions options;
    options.keyframe_translation = value;
    expectNamed(options, "ScanOdometryOptions::keyframe_translation");
    options = ScanOdometryOptions();
    options.keyframe_rotation = value;
    expectNamed(options, "ScanOdometryOptions::keyframe_rotation");
  }
  for (const double value : {-0.1, nan}) {
    ScanOdometryOptions options;
    options.translation_per_translation = value;
    expectNamed(options, "ScanOdometryOptions::translation_per_translation");
    options = ScanOdometryOptions();
    options.translation_per_rotation = value;
    expectNamed(options, "ScanOdometryOptions::translation_per_rotation");
    options = ScanOdometryOptions();
    options.rotation_per_translation = value;
    expectNamed(options, "ScanOdometryOptions::rotation_per_translation");
    options = ScanOdometryOptions();
    options.rotation_per_rotation = value;
    expectNamed(options, "ScanOdometryOptions::rotation_per_rotation");
  }
  for (const double value : {0.0, -1.0, nan}) {
    ScanOdometryOptions options;
    options.consistency_gate = value;
    expectNamed(options, "ScanOdometryOptions::consistency_gate");
  }
  for (const double value : {0.0, 1.5, nan}) {
    ScanOdometryOptions options;
    options.min_match_score = value;
    expectNamed(options, "ScanOdometryOptions::min_match_score");
    options = ScanOdometryOptions();
    options.recovery_angular_window = value == 0.0 ? -1.0 : 4.0;
    expectNamed(options, "ScanOdometryOptions::recovery_angular_window");
    options = ScanOdometryOptions();
    options.recovery_linear_window = value == 0.0 ? -1.0 : nan;
    expectNamed(options, "ScanOdometryOptions::recovery_linear_window");
  }
  for (const int value : {0, -3}) {
    ScanOdometryOptions options;
    options.submap_keyframes = value;
    expectNamed(options, "ScanOdometryOptions::submap_keyframes");
  }
  ScanOdometryOptions options;
  options.search.resolution = 0.0;
  expectNamed(options, "CorrelativeOptions::resolution");
  options = ScanOdometryOptions();
  options.search.linear_window = -1.0;
  expectNamed(options, "CorrelativeOptions::linear_window");
  options = ScanOdometryOptions();
  options.icp.max_iterations = 0;
  expectNamed(options, "IcpOptions::max_iterations");
  options = ScanOdometryOptions();
  options.icp.max_correspondence_distance = nan;
  expectNamed(options, "IcpOptions::max_correspondence_distance");
}

TEST(ScanOdometry, TheFirstScanIsAKeyframeAtTheWheelPose) {
  ScanOdometry odometry;
  const Transform wheel = makePlanarTransform(1.5, 6.0, -0.5 * M_PI);
  const ScanOdometryPose first = odometry.track(laserScan(wheel, 1), wheel);
  EXPECT_TRUE(first.keyframe);
  EXPECT_FALSE(first.registered);
  EXPECT_TRUE(first.pose.isApprox(wheel, 1e-12));
  // No motion yet: the error model's floor, (1 mm, 1 mrad)^2.
  EXPECT_TRUE(first.covariance.isApprox(odometry.wheelCovariance(Transform::Identity()), 1e-12));
  EXPECT_TRUE(first.covariance.isApprox(Matrix6d::Identity() * 1e-6, 1e-9)) << first.covariance;
  EXPECT_TRUE(first.message.empty()) << first.message;
}

TEST(ScanOdometry, WheelCovarianceGrowsWithTheMotion) {
  ScanOdometryOptions options;  // GMapping's 0.1 m/m, 0.2 m/rad, 0.1 rad/m, 0.2 rad/rad
  const ScanOdometry odometry(options);
  // 1 m straight: 10 cm and 0.1 rad.
  Matrix6d covariance = odometry.wheelCovariance(makePlanarTransform(0.6, 0.8, 0.0));
  EXPECT_NEAR(covariance(0, 0), 0.1 * 0.1, 1e-12);
  EXPECT_NEAR(covariance(1, 1), 0.1 * 0.1, 1e-12);
  EXPECT_NEAR(covariance(5, 5), 0.1 * 0.1, 1e-12);
  for (const int plane : {2, 3, 4}) EXPECT_NEAR(covariance(plane, plane), 1e-6, 1e-15);
  EXPECT_TRUE(isPositiveDefinite(covariance));
  // 0.5 m and 0.5 rad (either sign): 0.05 + 0.1 m and 0.05 + 0.1 rad.
  covariance = odometry.wheelCovariance(makePlanarTransform(0.5, 0.0, -0.5));
  EXPECT_NEAR(covariance(0, 0), 0.15 * 0.15, 1e-12);
  EXPECT_NEAR(covariance(5, 5), 0.15 * 0.15, 1e-12);
  // The options are the model.
  options.translation_per_translation = 0.02;
  options.rotation_per_translation = 0.01;
  covariance = ScanOdometry(options).wheelCovariance(makePlanarTransform(2.0, 0.0, 0.0));
  EXPECT_NEAR(covariance(0, 0), 0.04 * 0.04, 1e-12);
  EXPECT_NEAR(covariance(5, 5), 0.02 * 0.02, 1e-12);
}

TEST(ScanOdometry, TracksAPathFarBetterThanBiasedWheelOdometry) {
  const std::vector<Transform> truth = path(0.1);
  ASSERT_GE(truth.size(), 80U);
  // 3 degrees per 0.5 m: 50 degrees of heading error after the 8.5 m. Measured: laser
  // odometry 2.0 cm / 0.26 degrees off at the end (4.7 cm / 0.81 degrees against the last
  // keyframe alone, before the submap), the wheels 2.86 m / 50.4 degrees. Most of what is left
  // is the pull of the wheels' biased rotation through the fusion (scans only: 0.4 cm).
  const std::vector<Transform> wheel = wheelOdometry(truth, 6.0 * kDegree);
  ScanOdometry odometry;
  std::vector<ScanOdometryPose> poses;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    poses.push_back(
        odometry.track(laserScan(truth[k], static_cast<std::uint32_t>(k + 1)), wheel[k]));
  }
  double worst = 0.0;
  std::size_t registered = 0, keyframes = 0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    worst = std::max(worst, (truth[k].inverse() * poses[k].pose).translation().norm());
    registered += poses[k].registered;
    keyframes += poses[k].keyframe;
    if (k > 0) {
      EXPECT_TRUE(poses[k].registered) << "scan " << k << ": " << poses[k].message;
    }
  }
  const Transform end_error = truth.back().inverse() * poses.back().pose;
  const Transform wheel_end_error = truth.back().inverse() * wheel.back();
  std::printf(
      "[          ] %zu scans, %zu registered, %zu keyframes; end error %.4f m %.3f deg "
      "(worst %.4f m), wheel %.3f m %.2f deg\n",
      truth.size(), registered, keyframes, end_error.translation().norm(),
      rotationAngle(end_error) / kDegree, worst, wheel_end_error.translation().norm(),
      rotationAngle(wheel_end_error) / kDegree);
  EXPECT_LT(end_error.translation().norm(), 0.05);
  EXPECT_LT(rotationAngle(end_error), 1.0 * kDegree);
  EXPECT_LT(worst, 0.05);
  EXPECT_GT(wheel_end_error.translation().norm(), 0.3);
  EXPECT_GT(rotationAngle(wheel_end_error), 40.0 * kDegree);
  // Keyframes every 0.5 m of the 8.5 m (or 0.5 rad of the turn): measured 16.
  EXPECT_GE(keyframes, 15U);
  EXPECT_LE(keyframes, 20U);
}

// The end error of the scan odometry along path(0.1), relative to the first pose, with scans
// of `noise` metres range noise; `wheel_bias` as wheelOdometry's, or scans only (stamps 0.1 s
// apart, 1 m/s) when absent.
struct PathRun {
  Transform end_error = Transform::Identity();
  double worst = 0.0;
  std::size_t registered = 0;
  std::size_t keyframes = 0;
};

PathRun runPath(const ScanOdometryOptions& options, double noise,
                std::optional<double> wheel_bias) {
  const std::vector<Transform> truth = path(0.1);
  const std::vector<Transform> wheel = wheelOdometry(truth, wheel_bias.value_or(0.0));
  ScanOdometry odometry(options);
  PathRun run;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const LaserScan scan = laserScan(truth[k], static_cast<std::uint32_t>(k + 1), noise);
    const ScanOdometryPose pose = wheel_bias ? odometry.track(scan, wheel[k])
                                             : odometry.track(scan, 0.1 * static_cast<double>(k));
    // Scans only start at the identity, the wheels at truth[0].
    const Transform expected = wheel_bias ? truth[k] : truth.front().inverse() * truth[k];
    run.end_error = expected.inverse() * pose.pose;
    run.worst = std::max(run.worst, run.end_error.translation().norm());
    run.registered += pose.registered;
    run.keyframes += pose.keyframe;
  }
  return run;
}

TEST(ScanOdometry, ScansOnlyTrackThePathFromAConstantVelocityPrediction) {
  const PathRun run = runPath(ScanOdometryOptions(), 0.01, std::nullopt);
  std::printf("[          ] scans only: %zu registered, %zu keyframes; end error %.4f m %.3f deg "
              "(worst %.4f m)\n",
              run.registered, run.keyframes, run.end_error.translation().norm(),
              rotationAngle(run.end_error) / kDegree, run.worst);
  EXPECT_EQ(run.registered, path(0.1).size() - 1) << "every scan after the first";
  EXPECT_LT(run.end_error.translation().norm(), 0.05);
  EXPECT_LT(rotationAngle(run.end_error), 1.0 * kDegree);
  EXPECT_LT(run.worst, 0.05);
  EXPECT_GE(run.keyframes, 15U);
}

TEST(ScanOdometry, ScansOnlyRecoverScansMetresApartWithoutAClock) {
  // Every 9th pose of the path (0.9 m apart, up to 40 degrees in the turn), all stamped 0: no
  // velocity, a prediction that is the last pose, as in the benchmark's corrected logs.
  const std::vector<Transform> truth = path(0.1);
  ScanOdometry odometry;
  Transform end_error = Transform::Identity();
  std::size_t tracked = 0, registered = 0;
  for (std::size_t k = 0; k < truth.size(); k += 9) {
    const ScanOdometryPose pose =
        odometry.track(laserScan(truth[k], static_cast<std::uint32_t>(k + 1)), 0.0);
    end_error = (truth.front().inverse() * truth[k]).inverse() * pose.pose;
    registered += pose.registered;
    ++tracked;
  }
  std::printf("[          ] %zu scans, %zu registered; end error %.4f m %.3f deg\n", tracked,
              registered, end_error.translation().norm(), rotationAngle(end_error) / kDegree);
  EXPECT_EQ(registered, tracked - 1);
  EXPECT_LT(end_error.translation().norm(), 0.05);
  EXPECT_LT(rotationAngle(end_error), 1.0 * kDegree);
  // With the search window alone (no recovery) the scans are lost.
  ScanOdometryOptions no_recovery;
  no_recovery.recovery_linear_window = 0.0;
  no_recovery.recovery_angular_window = 0.0;
  ScanOdometry lost(no_recovery);
  std::size_t lost_registered = 0;
  for (std::size_t k = 0; k < truth.size(); k += 9)
    lost_registered +=
        lost.track(laserScan(truth[k], static_cast<std::uint32_t>(k + 1)), 0.0).registered;
  EXPECT_LT(lost_registered, registered);
}

TEST(ScanOdometry, ScansOnlyWithoutAClockPredictTheLastScansMotion) {
  // Scans 1.2 m apart along the path (the first 0.8 m on), all stamped alike, with a recovery
  // window of 1 m: each step is beyond the window around the last pose, but the scans are the
  // clock, and the window around the last pose and the last scan's motion holds it.
  const std::vector<Transform> truth = path(0.1);
  ScanOdometryOptions options;
  options.recovery_linear_window = 1.0;
  ScanOdometry odometry(options);
  Transform end_error = Transform::Identity();
  std::size_t tracked = 0, registered = 0;
  for (std::size_t k = 0; k < truth.size(); k += (k == 0 ? 8 : 12)) {
    const ScanOdometryPose pose =
        odometry.track(laserScan(truth[k], static_cast<std::uint32_t>(k + 1)), 5.0);
    end_error = (truth.front().inverse() * truth[k]).inverse() * pose.pose;
    registered += pose.registered;
    ++tracked;
  }
  std::printf("[          ] %zu scans, %zu registered; end error %.4f m %.3f deg\n", tracked,
              registered, end_error.translation().norm(), rotationAngle(end_error) / kDegree);
  EXPECT_GE(tracked, 7u);
  EXPECT_EQ(registered, tracked - 1);
  EXPECT_LT(end_error.translation().norm(), 0.05);
  EXPECT_LT(rotationAngle(end_error), 1.0 * kDegree);
}

TEST(ScanOdometry, TheSubmapDriftsLessThanTheLastKeyframeAlone) {
  // Noisy scans (3 cm), scans only: each keyframe-to-keyframe registration adds its error;
  // the submap's scans agree with each other over the last metres.
  ScanOdometryOptions single;
  single.submap_keyframes = 1;
  const PathRun alone = runPath(single, 0.03, std::nullopt);
  const PathRun submap = runPath(ScanOdometryOptions(), 0.03, std::nullopt);
  std::printf("[          ] last keyframe: %.4f m %.3f deg (worst %.4f m); submap: %.4f m %.3f deg "
              "(worst %.4f m)\n",
              alone.end_error.translation().norm(), rotationAngle(alone.end_error) / kDegree,
              alone.worst, submap.end_error.translation().norm(),
              rotationAngle(submap.end_error) / kDegree, submap.worst);
  EXPECT_LT(submap.worst, alone.worst);
}

TEST(ScanOdometry, AKeyframeAppearsWhenTheMotionReachesKeyframeTranslation) {
  // Straight along the short arm, 12 cm per scan: 0.48 m after 4 scans, 0.6 m after 5.
  ScanOdometry odometry;
  std::vector<bool> keyframes;
  for (int k = 0; k <= 10; ++k) {
    const Transform pose = makePlanarTransform(1.5 + 0.12 * k, 1.5, 0.0);
    const ScanOdometryPose tracked =
        odometry.track(laserScan(pose, static_cast<std::uint32_t>(k + 1)), pose);
    if (k > 0) {
      EXPECT_TRUE(tracked.registered) << k << ": " << tracked.message;
    }
    keyframes.push_back(tracked.keyframe);
  }
  const std::vector<bool> expected = {true,  false, false, false, false, true,
                                      false, false, false, false, true};
  EXPECT_EQ(keyframes, expected);
}

TEST(ScanOdometry, AKeyframeAppearsWhenTheRotationReachesKeyframeRotation) {
  // Turning in place by 0.15 rad per scan: 0.45 rad after 3 scans, 0.6 rad after 4.
  ScanOdometry odometry;
  std::vector<bool> keyframes;
  for (int k = 0; k <= 8; ++k) {
    const Transform pose = makePlanarTransform(1.5, 1.5, 0.15 * k);
    const ScanOdometryPose tracked =
        odometry.track(laserScan(pose, static_cast<std::uint32_t>(k + 1)), pose);
    if (k > 0) {
      EXPECT_TRUE(tracked.registered) << k << ": " << tracked.message;
      EXPECT_LT(rotationAngle(pose.inverse() * tracked.pose), 0.2 * kDegree) << k;
    }
    keyframes.push_back(tracked.keyframe);
  }
  const std::vector<bool> expected = {true, false, false, false, true, false, false, false, true};
  EXPECT_EQ(keyframes, expected);
}

TEST(ScanOdometry, CovarianceIsTheRegistrationsFusedWithTheWheelsWhenRegistered) {
  const Transform start = makePlanarTransform(1.5, 1.5, 0.1);
  const Transform moved = start * makePlanarTransform(0.2, -0.05, 0.05);
  // The wheels err by 2 cm and 1.7 degrees.
  const Transform wheel_moved = start * makePlanarTransform(0.22, -0.03, 0.08);
  const LaserScan first = laserScan(start, 1);
  const LaserScan second = laserScan(moved, 2);
  const ScanOdometryOptions options;
  ScanOdometry odometry(options);
  odometry.track(first, start);
  const ScanOdometryPose tracked = odometry.track(second, wheel_moved);
  ASSERT_TRUE(tracked.registered) << tracked.message;
  EXPECT_FALSE(tracked.keyframe);
  EXPECT_TRUE(tracked.message.empty()) << tracked.message;
  EXPECT_LT((moved.inverse() * tracked.pose).translation().norm(), 0.005);
  EXPECT_LT(rotationAngle(moved.inverse() * tracked.pose), 0.1 * kDegree);
  EXPECT_TRUE(isPositiveDefinite(tracked.covariance)) << tracked.covariance;

  // The same registration done directly. Out of the plane the covariance is the inverse of its
  // information; in the plane (x, y, yaw) the product of the two measurements of the motion,
  // (wheel information + registration information)^-1.
  const Transform wheel_motion = start.inverse() * wheel_moved;
  const RegistrationResult direct =
      registerScansSearched(first, second, wheel_motion, options.search, options.icp);
  ASSERT_TRUE(direct.accepted()) << direct.message;
  const Matrix6d registration_covariance = direct.information.inverse();
  const Matrix6d wheel_covariance = odometry.wheelCovariance(wheel_motion);
  const int plane[3] = {0, 1, 5};
  Eigen::Matrix3d wheel_planar, registration_information, tracked_planar, registration_planar;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      wheel_planar(r, c) = wheel_covariance(plane[r], plane[c]);
      registration_information(r, c) = direct.information(plane[r], plane[c]);
      tracked_planar(r, c) = tracked.covariance(plane[r], plane[c]);
      registration_planar(r, c) = registration_covariance(plane[r], plane[c]);
    }
  }
  const Eigen::Matrix3d fused = (wheel_planar.inverse() + registration_information).inverse();
  EXPECT_TRUE(tracked_planar.isApprox(fused, 1e-9)) << tracked_planar << "\nvs\n" << fused;
  const std::optional<FusedMotion> product =
      fuseMotion(wheel_motion, wheel_covariance, direct, options.consistency_gate);
  ASSERT_TRUE(product.has_value());
  EXPECT_TRUE(tracked.covariance.isApprox(product->covariance, 1e-12));
  EXPECT_TRUE(tracked.pose.isApprox(start * product->motion, 1e-12));
  for (const int index : {2, 3, 4}) {
    EXPECT_NEAR(tracked.covariance(index, index), registration_covariance(index, index), 1e-15);
  }
  // Fusing only adds information: below both the registration's and the wheels' covariance.
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(registration_planar - tracked_planar)
                .eigenvalues()
                .minCoeff(),
            -1e-15);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(wheel_planar - tracked_planar)
                .eigenvalues()
                .minCoeff(),
            0.0);
  // Standard deviations on x (measured: registration 1.7 cm, wheels 0.1 x 22 cm + 0.2 x 0.08
  // rad = 3.8 cm, fused 1.5 cm).
  EXPECT_LT(std::sqrt(tracked.covariance(0, 0)), 0.018);
  EXPECT_GT(std::sqrt(tracked.covariance(0, 0)), 1e-3);
  EXPECT_NEAR(std::sqrt(wheel_covariance(0, 0)), 0.1 * 0.2223 + 0.2 * 0.08, 1e-3);
}

TEST(FuseMotion, ANonPositiveDefiniteCovarianceOrARejectedRegistrationIsRefused) {
  const Transform motion = makePlanarTransform(0.3, 0.1, 0.2);
  RegistrationResult registration;
  registration.status = RegistrationStatus::kAccepted;
  registration.transform = motion;
  registration.information = Matrix6d::Identity() * 1e4;
  Matrix6d singular = Matrix6d::Identity() * 1e-4;
  singular(5, 5) = 0.0;  // no yaw variance: the information would be infinite
  EXPECT_THROW(fuseMotion(motion, singular, registration, 16.27), LogicError);
  RegistrationResult rejected = registration;
  rejected.status = RegistrationStatus::kTooFewInliers;
  EXPECT_THROW(fuseMotion(motion, Matrix6d::Identity() * 1e-4, rejected, 16.27), LogicError);
}

// A first scan without returns cannot be registered against: the next scan replaces it.
TEST(ScanOdometry, AKeyframeWithoutReturnsIsReplacedByTheNextScan) {
  const Transform start = makePlanarTransform(1.5, 1.5, 0.1);
  LaserScan empty_view;
  empty_view.points = {Eigen::Vector2f(1.0F, 0.0F)};
  ScanOdometry odometry;
  EXPECT_TRUE(odometry.track(empty_view, start).keyframe);
  const Transform next = start * makePlanarTransform(0.05, 0.0, 0.0);
  const ScanOdometryPose second = odometry.track(laserScan(next, 2), next);
  EXPECT_FALSE(second.registered);
  EXPECT_TRUE(second.keyframe) << "the keyframe had one return";
  const Transform third = start * makePlanarTransform(0.15, 0.0, 0.0);
  const ScanOdometryPose registered = odometry.track(laserScan(third, 3), third);
  EXPECT_TRUE(registered.registered) << registered.message;
}

TEST(FuseMotion, IsTheInformationWeightedMeanWithinTheGate) {
  // The odometry and the registration measure the motion with the same 1 cm / 0.01 rad
  // uncertainty and differ by 1 cm on x: the product lies halfway, with half the variance.
  const Transform motion = makePlanarTransform(0.3, 0.1, 0.2);
  Matrix6d covariance = Matrix6d::Identity() * 1e-6;
  covariance(0, 0) = covariance(1, 1) = covariance(5, 5) = 1e-4;
  RegistrationResult registration;
  registration.status = RegistrationStatus::kAccepted;
  registration.transform = motion * makePlanarTransform(0.01, 0.0, 0.0);
  registration.information = Matrix6d::Identity() * 1e6;
  registration.information(0, 0) = registration.information(1, 1) = 1e4;
  registration.information(5, 5) = 1e4;
  const std::optional<FusedMotion> fused = fuseMotion(motion, covariance, registration, 16.27);
  ASSERT_TRUE(fused.has_value());
  EXPECT_NEAR(fused->distance2, 0.01 * 0.01 / 2e-4, 1e-9);  // 0.5
  const Eigen::Vector3d step = toPlanarVector(motion.inverse() * fused->motion);
  EXPECT_NEAR(step.x(), 0.005, 1e-9);
  EXPECT_NEAR(step.y(), 0.0, 1e-9);
  EXPECT_NEAR(step.z(), 0.0, 1e-9);
  EXPECT_NEAR(fused->covariance(0, 0), 0.5e-4, 1e-12);
  EXPECT_NEAR(fused->covariance(5, 5), 0.5e-4, 1e-12);
  EXPECT_NEAR(fused->covariance(2, 2), 1e-6, 1e-15) << "the registration's, out of the plane";
  // Outside the gate: none.
  EXPECT_FALSE(fuseMotion(motion, covariance, registration, 0.4).has_value());
  // A weaker odometry leaves the registration's estimate almost unchanged.
  covariance(0, 0) = covariance(1, 1) = covariance(5, 5) = 1e-2;
  const std::optional<FusedMotion> trusted = fuseMotion(motion, covariance, registration, 16.27);
  ASSERT_TRUE(trusted.has_value());
  EXPECT_NEAR(toPlanarVector(motion.inverse() * trusted->motion).x(), 0.01 * 100.0 / 101.0, 1e-9);
}

TEST(ScanOdometry, AScanThatClearlyContradictsTheWheelsOverrulesThem) {
  // The wheels say 40 cm forward (10 % of it is their standard deviation), the scans say the
  // robot stayed: 10 sigma, beyond the gate, so nothing is fused. In the room the scan fits
  // one pose only, and the wheels' pose explains it far worse: the wheels are wrong (a log
  // that counts reversing as driving forward, a slip), and the registration stands alone.
  const Transform start = makePlanarTransform(1.5, 1.5, 0.0);
  const Transform wheel = start * makePlanarTransform(0.4, 0.0, 0.0);
  ScanOdometry odometry;
  odometry.track(laserScan(start, 1), start);
  const ScanOdometryPose overruled = odometry.track(laserScan(start, 2), wheel);
  ASSERT_TRUE(overruled.registered) << overruled.message;
  EXPECT_LT((start.inverse() * overruled.pose).translation().norm(), 0.05);
  EXPECT_TRUE(isPositiveDefinite(overruled.covariance));
  EXPECT_LT(overruled.covariance(0, 0), odometry.wheelCovariance(start.inverse() * wheel)(0, 0))
      << "the registration's covariance, not the wheels'";
}

TEST(ScanOdometry, APoorMatchTheWheelsLetThroughGivesWayToTheScansClearPose) {
  // The robot moved 0.3 m and turned 12 degrees; the wheels say 1 m and -20 degrees, so
  // that the scan's pose is beyond the gate and beyond the narrow search's window around the
  // wheels. Whatever that search finds near the wheels explains the scan poorly: the
  // recovery's pose, which explains it clearly better, stands.
  const Transform start = makePlanarTransform(1.5, 1.5, 0.0);
  const Transform truth = start * makePlanarTransform(0.3, 0.0, 12.0 * kDegree);
  const Transform wheel = start * makePlanarTransform(1.0, 0.0, -20.0 * kDegree);
  ScanOdometry odometry;
  odometry.track(laserScan(start, 1), start);
  const ScanOdometryPose tracked = odometry.track(laserScan(truth, 2), wheel);
  ASSERT_TRUE(tracked.registered) << tracked.message;
  const Transform error = truth.inverse() * tracked.pose;
  EXPECT_LT(error.translation().norm(), 0.05);
  EXPECT_LT(rotationAngle(error), 1.0 * kDegree);
}

// A 360-beam scan, within 15 m, of two parallel walls 2 m apart and 60 m long, from their
// middle: the same from anywhere along the corridor, its points where the beams hit.
LaserScan corridorScan() {
  const std::vector<testing::Segment> walls = {{{-30.0, -1.0}, {30.0, -1.0}},
                                               {{-30.0, 1.0}, {30.0, 1.0}}};
  LaserScan scan;
  for (int beam = 0; beam < 360; ++beam) {
    const double angle = -M_PI + beam * M_PI / 180.0;
    const double range = testing::castRay(walls, Eigen::Vector2d::Zero(),
                                          Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    if (std::isfinite(range) && range < 15.0) {
      scan.points.emplace_back(static_cast<float>(range * std::cos(angle)),
                               static_cast<float>(range * std::sin(angle)));
    }
  }
  return scan;
}

TEST(ScanOdometry, InACorridorTheWheelsDecideWhatTheScanCannotSee) {
  // The scans cannot see the 40 cm the wheels say the robot moved down the corridor (nor
  // that it stayed). The searches' grids sample the walls where the keyframe's beams hit
  // them and slide the scan back onto those points, 10 sigma from the wheels; ICP from the
  // wheels' pose finds the motion along the corridor unconstrained: the wheels' pose stands.
  const Transform wheel = makePlanarTransform(0.4, 0.0, 0.0);
  ScanOdometry odometry;
  odometry.track(corridorScan(), Transform::Identity());
  const ScanOdometryPose tracked = odometry.track(corridorScan(), wheel);
  EXPECT_FALSE(tracked.registered);
  EXPECT_NE(tracked.message.find("consistency_gate"), std::string::npos) << tracked.message;
  EXPECT_TRUE(tracked.pose.isApprox(wheel, 1e-9));
}

TEST(ScanOdometry, AFailedRegistrationFallsBackOnTheWheelOdometry) {
  const Transform start = makePlanarTransform(1.5, 1.5, 0.1);
  ScanOdometry odometry;
  odometry.track(laserScan(start, 1), start);
  // A scan of 2 points: the search has too little, the wheels place it.
  LaserScan tiny;
  tiny.points = {Eigen::Vector2f(1.0F, 0.0F), Eigen::Vector2f(0.0F, 1.0F)};
  const Transform wheel = start * makePlanarTransform(0.1, 0.02, 0.03);
  const ScanOdometryPose failed = odometry.track(tiny, wheel);
  EXPECT_FALSE(failed.registered);
  EXPECT_FALSE(failed.keyframe);
  EXPECT_FALSE(failed.message.empty());
  EXPECT_NE(failed.message.find("fewer than 3"), std::string::npos) << failed.message;
  const Matrix6d expected = odometry.wheelCovariance(start.inverse() * wheel);
  EXPECT_TRUE(failed.covariance.isApprox(expected, 1e-12)) << failed.covariance;
  EXPECT_GT(failed.covariance(0, 0), 1e-4) << "0.1 x 10 cm, squared";
  EXPECT_TRUE(failed.pose.isApprox(wheel, 1e-9));
  // The keyframe is still the first scan: the next good scan registers against it.
  const Transform moved = start * makePlanarTransform(0.2, 0.0, 0.0);
  const ScanOdometryPose next = odometry.track(laserScan(moved, 3), moved);
  EXPECT_TRUE(next.registered) << next.message;
  EXPECT_LT((moved.inverse() * next.pose).translation().norm(), 0.01);
}

// A scan that does not register would be a poor reference: past keyframe_translation it
// stays out of the keyframes while the old keyframe is within the search's reach (0.5 m,
// 0.35 rad by default), and replaces it only beyond, where nothing could register against the
// old one any more.
TEST(ScanOdometry, AFailedScanBecomesTheKeyframeOnlyBeyondTheSearchWindow) {
  const Transform start = makePlanarTransform(1.5, 1.5, 0.1);
  LaserScan tiny;
  tiny.points = {Eigen::Vector2f(1.0F, 0.0F), Eigen::Vector2f(0.0F, 1.0F)};
  ScanOdometryOptions options;
  options.keyframe_translation = 0.2;

  ScanOdometry within_reach(options);
  within_reach.track(laserScan(start, 1), start);
  const Transform near = start * makePlanarTransform(0.3, 0.0, 0.0);
  const ScanOdometryPose failed_near = within_reach.track(tiny, near);
  EXPECT_FALSE(failed_near.registered);
  EXPECT_FALSE(failed_near.keyframe) << "0.3 m is past keyframe_translation but within reach";
  const ScanOdometryPose good = within_reach.track(laserScan(near, 2), near);
  EXPECT_TRUE(good.registered) << good.message << ": the first scan is still the keyframe";
  EXPECT_TRUE(good.keyframe);
  EXPECT_LT((near.inverse() * good.pose).translation().norm(), 0.01);

  ScanOdometry beyond_reach(options);
  beyond_reach.track(laserScan(start, 1), start);
  const Transform far = start * makePlanarTransform(0.6, 0.0, 0.0);
  const ScanOdometryPose failed_far = beyond_reach.track(tiny, far);
  EXPECT_FALSE(failed_far.registered);
  EXPECT_TRUE(failed_far.keyframe) << "0.6 m is beyond the 0.5 m search window";
  EXPECT_TRUE(failed_far.pose.isApprox(far, 1e-9)) << "placed by the wheels";
}

TEST(ScanOdometry, ResetMakesTheNextScanAKeyframeAtItsWheelPose) {
  const std::vector<Transform> truth = path(0.1);
  const std::vector<Transform> wheel = wheelOdometry(truth, 6.0 * kDegree);
  ScanOdometry odometry;
  for (std::size_t k = 0; k < 12; ++k) {
    odometry.track(laserScan(truth[k], static_cast<std::uint32_t>(k + 1)), wheel[k]);
  }
  odometry.reset();
  // A new session: the wheel odometry restarts somewhere else entirely.
  const Transform restart = makePlanarTransform(-3.0, 10.0, 1.0);
  const ScanOdometryPose first = odometry.track(laserScan(truth[12], 13), restart);
  EXPECT_TRUE(first.keyframe);
  EXPECT_FALSE(first.registered);
  EXPECT_TRUE(first.pose.isApprox(restart, 1e-12));
  // ... and the next scan is registered against it, in the new frame.
  const Transform motion = truth[12].inverse() * truth[14];
  const ScanOdometryPose second = odometry.track(laserScan(truth[14], 15), restart * motion);
  EXPECT_TRUE(second.registered) << second.message;
  EXPECT_LT(((restart * motion).inverse() * second.pose).translation().norm(), 0.01);
}

TEST(ScanOdometry, AnInvalidScanThrowsDataError) {
  ScanOdometry odometry;
  LaserScan both = laserScan(makePlanarTransform(1.5, 1.5, 0.0), 1);
  both.points = {Eigen::Vector2f(1.0F, 0.0F)};  // points and ranges
  EXPECT_THROW(odometry.track(both, Transform::Identity()), DataError);
  LaserScan nan_point;
  nan_point.points = {Eigen::Vector2f(std::numeric_limits<float>::quiet_NaN(), 0.0F)};
  EXPECT_THROW(odometry.track(nan_point, Transform::Identity()), DataError);
  LaserScan zero_step = laserScan(makePlanarTransform(1.5, 1.5, 0.0), 1);
  zero_step.angle_increment = 0.0F;
  EXPECT_THROW(odometry.track(zero_step, Transform::Identity()), DataError);
  // Nothing was kept: the next valid scan is the first keyframe.
  const Transform wheel = makePlanarTransform(1.5, 1.5, 0.0);
  const ScanOdometryPose first = odometry.track(laserScan(wheel, 2), wheel);
  EXPECT_TRUE(first.keyframe);
  EXPECT_TRUE(first.pose.isApprox(wheel, 1e-12));
  // After a keyframe too, and for a wheel pose that is not finite.
  EXPECT_THROW(odometry.track(both, wheel), DataError);
  Transform broken = wheel;
  broken.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(odometry.track(laserScan(wheel, 3), broken), DataError);
}

}  // namespace
}  // namespace engram::registration
