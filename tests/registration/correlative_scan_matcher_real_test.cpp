// The correlative scan search on real data (the corrected Freiburg 079 log): its result does
// not depend on the guess, where ICP's does. 2 x 500 registrations: a few seconds in Release,
// minutes under the sanitizers, hence its own target labelled end_to_end (run once, in the
// Release pass).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "engram/io/carmen.hpp"
#include "engram/registration/correlative_scan_matcher.hpp"
#include "engram/registration/icp.hpp"
#include "test_data.hpp"

namespace engram::registration {
namespace {

constexpr double kDegree = M_PI / 180.0;

// Real data: scans 5 apart of the corrected Freiburg 079 log, guess = corrected relative pose
// turned by +2 or -2 degrees. ICP keeps part of the rotation error of its guess, so its mean
// signed error follows the sign of the bias; the search does not depend on the guess.
// Measured (2 x 500 pairs, ~2 s each in Release): searched +0.0019 / +0.0050 deg (500 and
// 500 accepted), ICP +0.0473 / -0.0295 deg (498 and 498 accepted); with no bias, ICP +0.0106,
// the reference's own offset.
TEST(CorrelativeScanMatcherRealData, Freiburg079RotationBiasOfTheGuessIsRemoved) {
  ENGRAM_REQUIRE_DATA(path, "laser/corrected/freiburg-079-corrected.log.gz");
  io::CarmenReadOptions read;
  read.skip_unknown_messages = true;
  const io::CarmenLog log = io::readCarmenLog(path.string(), read);
  std::vector<const io::CarmenLaser*> lasers;
  for (const io::CarmenLaser& laser : log.lasers) {
    if (laser.source == io::CarmenLaser::Source::kFrontLaser) lasers.push_back(&laser);
  }
  constexpr std::size_t kGap = 5;
  constexpr std::size_t kPairs = 500;
  ASSERT_GE(lasers.size(), kPairs + kGap);
  const auto robotPose = [](const io::CarmenLaser& laser) {
    return laser.T_world_laser * laser.scan.T_robot_laser.inverse();
  };
  struct Means {
    double searched_deg = 0.0, icp_deg = 0.0;
  };
  // Mean signed yaw error (degrees) of each method over the accepted pairs.
  const auto measure = [&](double bias_deg) {
    const Transform bias = makePlanarTransform(0.0, 0.0, bias_deg * kDegree);
    double searched_sum = 0.0, icp_sum = 0.0;
    std::size_t searched_count = 0, icp_count = 0;
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < kPairs; ++i) {
      const io::CarmenLaser& from = *lasers[i];
      const io::CarmenLaser& to = *lasers[i + kGap];
      const Transform truth = robotPose(from).inverse() * robotPose(to);
      const Transform guess = truth * bias;
      const RegistrationResult searched =
          registerScansSearched(from.scan, to.scan, guess, CorrelativeOptions(), IcpOptions());
      if (searched.accepted()) {
        searched_sum += normalizeAngle(yawOf(truth.inverse() * searched.transform));
        ++searched_count;
      }
      const RegistrationResult icp = registerScans2d(from.scan, to.scan, guess, IcpOptions());
      if (icp.accepted()) {
        icp_sum += normalizeAngle(yawOf(truth.inverse() * icp.transform));
        ++icp_count;
      }
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_GE(searched_count, 95 * kPairs / 100) << "bias " << bias_deg;
    EXPECT_GE(icp_count, 95 * kPairs / 100) << "bias " << bias_deg;
    Means means;
    means.searched_deg =
        searched_sum / static_cast<double>(std::max<std::size_t>(1, searched_count)) / kDegree;
    means.icp_deg = icp_sum / static_cast<double>(std::max<std::size_t>(1, icp_count)) / kDegree;
    std::printf(
        "[          ] bias %+.0f deg, %zu pairs in %.2f s: searched %zu accepted, mean yaw "
        "error %+.4f deg; ICP %zu accepted, %+.4f deg\n",
        bias_deg, kPairs, seconds, searched_count, means.searched_deg, icp_count, means.icp_deg);
    return means;
  };
  const Means plus = measure(2.0);
  const Means minus = measure(-2.0);
  ::testing::Test::RecordProperty("searched_mean_yaw_error_deg", std::to_string(plus.searched_deg));
  ::testing::Test::RecordProperty("icp_mean_yaw_error_deg", std::to_string(plus.icp_deg));
  EXPECT_LT(std::abs(plus.searched_deg), 0.05);
  EXPECT_LT(std::abs(minus.searched_deg), 0.05);
  // The search's result does not move with the guess; ICP's follows its sign.
  EXPECT_LT(std::abs(plus.searched_deg - minus.searched_deg), 0.02);
  EXPECT_GT(plus.icp_deg - minus.icp_deg, 0.05);
  EXPECT_GT(plus.icp_deg, plus.searched_deg + 0.03);
  EXPECT_LT(minus.icp_deg, minus.searched_deg - 0.02);
}

}  // namespace
}  // namespace engram::registration
