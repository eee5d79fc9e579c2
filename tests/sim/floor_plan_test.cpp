// The floor-plan format: walls, doors as gaps, sessions, errors with their line, and the
// built-in plan's consistency (every session leg runs through corridors, never through a wall).
#include "engram/sim/floor_plan.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <sstream>

#include "engram/core/errors.hpp"

namespace engram::sim {
namespace {

FloorPlan parse(const std::string& text) {
  std::istringstream input(text);
  return parseFloorPlan(input, "test.plan");
}

TEST(FloorPlan, DoorsCutWallsIntoSegmentsThatKeepTheirPositionAlongTheWall) {
  const FloorPlan plan = parse(
      "height 3   # metres\n"
      "wall 0 0 10 0 door 2 1 door 6 1.5\n"
      "\n"
      "wall 10 0 10 5\n"
      "session 1 1 9 1 9 4\n");
  EXPECT_DOUBLE_EQ(plan.height, 3.0);
  EXPECT_EQ(plan.wall_count, 2);
  ASSERT_EQ(plan.walls.size(), 4u);  // [0, 2], [3, 6], [7.5, 10] and the second wall
  EXPECT_TRUE(plan.walls[1].a.isApprox(Eigen::Vector2d(3, 0)));
  EXPECT_TRUE(plan.walls[1].b.isApprox(Eigen::Vector2d(6, 0)));
  EXPECT_DOUBLE_EQ(plan.walls[1].u0, 3.0);
  EXPECT_DOUBLE_EQ(plan.walls[2].u0, 7.5);
  EXPECT_EQ(plan.walls[2].wall, 0);
  EXPECT_EQ(plan.walls[3].wall, 1);
  EXPECT_EQ(plan.walls[3].line, 4);
  ASSERT_EQ(plan.sessions.size(), 1u);
  EXPECT_EQ(plan.sessions[0].size(), 3u);
  EXPECT_TRUE(plan.bounds().max().isApprox(Eigen::Vector2d(10, 5)));
}

TEST(FloorPlan, BadStatementsAreRefusedWithTheirLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"wall 0 0 1 0\nroof 3\n", "unknown statement 'roof'"},
      {"wall 0 0 1 nan\n", "not a finite number"},
      {"wall 0 0 1\n", "missing wall y2"},
      {"wall 0 0 0 0\n", "zero length"},
      {"wall 0 0 4 0 door 3.5 1\n", "the door must lie on its wall"},
      {"wall 0 0 4 0 door 1 1 door 1.5 1\n", "overlap"},
      {"wall 0 0 4 0 window 1 1\n", "expected 'door OFFSET WIDTH'"},
      {"wall 0 0 4 0\nheight -1\n", "ceiling height must be > 0"},
      {"wall 0 0 4 0\nsession 1 1\n", "at least two waypoints"},
      {"wall 0 0 4 0\nsession 1 2 1 2 9 2\n", "waypoints 1 and 2 coincide"},
  };
  for (const auto& [text, message] : cases) {
    try {
      parse("# a comment\n" + text);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ParseError& error) {
      EXPECT_NE(std::string(error.what()).find(message), std::string::npos) << error.what();
      EXPECT_NE(std::string(error.what()).find("test.plan"), std::string::npos) << error.what();
      // The bad statement is the last line of `text`, after the comment line.
      const auto line = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
      EXPECT_EQ(error.line(), line) << error.what();
    }
  }
  EXPECT_THROW(parse("# nothing\n"), ParseError);
  EXPECT_THROW(readFloorPlan("/nonexistent/plan.txt"), IoError);
}

double crossProduct(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return p.x() * q.y() - p.y() * q.x();
}

bool segmentsCross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d) {
  const double d1 = crossProduct(b - a, c - a);
  const double d2 = crossProduct(b - a, d - a);
  const double d3 = crossProduct(d - c, a - c);
  const double d4 = crossProduct(d - c, b - c);
  return d1 * d2 < 0.0 && d3 * d4 < 0.0;
}

TEST(DefaultFloorPlan, IsAboutTheLabFloorAndItsSessionsNeverCrossAWall) {
  const FloorPlan plan = defaultFloorPlan();
  const Eigen::AlignedBox2d box = plan.bounds();
  EXPECT_NEAR(box.sizes().x(), 60.0, 1e-9);
  EXPECT_NEAR(box.sizes().y(), 40.0, 1e-9);
  ASSERT_EQ(plan.sessions.size(), 5u);
  double length = 0.0;
  for (std::size_t s = 0; s < plan.sessions.size(); ++s) {
    const auto& path = plan.sessions[s];
    for (std::size_t k = 0; k + 1 < path.size(); ++k) {
      length += (path[k + 1] - path[k]).norm();
      for (const WallSegment& wall : plan.walls) {
        EXPECT_FALSE(segmentsCross(path[k], path[k + 1], wall.a, wall.b))
            << "session " << s << " leg " << k << " crosses the wall of line " << wall.line;
      }
    }
    // Each session starts somewhere else.
    for (std::size_t t = 0; t < s; ++t)
      EXPECT_GT((plan.sessions[t][0] - path[0]).norm(), 1.0) << s << " " << t;
  }
  std::printf("built-in plan: %zu wall segments, 5 sessions, %.0f m of path\n", plan.walls.size(),
              length);
  EXPECT_GT(length, 500.0);
}

}  // namespace
}  // namespace engram::sim
