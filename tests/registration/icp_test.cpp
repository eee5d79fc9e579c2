// 2D ICP on synthetic scans with a known transform: a simulated laser in a room of wall
// segments, seen from two poses.
#include "engram/registration/icp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>

#include "engram/core/errors.hpp"
#include "synthetic_room.hpp"

namespace engram::registration {
namespace {

using testing::castRay;
using testing::Segment;

// A 8 m x 6 m room with a box, a pillar and a slanted wall: enough structure to fix x, y, yaw.
std::vector<Segment> room() {
  const auto box = [](double x0, double y0, double x1, double y1) {
    return std::vector<Segment>{
        {{x0, y0}, {x1, y0}}, {{x1, y0}, {x1, y1}}, {{x1, y1}, {x0, y1}}, {{x0, y1}, {x0, y0}}};
  };
  std::vector<Segment> walls = box(-4.0, -3.0, 4.0, 3.0);
  for (const Segment& s : box(1.0, 0.5, 1.6, 1.1)) walls.push_back(s);
  for (const Segment& s : box(-2.2, -1.5, -2.0, -1.3)) walls.push_back(s);
  walls.push_back({{-3.0, 1.5}, {-1.5, 2.8}});
  return walls;
}

struct ScanOptions {
  int beams = 360;
  double field_of_view = 2.0 * M_PI;
  double noise = 0.0;  // range noise, metres
  std::uint32_t seed = 1;
};

// The points a laser at T_world_laser sees, in the laser frame.
std::vector<Eigen::Vector2f> simulateScan(const Transform& T_world_laser,
                                          const ScanOptions& scan = {}) {
  const std::vector<Segment> walls = room();
  std::mt19937 random(scan.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Vector3d pose = toPlanarVector(T_world_laser);
  std::vector<Eigen::Vector2f> points;
  for (int i = 0; i < scan.beams; ++i) {
    const double angle = -0.5 * scan.field_of_view + scan.field_of_view * i / scan.beams;
    const Eigen::Vector2d direction(std::cos(pose.z() + angle), std::sin(pose.z() + angle));
    double range = castRay(walls, pose.head<2>(), direction);
    if (!std::isfinite(range)) continue;
    range += scan.noise * noise(random);
    points.emplace_back(static_cast<float>(range * std::cos(angle)),
                        static_cast<float>(range * std::sin(angle)));
  }
  return points;
}

std::vector<Eigen::Vector2f> transformed(const Transform& T,
                                         const std::vector<Eigen::Vector2f>& points) {
  std::vector<Eigen::Vector2f> result;
  for (const Eigen::Vector2f& p : points) {
    const Eigen::Vector3d q = T * Eigen::Vector3d(p.x(), p.y(), 0.0);
    result.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
  }
  return result;
}

double translationError(const Transform& estimate, const Transform& truth) {
  return (truth.inverse() * estimate).translation().norm();
}
double rotationError(const Transform& estimate, const Transform& truth) {
  return rotationAngle(truth.inverse() * estimate);
}

const Transform kPoseFrom = makePlanarTransform(-0.5, 0.2, 0.3);
const Transform kPoseTo = makePlanarTransform(-0.1, 0.35, 0.42);
const Transform kTruth = kPoseFrom.inverse() * kPoseTo;  // T_from_to
// The guess is off by 6 cm and 2.3 degrees, as odometry over a short move can be.
const Transform kGuess = kTruth * makePlanarTransform(0.05, -0.035, 0.04);

class RegisterScans2dMetric : public ::testing::TestWithParam<IcpErrorMetric> {
 protected:
  IcpOptions options() const {
    IcpOptions options;
    options.metric = GetParam();
    return options;
  }
  // For the tests of the fixed point on identical point sets: point-to-point approaches it
  // linearly, so iterate to a tight threshold; and the two sets overlap fully, so trim
  // nothing (trimming assumes partial overlap, Chetverikov 2002: on a full overlap it drops
  // the pairs that pull point-to-point out of a slide, and it can stall 1 degree short).
  IcpOptions exactOptions() const {
    IcpOptions options = this->options();
    options.convergence_translation = 1e-7;
    options.convergence_rotation = 1e-7;
    options.max_iterations = 300;
    options.trim_ratio = 1.0;
    return options;
  }
};

TEST(IcpOptions, DefaultsAreValid) {
  EXPECT_EQ(IcpOptions().validate(), std::nullopt);
}

TEST(IcpOptions, ValidateNamesTheViolatedField) {
  IcpOptions options;
  options.trim_ratio = 0.0;
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_NE(options.validate()->find("IcpOptions::trim_ratio"), std::string::npos)
      << *options.validate();
  options = IcpOptions();
  options.max_correspondence_distance = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_NE(options.validate()->find("max_correspondence_distance"), std::string::npos);
  options = IcpOptions();
  options.min_correspondence_ratio = 1.5;
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_NE(options.validate()->find("min_correspondence_ratio"), std::string::npos);
  options = IcpOptions();
  options.normal_neighbors = 1;
  EXPECT_TRUE(options.validate().has_value());
  options = IcpOptions();
  options.max_iterations = 0;
  EXPECT_TRUE(options.validate().has_value());
}

TEST(RegisterScans2d, InvalidOptionsThrow) {
  IcpOptions options;
  options.max_translation_correction = -1.0;
  const std::vector<Eigen::Vector2f> scan = simulateScan(kPoseFrom);
  EXPECT_THROW(registerScans2d(scan, scan, Transform::Identity(), options), InvalidOptionsError);
}

TEST(RegisterScans2d, NonFiniteGuessIsAPreconditionFailure) {
  const std::vector<Eigen::Vector2f> scan = simulateScan(kPoseFrom);
  Transform guess = Transform::Identity();
  guess.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(registerScans2d(scan, scan, guess), LogicError);
}

TEST_P(RegisterScans2dMetric, RecoversAKnownTransformExactlyOnTheSamePoints) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> to = transformed(kTruth.inverse(), from);
  const RegistrationResult result = registerScans2d(from, to, kGuess, exactOptions());
  ASSERT_TRUE(result.accepted()) << result.message;
  EXPECT_LT(translationError(result.transform, kTruth), 1e-4);
  EXPECT_LT(rotationError(result.transform, kTruth), 1e-4);
  EXPECT_LT(result.inlier_rmse, 1e-4);
  EXPECT_TRUE(result.message.empty());
}

TEST_P(RegisterScans2dMetric, RecoversTheTransformBetweenTwoNoisyScans) {
  ScanOptions scan;
  scan.noise = 0.01;
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, scan);
  scan.seed = 2;
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, scan);
  const RegistrationResult result = registerScans2d(from, to, kGuess, options());
  ASSERT_TRUE(result.accepted()) << result.message;
  // The scans sample the walls at different places: point-to-point is biased by that.
  const bool point_to_line = GetParam() == IcpErrorMetric::kPointToLine;
  EXPECT_LT(translationError(result.transform, kTruth), point_to_line ? 0.01 : 0.02);
  EXPECT_LT(rotationError(result.transform, kTruth), (point_to_line ? 0.5 : 1.0) * M_PI / 180.0);
  // The residuals reflect the 1 cm range noise, and the information matrix follows them.
  EXPECT_GT(result.inlier_rmse, 0.002);
  EXPECT_LT(result.inlier_rmse, 0.03);
  // Information: the residual variance with the shape of J^T J averaged over the pairs,
  // symmetric, positive definite, the plane fixed, and the standard deviation of x that of one
  // residual up to the geometry (about half the walls constrain x) -- not the sigma / sqrt(n)
  // of n independent residuals, which the translation error above (1-2 cm) would belie.
  EXPECT_TRUE(result.information.isApprox(result.information.transpose(), 1e-12));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(result.information).eigenvalues().minCoeff(),
            0.0);
  EXPECT_DOUBLE_EQ(result.information(2, 2), 1e6);
  const Matrix6d covariance = result.information.inverse();
  const double sigma_x = std::sqrt(covariance(0, 0));
  EXPECT_GT(sigma_x, 0.5 * result.inlier_rmse);
  EXPECT_LT(sigma_x, 5.0 * result.inlier_rmse);
  EXPECT_GT(3.0 * sigma_x, translationError(result.transform, kTruth))
      << "the error is within 3 sigma";
}

// Two parallel walls 2 m apart and 40 m long, sampled every `spacing` metres from `offset`.
std::vector<Eigen::Vector2f> corridor(double offset, double spacing, double noise,
                                      std::uint32_t seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> jitter(0.0, noise > 0.0 ? noise : 1.0);
  std::vector<Eigen::Vector2f> points;
  for (double x = -20.0 + offset; x < 20.0; x += spacing) {
    for (const double y : {1.0, -1.0}) {
      points.emplace_back(static_cast<float>(x),
                          static_cast<float>(y + (noise > 0.0 ? jitter(random) : 0.0)));
    }
  }
  return points;
}

TEST(RegisterScans2d, AStraightCorridorIsDegenerateAlongItsWalls) {
  const Transform truth = makePlanarTransform(0.3, 0.02, 0.01);
  const std::vector<Eigen::Vector2f> from = corridor(0.0, 0.1, 0.0, 1);
  const std::vector<Eigen::Vector2f> to = transformed(truth.inverse(), corridor(0.05, 0.1, 0.0, 2));
  const RegistrationResult result = registerScans2d(from, to, makePlanarTransform(0.25, 0.0, 0.0));
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate) << result.message;
  EXPECT_NE(result.message.find("corridor"), std::string::npos) << result.message;
}

TEST(RegisterScans2d, ANoisyCorridorIsWeakAlongItsWallsInTheInformation) {
  // Noisy walls tilt the fitted normals enough to pass the degeneracy test; the information
  // must still say that the slide along the corridor is far less known than across it.
  const Transform truth = makePlanarTransform(0.3, 0.02, 0.01);
  const std::vector<Eigen::Vector2f> from = corridor(0.0, 0.1, 0.01, 1);
  const std::vector<Eigen::Vector2f> to =
      transformed(truth.inverse(), corridor(0.05, 0.1, 0.01, 2));
  const RegistrationResult result = registerScans2d(from, to, makePlanarTransform(0.25, 0.0, 0.0));
  if (!result.accepted()) {
    EXPECT_EQ(result.status, RegistrationStatus::kDegenerate) << result.message;
    return;
  }
  const Matrix6d covariance = result.information.inverse();
  EXPECT_GT(std::sqrt(covariance(0, 0)), 5.0 * std::sqrt(covariance(1, 1)));
}

TEST_P(RegisterScans2dMetric, IsRobustToClutterAndPartialOverlap) {
  ScanOptions scan;
  scan.noise = 0.01;
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, scan);
  // `to` sees 240 of 360 degrees, and a quarter of its points hit people and chairs that
  // `from` did not see: random points in front of the walls.
  scan.seed = 3;
  scan.beams = 240;
  scan.field_of_view = 240.0 * M_PI / 180.0;
  std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, scan);
  std::mt19937 random(7);
  std::uniform_real_distribution<float> shrink(0.3F, 0.9F);
  for (std::size_t i = 0; i < to.size(); i += 4) to[i] *= shrink(random);
  const RegistrationResult result = registerScans2d(from, to, kGuess, options());
  ASSERT_TRUE(result.accepted()) << result.message;
  EXPECT_LT(translationError(result.transform, kTruth), 0.02);
  EXPECT_LT(rotationError(result.transform, kTruth), 1.0 * M_PI / 180.0);
  EXPECT_LT(result.inliers, static_cast<int>(to.size()));
}

TEST_P(RegisterScans2dMetric, IsDeterministic) {
  ScanOptions scan;
  scan.noise = 0.01;
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, scan);
  scan.seed = 5;
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, scan);
  const RegistrationResult first = registerScans2d(from, to, kGuess, options());
  const RegistrationResult second = registerScans2d(from, to, kGuess, options());
  ASSERT_TRUE(first.accepted()) << first.message;
  EXPECT_TRUE(first.transform.matrix() == second.transform.matrix());
  EXPECT_EQ(first.inlier_indices, second.inlier_indices);
  EXPECT_EQ(first.inlier_rmse, second.inlier_rmse);
}

TEST_P(RegisterScans2dMetric, RejectsEmptyAndTinyScans) {
  const std::vector<Eigen::Vector2f> scan = simulateScan(kPoseFrom);
  RegistrationResult result = registerScans2d({}, scan, kGuess, options());
  EXPECT_EQ(result.status, RegistrationStatus::kTooFewCorrespondences);
  EXPECT_NE(result.message.find("`from`"), std::string::npos) << result.message;
  result = registerScans2d(scan, {}, kGuess, options());
  EXPECT_EQ(result.status, RegistrationStatus::kTooFewCorrespondences);
  EXPECT_NE(result.message.find("`to`"), std::string::npos) << result.message;
  result = registerScans2d(scan, {scan[0], scan[1]}, kGuess, options());
  EXPECT_EQ(result.status, RegistrationStatus::kTooFewCorrespondences);
  EXPECT_FALSE(result.accepted());
  EXPECT_TRUE(result.transform.isApprox(Transform::Identity()));
}

TEST_P(RegisterScans2dMetric, RejectsScansOfNaNs) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector2f> nans(100, Eigen::Vector2f(nan, 1.0F));
  const std::vector<Eigen::Vector2f> scan = simulateScan(kPoseFrom);
  const RegistrationResult result = registerScans2d(scan, nans, kGuess, options());
  EXPECT_EQ(result.status, RegistrationStatus::kTooFewCorrespondences);
  EXPECT_NE(result.message.find("0 finite points (of 100)"), std::string::npos) << result.message;
}

TEST_P(RegisterScans2dMetric, IgnoresNaNPointsAmongValidOnes) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  std::vector<Eigen::Vector2f> to = transformed(kTruth.inverse(), from);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < to.size(); i += 10) to[i] = Eigen::Vector2f(nan, nan);
  const RegistrationResult result = registerScans2d(from, to, kGuess, exactOptions());
  ASSERT_TRUE(result.accepted()) << result.message;
  EXPECT_LT(translationError(result.transform, kTruth), 1e-4);
  for (int index : result.inlier_indices)
    EXPECT_NE(index % 10, 0) << "NaN point " << index << " used";
}

TEST_P(RegisterScans2dMetric, RejectsCoincidentPointsAsDegenerate) {
  const std::vector<Eigen::Vector2f> same(50, Eigen::Vector2f(1.0F, 2.0F));
  const std::vector<Eigen::Vector2f> scan = simulateScan(kPoseFrom);
  RegistrationResult result = registerScans2d(same, scan, kGuess, options());
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
  EXPECT_NE(result.message.find("coincide"), std::string::npos) << result.message;
  result = registerScans2d(scan, same, kGuess, options());
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
}

TEST_P(RegisterScans2dMetric, RejectsOneStraightWallAsDegenerate) {
  std::vector<Eigen::Vector2f> wall;
  for (int i = 0; i < 200; ++i) wall.emplace_back(2.0F, -2.0F + 0.02F * static_cast<float>(i));
  const RegistrationResult result =
      registerScans2d(wall, wall, makePlanarTransform(0.0, 0.05, 0.0), options());
  EXPECT_EQ(result.status, RegistrationStatus::kDegenerate);
  EXPECT_NE(result.message.find("collinear"), std::string::npos) << result.message;
}

TEST_P(RegisterScans2dMetric, RejectsACorrectionLargerThanAllowed) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> to = transformed(kTruth.inverse(), from);
  IcpOptions options = exactOptions();
  options.max_translation_correction = 0.02;  // the guess is 6 cm off
  RegistrationResult result = registerScans2d(from, to, kGuess, options);
  EXPECT_EQ(result.status, RegistrationStatus::kCorrectionTooLarge);
  EXPECT_NE(result.message.find("max_translation_correction 0.020"), std::string::npos)
      << result.message;
  EXPECT_NE(result.message.find("0.061 m"), std::string::npos) << result.message;
  options = exactOptions();
  options.max_rotation_correction = 0.01;  // the guess is 0.04 rad off
  result = registerScans2d(from, to, kGuess, options);
  EXPECT_EQ(result.status, RegistrationStatus::kCorrectionTooLarge);
  // The same pair with the defaults is accepted: the check is what rejected it.
  EXPECT_TRUE(registerScans2d(from, to, kGuess, exactOptions()).accepted());
}

TEST_P(RegisterScans2dMetric, RejectsALowCorrespondenceRatio) {
  // `to` holds a fifth of `from`'s points plus unrelated points 5 m away.
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> seen = transformed(kTruth.inverse(), from);
  std::vector<Eigen::Vector2f> to;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    to.push_back(i % 5 == 0 ? seen[i] : Eigen::Vector2f(seen[i] + Eigen::Vector2f(40.0F, 40.0F)));
  }
  IcpOptions options = this->options();
  options.min_correspondence_ratio = 0.5;
  const RegistrationResult result = registerScans2d(from, to, kGuess, options);
  EXPECT_EQ(result.status, RegistrationStatus::kTooFewInliers);
  EXPECT_NE(result.message.find("correspondence ratio 0.200"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find("min_correspondence_ratio 0.500"), std::string::npos)
      << result.message;
}

TEST_P(RegisterScans2dMetric, RejectsWhenTheIterationsEndBeforeConvergence) {
  ScanOptions scan;
  scan.noise = 0.01;
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom, scan);
  scan.seed = 9;
  const std::vector<Eigen::Vector2f> to = simulateScan(kPoseTo, scan);
  IcpOptions options = this->options();
  options.max_iterations = 1;
  const RegistrationResult result = registerScans2d(from, to, kGuess, options);
  EXPECT_EQ(result.status, RegistrationStatus::kNotConverged);
  EXPECT_NE(result.message.find("not converged in 1 iterations"), std::string::npos)
      << result.message;
}

TEST_P(RegisterScans2dMetric, RejectsScansTooFarApartToMatch) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> to = transformed(kTruth.inverse(), from);
  // A guess 1 m off: no point of `to` lands within 0.1 m of a wall of `from` often enough.
  const RegistrationResult result =
      registerScans2d(from, to, kTruth * makePlanarTransform(1.0, 0.7, 0.0), options());
  EXPECT_FALSE(result.accepted());
  EXPECT_FALSE(result.message.empty());
  EXPECT_TRUE(result.transform.isApprox(Transform::Identity()))
      << "a rejection carries no transform";
}

TEST_P(RegisterScans2dMetric, GivesAPlanarResultForANonPlanarGuess) {
  const std::vector<Eigen::Vector2f> from = simulateScan(kPoseFrom);
  const std::vector<Eigen::Vector2f> to = transformed(kTruth.inverse(), from);
  const Transform guess = kGuess * makeTransform(0.0, 0.0, 0.3, 0.02, -0.03, 0.0);
  const RegistrationResult result = registerScans2d(from, to, guess, exactOptions());
  ASSERT_TRUE(result.accepted()) << result.message;
  const XyzRpy pose = toXyzRpy(result.transform);
  EXPECT_EQ(pose.z, 0.0);
  EXPECT_NEAR(pose.roll, 0.0, 1e-12);
  EXPECT_NEAR(pose.pitch, 0.0, 1e-12);
  EXPECT_LT(translationError(result.transform, kTruth), 1e-4);
}

TEST_P(RegisterScans2dMetric, RegistersLaserScansInTheirRobotFrames) {
  // The laser sits 30 cm ahead of the robot centre, turned by 0.1 rad; the scans are ranges.
  const Transform T_robot_laser = makePlanarTransform(0.3, 0.05, 0.1);
  const auto laserScan = [&](const Transform& T_world_robot) {
    LaserScan scan;
    scan.angle_min = static_cast<float>(-M_PI);
    scan.angle_increment = static_cast<float>(2.0 * M_PI / 360.0);
    scan.range_min = 0.05F;
    scan.range_max = 30.0F;
    scan.T_robot_laser = T_robot_laser;
    const std::vector<Segment> walls = room();
    const Eigen::Vector3d pose = toPlanarVector(T_world_robot * T_robot_laser);
    for (int i = 0; i < 360; ++i) {
      const double angle = scan.angle_min + i * static_cast<double>(scan.angle_increment);
      const double range =
          castRay(walls, pose.head<2>(),
                  Eigen::Vector2d(std::cos(pose.z() + angle), std::sin(pose.z() + angle)));
      scan.ranges.push_back(std::isfinite(range) ? static_cast<float>(range) : 0.0F);
    }
    return scan;
  };
  const LaserScan from = laserScan(kPoseFrom);
  const LaserScan to = laserScan(kPoseTo);
  const RegistrationResult result = registerScans2d(from, to, kGuess, options());
  ASSERT_TRUE(result.accepted()) << result.message;
  EXPECT_LT(translationError(result.transform, kTruth),
            GetParam() == IcpErrorMetric::kPointToLine ? 0.003 : 0.01);
  EXPECT_LT(rotationError(result.transform, kTruth),
            (GetParam() == IcpErrorMetric::kPointToLine ? 0.3 : 1.0) * M_PI / 180.0);

  LaserScan broken = to;
  broken.T_robot_laser.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(registerScans2d(from, broken, kGuess, options()), DataError);
}

INSTANTIATE_TEST_SUITE_P(Metrics, RegisterScans2dMetric,
                         ::testing::Values(IcpErrorMetric::kPointToPoint,
                                           IcpErrorMetric::kPointToLine),
                         [](const ::testing::TestParamInfo<IcpErrorMetric>& info) {
                           return info.param == IcpErrorMetric::kPointToLine
                                      ? std::string("PointToLine")
                                      : std::string("PointToPoint");
                         });

}  // namespace
}  // namespace engram::registration
