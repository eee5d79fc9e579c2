#include "engram/maps/occupancy_grid_builder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"

namespace engram::maps {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Walls of the square room run through the centres of cell columns/rows 40 and -41 of the
// default 5 cm grid (x = +-2.025 m), so that no beam end lies on a cell border.
constexpr double kWall = 2.025;
constexpr std::int64_t kWallHigh = 40;
constexpr std::int64_t kWallLow = -41;

/// World cell keys (column, row) at the default resolution.
using Cell = std::pair<std::int64_t, std::int64_t>;

/// Range from (x, y) along world direction `angle` to the walls x = +-kWall, y = +-kWall (the
/// position is inside the room).
double rangeToWalls(double x, double y, double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  double range = std::numeric_limits<double>::infinity();
  if (c > 1e-12) range = std::min(range, (kWall - x) / c);
  if (c < -1e-12) range = std::min(range, (-kWall - x) / c);
  if (s > 1e-12) range = std::min(range, (kWall - y) / s);
  if (s < -1e-12) range = std::min(range, (-kWall - y) / s);
  return range;
}

/// A full-circle scan of `beams` beams of a laser at world pose T_world_robot * T_robot_laser
/// (planar) inside the room, computed analytically.
LaserScan roomScan(const Transform& T_world_robot, const Transform& T_robot_laser,
                   int beams = 1440) {
  LaserScan scan;
  scan.T_robot_laser = T_robot_laser;
  scan.angle_min = static_cast<float>(-kPi);
  scan.angle_increment = static_cast<float>(2.0 * kPi / beams);
  scan.range_min = 0.02F;
  scan.range_max = 30.0F;
  const Transform T_world_laser = T_world_robot * T_robot_laser;
  const double yaw = yawOf(T_world_laser);
  for (int i = 0; i < beams; ++i) {
    // The angle the builder will use: computed in float like LaserScan::toPoints().
    const float angle = scan.angle_min + static_cast<float>(i) * scan.angle_increment;
    scan.ranges.push_back(static_cast<float>(rangeToWalls(
        T_world_laser.translation().x(), T_world_laser.translation().y(), yaw + angle)));
  }
  return scan;
}

/// The grid value of the cell with world key (column, row).
int valueAt(const io::OccupancyGrid& grid, Cell cell) {
  const auto first_col = static_cast<std::int64_t>(std::lround(grid.origin_x / grid.resolution));
  const auto first_row = static_cast<std::int64_t>(std::lround(grid.origin_y / grid.resolution));
  const std::int64_t col = cell.first - first_col;
  const std::int64_t row = cell.second - first_row;
  if (col < 0 || row < 0 || col >= grid.cells.cols || row >= grid.cells.rows) return -2;
  return grid.cells.at<std::int8_t>(static_cast<int>(row), static_cast<int>(col));
}

/// The value of the cell containing world point (x, y), found from the origin and resolution.
int valueAtPoint(const io::OccupancyGrid& grid, double x, double y) {
  const int col = static_cast<int>(std::floor((x - grid.origin_x) / grid.resolution));
  const int row = static_cast<int>(std::floor((y - grid.origin_y) / grid.resolution));
  if (col < 0 || row < 0 || col >= grid.cells.cols || row >= grid.cells.rows) return -2;
  return grid.cells.at<std::int8_t>(row, col);
}

/// World keys of every cell above `threshold`.
std::set<Cell> cellsAbove(const io::OccupancyGrid& grid, int threshold) {
  const auto first_col = static_cast<std::int64_t>(std::lround(grid.origin_x / grid.resolution));
  const auto first_row = static_cast<std::int64_t>(std::lround(grid.origin_y / grid.resolution));
  std::set<Cell> cells;
  for (int row = 0; row < grid.cells.rows; ++row) {
    for (int col = 0; col < grid.cells.cols; ++col) {
      if (grid.cells.at<std::int8_t>(row, col) > threshold) {
        cells.emplace(first_col + col, first_row + row);
      }
    }
  }
  return cells;
}

/// The wall cells of the room, corners excepted (a corner cell is only a sliver of wall, which
/// a sparse scan may miss).
std::set<Cell> wallCellsWithoutCorners() {
  std::set<Cell> cells;
  for (std::int64_t k = kWallLow + 1; k < kWallHigh; ++k) {
    cells.emplace(kWallHigh, k);
    cells.emplace(kWallLow, k);
    cells.emplace(k, kWallHigh);
    cells.emplace(k, kWallLow);
  }
  return cells;
}

bool isCorner(Cell cell) {
  return (cell.first == kWallHigh || cell.first == kWallLow) &&
         (cell.second == kWallHigh || cell.second == kWallLow);
}

/// A scan of one beam along the laser's x axis.
LaserScan oneBeam(float range) {
  LaserScan scan;
  scan.ranges = {range};
  scan.angle_min = 0.0F;
  scan.angle_increment = 0.01F;
  scan.range_min = 0.1F;
  scan.range_max = 10.0F;
  return scan;
}

template <typename Exception>
void expectThrowWith(const std::function<void()>& call, const std::vector<std::string>& parts) {
  try {
    call();
    ADD_FAILURE() << "no exception";
  } catch (const Exception& error) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(error.what()).find(part), std::string::npos)
          << "'" << part << "' not in: " << error.what();
    }
  }
}

/// Five poses inside the room, none near a wall.
std::vector<Transform> roomPoses() {
  return {makePlanarTransform(0.0, 0.0, 0.0), makePlanarTransform(0.5, 0.3, 0.4),
          makePlanarTransform(-0.6, 0.5, -1.0), makePlanarTransform(0.4, -0.7, 2.0),
          makePlanarTransform(-0.5, -0.5, 3.0)};
}

TEST(OccupancyGridBuilder, RoomWallsAreOccupiedInsideFreeOutsideUnknown) {
  std::vector<LaserScan> laser_scans;
  for (const Transform& pose : roomPoses()) {
    laser_scans.push_back(roomScan(pose, Transform::Identity()));
  }
  std::vector<PlacedScan> scans;
  for (std::size_t i = 0; i < laser_scans.size(); ++i) {
    scans.push_back({roomPoses()[i], &laser_scans[i]});
  }
  const io::OccupancyGrid grid = buildOccupancyGrid(scans);
  ASSERT_EQ(grid.cells.type(), CV_8SC1);

  for (const Cell& cell : wallCellsWithoutCorners()) {
    EXPECT_GT(valueAt(grid, cell), 65) << "wall cell " << cell.first << ", " << cell.second;
  }
  // Every cell strictly inside is crossed by every one of the five scans: 0.4 five times.
  for (std::int64_t col = kWallLow + 1; col < kWallHigh; ++col) {
    for (std::int64_t row = kWallLow + 1; row < kWallHigh; ++row) {
      const int value = valueAt(grid, {col, row});
      EXPECT_GE(value, 0) << "interior cell " << col << ", " << row;
      EXPECT_LT(value, 20) << "interior cell " << col << ", " << row;
    }
  }
  // Beyond the walls nothing is seen; the margin (0.5 m = 10 cells) is there and unknown.
  for (std::int64_t k = kWallLow - 10; k <= kWallHigh + 10; ++k) {
    for (std::int64_t outside = 1; outside <= 10; ++outside) {
      EXPECT_EQ(valueAt(grid, {kWallHigh + outside, k}), -1);
      EXPECT_EQ(valueAt(grid, {kWallLow - outside, k}), -1);
      EXPECT_EQ(valueAt(grid, {k, kWallHigh + outside}), -1);
      EXPECT_EQ(valueAt(grid, {k, kWallLow - outside}), -1);
    }
  }
  EXPECT_EQ(grid.cells.cols, kWallHigh - kWallLow + 1 + 20);
  EXPECT_EQ(grid.cells.rows, kWallHigh - kWallLow + 1 + 20);
}

TEST(OccupancyGridBuilder, RepeatedObservationsSaturateAtTheClamps) {
  const Transform pose = makePlanarTransform(0.1, -0.2, 0.5);
  const LaserScan scan = roomScan(pose, Transform::Identity());
  const std::vector<PlacedScan> scans(12, PlacedScan{pose, &scan});
  const io::OccupancyGrid grid = buildOccupancyGrid(scans);
  EXPECT_EQ(valueAt(grid, {kWallHigh, 5}), 97);
  EXPECT_EQ(valueAt(grid, {kWallLow, -3}), 97);
  EXPECT_EQ(valueAt(grid, {0, 0}), 12);
  EXPECT_EQ(valueAt(grid, {-30, 20}), 12);
}

TEST(OccupancyGridBuilder, BeamEndCellIsOccupiedAndCrossedCellsFree) {
  // One beam from (0, 0) along x ending at x = 1.025, the centre of cell 20.
  const LaserScan scan = oneBeam(1.025F);
  const io::OccupancyGrid grid = buildOccupancyGrid({{Transform::Identity(), &scan}});
  for (std::int64_t col = 0; col < 20; ++col) EXPECT_EQ(valueAt(grid, {col, 0}), 40) << col;
  EXPECT_EQ(valueAt(grid, {20, 0}), 70);
  EXPECT_EQ(valueAt(grid, {21, 0}), -1);
  EXPECT_EQ(valueAt(grid, {-1, 0}), -1);
  EXPECT_EQ(valueAt(grid, {5, 1}), -1);
  EXPECT_EQ(valueAt(grid, {5, -1}), -1);
  // Cells 0..20 plus 10 cells of margin on each side.
  EXPECT_EQ(grid.cells.cols, 41);
  EXPECT_EQ(grid.cells.rows, 21);
}

TEST(OccupancyGridBuilder, EachCellIsUpdatedOncePerScanAndAHitWins) {
  // Two beams along x in one scan: the long one crosses the short one's end cell (10).
  LaserScan scan;
  scan.points = {Eigen::Vector2f(0.525F, 0.0F), Eigen::Vector2f(1.025F, 0.0F)};
  const io::OccupancyGrid grid = buildOccupancyGrid({{Transform::Identity(), &scan}});
  EXPECT_EQ(valueAt(grid, {10, 0}), 70);
  EXPECT_EQ(valueAt(grid, {20, 0}), 70);
  // Crossed by both beams, but one miss only (0.4, not 0.4 twice = 31).
  for (std::int64_t col : {0, 3, 9, 11, 19}) EXPECT_EQ(valueAt(grid, {col, 0}), 40) << col;
}

TEST(OccupancyGridBuilder, OriginAndResolutionLocateAKnownWorldPoint) {
  // Robot at (10.33, -4.27) facing +y; the beam along the laser's x axis ends at
  // (10.33, -2.77). At 0.1 m: x in cell 103, y from cell -43 to cell -28.
  const Transform pose = makePlanarTransform(10.33, -4.27, kPi / 2.0);
  const LaserScan scan = oneBeam(1.5F);
  OccupancyGridOptions options;
  options.resolution = 0.1;
  options.margin = 0.25;
  const io::OccupancyGrid grid = buildOccupancyGrid({{pose, &scan}}, options);
  EXPECT_DOUBLE_EQ(grid.resolution, 0.1);
  EXPECT_EQ(grid.origin_yaw, 0.0);
  EXPECT_EQ(valueAtPoint(grid, 10.33, -2.77), 70);
  EXPECT_EQ(valueAtPoint(grid, 10.33, -3.5), 40);
  EXPECT_EQ(valueAtPoint(grid, 10.33, -4.25), 40);
  EXPECT_EQ(valueAtPoint(grid, 10.33, -2.65), -1);
  EXPECT_EQ(valueAtPoint(grid, 10.23, -3.5), -1);
  // The origin is a whole number of cells, and 0.25 m rounds up to 3 cells of margin.
  EXPECT_NEAR(grid.origin_x, 10.0, 1e-9);
  EXPECT_NEAR(grid.origin_y, -4.6, 1e-9);
  EXPECT_EQ(grid.cells.cols, 1 + 6);
  EXPECT_EQ(grid.cells.rows, 16 + 6);
}

TEST(OccupancyGridBuilder, ScansFromDifferentPosesGiveTheSameWalls) {
  // The same room from two robot poses, the second with a laser mounted off-centre and
  // turned; each scan alone must give exactly the wall cells (70 once hit).
  const Transform pose_a = makePlanarTransform(-0.3, 0.2, 0.0);
  const Transform pose_b = makePlanarTransform(0.7, -0.4, 2.3);
  const Transform laser_b = makeTransform(0.2, -0.1, 0.4, 0.0, 0.0, -0.6);
  const LaserScan scan_a = roomScan(pose_a, Transform::Identity());
  const LaserScan scan_b = roomScan(pose_b, laser_b);
  const std::set<Cell> walls = wallCellsWithoutCorners();
  for (const auto& [pose, scan] :
       {std::make_pair(pose_a, &scan_a), std::make_pair(pose_b, &scan_b)}) {
    std::set<Cell> occupied = cellsAbove(buildOccupancyGrid({{pose, scan}}), 50);
    for (auto it = occupied.begin(); it != occupied.end();) {
      it = isCorner(*it) ? occupied.erase(it) : std::next(it);
    }
    EXPECT_EQ(occupied, walls);
  }
}

TEST(OccupancyGridBuilder, MaxRangeCutsBeamsToFreeSpace) {
  const LaserScan scan = roomScan(Transform::Identity(), Transform::Identity());
  OccupancyGridOptions options;
  options.max_range = 1.0;
  options.margin = 0.0;
  const io::OccupancyGrid grid = buildOccupancyGrid({{Transform::Identity(), &scan}}, options);
  EXPECT_TRUE(cellsAbove(grid, 50).empty());
  EXPECT_EQ(valueAt(grid, {19, 0}), 40);   // x = 0.975: within 1 m, free
  EXPECT_EQ(valueAt(grid, {0, -19}), 40);  // y = -0.925
  EXPECT_EQ(valueAt(grid, {15, 15}), -1);  // nearest corner 1.06 m away: not reached
  // The grid covers the 1 m disc only, not the walls.
  EXPECT_LE(grid.cells.cols, 41);
  EXPECT_LE(grid.cells.rows, 41);
  EXPECT_EQ(valueAt(grid, {kWallHigh, 0}), -2);

  options.max_range = 5.0;  // longer than every beam: walls are hit
  const io::OccupancyGrid walls = buildOccupancyGrid({{Transform::Identity(), &scan}}, options);
  EXPECT_EQ(valueAt(walls, {kWallHigh, 0}), 70);
}

TEST(OccupancyGridBuilder, InvalidReadingsAreSkipped) {
  LaserScan scan = oneBeam(1.025F);
  scan.ranges = {std::numeric_limits<float>::quiet_NaN(), 0.05F, 25.0F};  // none valid
  const io::OccupancyGrid grid = buildOccupancyGrid({{Transform::Identity(), &scan}});
  EXPECT_TRUE(cellsAbove(grid, -1).empty());
  // The unknown area around the laser: its cell and the margin.
  EXPECT_EQ(grid.cells.cols, 21);
  EXPECT_EQ(grid.cells.rows, 21);
}

TEST(OccupancyGridBuilder, NoScansGiveOneUnknownCell) {
  const io::OccupancyGrid grid = buildOccupancyGrid({});
  ASSERT_EQ(grid.cells.rows, 1);
  ASSERT_EQ(grid.cells.cols, 1);
  EXPECT_EQ(grid.cells.at<std::int8_t>(0, 0), -1);
  EXPECT_EQ(grid.origin_x, 0.0);
  EXPECT_EQ(grid.origin_y, 0.0);
}

TEST(OccupancyGridBuilder, BadScansThrowDataErrorNamingTheScan) {
  const LaserScan scan = oneBeam(1.0F);
  Transform nan_pose = Transform::Identity();
  nan_pose.translation().x() = std::numeric_limits<double>::quiet_NaN();
  expectThrowWith<DataError>(
      [&] {
        buildOccupancyGrid({{Transform::Identity(), &scan}, {nan_pose, &scan}});
      },
      {"scan 1", "T_world_robot"});
  expectThrowWith<DataError>(
      [&] {
        buildOccupancyGrid({{Transform::Identity(), nullptr}});
      },
      {"scan 0", "null"});
  LaserScan bad = oneBeam(1.0F);
  bad.angle_increment = 0.0F;
  expectThrowWith<DataError>(
      [&] {
        buildOccupancyGrid({{Transform::Identity(), &scan}, {Transform::Identity(), &bad}});
      },
      {"scan 1", "angle_increment"});
}

TEST(OccupancyGridBuilder, RefusesAGridTooLargeNamingItsSize) {
  // 2 km apart at 5 cm: cells 0 to 40020, plus the margin.
  const LaserScan scan = oneBeam(1.025F);
  const std::vector<PlacedScan> scans = {{Transform::Identity(), &scan},
                                         {makePlanarTransform(2000.0, 0.0, 0.0), &scan}};
  expectThrowWith<DataError>([&] { buildOccupancyGrid(scans); },
                             {"40041 x 21 cells", "scan 0 to scan 1", "20000 x 20000"});
}

TEST(OccupancyGridOptions, ValidateNamesTheField) {
  EXPECT_FALSE(OccupancyGridOptions{}.validate());
  const auto message = [](const std::function<void(OccupancyGridOptions&)>& change) {
    OccupancyGridOptions options;
    change(options);
    return options.validate().value_or("");
  };
  EXPECT_NE(message([](auto& o) { o.resolution = 0.0; }).find("resolution = 0"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.resolution = std::nan(""); }).find("resolution"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.hit_probability = 0.5; }).find("hit_probability"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.miss_probability = 0.6; }).find("miss_probability"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.clamp_min_probability = 0.0; }).find("clamp_min"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.clamp_max_probability = 0.1; }).find("clamp_max"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.max_range = -1.0; }).find("max_range"), std::string::npos);
  EXPECT_NE(message([](auto& o) { o.margin = -0.1; }).find("margin"), std::string::npos);

  OccupancyGridOptions invalid;
  invalid.resolution = -0.05;
  EXPECT_THROW(buildOccupancyGrid({}, invalid), InvalidOptionsError);
}

}  // namespace
}  // namespace engram::maps
