// Correlative scan matching (search, then ICP) on synthetic scans of an asymmetric room seen
// from two poses, and on a real laser log (Freiburg 079, laser/corrected in the shared data).
#include "engram/registration/correlative_scan_matcher.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "engram/core/errors.hpp"
#include "synthetic_room.hpp"

namespace engram::registration {
namespace {

constexpr double kDegree = M_PI / 180.0;

using testing::lShapedRoomScan;

// The ranges a 360-beam laser at T_world_robot * T_robot_laser reads, with Gaussian noise.
LaserScan laserScan(const Transform& T_world_robot, double noise = 0.0, std::uint32_t seed = 1,
                    const Transform& T_robot_laser = Transform::Identity()) {
  return lShapedRoomScan(T_world_robot, T_robot_laser, noise, seed);
}

// The same scan as points in the laser frame.
std::vector<Eigen::Vector2f> simulateScan(const Transform& T_world_laser, double noise = 0.0,
                                          std::uint32_t seed = 1) {
  return laserScan(T_world_laser, noise, seed).toPoints();
}

double translationError(const Transform& estimate, const Transform& truth) {
  return (truth.inverse() * estimate).translation().norm();
}
double rotationError(const Transform& estimate, const Transform& truth) {
  return rotationAngle(truth.inverse() * estimate);
}

// The angular step of the search on `to` points (Olson 2009): the farthest point moves by one
// cell.
double angularStep(const std::vector<Eigen::Vector2f>& to, const CorrelativeOptions& options) {
  double farthest = options.resolution;
  for (const Eigen::Vector2f& p : to) {
    if (p.allFinite() && p.norm() <= options.max_range)
      farthest = std::max(farthest, static_cast<double>(p.norm()));
  }
  const double r = options.resolution;
  return std::acos(1.0 - r * r / (2.0 * farthest * farthest));
}

// `from` in the short arm of the L, `to` offset by 30 cm, -20 cm and 12 degrees from it.
const Transform kPoseFrom = makePlanarTransform(1.6, 1.4, 0.2);
const Transform kOffset = makePlanarTransform(0.3, -0.2, 12.0 * kDegree);  // T_from_to
const Transform kPoseTo = kPoseFrom * kOffset;

TEST(CorrelativeOptions, DefaultsAreValid) {
  EXPECT_EQ(CorrelativeOptions().validate(), std::nullopt);
  // The bounds themselves are allowed: no window (the guess is the only pose), no pyramid.
  CorrelativeOptions options;
  options.linear_window = 0.0;
  options.angular_window = 0.0;
  options.coarse_factor = 1;
  EXPECT_EQ(options.validate(), std::nullopt);
}

TEST(CorrelativeOptions, ValidateNamesTheViolatedField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* field;
    void (*mutate)(CorrelativeOptions&, double);
    double value;
  };
  const std::vector<Case> cases = {
      {"resolution", [](CorrelativeOptions& o, double v) { o.resolution = v; }, 0.0},
      {"resolution", [](CorrelativeOptions& o, double v) { o.resolution = v; }, -0.05},
      {"resolution", [](CorrelativeOptions& o, double v) { o.resolution = v; }, nan},
      {"resolution", [](CorrelativeOptions& o, double v) { o.resolution = v; }, inf},
      {"linear_window", [](CorrelativeOptions& o, double v) { o.linear_window = v; }, -0.1},
      {"linear_window", [](CorrelativeOptions& o, double v) { o.linear_window = v; }, nan},
      {"angular_window", [](CorrelativeOptions& o, double v) { o.angular_window = v; }, -0.1},
      {"angular_window", [](CorrelativeOptions& o, double v) { o.angular_window = v; }, nan},
      {"max_range", [](CorrelativeOptions& o, double v) { o.max_range = v; }, 0.0},
      {"max_range", [](CorrelativeOptions& o, double v) { o.max_range = v; }, -1.0},
      {"max_range", [](CorrelativeOptions& o, double v) { o.max_range = v; }, nan},
      {"coarse_factor",
       [](CorrelativeOptions& o, double v) { o.coarse_factor = static_cast<int>(v); }, 0.0},
      {"coarse_factor",
       [](CorrelativeOptions& o, double v) { o.coarse_factor = static_cast<int>(v); }, -3.0},
      // Upper bounds: no setting may make one search exhaust the memory or the time.
      {"coarse_factor",
       [](CorrelativeOptions& o, double v) { o.coarse_factor = static_cast<int>(v); }, 65.0},
      {"resolution", [](CorrelativeOptions& o, double v) { o.resolution = v; }, 1e-4},
      {"linear_window", [](CorrelativeOptions& o, double v) { o.linear_window = v; }, 10.1},
      {"angular_window", [](CorrelativeOptions& o, double v) { o.angular_window = v; }, 3.2},
  };
  for (const Case& c : cases) {
    CorrelativeOptions options;
    c.mutate(options, c.value);
    const std::optional<std::string> error = options.validate();
    ASSERT_TRUE(error.has_value()) << c.field << " = " << c.value << " accepted";
    EXPECT_NE(error->find(std::string("CorrelativeOptions::") + c.field), std::string::npos)
        << *error;
    EXPECT_NE(error->find("violated"), std::string::npos) << *error;
  }
}

TEST(MatchScansCorrelative, InvalidOptionsThrow) {
  const LaserScan scan = laserScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> points = scan.toPoints();
  CorrelativeOptions options;
  options.resolution = 0.0;
  EXPECT_THROW(matchScansCorrelative(points, points, Transform::Identity(), options),
               InvalidOptionsError);
  options = CorrelativeOptions();
  options.coarse_factor = 0;
  EXPECT_THROW(matchScansCorrelative(points, points, Transform::Identity(), options),
               InvalidOptionsError);
  EXPECT_THROW(registerScansSearched(scan, scan, Transform::Identity(), options, IcpOptions()),
               InvalidOptionsError);
  IcpOptions icp;
  icp.trim_ratio = 0.0;
  EXPECT_THROW(registerScansSearched(scan, scan, Transform::Identity(), CorrelativeOptions(), icp),
               InvalidOptionsError);
}

TEST(MatchScansCorrelative, NonFiniteGuessIsAPreconditionFailure) {
  const std::vector<Eigen::Vector2f> points = simulateScan(kPoseFrom);
  Transform guess = Transform::Identity();
  guess.translation().y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(matchScansCorrelative(points, points, guess), LogicError);
}

TEST(MatchScansCorrelative, RecoversAnOffsetWithinOneStepFromTheIdentity) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, 0.01, 1);
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, 0.01, 2);
  const CorrelativeOptions options;
  const std::optional<CorrelativeMatch> match =
      matchScansCorrelative(from, to, Transform::Identity(), options);
  ASSERT_TRUE(match.has_value());
  const double step = angularStep(to, options);
  ASSERT_LT(step, 0.5 * kDegree) << "the room is large enough for a fine angular step";
  const Eigen::Vector3d found = toPlanarVector(match->transform);
  const Eigen::Vector3d truth = toPlanarVector(kOffset);
  EXPECT_LE(std::abs(found.x() - truth.x()), options.resolution) << found.transpose();
  EXPECT_LE(std::abs(found.y() - truth.y()), options.resolution) << found.transpose();
  EXPECT_LE(std::abs(normalizeAngle(found.z() - truth.z())), step) << found.transpose();
  EXPECT_EQ(match->transform.translation().z(), 0.0);
  EXPECT_EQ(match->points, to.size());
  // Most points land on a wall of `from` (score 1 on a point, exp(-1/8) half a cell away).
  EXPECT_GT(match->score, 0.6);
  EXPECT_LE(match->score, 1.0);
  // The identity, the guess, scores far lower: the search moved for a reason.
  CorrelativeOptions no_window = options;
  no_window.linear_window = 0.0;
  no_window.angular_window = 0.0;
  const std::optional<CorrelativeMatch> at_guess =
      matchScansCorrelative(from, to, Transform::Identity(), no_window);
  ASSERT_TRUE(at_guess.has_value());
  EXPECT_LT(at_guess->score, 0.5 * match->score);
}

TEST(MatchScansCorrelative, BranchAndBoundIsExact) {
  // coarse_factor 1: every block is one translation, bounded by its own score, so the search
  // is exhaustive. The pruned search must find the same pose and score.
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, 0.01, 3);
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, 0.01, 4);
  CorrelativeOptions options;
  options.linear_window = 0.4;
  options.angular_window = 0.25;
  const Transform guess = makePlanarTransform(0.1, 0.05, 0.1);
  const std::optional<CorrelativeMatch> pruned = matchScansCorrelative(from, to, guess, options);
  options.coarse_factor = 1;
  const std::optional<CorrelativeMatch> exhaustive =
      matchScansCorrelative(from, to, guess, options);
  ASSERT_TRUE(pruned.has_value());
  ASSERT_TRUE(exhaustive.has_value());
  EXPECT_NEAR(pruned->score, exhaustive->score, 1e-6);
  EXPECT_LT(translationError(pruned->transform, exhaustive->transform), 1e-9);
  EXPECT_LT(rotationError(pruned->transform, exhaustive->transform), 1e-9);
}

TEST(MatchScansCorrelative, ZeroWindowsReturnTheGuessProjectedOnThePlane) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo);
  CorrelativeOptions options;
  options.linear_window = 0.0;
  options.angular_window = 0.0;
  const Transform guess = makeTransform(0.2, -0.1, 0.4, 0.03, -0.02, 0.15);
  const std::optional<CorrelativeMatch> match = matchScansCorrelative(from, to, guess, options);
  ASSERT_TRUE(match.has_value());
  const XyzRpy pose = toXyzRpy(match->transform);
  EXPECT_NEAR(pose.x, 0.2, 1e-9);
  EXPECT_NEAR(pose.y, -0.1, 1e-9);
  EXPECT_EQ(pose.z, 0.0);
  EXPECT_NEAR(pose.roll, 0.0, 1e-12);
  EXPECT_NEAR(pose.pitch, 0.0, 1e-12);
  EXPECT_NEAR(pose.yaw, yawOf(guess), 1e-9);
}

TEST(MatchScansCorrelative, StaysWithinTheWindowOfTheGuess) {
  // The truth is 2 m away on x; the window reaches 0.5 m: the search cannot find it, and
  // answers within its window.
  const Transform far_offset = makePlanarTransform(2.0, 0.1, 0.05);
  const Transform pose_to = kPoseFrom * far_offset;
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, 0.01, 5);
  const std::vector<Eigen::Vector2f> to = simulateScan(pose_to, 0.01, 6);
  CorrelativeOptions options;
  options.linear_window = 0.5;
  options.angular_window = 0.2;
  const std::optional<CorrelativeMatch> match =
      matchScansCorrelative(from, to, Transform::Identity(), options);
  ASSERT_TRUE(match.has_value());
  const Eigen::Vector3d found = toPlanarVector(match->transform);
  EXPECT_LE(std::abs(found.x()), options.linear_window + 1e-9) << found.transpose();
  EXPECT_LE(std::abs(found.y()), options.linear_window + 1e-9) << found.transpose();
  EXPECT_LE(std::abs(found.z()), options.angular_window + 1e-9) << found.transpose();
  EXPECT_GT(translationError(match->transform, far_offset), 1.0);
  // Centred on the truth, the same window finds it.
  const std::optional<CorrelativeMatch> centred =
      matchScansCorrelative(from, to, makePlanarTransform(1.8, 0.3, 0.0), options);
  ASSERT_TRUE(centred.has_value());
  EXPECT_LT(translationError(centred->transform, far_offset), 2.0 * options.resolution);
  EXPECT_GT(centred->score, match->score);
}

TEST(MatchScansCorrelative, DoesNotDependOnWhereTheGuessLiesInTheWindow) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, 0.01, 7);
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, 0.01, 8);
  const CorrelativeOptions options;
  const Eigen::Vector3d truth = toPlanarVector(kOffset);
  // Two guesses on opposite sides of the truth: +-(25 cm, 20 cm, 8 degrees).
  const Transform above =
      makePlanarTransform(truth.x() + 0.25, truth.y() + 0.2, truth.z() + 8.0 * kDegree);
  const Transform below =
      makePlanarTransform(truth.x() - 0.25, truth.y() - 0.2, truth.z() - 8.0 * kDegree);
  const std::optional<CorrelativeMatch> a = matchScansCorrelative(from, to, above, options);
  const std::optional<CorrelativeMatch> b = matchScansCorrelative(from, to, below, options);
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(b.has_value());
  const double step = angularStep(to, options);
  const Eigen::Vector3d pa = toPlanarVector(a->transform), pb = toPlanarVector(b->transform);
  EXPECT_LE(std::abs(pa.x() - pb.x()), options.resolution + 1e-9)
      << pa.transpose() << " vs " << pb.transpose();
  EXPECT_LE(std::abs(pa.y() - pb.y()), options.resolution + 1e-9);
  EXPECT_LE(std::abs(normalizeAngle(pa.z() - pb.z())), step + 1e-9);
  // ... and both are the truth within one step, 25 cm and 8 degrees from their guesses.
  EXPECT_LE(std::abs(pa.x() - truth.x()), options.resolution);
  EXPECT_LE(std::abs(pb.y() - truth.y()), options.resolution);
  EXPECT_LE(std::abs(normalizeAngle(pb.z() - truth.z())), step);
}

TEST(MatchScansCorrelative, ReturnsNulloptWithFewerThanThreeUsablePoints) {
  const std::vector<Eigen::Vector2f> scan = simulateScan(kPoseFrom);
  const Transform guess = Transform::Identity();
  EXPECT_FALSE(matchScansCorrelative({}, scan, guess).has_value());
  EXPECT_FALSE(matchScansCorrelative(scan, {}, guess).has_value());
  EXPECT_FALSE(matchScansCorrelative(scan, {scan[0], scan[1]}, guess).has_value());
  EXPECT_FALSE(matchScansCorrelative({scan[0], scan[1]}, scan, guess).has_value());
  // Beyond max_range (30 m by default): left out, as are NaN points.
  const std::vector<Eigen::Vector2f> far(50, Eigen::Vector2f(40.0F, 5.0F));
  EXPECT_FALSE(matchScansCorrelative(scan, far, guess).has_value());
  EXPECT_FALSE(matchScansCorrelative(far, scan, guess).has_value());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector2f> nans(50, Eigen::Vector2f(nan, 1.0F));
  EXPECT_FALSE(matchScansCorrelative(scan, nans, guess).has_value());
  nans.push_back(scan[0]);
  nans.push_back(scan[1]);
  nans.push_back(far[0]);
  EXPECT_FALSE(matchScansCorrelative(scan, nans, guess).has_value()) << "2 usable points";
  // Three usable points are enough, and only those are counted.
  nans.push_back(scan[90]);
  const std::optional<CorrelativeMatch> three = matchScansCorrelative(scan, nans, guess);
  ASSERT_TRUE(three.has_value());
  EXPECT_EQ(three->points, 3U);
  // A smaller max_range leaves out points that the default keeps.
  CorrelativeOptions options;
  options.max_range = 0.01;
  EXPECT_FALSE(matchScansCorrelative(scan, scan, guess, options).has_value());
}

TEST(RegisterScansSearched, RecoversAnOffsetBeyondTheCorrectionLimitsOfIcp) {
  const LaserScan from = laserScan(kPoseFrom, 0.01, 11);
  const LaserScan to = laserScan(kPoseTo, 0.01, 12);
  const RegistrationResult searched =
      registerScansSearched(from, to, Transform::Identity(), CorrelativeOptions(), IcpOptions());
  ASSERT_TRUE(searched.accepted()) << searched.message;
  EXPECT_LT(translationError(searched.transform, kOffset), 0.01);
  EXPECT_LT(rotationError(searched.transform, kOffset), 0.2 * kDegree);
  EXPECT_TRUE(searched.message.empty());
  EXPECT_GT(searched.inliers, 360 / 2);  // half the beams

  // ICP alone from the same guess: the 36 cm / 12 degree correction exceeds its limits.
  const RegistrationResult icp = registerScans2d(from, to, Transform::Identity(), IcpOptions());
  EXPECT_EQ(icp.status, RegistrationStatus::kCorrectionTooLarge) << icp.message;
}

TEST(RegisterScansSearched, RecoversARotationThatIcpAloneAcceptsWrong) {
  // 19 degrees (within the search's 20), no translation: ICP from the identity stays in a
  // local optimum within its correction limits, and accepts it.
  const Transform offset = makePlanarTransform(0.0, 0.0, 19.0 * kDegree);
  const LaserScan from = laserScan(kPoseFrom, 0.01, 11);
  const LaserScan to = laserScan(kPoseFrom * offset, 0.01, 12);
  const RegistrationResult searched =
      registerScansSearched(from, to, Transform::Identity(), CorrelativeOptions(), IcpOptions());
  ASSERT_TRUE(searched.accepted()) << searched.message;
  EXPECT_LT(translationError(searched.transform, offset), 0.01);
  EXPECT_LT(rotationError(searched.transform, offset), 0.2 * kDegree);
  const RegistrationResult icp = registerScans2d(from, to, Transform::Identity(), IcpOptions());
  if (icp.accepted()) {
    EXPECT_GT(rotationError(icp.transform, offset), 10.0 * kDegree);
  }
}

TEST(RegisterScansSearched, RegistersLaserScansInTheirRobotFrames) {
  // The laser sits 30 cm ahead of the robot centre, turned by 0.1 rad.
  const Transform T_robot_laser = makePlanarTransform(0.3, 0.05, 0.1);
  const LaserScan from = laserScan(kPoseFrom, 0.01, 13, T_robot_laser);
  const LaserScan to = laserScan(kPoseTo, 0.01, 14, T_robot_laser);
  const RegistrationResult result =
      registerScansSearched(from, to, Transform::Identity(), CorrelativeOptions(), IcpOptions());
  ASSERT_TRUE(result.accepted()) << result.message;
  EXPECT_LT(translationError(result.transform, kOffset), 0.01);
  EXPECT_LT(rotationError(result.transform, kOffset), 0.2 * kDegree);

  LaserScan broken = to;
  broken.T_robot_laser.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(registerScansSearched(from, broken, Transform::Identity(), CorrelativeOptions(),
                                     IcpOptions()),
               DataError);
}

TEST(RegisterScansSearched, RejectsScansWithFewerThanThreeUsablePoints) {
  const LaserScan scan = laserScan(kPoseFrom);
  const auto expectRejected = [](const RegistrationResult& result) {
    EXPECT_EQ(result.status, RegistrationStatus::kTooFewCorrespondences) << result.message;
    EXPECT_FALSE(result.accepted());
    EXPECT_FALSE(result.message.empty());
    EXPECT_NE(result.message.find("fewer than 3"), std::string::npos) << result.message;
    EXPECT_TRUE(result.transform.isApprox(Transform::Identity()));
  };
  const CorrelativeOptions search;
  const IcpOptions icp;
  const Transform guess = makePlanarTransform(0.1, 0.0, 0.0);
  expectRejected(registerScansSearched(LaserScan(), scan, guess, search, icp));
  expectRejected(registerScansSearched(scan, LaserScan(), guess, search, icp));
  // Every reading invalid (NaN): no point at all.
  LaserScan nans = scan;
  std::fill(nans.ranges.begin(), nans.ranges.end(), std::numeric_limits<float>::quiet_NaN());
  expectRejected(registerScansSearched(scan, nans, guess, search, icp));
  // Two points.
  LaserScan two;
  two.points = {Eigen::Vector2f(1.0F, 0.0F), Eigen::Vector2f(0.0F, 1.0F)};
  expectRejected(registerScansSearched(two, scan, guess, search, icp));
  // Valid returns, all beyond the search's max_range: the search has nothing, although ICP
  // alone would have every point.
  CorrelativeOptions short_range;
  short_range.max_range = 1.0;
  LaserScan far = scan;
  for (float& range : far.ranges) range += 2.0F;
  expectRejected(registerScansSearched(far, far, Transform::Identity(), short_range, icp));
  EXPECT_TRUE(registerScans2d(far, far, Transform::Identity(), icp).accepted());
}

}  // namespace
}  // namespace engram::registration
