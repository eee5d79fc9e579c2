// The branch-and-bound scan-to-submap matcher on synthetic scans: a pose recovered from metres
// and tens of degrees off, the same optimum as the exhaustive search, a scan of another place
// refused.
#include "engram/registration/branch_and_bound_matcher.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "engram/core/errors.hpp"
#include "engram/registration/correlative_scan_matcher.hpp"
#include "synthetic_room.hpp"

namespace engram::registration {
namespace {

constexpr double kDegree = M_PI / 180.0;

// The returns of the L-shaped room's scan at `pose`, in the robot frame (laser at the centre).
std::vector<Eigen::Vector2f> roomPoints(const Transform& pose, std::uint32_t seed,
                                        double noise = 0.01) {
  return testing::lShapedRoomScan(pose, Transform::Identity(), noise, seed).toPoints();
}

// A submap of three scans of the room placed exactly, in the frame of the first.
std::vector<Eigen::Vector2f> roomSubmap(const Transform& origin) {
  std::vector<Eigen::Vector2f> points;
  std::uint32_t seed = 100;
  for (const Transform& pose : {origin, makePlanarTransform(4.0, 1.5, 0.3),
                                makePlanarTransform(1.5, 5.0, 1.6)}) {
    const Transform relative = origin.inverse() * pose;
    for (const Eigen::Vector2f& point : roomPoints(pose, seed++)) {
      points.push_back((relative * Eigen::Vector3d(point.x(), point.y(), 0.0))
                           .head<2>()
                           .cast<float>());
    }
  }
  return points;
}

TEST(BranchAndBoundOptions, DefaultsAreValidAndViolationsAreNamed) {
  EXPECT_EQ(BranchAndBoundOptions().validate(), std::nullopt);
  const auto expectNamed = [](const BranchAndBoundOptions& options, const std::string& field) {
    const std::optional<std::string> error = options.validate();
    ASSERT_TRUE(error.has_value()) << field;
    EXPECT_NE(error->find(field), std::string::npos) << *error;
    EXPECT_THROW(BranchAndBoundMatcher(roomSubmap(Transform::Identity()), options),
                 InvalidOptionsError);
  };
  BranchAndBoundOptions options;
  options.resolution = 0.0;
  expectNamed(options, "BranchAndBoundOptions::resolution");
  options = BranchAndBoundOptions();
  options.depth = 0;
  expectNamed(options, "BranchAndBoundOptions::depth");
  options.depth = 11;
  expectNamed(options, "BranchAndBoundOptions::depth");
  options = BranchAndBoundOptions();
  options.min_score = 0.0;
  expectNamed(options, "BranchAndBoundOptions::min_score");
  options = BranchAndBoundOptions();
  options.max_range = std::numeric_limits<double>::quiet_NaN();
  expectNamed(options, "BranchAndBoundOptions::max_range");
  EXPECT_THROW(BranchAndBoundMatcher({Eigen::Vector2f(1.0F, 0.0F)}), DataError);
  const BranchAndBoundMatcher matcher(roomSubmap(Transform::Identity()));
  EXPECT_THROW(matcher.match(roomPoints(Transform::Identity(), 1), Transform::Identity(), -1.0, 0.1),
               InvalidOptionsError);
}

TEST(BranchAndBoundMatcher, RecoversAPoseFromMetresAndDegreesOff) {
  const Transform origin = makePlanarTransform(1.5, 1.5, 0.0);
  const BranchAndBoundMatcher matcher(roomSubmap(origin));
  // The scan is taken 2.5 m and 35 degrees away from where the guess puts it.
  const Transform truth = origin.inverse() * makePlanarTransform(4.5, 1.8, 0.8);
  const Transform guess = truth * makePlanarTransform(-1.5, 2.0, -35.0 * kDegree);
  const std::optional<CorrelativeMatch> found =
      matcher.match(roomPoints(origin * truth, 7), guess, 3.0, 45.0 * kDegree);
  ASSERT_TRUE(found.has_value());
  const Transform error = truth.inverse() * found->transform;
  EXPECT_LT(error.translation().norm(), 0.05) << error.matrix();
  EXPECT_LT(rotationAngle(error), 1.0 * kDegree);
  EXPECT_GT(found->score, 0.6);
  // Every heading: the same pose.
  const std::optional<CorrelativeMatch> any_heading =
      matcher.match(roomPoints(origin * truth, 7), guess, 3.0, M_PI);
  ASSERT_TRUE(any_heading.has_value());
  const Transform any_error = truth.inverse() * any_heading->transform;
  EXPECT_LT(any_error.translation().norm(), 0.05);
  EXPECT_LT(rotationAngle(any_error), 1.0 * kDegree);
}

TEST(BranchAndBoundMatcher, FindsTheExhaustiveSearchsOptimum) {
  // Within the correlative matcher's own window both searches are exact on the same kernel
  // grid: the same best score.
  const Transform origin = makePlanarTransform(1.5, 1.5, 0.0);
  const std::vector<Eigen::Vector2f> submap = roomSubmap(origin);
  const Transform truth = origin.inverse() * makePlanarTransform(2.0, 1.2, 0.1);
  const Transform guess = truth * makePlanarTransform(0.2, -0.15, 0.05);
  const std::vector<Eigen::Vector2f> scan = roomPoints(origin * truth, 9, 0.03);
  CorrelativeOptions exhaustive;
  exhaustive.coarse_factor = 1;  // no bound at all: every pose scored
  exhaustive.linear_window = 0.3;
  exhaustive.angular_window = 0.1;
  const std::optional<CorrelativeMatch> reference =
      matchScansCorrelative(submap, scan, guess, exhaustive);
  ASSERT_TRUE(reference.has_value());
  BranchAndBoundOptions options;
  options.min_score = 0.05;
  const std::optional<CorrelativeMatch> found =
      BranchAndBoundMatcher(submap, options).match(scan, guess, 0.3, 0.1);
  ASSERT_TRUE(found.has_value());
  EXPECT_NEAR(found->score, reference->score, 1e-5);
}

TEST(BranchAndBoundMatcher, RefusesAScanOfAnotherPlace) {
  const Transform origin = makePlanarTransform(1.5, 1.5, 0.0);
  const BranchAndBoundMatcher matcher(roomSubmap(origin));
  // A corridor 2 m wide with doors every 3 m: a place the room does not have.
  std::vector<testing::Segment> corridor = {{{-10.0, 0.0}, {10.0, 0.0}}};
  for (double x = -10.0; x < 10.0; x += 3.0) {
    corridor.push_back({{x, 2.0}, {x + 2.0, 2.0}});
    corridor.push_back({{x + 2.0, 2.0}, {x + 2.0, 3.0}});
  }
  std::vector<Eigen::Vector2f> scan;
  for (int beam = 0; beam < 360; ++beam) {
    const double angle = -M_PI + beam * M_PI / 180.0;
    const double range = testing::castRay(corridor, Eigen::Vector2d(0.0, 1.0),
                                          Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    if (std::isfinite(range) && range < 30.0) {
      scan.emplace_back(static_cast<float>(range * std::cos(angle)),
                        static_cast<float>(range * std::sin(angle)));
    }
  }
  ASSERT_GT(scan.size(), 100u);
  EXPECT_FALSE(matcher.match(scan, Transform::Identity(), 4.0, M_PI).has_value());
  // Fewer than 3 points: nothing to match.
  EXPECT_FALSE(matcher
                   .match({Eigen::Vector2f(1.0F, 0.0F), Eigen::Vector2f(2.0F, 0.0F)},
                          Transform::Identity(), 1.0, 0.1)
                   .has_value());
}

// The returns at `origin` (x, y) of two parallel walls, 2 m apart and 60 m long: a corridor that
// looks the same a metre on, beyond the scan's 30 m reach.
std::vector<Eigen::Vector2f> corridorPoints(double x, double y) {
  const std::vector<testing::Segment> walls = {{{-30.0, 0.0}, {30.0, 0.0}},
                                               {{-30.0, 2.0}, {30.0, 2.0}}};
  std::vector<Eigen::Vector2f> scan;
  for (int beam = 0; beam < 360; ++beam) {
    const double angle = -M_PI + beam * M_PI / 180.0;
    const double range = testing::castRay(walls, Eigen::Vector2d(x, y),
                                          Eigen::Vector2d(std::cos(angle), std::sin(angle)));
    if (std::isfinite(range) && range < 20.0) {
      scan.emplace_back(static_cast<float>(range * std::cos(angle)),
                        static_cast<float>(range * std::sin(angle)));
    }
  }
  return scan;
}

TEST(BranchAndBoundMatcher, AmongPosesTheScanCannotTellApartTheNearestToThePriorIsReturned) {
  // The submap's walls (densely sampled, as a submap merged from many scans is) seen from
  // (0, 1), the scan 1 m down the corridor: every pose along it scores alike, and the prior
  // (where the robot's motion puts the scan) decides.
  std::vector<Eigen::Vector2f> walls;
  for (double x = -25.0; x <= 25.0; x += 0.02) {
    walls.emplace_back(static_cast<float>(x), -1.0F);
    walls.emplace_back(static_cast<float>(x), 1.0F);
  }
  const BranchAndBoundMatcher matcher(walls);
  const std::vector<Eigen::Vector2f> scan = corridorPoints(1.0, 1.0);
  for (const double prior_x : {-1.2, 0.0, 1.0, 1.6}) {
    const std::optional<CorrelativeMatch> found =
        matcher.matchNearest(scan, Transform::Identity(), 2.0, 0.5,
                             makePlanarTransform(prior_x, 0.0, 0.0), 0.97);
    ASSERT_TRUE(found.has_value()) << prior_x;
    EXPECT_NEAR(found->transform.translation().x(), prior_x, 0.06) << prior_x;
    // Across the corridor and in heading the scan is exact.
    EXPECT_NEAR(found->transform.translation().y(), 0.0, 0.06) << prior_x;
    EXPECT_NEAR(std::atan2(found->transform.linear()(1, 0), found->transform.linear()(0, 0)),
                0.0, 0.02) << prior_x;
  }
  EXPECT_THROW(matcher.matchNearest(scan, Transform::Identity(), 2.0, 0.5,
                                    Transform::Identity(), 0.0),
               InvalidOptionsError);
}

TEST(BranchAndBoundMatcher, APriorDoesNotMoveAPoseTheScanDetermines) {
  // In the room the scan fits one pose: a prior a metre and 20 degrees off changes nothing.
  const Transform origin = makePlanarTransform(1.5, 1.5, 0.0);
  const BranchAndBoundMatcher matcher(roomSubmap(origin));
  const Transform truth = origin.inverse() * makePlanarTransform(3.0, 2.0, 0.4);
  const std::vector<Eigen::Vector2f> scan = roomPoints(origin * truth, 11);
  const Transform prior = truth * makePlanarTransform(1.0, -0.5, -20.0 * kDegree);
  const std::optional<CorrelativeMatch> nearest =
      matcher.matchNearest(scan, prior, 2.0, 45.0 * kDegree, prior, 0.97);
  ASSERT_TRUE(nearest.has_value());
  const Transform error = truth.inverse() * nearest->transform;
  EXPECT_LT(error.translation().norm(), 0.1);
  EXPECT_LT(Eigen::AngleAxisd(error.linear()).angle(), 2.0 * kDegree);
}

}  // namespace
}  // namespace engram::registration
