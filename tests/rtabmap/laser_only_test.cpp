// Laser-only mapping through Rtabmap::process (issue 9): frames with a laser scan and wheel
// odometry but no image, neighbour links refined by scan registration and loops closed by
// proximity loop closures, on a simulated corridor loop driven twice.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "engram/core/errors.hpp"
#include "engram/rtabmap.hpp"
#include "engram/sim/floor_plan.hpp"
#include "engram/sim/random.hpp"
#include "engram/sim/ray_caster.hpp"
#include "engram/sim/trajectory.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "test_data.hpp"

namespace engram {
namespace {

// A ring corridor 3 m wide around a 10 m x 4 m block, with alcoves and pillars that make every
// stretch of it different (a corridor that looks the same everywhere leaves the slide along it
// to the odometry, which is not what this test is about).
constexpr const char* kPlan = R"(
wall 0 0 16 0
wall 16 0 16 10
wall 16 10 0 10
wall 0 10 0 0
wall 3 3 13 3
wall 13 3 13 7
wall 13 7 3 7
wall 3 7 3 3
wall 5 0 5 0.6
wall 5 0.6 5.8 0.6
wall 11 0 11.4 0.9
wall 16 5 15.2 5
wall 15.2 5 15.2 5.6
wall 9 10 9 9.4
wall 9 9.4 8 9.4
wall 0 6 0.7 6.5
wall 7 3 7.5 2.4
wall 13 5 13.6 5.3
session 1.5 1.5 14.5 1.5 14.5 8.5 1.5 8.5 1.5 1.5 14.5 1.5 14.5 8.5 1.5 8.5 1.5 2.5
)";

struct LaserRun {
  std::vector<sim::PoseSample> truth;
  std::vector<Transform> odometry;
  std::vector<LaserScan> scans;
};

// Two laps at 0.8 m/s, a frame every 0.4 m, with wheel odometry whose heading drifts by about
// 0.09 rad per 10 m (several times the simulator's default) and a 270-degree laser.
LaserRun driveTwoLaps() {
  std::istringstream text(kPlan);
  const sim::FloorPlan plan = sim::parseFloorPlan(text, "laser_only_test plan");
  const sim::WallRayCaster caster(plan, 1.0);
  sim::MotionOptions motion;
  motion.rate_hz = 2.0;
  LaserRun run;
  run.truth = sim::samplePath(plan.sessions.front(), motion);
  sim::OdometryNoise noise;
  noise.rotation = 0.05;
  noise.rotation_per_metre = 0.03;
  sim::Random odometry_random(7, 1);
  run.odometry = sim::integrateOdometry(run.truth, noise, odometry_random);
  sim::LaserModel laser;
  laser.field_of_view = 1.5 * M_PI;
  laser.beams = 541;
  laser.range_max = 10.0;
  laser.range_noise = 0.01;
  sim::Random laser_random(7, 2);
  for (const sim::PoseSample& sample : run.truth)
    run.scans.push_back(sim::renderLaser(caster, sample.T_world_robot, laser, &laser_random));
  return run;
}

SensorData laserFrame(const LaserRun& run, std::size_t k) {
  SensorData frame;
  frame.id = static_cast<std::int64_t>(k) + 1;
  frame.stamp = run.truth[k].stamp;
  frame.scan = run.scans[k];
  frame.odometry = Odometry{};
  frame.odometry->T_odom_robot = run.odometry[k];
  // The increment's error at 0.4 m per frame, as the noise above makes it (about 3 cm, 2 deg).
  frame.odometry->covariance = Matrix6d::Identity() * 1e-6;
  frame.odometry->covariance(0, 0) = frame.odometry->covariance(1, 1) = 0.03 * 0.03;
  frame.odometry->covariance(5, 5) = 0.035 * 0.035;
  return frame;
}

RtabmapOptions laserOptions(bool proximity, bool refinement) {
  RtabmapOptions options;
  options.registration.planar = true;
  options.local_map.proximity_loop_closures = proximity;
  options.local_map.icp_odometry_refinement = refinement;
  return options;
}

double yawOf(const Transform& transform) {
  return std::atan2(transform.linear()(1, 0), transform.linear()(0, 0));
}

// The robot's pose relative to the first frame, estimated and true: what drifted since the start.
struct EndError {
  double translation = 0.0;
  double rotation = 0.0;
};

EndError endError(const Transform& first_estimate, const Transform& last_estimate,
                  const LaserRun& run) {
  const Transform estimated = first_estimate.inverse() * last_estimate;
  const Transform truth =
      run.truth.front().T_world_robot.inverse() * run.truth.back().T_world_robot;
  const Transform error = truth.inverse() * estimated;
  return {error.translation().norm(), std::abs(yawOf(error))};
}

TEST(LaserOnly, ProximityLoopClosuresCloseTheLoopsOfTheWheelOdometry) {
  const LaserRun run = driveTwoLaps();
  ASSERT_GT(run.truth.size(), 150U);
  const EndError wheel = endError(run.odometry.front(), run.odometry.back(), run);
  // The test is meaningful only when the wheels alone end far off.
  ASSERT_GT(wheel.translation, 0.5) << "the odometry drift is too small to show anything";

  testing::TemporaryDirectory folder;
  RtabmapOptions options = laserOptions(true, true);
  options.storage.database_path = folder.file("laser.db");
  std::vector<Link> proximity;
  std::size_t refined = 0;
  Transform first = Transform::Identity(), last = Transform::Identity();
  {
    Rtabmap rtabmap(options);
    for (std::size_t k = 0; k < run.truth.size(); ++k) {
      const ProcessResult result = rtabmap.process(laserFrame(run, k));
      ASSERT_TRUE(result.pose.has_value()) << "frame " << k;
      EXPECT_EQ(result.words, 0U);
      EXPECT_TRUE(result.bad_signature) << "a laser-only node has no words to recognise";
      refined += result.odometry_refined;
      for (const Link& link : result.loop_closures) {
        EXPECT_EQ(link.kind, LinkKind::kProximityLoopClosure);
        proximity.push_back(link);
      }
      if (k == 0) first = *result.pose;
      last = *result.pose;
    }
    // The local map through the API: every node, each neighbour and loop closure once, the
    // poses the frames were given.
    const PoseGraph graph = rtabmap.localMap();
    EXPECT_EQ(graph.dimension, GraphDimension::k2D);
    ASSERT_EQ(graph.poses.size(), run.truth.size());
    EXPECT_EQ(graph.links.size(), run.truth.size() - 1 + proximity.size());
    EXPECT_TRUE(graph.poses.rbegin()->second.isApprox(last, 1e-9));
  }
  EXPECT_GT(refined, run.truth.size() * 9 / 10) << "most neighbour links are scan registrations";
  ASSERT_GE(proximity.size(), 5U) << "the second lap revisits the whole ring";
  // Node k is frame k (every frame moved): each proximity loop closure against the truth,
  // within the uncertainty it states (a corridor constrains the slide along it weakly, and the
  // link says so), and most of them to the centimetre.
  std::vector<double> errors;
  for (const Link& link : proximity) {
    const Transform truth =
        run.truth[link.from - 1].T_world_robot.inverse() * run.truth[link.to - 1].T_world_robot;
    const Transform error = truth.inverse() * link.transform;
    const Eigen::Vector3d planar(error.translation().x(), error.translation().y(), yawOf(error));
    Eigen::Matrix3d information;
    const int index[3] = {0, 1, 5};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) information(r, c) = link.information(index[r], index[c]);
    }
    EXPECT_LT(planar.dot(information * planar), 16.27)
        << link.from << " -> " << link.to << ": error " << planar.transpose();
    EXPECT_LT(std::abs(yawOf(error)), 0.01) << link.from << " -> " << link.to;
    errors.push_back(error.translation().norm());
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.01) << "median translation error of the loop closures";
  const EndError mapped = endError(first, last, run);
  EXPECT_LT(mapped.translation, 0.15) << "wheels: " << wheel.translation << " m";
  EXPECT_LT(mapped.translation, wheel.translation / 4.0);
  EXPECT_LT(mapped.rotation, 0.03) << "wheels: " << wheel.rotation << " rad";

  // The database holds them, and a reopened map keeps them.
  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  const storage::SqliteStorage stored(options.storage.database_path, read_only);
  std::size_t stored_proximity = 0;
  for (const Link& link : proximity) {
    for (const Link& saved : stored.loadLinks(link.from)) {
      if (saved.to == link.to && saved.kind == LinkKind::kProximityLoopClosure) ++stored_proximity;
    }
  }
  EXPECT_EQ(stored_proximity, proximity.size());
}

TEST(LaserOnly, WithoutProximityTheMapFollowsTheRegisteredOdometry) {
  const LaserRun run = driveTwoLaps();
  Rtabmap rtabmap(laserOptions(false, true));
  Transform first = Transform::Identity(), last = Transform::Identity();
  for (std::size_t k = 0; k < run.truth.size(); ++k) {
    const ProcessResult result = rtabmap.process(laserFrame(run, k));
    EXPECT_TRUE(result.loop_closures.empty()) << "frame " << k;
    EXPECT_TRUE(result.proximity_loop_closures.empty());
    if (k == 0) first = *result.pose;
    last = *result.pose;
  }
  // Registration alone beats the wheels, but without loop closures it still drifts.
  const EndError wheel = endError(run.odometry.front(), run.odometry.back(), run);
  const EndError registered = endError(first, last, run);
  EXPECT_LT(registered.rotation, wheel.rotation);
}

TEST(LaserOnly, WithoutScanMatchingThePosesAreTheWheelOdometry) {
  const LaserRun run = driveTwoLaps();
  Rtabmap rtabmap(laserOptions(false, false));
  Transform first = Transform::Identity();
  for (std::size_t k = 0; k < 40; ++k) {
    const ProcessResult result = rtabmap.process(laserFrame(run, k));
    ASSERT_TRUE(result.pose.has_value());
    EXPECT_FALSE(result.odometry_refined);
    if (k == 0) first = *result.pose;
    const Transform expected = run.odometry.front().inverse() * run.odometry[k];
    EXPECT_TRUE((first.inverse() * *result.pose).isApprox(expected, 1e-9)) << "frame " << k;
  }
}

// The planar error of a loop closure against the truth (node k is frame k).
double linkError(const Link& link, const LaserRun& run, double* rotation) {
  const Transform truth =
      run.truth[link.from - 1].T_world_robot.inverse() * run.truth[link.to - 1].T_world_robot;
  const Transform error = truth.inverse() * link.transform;
  *rotation = std::abs(yawOf(error));
  return error.translation().norm();
}

TEST(LaserOnly, ScanLoopClosuresJoinASecondSessionStartedAtAnUnknownPlace) {
  // Lap 1 is a session; lap 2 another, its odometry reset to the identity where it starts (a
  // robot switched on again at a place it does not know), so nothing but the scans relates
  // the two. The search over the first session's submaps at every heading finds the place,
  // and the consensus of the session join accepts it.
  const LaserRun run = driveTwoLaps();
  const std::size_t half = run.truth.size() / 2;
  RtabmapOptions options = laserOptions(true, true);
  options.local_map.scan_loop_closures = true;
  Rtabmap rtabmap(options);
  std::vector<Link> across;
  std::size_t scan_loop_closures = 0;
  Transform restart = Transform::Identity();
  for (std::size_t k = 0; k < run.truth.size(); ++k) {
    SensorData frame = laserFrame(run, k);
    if (k == half) {
      rtabmap.startNewSession();
      restart = run.odometry[k].inverse();
    }
    if (k >= half) frame.odometry->T_odom_robot = restart * run.odometry[k];
    const ProcessResult result = rtabmap.process(frame);
    scan_loop_closures += result.scan_loop_closures.size();
    for (const Link& link : result.loop_closures) {
      if (link.to <= static_cast<NodeId>(half) && link.from > static_cast<NodeId>(half))
        across.push_back(link);
    }
  }
  ASSERT_GE(across.size(), 3U) << "the join needs 3 consistent loop closures";
  EXPECT_GE(scan_loop_closures, 1U);
  for (const Link& link : across) {
    double rotation = 0.0;
    const double translation = linkError(link, run, &rotation);
    EXPECT_LT(translation, 0.1) << link.from << " -> " << link.to;
    EXPECT_LT(rotation, 0.02) << link.from << " -> " << link.to;
  }
  // One map now: the local map holds both sessions.
  const PoseGraph graph = rtabmap.localMap();
  EXPECT_TRUE(graph.poses.count(1)) << "the first session's first node";
  EXPECT_TRUE(graph.poses.count(static_cast<NodeId>(run.truth.size())));
}

TEST(LaserOnly, AFrameWithAScanButNoOdometryIsRefused) {
  const LaserRun run = driveTwoLaps();
  Rtabmap rtabmap(laserOptions(true, true));
  SensorData frame = laserFrame(run, 0);
  frame.odometry.reset();
  try {
    rtabmap.process(frame);
    FAIL() << "a frame without image nor odometry was accepted";
  } catch (const DataError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("frame 1"), std::string::npos) << message;
    EXPECT_NE(message.find("odometry"), std::string::npos) << message;
  }
  EXPECT_EQ(rtabmap.framesProcessed(), 0U);
}

}  // namespace
}  // namespace engram
