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
  // One frame per second to the end: the last is the first at or after the arrival.
  EXPECT_NEAR(samples.back().stamp - samples.front().stamp, std::ceil(duration), 1e-9);
  const double corner_cut = r * (std::sqrt(2.0) - 1.0);  // arc midpoint to the corner
  for (std::size_t k = 1; k < samples.size(); ++k) {
    const Eigen::Vector2d p = samples[k].T_world_robot.translation().head<2>();
    const double step = (p - samples[k - 1].T_world_robot.translation().head<2>()).norm();
    EXPECT_LE(step, 0.8 + 1e-9) << k;
    const double yaw_step = std::abs(
        normalizeAngle(yawOf(samples[k].T_world_robot) - yawOf(samples[k - 1].T_world_robot)));
    EXPECT_LE(yaw_step, options.turn_rate + 1e-9) << k;
    EXPECT_LE(distanceToPath(p, waypoints), corner_cut + 1e-9) << k;
    EXPECT_NEAR(samples[k].stamp - samples[k - 1].stamp, 1.0, 1e-9) << "a constant rate";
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
  EXPECT_NEAR(back.back().stamp, std::ceil(9.0 / options.speed + M_PI / options.turn_rate), 1e-9);
  EXPECT_TRUE(back.back().T_world_robot.translation().isApprox(Eigen::Vector3d(1, 0, 0), 1e-12));
  EXPECT_GT((back[back.size() - 2].T_world_robot.translation() - Eigen::Vector3d(1, 0, 0)).norm(),
            0.0)
      << "the last frame comes after the arrival, the one before it on the way";
  for (const PoseSample& sample : back)
    EXPECT_NEAR(sample.T_world_robot.translation().y(), 0.0, 1e-12) << sample.stamp;
  options.turn_radius = 0.0;
  const std::vector<PoseSample> square = samplePath({{0, 0}, {4, 0}, {4, 4}}, options);
  // 10 s driving plus 1.96 s turning on the spot: the robot waits for the frame at 12 s.
  EXPECT_NEAR(square.back().stamp,
              std::ceil(8.0 / options.speed + (M_PI / 2.0) / options.turn_rate), 1e-9);
  const Transform before_last = square[square.size() - 2].T_world_robot;
  EXPECT_NEAR(before_last.translation().y(),
              options.speed * (square.back().stamp - 1.0 -
                               (4.0 / options.speed + (M_PI / 2.0) / options.turn_rate)),
              1e-9)
      << "driving up the second leg at 0.8 m/s";
  EXPECT_THROW(samplePath({{0, 0}, {0, 0}, {1, 0}}, options), std::exception);
}

TEST(IntegrateOdometry, WithoutNoiseIsTheTruthSeenFromTheSessionStart) {
  const std::vector<PoseSample> truth = samplePath({{3, 4}, {10, 4}, {10, 9}}, MotionOptions{});
  Random random(1);
  const std::vector<Transform> odometry =
      integrateOdometry(truth, OdometryNoise{0, 0, 0, 0}, random);
  ASSERT_EQ(odometry.size(), truth.size());
  EXPECT_TRUE(odometry.front().isApprox(Transform::Identity())) << "reset at the session start";
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const Transform expected = truth.front().T_world_robot.inverse() * truth[k].T_world_robot;
    EXPECT_LT((odometry[k].matrix() - expected.matrix()).norm(), 1e-9) << k;
  }
}

// The deviation of `values` about 0 (the noise has zero mean).
double deviation(const std::vector<double>& values) {
  double squares = 0.0;
  for (const double v : values) squares += v * v;
  return std::sqrt(squares / static_cast<double>(values.size()));
}

TEST(IntegrateOdometry, EachIncrementHasTheConfiguredNoise) {
  // Straight 0.8 m steps: length, slip and heading errors per sqrt(metre) have deviations a,
  // b and d; turning on the spot by 0.5 rad per frame: the angle error per sqrt(radian), c.
  const std::vector<PoseSample> truth = samplePath({{0, 0}, {4000, 0}}, MotionOptions{});
  const OdometryNoise noise;
  Random random(7);
  const std::vector<Transform> odometry = integrateOdometry(truth, noise, random);
  std::vector<double> a, b, d;
  for (std::size_t k = 1; k < truth.size(); ++k) {
    const Eigen::Vector3d t =
        toPlanarVector(truth[k - 1].T_world_robot.inverse() * truth[k].T_world_robot);
    const Eigen::Vector3d m = toPlanarVector(odometry[k - 1].inverse() * odometry[k]);
    if (t.x() < 0.5) continue;
    a.push_back((m.x() - t.x()) / std::sqrt(t.x()));
    b.push_back((m.y() - t.y()) / std::sqrt(t.x()));
    d.push_back(normalizeAngle(m.z() - t.z()) / std::sqrt(t.x()));
  }
  ASSERT_GT(a.size(), 4000u);
  // 5000 samples: the sample deviation is within 3 % of the true one at 3 sigma.
  EXPECT_NEAR(deviation(a), noise.translation, 0.03 * noise.translation);
  EXPECT_NEAR(deviation(b), noise.lateral, 0.03 * noise.lateral);
  EXPECT_NEAR(deviation(d), noise.rotation_per_metre, 0.03 * noise.rotation_per_metre);

  std::vector<PoseSample> spin;
  for (int k = 0; k < 5000; ++k)
    spin.push_back({static_cast<double>(k), makePlanarTransform(1.0, 2.0, 0.5 * k)});
  const std::vector<Transform> spun = integrateOdometry(spin, noise, random);
  std::vector<double> c;
  for (std::size_t k = 1; k < spin.size(); ++k) {
    const Eigen::Vector3d m = toPlanarVector(spun[k - 1].inverse() * spun[k]);
    EXPECT_NEAR(m.head<2>().norm(), 0.0, 1e-12) << "no motion, no translation noise";
    c.push_back(normalizeAngle(m.z() - 0.5) / std::sqrt(0.5));
  }
  EXPECT_NEAR(deviation(c), noise.rotation, 0.03 * noise.rotation);
}

TEST(IntegrateOdometry, DriftAfterADistanceDoesNotDependOnTheFrameRate) {
  // 100 m straight, 400 runs at 1 Hz and at 10 Hz: the final length and heading errors have
  // the deviations a sqrt(100 m) and d sqrt(100 m) at both rates.
  const OdometryNoise noise;
  for (const double rate : {1.0, 10.0}) {
    MotionOptions options;
    options.rate_hz = rate;
    const std::vector<PoseSample> truth = samplePath({{0, 0}, {100, 0}}, options);
    std::vector<double> length, heading;
    for (std::uint64_t run = 0; run < 400; ++run) {
      Random random(99, run);
      const Transform end = integrateOdometry(truth, noise, random).back();
      // Along the drifting heading the length error is the distance's, to first order.
      length.push_back(end.translation().head<2>().norm() - 100.0);
      heading.push_back(yawOf(end));
    }
    // 400 runs: within 15 % at about 3 sigma.
    EXPECT_NEAR(deviation(length), noise.translation * 10.0, 0.15 * noise.translation * 10.0)
        << rate << " Hz";
    EXPECT_NEAR(deviation(heading), noise.rotation_per_metre * 10.0,
                0.15 * noise.rotation_per_metre * 10.0)
        << rate << " Hz";
  }
}

}  // namespace
}  // namespace engram::sim
