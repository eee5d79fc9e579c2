// Ray casting against the plan: exact distances in a known room, doors letting rays through,
// the grid walk agreeing with a brute-force search, and the simulated laser.
#include "engram/sim/ray_caster.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

namespace engram::sim {
namespace {

FloorPlan room() {
  // A 10 m x 6 m room with a 1 m door in its east wall, from y = 2 to 3, and a far wall at x = 14.
  std::istringstream input(
      "wall 0 0 10 0\n"
      "wall 10 0 10 6 door 2 1\n"
      "wall 10 6 0 6\n"
      "wall 0 6 0 0\n"
      "wall 14 -5 14 10\n");
  return parseFloorPlan(input, "room");
}

TEST(WallRayCaster, GivesExactDistancesAndTextureCoordinates) {
  const WallRayCaster caster(room(), 0.7);
  const Eigen::Vector2d origin(4.0, 1.0);
  const auto east = caster.cast(origin, Eigen::Vector2d(1, 0), 100.0);
  ASSERT_TRUE(east);
  EXPECT_NEAR(east->distance, 6.0, 1e-12);
  EXPECT_NEAR(east->u, 1.0, 1e-12) << "1 m along the east wall from its start (10, 0)";
  const auto north = caster.cast(origin, Eigen::Vector2d(0, 1), 100.0);
  ASSERT_TRUE(north);
  EXPECT_NEAR(north->distance, 5.0, 1e-12);
  EXPECT_NEAR(north->u, 6.0, 1e-12) << "the north wall runs from (10, 6) to (0, 6)";
  const Eigen::Vector2d diagonal = Eigen::Vector2d(1, 1).normalized();
  const auto corner = caster.cast(Eigen::Vector2d(1, 1), diagonal, 100.0);
  ASSERT_TRUE(corner);
  EXPECT_NEAR(corner->distance, 5.0 * std::sqrt(2.0), 1e-9);
  // Through the door to the far wall; nothing within a short range.
  const auto through = caster.cast(Eigen::Vector2d(4.0, 2.5), Eigen::Vector2d(1, 0), 100.0);
  ASSERT_TRUE(through);
  EXPECT_NEAR(through->distance, 10.0, 1e-12);
  EXPECT_FALSE(caster.cast(Eigen::Vector2d(4.0, 2.5), Eigen::Vector2d(1, 0), 9.5));
}

TEST(WallRayCaster, RaysAimedAtCornersNeverSlipBetweenTheWalls) {
  // A closed room: every ray from inside must hit a wall, also when it is aimed exactly at a
  // corner, where two segments end and rounding could put the crossing just off both.
  std::istringstream input("wall 0 0 10 0\nwall 10 0 10 6\nwall 10 6 0 6\nwall 0 6 0 0\n");
  const WallRayCaster caster(parseFloorPlan(input, "closed room"));
  std::mt19937 random(11);
  std::uniform_real_distribution<double> x(0.1, 9.9), y(0.1, 5.9);
  const Eigen::Vector2d corners[] = {{0, 0}, {10, 0}, {10, 6}, {0, 6}};
  int escaped = 0;
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector2d origin(x(random), y(random));
    const Eigen::Vector2d corner = corners[k % 4];
    const auto hit = caster.cast(origin, (corner - origin).normalized(), 100.0);
    if (!hit) {
      ++escaped;
      continue;
    }
    EXPECT_NEAR(hit->distance, (corner - origin).norm(), 1e-9);
  }
  EXPECT_EQ(escaped, 0);
}

TEST(WallRayCaster, AgreesWithABruteForceSearchOnTheBuiltInPlan) {
  const FloorPlan plan = defaultFloorPlan();
  const WallRayCaster caster(plan);
  std::mt19937 random(3);
  std::uniform_real_distribution<double> x(1.0, 59.0), y(1.0, 39.0), angle(-M_PI, M_PI);
  int hits = 0;
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Vector2d origin(x(random), y(random));
    const double a = angle(random);
    const Eigen::Vector2d direction(std::cos(a), std::sin(a));
    double best = std::numeric_limits<double>::infinity();
    for (const WallSegment& wall : plan.walls) {
      const Eigen::Vector2d e = wall.b - wall.a;
      const double denominator = direction.x() * e.y() - direction.y() * e.x();
      if (std::abs(denominator) < 1e-12) continue;
      const Eigen::Vector2d ao = wall.a - origin;
      const double t = (ao.x() * e.y() - ao.y() * e.x()) / denominator;
      const double s = (ao.x() * direction.y() - ao.y() * direction.x()) / denominator;
      if (t >= 0.0 && s >= 0.0 && s <= 1.0) best = std::min(best, t);
    }
    const auto hit = caster.cast(origin, direction, 30.0);
    if (best > 30.0) {
      EXPECT_FALSE(hit) << k;
    } else {
      ASSERT_TRUE(hit) << k;
      EXPECT_NEAR(hit->distance, best, 1e-9) << k;
      ++hits;
    }
  }
  EXPECT_GT(hits, 2500);
}

TEST(RenderLaser, SeesTheRoomAsItIsAndNothingBeyondItsRange) {
  const WallRayCaster caster(room());
  LaserModel model;  // URG-04LX: 240 degrees, 683 beams, 5.6 m
  const Transform pose = makePlanarTransform(4.0, 1.0, M_PI / 2.0);  // facing north (+y)
  const LaserScan scan = renderLaser(caster, pose, model, nullptr);
  ASSERT_EQ(scan.ranges.size(), 683u);
  EXPECT_FALSE(scan.validate().has_value()) << *scan.validate();
  // The middle beam looks north: the wall 5 m away.
  EXPECT_NEAR(scan.ranges[341], 5.0F, 1e-5F);
  // Every valid return lies on a wall: its point in the world is on the room's boundary.
  int valid = 0;
  for (const Eigen::Vector3d& p : scan.toRobotFrame()) {
    const Eigen::Vector3d w = pose * p;
    const double to_wall =
        std::min({std::abs(w.x()), std::abs(w.x() - 10.0), std::abs(w.y()), std::abs(w.y() - 6.0)});
    EXPECT_LT(to_wall, 1e-4) << w.transpose();
    ++valid;
  }
  // Beams towards the east wall's far end (beyond 5.6 m) return nothing.
  EXPECT_LT(valid, 683);
  EXPECT_GT(valid, 400);
}

TEST(RenderLaser, RangeNoiseHasTheConfiguredDeviation) {
  const WallRayCaster caster(room());
  LaserModel model;
  model.range_noise = 0.01;
  Random random(5);
  const Transform pose = makePlanarTransform(4.0, 3.0, 0.0);
  const LaserScan exact = renderLaser(caster, pose, LaserModel{}, nullptr);
  double sum = 0.0, squares = 0.0;
  int count = 0;
  for (int repeat = 0; repeat < 20; ++repeat) {
    const LaserScan noisy = renderLaser(caster, pose, model, &random);
    for (std::size_t k = 0; k < exact.ranges.size(); ++k) {
      if (exact.ranges[k] <= 0.0F || noisy.ranges[k] <= 0.0F) continue;
      const double error = noisy.ranges[k] - exact.ranges[k];
      sum += error;
      squares += error * error;
      ++count;
    }
  }
  const double mean = sum / count;
  const double deviation = std::sqrt(squares / count - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.001);
  EXPECT_NEAR(deviation, 0.01, 0.0005);
}

}  // namespace
}  // namespace engram::sim
