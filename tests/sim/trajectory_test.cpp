// Robot motion along waypoints and the drifting odometry.
#include "engram/sim/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace engram::sim {
namespace {

double distanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b) {
  const Eigen::Vector2d e = b - a;
  const double s = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
  return (a + s * e - p).norm();
}

double distanceToPath(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& waypoints) {
  double to_path = std::numeric_limits<double>::infinity();
  for (std::size_t w = 0; w + 1 < waypoints.size(); ++w) {
    to_path = std::min(to_path, distanceToSegment(p, waypoints[w], waypoints[w + 1]));
  }
  return to_path;
}

TEST(SamplePath, DrivesTheLegsAtWalkingSpeedAndRoundsTheCorners) {
  const std::vector<Eigen::Vector2d> waypoints = {{0, 0}, {10, 0}, {10, 5}, {2, 5}};
  const MotionOptions options;  // 0.8 m/s, at most 0.8 rad/s, 0.5 m arcs, 1 Hz
  const std::vector<PoseSample> samples = samplePath(waypoints, options, 100.0);
  ASSERT_GE(samples.size(), 2u);
  EXPECT_DOUBLE_EQ(samples.front().stamp, 100.0);
  EXPECT_TRUE(samples.front().T_world_robot.isApprox(makePlanarTransform(0, 0, 0)));
  EXPECT_TRUE(
      samples.back().T_world_robot.translation().head<2>().isApprox(Eigen::Vector2d(2, 5), 1e-9));
  EXPECT_NEAR(yawOf(samples.back().T_world_robot), M_PI, 1e-9);
  // Each quarter turn replaces 2 r of the legs by an arc of length r pi / 2, driven at
  // r * turn_rate = 0.4 m/s so that the yaw rate stays at 0.8 rad/s.
  const double r = options.turn_radius;
  const double arc_time = (M_PI / 2.0) / options.turn_rate;
  const double duration = (23.0 - 4.0 * r) / options.speed + 2.0 * arc_time;
  EXPECT_NEAR(samples.back().stamp - samples.front().stamp, duration, 1e-9);
  const double corner_cut = r * (std::sqrt(2.0) - 1.0);  // arc midpoint to the corner
  for (std::size_t k = 1; k < samples.size(); ++k) {
    const Eigen::Vector2d p = samples[k].T_world_robot.translation().head<2>();
    const double step = (p - samples[k - 1].T_world_robot.translation().head<2>()).norm();
    EXPECT_LE(step, 0.8 + 1e-9) << k;
    const double yaw_step = std::abs(
        normalizeAngle(yawOf(samples[k].T_world_robot) - yawOf(samples[k - 1].T_world_robot)));
    EXPECT_LE(yaw_step, options.turn_rate + 1e-9) << k;
    EXPECT_LE(distanceToPath(p, waypoints), corner_cut + 1e-9) << k;
    EXPECT_LE(samples[k].stamp - samples[k - 1].stamp, 1.0 + 1e-9);
  }
}

TEST(SamplePath, MotionIsSmoothAndAlongTheHeading) {
  // Sampled finely, consecutive poses move along the robot's heading (no sideways step, no
  // jump in position or heading, no stop to turn), also through a sharp 135 degree turn.
  const std::vector<Eigen::Vector2d> waypoints = {{0, 0}, {6, 0}, {6, 6}, {0, 0}};
  MotionOptions options;
  options.rate_hz = 100.0;
  const std::vector<PoseSample> samples = samplePath(waypoints, options);
  ASSERT_GT(samples.size(), 2000u);
  for (std::size_t k = 1; k + 1 < samples.size(); ++k) {
    const Eigen::Vector3d delta =
        toPlanarVector(samples[k - 1].T_world_robot.inverse() * samples[k].T_world_robot);
    EXPECT_GT(delta.x(), 1e-4) << k << ": always moving forwards, also while turning";
    EXPECT_LE(std::abs(delta.y()), 0.01 * std::max(delta.x(), 1e-3)) << k << ": no side step";
    EXPECT_LE(std::abs(delta.z()), options.turn_rate / options.rate_hz + 1e-9) << k;
  }
}

TEST(SamplePath, TurnsOnTheSpotForAUTurnOrWithoutRadius) {
  MotionOptions options;
  const std::vector<PoseSample> back = samplePath({{0, 0}, {5, 0}, {1, 0}}, options);
  EXPECT_NEAR(back.back().stamp, 9.0 / options.speed + M_PI / options.turn_rate, 1e-9);
  for (const PoseSample& sample : back)
    EXPECT_NEAR(sample.T_world_robot.translation().y(), 0.0, 1e-12) << sample.stamp;
  options.turn_radius = 0.0;
  const std::vector<PoseSample> square = samplePath({{0, 0}, {4, 0}, {4, 4}}, options);
  EXPECT_NEAR(square.back().stamp, 8.0 / options.speed + (M_PI / 2.0) / options.turn_rate, 1e-9);
  EXPECT_THROW(samplePath({{0, 0}, {0, 0}, {1, 0}}, options), std::exception);
}

TEST(IntegrateOdometry, WithoutNoiseIsTheTruthSeenFromTheSessionStart) {
  const std::vector<PoseSample> truth = samplePath({{3, 4}, {10, 4}, {10, 9}}, MotionOptions{});
  std::mt19937 random(1);
  const std::vector<Transform> odometry =
      integrateOdometry(truth, OdometryNoise{0, 0, 0, 0}, random);
  ASSERT_EQ(odometry.size(), truth.size());
  EXPECT_TRUE(odometry.front().isApprox(Transform::Identity())) << "reset at the session start";
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const Transform expected = truth.front().T_world_robot.inverse() * truth[k].T_world_robot;
    EXPECT_LT((odometry[k].matrix() - expected.matrix()).norm(), 1e-9) << k;
  }
}

TEST(IntegrateOdometry, DriftHasTheConfiguredStatistics) {
  // A long straight drive: the measured increments' relative length errors and lateral slips
  // have the configured deviations.
  const std::vector<PoseSample> truth = samplePath({{0, 0}, {4000, 0}}, MotionOptions{});
  OdometryNoise noise;
  std::mt19937 random(7);
  const std::vector<Transform> odometry = integrateOdometry(truth, noise, random);
  double sum_a = 0, sum_a2 = 0, sum_b2 = 0;
  int n = 0;
  for (std::size_t k = 1; k < truth.size(); ++k) {
    const Eigen::Vector3d t =
        toPlanarVector(truth[k - 1].T_world_robot.inverse() * truth[k].T_world_robot);
    const Eigen::Vector3d m = toPlanarVector(odometry[k - 1].inverse() * odometry[k]);
    if (t.x() < 0.5) continue;
    const double a = m.x() / t.x() - 1.0;
    sum_a += a;
    sum_a2 += a * a;
    sum_b2 += (m.y() / t.x()) * (m.y() / t.x());
    ++n;
  }
  ASSERT_GT(n, 4000);
  const double mean_a = sum_a / n;
  EXPECT_NEAR(mean_a, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sum_a2 / n - mean_a * mean_a), noise.translation, 0.002);
  EXPECT_NEAR(std::sqrt(sum_b2 / n), noise.lateral, 0.001);
}

}  // namespace
}  // namespace engram::sim
