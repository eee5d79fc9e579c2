#include "engram/io/carmen.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "engram/core/errors.hpp"
#include "engram/core/transform.hpp"
#include "internal/line_reader.hpp"
#include "mutation.hpp"
#include "test_data.hpp"

namespace {

using engram::io::CarmenLaser;
using engram::io::CarmenLog;
using engram::io::CarmenReadOptions;
using engram::io::readCarmenLog;

constexpr double kPi = 3.14159265358979323846;

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

std::string readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// "TAG n r r r ... tail" with every range `range`; the default tail puts laser and robot at
/// the origin and stamps the line 10.5.
std::string laserLine(std::size_t beams, const std::string& range = "1.5",
                      const std::string& tail = "0 0 0 0 0 0 10.5 host 0.5",
                      const std::string& tag = "FLASER") {
  std::string line = tag + " " + std::to_string(beams);
  for (std::size_t beam = 0; beam < beams; ++beam) line += " " + range;
  return line + " " + tail + "\n";
}

/// Succeeds when reading `path` throws a ParseError located at `line` of `path`, whose message
/// contains "path:line:" and `fragment`.
::testing::AssertionResult failsWithParseErrorAt(const std::string& path, std::size_t line,
                                                 const std::string& fragment = "",
                                                 const CarmenReadOptions& options = {}) {
  try {
    readCarmenLog(path, options);
    return ::testing::AssertionFailure() << "no error reading " << path;
  } catch (const engram::ParseError& error) {
    const std::string message = error.what();
    const std::string location = path + ":" + std::to_string(line) + ":";
    if (error.path() != path || error.line() != line) {
      return ::testing::AssertionFailure() << "wrong location: " << message;
    }
    if (message.find(location) == std::string::npos ||
        message.find(fragment) == std::string::npos) {
      return ::testing::AssertionFailure()
             << "message lacks '" << location << "' or '" << fragment << "': " << message;
    }
    return ::testing::AssertionSuccess();
  } catch (const std::exception& error) {
    return ::testing::AssertionFailure() << "not a ParseError: " << error.what();
  }
}

/// Succeeds when reading `path` either works or throws an engram::Error; anything else (another
/// exception type) is a failure. Crashes are caught by the sanitizers.
::testing::AssertionResult succeedsOrThrowsEngramError(const std::filesystem::path& path) {
  try {
    readCarmenLog(path.string());
  } catch (const engram::Error&) {
  } catch (const std::exception& error) {
    return ::testing::AssertionFailure() << path << ": unexpected exception " << error.what();
  }
  return ::testing::AssertionSuccess();
}

// A gzip container of `text` (windowBits 15 + 16 selects the gzip wrapper).
std::string gzipCompressed(const std::string& text) {
  z_stream stream{};
  EXPECT_EQ(deflateInit2(&stream, Z_BEST_SPEED, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&stream, static_cast<uLong>(text.size())), '\0');
  std::string input = text;
  stream.next_in = reinterpret_cast<Bytef*>(input.data());
  stream.avail_in = static_cast<uInt>(input.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&stream, Z_FINISH), Z_STREAM_END);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  return out;
}

/// Reads each real log once per test process: several tests look at the same large file.
const CarmenLog& readCached(const std::filesystem::path& path) {
  static std::map<std::string, CarmenLog> logs;
  auto found = logs.find(path.string());
  if (found == logs.end()) found = logs.emplace(path.string(), readCarmenLog(path.string())).first;
  return found->second;
}

constexpr const char* kSmallLog =
    "# CARMEN Logfile\n"
    "PARAM robot_frontlaser_offset 0.0 nohost 0\n"
    "ODOM 1.0 2.0 0.5 0.3 0.1 0.0 100.25 nohost 0.01\n"
    "FLASER 3 1.0 2.0 3.0 1.1 2.0 0.5 1.0 2.0 0.5 100.5 nohost 0.02\n";

// ---------------------------------------------------------------- real data

TEST(CarmenRealData, IntelHasAllFrontLaserScansOdometryAndParams) {
  ENGRAM_REQUIRE_DATA(path, "laser/intel.clf.bz2");
  const CarmenLog& log = readCached(path);
  ASSERT_EQ(log.lasers.size(), 13631U);
  EXPECT_EQ(log.odometry.size(), 26915U);
  EXPECT_EQ(log.params.size(), 2U);
  EXPECT_EQ(log.params.at("robot_frontlaser_offset"), "0.0");
  EXPECT_EQ(log.skipped_messages, 0U);
  for (const CarmenLaser& laser : log.lasers) {
    ASSERT_EQ(laser.source, CarmenLaser::Source::kFrontLaser);
    ASSERT_EQ(laser.scan.ranges.size(), 180U);
  }
  // First FLASER line: "FLASER 180 1.07 ... 0 0 -0.002458 0 0 -0.002458 976052857.337530 ...".
  const CarmenLaser& first = log.lasers.front();
  EXPECT_FLOAT_EQ(first.scan.ranges.front(), 1.07F);
  EXPECT_DOUBLE_EQ(first.stamp, 976052857.337530);
  EXPECT_DOUBLE_EQ(first.logger_stamp, 0.000246) << "the logger's clock, the line's last field";
  EXPECT_NEAR(engram::yawOf(first.T_world_laser), -0.002458, 1e-12);
  EXPECT_DOUBLE_EQ(log.odometry.front().stamp, 976052857.337284);
  EXPECT_DOUBLE_EQ(log.odometry.front().logger_stamp, 0.0);
}

TEST(CarmenRealData, IntelBeamGeometrySpansHalfACircleFromMinusNinetyDegrees) {
  ENGRAM_REQUIRE_DATA(path, "laser/intel.clf.bz2");
  const CarmenLog& log = readCached(path);
  ASSERT_FALSE(log.lasers.empty());
  for (const CarmenLaser& laser : log.lasers) {
    ASSERT_FLOAT_EQ(laser.scan.angle_min, static_cast<float>(-kPi / 2));
    ASSERT_FLOAT_EQ(laser.scan.angle_increment, static_cast<float>(kPi / 180));
    ASSERT_EQ(laser.scan.range_min, 0.0F);
    ASSERT_EQ(laser.scan.validate(), std::nullopt);
    // The Intel log writes laser pose == robot pose: the laser sits on the robot's origin.
    ASSERT_LT(laser.scan.T_robot_laser.translation().norm(), 1e-9);
    ASSERT_LT(engram::rotationAngle(laser.scan.T_robot_laser), 1e-9);
  }
}

TEST(CarmenRealData, IntelMaxRangeReadingsAreKeptButDroppedByToPoints) {
  ENGRAM_REQUIRE_DATA(path, "laser/intel.clf.bz2");
  const CarmenLog& log = readCached(path);
  std::size_t scans_with_no_return = 0;
  for (const CarmenLaser& laser : log.lasers) {
    const engram::LaserScan& scan = laser.scan;
    ASSERT_LT(scan.range_max, 80.0F);
    ASSERT_GT(scan.range_max, 79.999F);
    const auto no_return = static_cast<std::size_t>(
        std::count_if(scan.ranges.begin(), scan.ranges.end(), [](float r) { return r >= 80.0F; }));
    if (no_return > 0) ++scans_with_no_return;
    ASSERT_EQ(scan.toPoints().size(), scan.ranges.size() - no_return);
  }
  EXPECT_GT(scans_with_no_return, 100U);
}

TEST(CarmenRealData, Fr079HasHalfDegreeScansWithASmallLaserOffset) {
  ENGRAM_REQUIRE_DATA(path, "laser/fr079.clf.bz2");
  const CarmenLog& log = readCached(path);
  ASSERT_EQ(log.lasers.size(), 4934U);
  EXPECT_EQ(log.odometry.size(), 8951U);
  EXPECT_EQ(log.params.size(), 187U);
  EXPECT_EQ(log.params.at("laser_front_laser_resolution"), "0.5");
  EXPECT_EQ(log.params.at("robot_frontlaser_offset"), "-0.04");
  for (const CarmenLaser& laser : log.lasers) {
    ASSERT_EQ(laser.scan.ranges.size(), 360U);
    ASSERT_FLOAT_EQ(laser.scan.angle_min, static_cast<float>(-kPi / 2));
    ASSERT_FLOAT_EQ(laser.scan.angle_increment, static_cast<float>(kPi / 360));
    // The two poses of each line differ by the mounting offset, PARAM robot_frontlaser_offset.
    const Eigen::Vector3d offset = engram::toPlanarVector(laser.scan.T_robot_laser);
    ASSERT_NEAR(offset.x(), -0.04, 2e-3);
    ASSERT_NEAR(offset.y(), 0.0, 2e-3);
    ASSERT_NEAR(offset.z(), 0.0, 1e-9);
  }
}

TEST(CarmenRealData, MitCsailHas361BeamScansAndOdometryOnlyInsideLaserLines) {
  ENGRAM_REQUIRE_DATA(path, "laser/mit-csail.clf.bz2");
  const CarmenLog& log = readCached(path);
  ASSERT_EQ(log.lasers.size(), 1988U);
  EXPECT_TRUE(log.odometry.empty());
  for (const CarmenLaser& laser : log.lasers) {
    ASSERT_EQ(laser.scan.ranges.size(), 361U);
    ASSERT_FLOAT_EQ(laser.scan.angle_min, static_cast<float>(-kPi / 2));
    ASSERT_FLOAT_EQ(laser.scan.angle_increment, static_cast<float>(kPi / 360));
  }
  const CarmenLaser& last = log.lasers.back();
  const float last_angle = last.scan.angle_min + 360.0F * last.scan.angle_increment;
  EXPECT_NEAR(last_angle, kPi / 2, 1e-5);
  EXPECT_GT(log.lasers.front().T_odom_robot.translation().norm(), 100.0);  // x = 576.5 m.
}

TEST(CarmenRealData, FrClinicRobotLaserLinesCarryTheirOwnGeometry) {
  ENGRAM_REQUIRE_DATA(path, "laser/fr-clinic_robotlaser.clf.bz2");
  const CarmenLog& log = readCached(path);
  ASSERT_EQ(log.lasers.size(), 6917U);
  EXPECT_TRUE(log.odometry.empty());
  std::map<std::size_t, std::size_t> scans_per_beam_count;
  for (const CarmenLaser& laser : log.lasers) {
    ASSERT_EQ(laser.source, CarmenLaser::Source::kRobotLaser);
    ++scans_per_beam_count[laser.scan.ranges.size()];
    ASSERT_NEAR(laser.scan.angle_increment, 0.017453, 1e-6);
    ASSERT_GE(laser.scan.angle_min, -1.570797F);
    ASSERT_LE(laser.scan.angle_min, -1.557705F);
    ASSERT_LT(laser.scan.range_max, 80.0F);  // min(option 80, max_range field 81.9)
    ASSERT_EQ(laser.scan.validate(), std::nullopt);
    // The laser is mounted 0.22 m ahead of the robot's origin.
    const Eigen::Vector3d offset = engram::toPlanarVector(laser.scan.T_robot_laser);
    ASSERT_NEAR(offset.x(), 0.22, 1e-3);
    ASSERT_NEAR(offset.y(), 0.0, 1e-3);
    ASSERT_NEAR(offset.z(), 0.0, 1e-5);
  }
  // Most lines hold 180 beams (starting a quarter degree apart), a quarter 181.
  const std::map<std::size_t, std::size_t> expected = {{180, 5169}, {181, 1748}};
  EXPECT_EQ(scans_per_beam_count, expected);
  EXPECT_FLOAT_EQ(log.lasers.front().scan.angle_min, -1.570796F);
  EXPECT_DOUBLE_EQ(log.lasers.front().stamp, 1232658478.161285);
}

TEST(CarmenRealData, IntelCorrectedCountsNeffLinesAsSkipped) {
  ENGRAM_REQUIRE_DATA(path, "laser/corrected/intel-corrected.log.gz");
  const CarmenLog& log = readCached(path);
  EXPECT_EQ(log.lasers.size(), 910U);
  EXPECT_EQ(log.skipped_messages, 910U);
  EXPECT_EQ(log.odometry.size(), 14541U);
  ASSERT_FALSE(log.lasers.empty());
  EXPECT_NEAR(log.lasers.front().T_world_laser.translation().x(), 0.600266, 1e-9);
  EXPECT_DOUBLE_EQ(log.lasers.front().stamp, 32.9068);
}

TEST(CarmenRealData, CsailCorrectedFieldOfViewWrittenInRadiansIsRecognised) {
  ENGRAM_REQUIRE_DATA(path, "laser/corrected/csail-corrected.log.gz");
  const CarmenLog& log = readCached(path);
  EXPECT_EQ(log.params.at("laser_front_laser_fov"), "3.14159");
  ASSERT_EQ(log.lasers.size(), 406U);
  for (const CarmenLaser& laser : log.lasers) {
    ASSERT_EQ(laser.scan.ranges.size(), 361U);
    ASSERT_NEAR(laser.scan.angle_min, -kPi / 2, 1e-5);
    ASSERT_FLOAT_EQ(laser.scan.angle_increment, static_cast<float>(kPi / 360));
  }
}

// ---------------------------------------------------------------- synthetic files

TEST(CarmenParse, ReadsOdometryLaserAndParamFields) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("small.clf");
  writeText(path, kSmallLog);
  const CarmenLog log = readCarmenLog(path);
  ASSERT_EQ(log.odometry.size(), 1U);
  EXPECT_DOUBLE_EQ(log.odometry[0].stamp, 100.25);
  EXPECT_DOUBLE_EQ(log.odometry[0].translational_velocity, 0.3);
  EXPECT_DOUBLE_EQ(log.odometry[0].rotational_velocity, 0.1);
  EXPECT_TRUE(
      engram::isApprox(log.odometry[0].T_odom_robot, engram::makePlanarTransform(1, 2, 0.5)));
  ASSERT_EQ(log.lasers.size(), 1U);
  const CarmenLaser& laser = log.lasers[0];
  EXPECT_EQ(laser.source, CarmenLaser::Source::kFrontLaser);
  EXPECT_DOUBLE_EQ(laser.stamp, 100.5);
  EXPECT_EQ(laser.scan.ranges, (std::vector<float>{1.0F, 2.0F, 3.0F}));
  // Three beams: pi/(n-1) = 90 degrees apart from -90 degrees.
  EXPECT_FLOAT_EQ(laser.scan.angle_min, static_cast<float>(-kPi / 2));
  EXPECT_FLOAT_EQ(laser.scan.angle_increment, static_cast<float>(kPi / 2));
  EXPECT_TRUE(engram::isApprox(laser.T_world_laser, engram::makePlanarTransform(1.1, 2, 0.5)));
  EXPECT_TRUE(engram::isApprox(laser.T_odom_robot, engram::makePlanarTransform(1, 2, 0.5)));
  EXPECT_EQ(log.params.at("robot_frontlaser_offset"), "0.0");
  EXPECT_EQ(log.skipped_messages, 0U);
}

TEST(CarmenParse, LaserPoseRelativeToRobotComesFromTheTwoPosesOfTheLine) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("offset.clf");
  // Robot at (1, 2) facing +y; the laser 0.3 m further along +y, i.e. 0.3 m ahead.
  writeText(path, laserLine(2, "1.5", "1 2.3 1.5707963267948966 1 2 1.5707963267948966 5 h 5") +
                      laserLine(2, "1.5", "0 0 0 0 0 0 6 h 6", "RLASER"));
  const CarmenLog log = readCarmenLog(path);
  ASSERT_EQ(log.lasers.size(), 2U);
  EXPECT_TRUE(engram::isApprox(log.lasers[0].scan.T_robot_laser,
                               engram::makePlanarTransform(0.3, 0, 0), 1e-12, 1e-12));
  EXPECT_EQ(log.lasers[1].source, CarmenLaser::Source::kRearLaser);
  EXPECT_DOUBLE_EQ(log.lasers[1].stamp, 6.0);
}

TEST(CarmenParse, DefaultBeamStepDependsOnTheBeamCount) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("steps.clf");
  writeText(path, laserLine(180) + laserLine(181) + laserLine(360) + laserLine(361) +
                      laserLine(90) + laserLine(1) + laserLine(0));
  const CarmenLog log = readCarmenLog(path);
  ASSERT_EQ(log.lasers.size(), 7U);
  const std::vector<double> expected = {kPi / 180, kPi / 180, kPi / 360, kPi / 360, kPi / 89};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_FLOAT_EQ(log.lasers[i].scan.angle_increment, static_cast<float>(expected[i])) << i;
    EXPECT_FLOAT_EQ(log.lasers[i].scan.angle_min, static_cast<float>(-kPi / 2)) << i;
  }
  // One or no beam: still a usable (non-zero) step, and an empty scan for n = 0.
  EXPECT_NE(log.lasers[5].scan.angle_increment, 0.0F);
  EXPECT_EQ(log.lasers[5].scan.ranges.size(), 1U);
  EXPECT_TRUE(log.lasers[6].scan.ranges.empty());
}

TEST(CarmenParse, FieldOfViewAndResolutionParamsApplyToLaterLines) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("params.clf");
  writeText(path, laserLine(181) +
                      "PARAM laser_front_laser_fov 100 nohost 0\n"
                      "PARAM laser_front_laser_resolution 0.25 nohost 0\n" +
                      laserLine(401) + laserLine(181, "1.5", "0 0 0 0 0 0 1 h 1", "RLASER") +
                      "PARAM laser_rear_laser_fov 90 nohost 0\n" +
                      laserLine(91, "1.5", "0 0 0 0 0 0 1 h 1", "RLASER"));
  const CarmenLog log = readCarmenLog(path);
  ASSERT_EQ(log.lasers.size(), 4U);
  const double degree = kPi / 180;
  EXPECT_FLOAT_EQ(log.lasers[0].scan.angle_min, static_cast<float>(-90 * degree));  // before
  EXPECT_FLOAT_EQ(log.lasers[1].scan.angle_min, static_cast<float>(-50 * degree));
  EXPECT_FLOAT_EQ(log.lasers[1].scan.angle_increment, static_cast<float>(0.25 * degree));
  // Front-laser PARAMs leave the rear laser alone.
  EXPECT_FLOAT_EQ(log.lasers[2].scan.angle_min, static_cast<float>(-90 * degree));
  EXPECT_FLOAT_EQ(log.lasers[2].scan.angle_increment, static_cast<float>(degree));
  // A field of view without a resolution spreads the beams over it.
  EXPECT_FLOAT_EQ(log.lasers[3].scan.angle_min, static_cast<float>(-45 * degree));
  EXPECT_FLOAT_EQ(log.lasers[3].scan.angle_increment, static_cast<float>(degree));
  EXPECT_EQ(log.params.at("laser_front_laser_fov"), "100");
}

TEST(CarmenParse, FieldOfViewUpToTwoPiIsTakenAsRadians) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("radians.clf");
  // As csail-corrected.log.gz writes it; a 3-degree laser with 361 beams does not exist.
  writeText(path, "PARAM laser_front_laser_fov 3.14159 nohost 0\n" + laserLine(361) +
                      "PARAM laser_front_laser_fov 6.5 nohost 0\n" + laserLine(361));
  const CarmenLog log = readCarmenLog(path);
  ASSERT_EQ(log.lasers.size(), 2U);
  EXPECT_NEAR(log.lasers[0].scan.angle_min, -3.14159 / 2, 1e-6);
  EXPECT_NEAR(log.lasers[0].scan.angle_increment, 3.14159 / 360, 1e-7);
  EXPECT_NEAR(log.lasers[1].scan.angle_min, -6.5 / 2 * kPi / 180, 1e-6);  // Degrees above 2 pi.
}

TEST(CarmenParse, RobotLaserLineUsesItsGeometryMaxRangeAndSkipsRemissions) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("robotlaser.clf");
  // 4 beams from -1 rad by 0.01 rad, max range 30 m, 2 remissions; laser 0.2 m ahead.
  writeText(path,
            "ROBOTLASER1 0 -1.0 0.03 0.01 30.0 0.01 0 4 1.0 29.9 30.0 45.0 2 0.5 0.6 "
            "5.2 3 0 5 3 0 0.1 0.2 0.3 0.4 0.5 77.5 host 77.6\n");
  const CarmenLog log = readCarmenLog(path);
  ASSERT_EQ(log.lasers.size(), 1U);
  const CarmenLaser& laser = log.lasers[0];
  EXPECT_EQ(laser.source, CarmenLaser::Source::kRobotLaser);
  EXPECT_DOUBLE_EQ(laser.stamp, 77.5);
  EXPECT_FLOAT_EQ(laser.scan.angle_min, -1.0F);
  EXPECT_FLOAT_EQ(laser.scan.angle_increment, 0.01F);
  ASSERT_EQ(laser.scan.ranges.size(), 4U);
  EXPECT_LT(laser.scan.range_max, 30.0F);
  EXPECT_EQ(laser.scan.toPoints().size(), 2U);  // 30 and 45 are "no return" (>= max range).
  EXPECT_TRUE(engram::isApprox(laser.scan.T_robot_laser, engram::makePlanarTransform(0.2, 0, 0),
                               1e-12, 1e-12));
  EXPECT_TRUE(engram::isApprox(laser.T_odom_robot, engram::makePlanarTransform(5, 3, 0)));
}

TEST(CarmenParse, ReadingsAtOrAboveMaxValidRangeStayInTheScanButAreInvalid) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("ranges.clf");
  writeText(path, "FLASER 5 1.0 4.999 5.0 6.0 81.9 0 0 0 0 0 0 1 h 1\n");
  CarmenReadOptions options;
  options.max_valid_range = 5.0;
  const CarmenLog log = readCarmenLog(path, options);
  ASSERT_EQ(log.lasers.size(), 1U);
  const engram::LaserScan& scan = log.lasers[0].scan;
  EXPECT_EQ(scan.ranges.size(), 5U);
  EXPECT_EQ(scan.range_min, 0.0F);
  EXPECT_LT(scan.range_max, 5.0F);
  EXPECT_GT(scan.range_max, 4.999F);
  EXPECT_EQ(scan.toPoints().size(), 2U);
  EXPECT_FLOAT_EQ(scan.ranges[4], 81.9F);  // Written values are kept as they are.
}

TEST(CarmenParse, CommentsBlankLinesAndCrlfLineEndingsAreHandled) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("crlf.clf");
  std::string text;
  for (const char character : std::string(kSmallLog)) {
    text += character == '\n' ? std::string("\r\n\r\n   \t\r\n") : std::string(1, character);
  }
  writeText(path, text);
  const CarmenLog log = readCarmenLog(path);
  EXPECT_EQ(log.odometry.size(), 1U);
  ASSERT_EQ(log.lasers.size(), 1U);
  EXPECT_DOUBLE_EQ(log.lasers[0].stamp, 100.5);
  EXPECT_EQ(log.params.at("robot_frontlaser_offset"), "0.0");
}

TEST(CarmenParse, KnownUnusedMessagesAreSkippedAndCounted) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("skipped.clf");
  writeText(path, std::string("NEFF 14.8\nTRUEPOS 1 2 3 1 2 3 1 h 1\nSYNC tag\n") + kSmallLog +
                      "RAWLASER1 0 -1.57 3.14 0.01 81.9 0.01 0 0 0 1 h 1\n");
  const CarmenLog log = readCarmenLog(path);
  EXPECT_EQ(log.skipped_messages, 4U);
  EXPECT_EQ(log.lasers.size(), 1U);
  EXPECT_EQ(log.odometry.size(), 1U);
}

TEST(CarmenParse, SkipUnknownMessagesIgnoresForeignTagsWithoutCountingThem) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("foreign.clf");
  writeText(path, std::string("MYSENSOR 1 2 3\n") + kSmallLog);
  EXPECT_TRUE(failsWithParseErrorAt(path, 1, "unknown tag 'MYSENSOR'"));
  CarmenReadOptions options;
  options.skip_unknown_messages = true;
  const CarmenLog log = readCarmenLog(path, options);
  EXPECT_EQ(log.lasers.size(), 1U);
  EXPECT_EQ(log.skipped_messages, 0U);  // Only known message types are counted.
}

TEST(CarmenOptions, MaxValidRangeMustBePositiveAndFinite) {
  CarmenReadOptions options;
  EXPECT_EQ(options.validate(), std::nullopt);
  options.max_valid_range = 0.0;
  EXPECT_EQ(options.validate(), "CarmenReadOptions::max_valid_range = 0, violated: > 0, finite");
  for (const double bad : {-1.0, std::nan(""), HUGE_VAL}) {
    options.max_valid_range = bad;
    EXPECT_NE(options.validate(), std::nullopt) << bad;
  }
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("small.clf");
  writeText(path, kSmallLog);
  EXPECT_THROW(readCarmenLog(path, options), engram::InvalidOptionsError);
}

// ---------------------------------------------------------------- malformed files

struct BadLine {
  const char* name;
  std::string line;
  const char* fragment;
};

TEST(CarmenErrors, MalformedLinesThrowParseErrorNamingFileAndLine) {
  const std::string three_ranges = " 1 2 3";
  const std::vector<BadLine> cases = {
      {"truncated_flaser", "FLASER 3 1 2 3 0 0 0 0 0", "expected 14 fields"},
      {"too_few_ranges", "FLASER 180 1 2 3 0 0 0 0 0 0 1 h 1", "only 12 fields follow"},
      {"too_many_fields", "FLASER 3" + three_ranges + " 0 0 0 0 0 0 1 h 1 7", "found 15"},
      {"negative_count", "FLASER -3 0 0 0 0 0 0 1 h 1", "negative count"},
      {"huge_count", "FLASER 4000000000000000 0 0 0 0 0 0 1 h 1", "only 9 fields follow"},
      {"count_overflow", "FLASER 99999999999999999999999 1 h 1", "not an integer"},
      {"fractional_count", "FLASER 3.5" + three_ranges + " 0 0 0 0 0 0 1 h 1", "not an integer"},
      {"nan_range", "FLASER 3 1 nan 3 0 0 0 0 0 0 1 h 1", "not finite"},
      {"inf_range", "FLASER 3 1 inf 3 0 0 0 0 0 0 1 h 1", "not finite"},
      {"huge_range", "FLASER 3 1 1e999 3 0 0 0 0 0 0 1 h 1", "out of range"},
      {"text_range", "FLASER 3 1 abc 3 0 0 0 0 0 0 1 h 1", "'abc' is not a number"},
      {"nan_pose", "FLASER 3" + three_ranges + " 0 nan 0 0 0 0 1 h 1", "not finite"},
      {"nan_stamp", "FLASER 3" + three_ranges + " 0 0 0 0 0 0 nan h 1", "not finite"},
      {"bare_tag", "FLASER", "expected at least 2"},
      {"truncated_odom", "ODOM 1 2 0.5 0 0 0 1", "expected 10 fields"},
      {"inf_odom", "ODOM 1 -inf 0.5 0 0 0 1 h 1", "not finite"},
      {"bare_param", "PARAM name_only", "expected at least 3"},
      {"bad_fov_param", "PARAM laser_front_laser_fov wide nohost 0", "not a number"},
      {"zero_resolution_param", "PARAM laser_front_laser_resolution 0 nohost 0", "outside"},
      {"robotlaser_remissions",
       "ROBOTLASER1 0 -1 0.03 0.01 30 0.01 0 2 1 2 99 0 0 0 0 0 0 0 0 0 0 0 1 h 1", "count 99"},
      {"robotlaser_zero_step",
       "ROBOTLASER1 0 -1 0.03 0 30 0.01 0 2 1 2 0 0 0 0 0 0 0 0 0 0 0 0 1 h 1", "resolution"},
      {"robotlaser_max_range",
       "ROBOTLASER1 0 -1 0.03 0.01 -5 0.01 0 2 1 2 0 0 0 0 0 0 0 0 0 0 0 0 1 h 1", "max range"},
      {"robotlaser_truncated", "ROBOTLASER1 0 -1 0.03 0.01 30 0.01 0 2 1 2 0 0 0 0", "expected 26"},
      {"unknown_tag", "LASERSCAN 3 1 2 3", "unknown tag 'LASERSCAN'"},
      {"lowercase_tag", "flaser 3" + three_ranges + " 0 0 0 0 0 0 1 h 1", "unknown tag 'flaser'"},
  };
  engram::testing::TemporaryDirectory folder;
  for (const BadLine& bad : cases) {
    SCOPED_TRACE(bad.name);
    const std::string path = folder.file(std::string(bad.name) + ".clf");
    // The bad line is line 4, after a comment, a blank line and a valid ODOM line.
    writeText(path,
              "# header\n\nODOM 0 0 0 0 0 0 1 h 1\n" + bad.line + "\nODOM 0 0 0 0 0 0 2 h 2\n");
    EXPECT_TRUE(failsWithParseErrorAt(path, 4, bad.fragment));
  }
}

TEST(CarmenErrors, MissingFileIsIoError) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("does_not_exist.clf");
  try {
    readCarmenLog(path);
    FAIL() << "no error";
  } catch (const engram::IoError& error) {
    EXPECT_EQ(error.path(), path);
    EXPECT_NE(std::string(error.what()).find(path), std::string::npos);
  }
}

// ---------------------------------------------------------------- compressed input

TEST(CarmenCompression, GzipFileIsReadLikeThePlainText) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("small.log.gz");
  writeText(path, gzipCompressed(kSmallLog));
  const CarmenLog log = readCarmenLog(path);
  EXPECT_EQ(log.odometry.size(), 1U);
  ASSERT_EQ(log.lasers.size(), 1U);
  EXPECT_EQ(log.lasers[0].scan.ranges, (std::vector<float>{1.0F, 2.0F, 3.0F}));
}

TEST(CarmenCompression, ParseErrorInsideGzipNamesTheCompressedFileAndLine) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("bad.log.gz");
  writeText(path, gzipCompressed(std::string(kSmallLog) + "FLASER 3 1 nan 3 0 0 0 0 0 0 1 h 1\n"));
  EXPECT_TRUE(failsWithParseErrorAt(path, 5, "not finite"));
}

TEST(CarmenCompression, TruncatedGzipIsIoError) {
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("truncated.log.gz");
  const std::string compressed = gzipCompressed(kSmallLog);
  writeText(path, compressed.substr(0, compressed.size() - 20));
  EXPECT_THROW(readCarmenLog(path), engram::IoError);
}

TEST(CarmenCompression, TruncatedBzip2IsIoError) {
  ENGRAM_REQUIRE_DATA(source, "laser/intel.clf.bz2");
  engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("truncated.clf.bz2");
  // Cut inside the first compressed block: no line can be decoded.
  writeText(path, readBytes(source).substr(0, 100000));
  EXPECT_THROW(readCarmenLog(path), engram::IoError);
}

// ---------------------------------------------------------------- robustness

TEST(CarmenMutation, MutatedRealFilesSucceedOrThrowEngramError) {
  ENGRAM_REQUIRE_DATA(bzip2_log, "laser/intel.clf.bz2");
  ENGRAM_REQUIRE_DATA(gzip_log, "laser/corrected/intel-corrected.log.gz");
  engram::testing::TemporaryDirectory folder;
  std::size_t checked = 0;
  for (const std::filesystem::path& source : {bzip2_log, gzip_log}) {
    const std::filesystem::path copies = folder.path() / source.filename();
    std::filesystem::create_directory(copies);
    for (const std::filesystem::path& copy :
         engram::testing::writeMutatedCopies(source, copies, 6, 4, 20240611U)) {
      // The text before a cut is intact, so a cut compressed stream must be an IoError.
      if (copy.filename().string().rfind("truncated_", 0) == 0) {
        EXPECT_THROW(readCarmenLog(copy.string()), engram::IoError) << copy;
      } else {
        EXPECT_TRUE(succeedsOrThrowsEngramError(copy));
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 24U);
}

/// The first `line_count` lines of the Intel log as plain text, written to `path`.
void writeIntelExcerpt(const std::filesystem::path& source, const std::string& path,
                       std::size_t line_count) {
  engram::io::LineReader reader(source.string());
  std::string text;
  std::string line;
  while (reader.lineNumber() < line_count && reader.next(line)) text += line + "\n";
  writeText(path, text);
}

/// The index (as writeTextLineMutations counts: non-comment lines with >= 3 fields) and the
/// 1-based line number of the first line starting with `tag`.
std::pair<std::size_t, std::size_t> findLine(const std::string& path, const std::string& tag) {
  std::ifstream in(path);
  std::size_t candidate_index = 0;
  std::size_t line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (line.rfind(tag + " ", 0) == 0) return {candidate_index, line_number};
    if (!line.empty() && line[0] != '#') ++candidate_index;  // Excerpt lines all have >= 3 fields.
  }
  ADD_FAILURE() << "no " << tag << " line in " << path;
  return {0, 0};
}

TEST(CarmenMutation, LineMutationsThrowParseErrorNamingFileAndLine) {
  ENGRAM_REQUIRE_DATA(source, "laser/intel.clf.bz2");
  engram::testing::TemporaryDirectory folder;
  const std::string excerpt = folder.file("intel_excerpt.clf");
  writeIntelExcerpt(source, excerpt, 200);
  const CarmenLog original = readCarmenLog(excerpt);
  ASSERT_GT(original.lasers.size(), 10U);
  for (const std::string tag : {"FLASER", "ODOM"}) {
    SCOPED_TRACE(tag);
    const auto [index, line_number] = findLine(excerpt, tag);
    const std::filesystem::path mutations = folder.path() / tag;
    std::filesystem::create_directory(mutations);
    const std::vector<std::filesystem::path> written =
        engram::testing::writeTextLineMutations(excerpt, mutations, index);
    ASSERT_EQ(written.size(), 6U);
    // Exact field counts make even a removed or an added field an error.
    for (const std::filesystem::path& mutated : written) {
      SCOPED_TRACE(mutated.filename().string());
      EXPECT_TRUE(failsWithParseErrorAt(mutated.string(), line_number));
    }
  }
}

}  // namespace
