// Tests of the TUM / KITTI trajectory files and of associateByStamp, on the shared real data.
#include "engram/io/trajectory_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "engram/core/errors.hpp"
#include "mutation.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

using IndexPairs = std::vector<std::pair<std::size_t, std::size_t>>;

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

// Runs `read` and checks it throws a ParseError located at path:line, in the fields and in
// the message.
template <typename Read>
void expectParseErrorAt(Read read, const std::string& path, std::size_t line) {
  try {
    read();
    ADD_FAILURE() << "no ParseError for " << path;
  } catch (const ParseError& error) {
    EXPECT_EQ(error.path(), path);
    EXPECT_EQ(error.line(), line);
    const std::string location = path + ":" + std::to_string(line) + ":";
    EXPECT_NE(std::string(error.what()).find(location), std::string::npos)
        << "message '" << error.what() << "' does not contain " << location;
  }
}

double maxRotationDifference(const Transform& a, const Transform& b) {
  return (a.linear() - b.linear()).cwiseAbs().maxCoeff();
}

double orthonormalityError(const Transform& pose) {
  return (pose.linear().transpose() * pose.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

// The associate.py algorithm written the slow, obvious way: every pair, sorted, greedy.
IndexPairs bruteForceAssociation(const std::vector<double>& first, const std::vector<double>& second,
                                 double max_difference, double offset) {
  std::vector<std::tuple<double, double, double, std::size_t, std::size_t>> candidates;
  for (std::size_t i = 0; i < first.size(); ++i) {
    for (std::size_t j = 0; j < second.size(); ++j) {
      const double difference = std::abs(first[i] - (second[j] + offset));
      if (difference < max_difference) candidates.emplace_back(difference, first[i], second[j], i, j);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::set<std::size_t> used_first, used_second;
  IndexPairs matches;
  for (const auto& candidate : candidates) {
    const std::size_t i = std::get<3>(candidate), j = std::get<4>(candidate);
    if (used_first.count(i) || used_second.count(j)) continue;
    used_first.insert(i);
    used_second.insert(j);
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

// --- TUM format on real files -------------------------------------------------------------

TEST(TumTrajectory, ReadsFr2DeskOrbEstimate) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/fr2_desk_ORB.txt");
  const Trajectory trajectory = readTumTrajectory(path.string());
  ASSERT_EQ(trajectory.size(), 2893U);
  EXPECT_DOUBLE_EQ(trajectory.front().stamp, 1311868164.363181);
  EXPECT_TRUE(trajectory.front().pose.isApprox(Transform::Identity()));
  // Line 2: 1311868164.399026 -0.000501930 0.001013860 -0.002009786 ...
  EXPECT_DOUBLE_EQ(trajectory[1].stamp, 1311868164.399026);
  EXPECT_EQ(trajectory[1].pose.translation().x(), -0.000501930);
  EXPECT_EQ(trajectory[1].pose.translation().z(), -0.002009786);
  for (const StampedPose& stamped : trajectory) ASSERT_LT(orthonormalityError(stamped.pose), 1e-12);
}

TEST(TumTrajectory, ReadsGroundTruthSkippingCommentLines) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/fr2_desk_groundtruth.txt");
  const Trajectory trajectory = readTumTrajectory(path.string());
  EXPECT_EQ(trajectory.size(), 20960U - 3U);  // three '#' header lines
  EXPECT_DOUBLE_EQ(trajectory.front().stamp, 1311868163.8697);
  EXPECT_EQ(trajectory.front().pose.translation(), Eigen::Vector3d(-0.1357, -1.4217, 1.4764));
  // The file's quaternions have 4 digits; they are normalised on reading.
  const Eigen::Quaterniond expected = Eigen::Quaterniond(-0.4101, 0.6453, -0.5498, 0.3363).normalized();
  EXPECT_LT(maxRotationDifference(trajectory.front().pose,
                                  Transform(expected.toRotationMatrix())), 1e-12);
}

TEST(TumTrajectory, ReadsFreiburg1XyzFiles) {
  ENGRAM_REQUIRE_DATA(ground_truth, "trajectories/freiburg1_xyz-groundtruth.txt");
  ENGRAM_REQUIRE_DATA(rgbdslam, "trajectories/freiburg1_xyz-rgbdslam.txt");
  ENGRAM_REQUIRE_DATA(keyframes, "trajectories/freiburg1_xyz-ORB_kf_mono.txt");
  EXPECT_EQ(readTumTrajectory(ground_truth.string()).size(), 3003U - 3U);
  EXPECT_EQ(readTumTrajectory(rgbdslam.string()).size(), 789U - 1U);
  EXPECT_EQ(readTumTrajectory(keyframes.string()).size(), 32U);
}

TEST(TumTrajectory, RoundTripOfRealFileIsExact) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/fr2_desk_ORB.txt");
  const Trajectory original = readTumTrajectory(path.string());
  testing::TemporaryDirectory folder;
  const std::string copy = folder.file("fr2_desk_copy.txt");
  writeTumTrajectory(original, copy);
  const Trajectory reread = readTumTrajectory(copy);
  ASSERT_EQ(reread.size(), original.size());
  for (std::size_t i = 0; i < original.size(); ++i) {
    ASSERT_EQ(reread[i].stamp, original[i].stamp) << "pose " << i;
    ASSERT_EQ(reread[i].pose.translation(), original[i].pose.translation()) << "pose " << i;
    ASSERT_LE(maxRotationDifference(reread[i].pose, original[i].pose), 1e-14) << "pose " << i;
  }
}

TEST(TumTrajectory, RoundTripOfRandomPosesIsExact) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> value(-1000.0, 1000.0);
  Trajectory original;
  for (int i = 0; i < 500; ++i) {
    StampedPose stamped;
    stamped.stamp = 1.6e9 + value(random);
    const Eigen::Quaterniond rotation =
        Eigen::Quaterniond(value(random), value(random), value(random), value(random)).normalized();
    stamped.pose.linear() = rotation.toRotationMatrix();
    stamped.pose.translation() = Eigen::Vector3d(value(random), value(random), value(random)) / 7.0;
    original.push_back(stamped);
  }
  testing::TemporaryDirectory folder;
  writeTumTrajectory(original, folder.file("random.txt"));
  const Trajectory reread = readTumTrajectory(folder.file("random.txt"));
  ASSERT_EQ(reread.size(), original.size());
  for (std::size_t i = 0; i < original.size(); ++i) {
    ASSERT_EQ(reread[i].stamp, original[i].stamp);
    ASSERT_EQ(reread[i].pose.translation(), original[i].pose.translation());
    ASSERT_LE(maxRotationDifference(reread[i].pose, original[i].pose), 1e-14);
  }
}

// --- KITTI format on real files -----------------------------------------------------------

TEST(KittiTrajectory, ReadsGroundTruthWithTimesFile) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/KITTI_00_gt.txt");
  ENGRAM_REQUIRE_DATA(times, "trajectories/KITTI_00_gt_times.txt");
  const Trajectory trajectory = readKittiTrajectory(path.string(), times.string());
  ASSERT_EQ(trajectory.size(), 4541U);
  EXPECT_EQ(trajectory[0].stamp, 0.0);
  EXPECT_EQ(trajectory[1].stamp, 1.037359e-01);
  EXPECT_EQ(trajectory[4].stamp, 4.146917e-01);
  // Line 2: ... -4.690294e-02 ... -2.839928e-02 ... 8.586941e-01
  EXPECT_EQ(trajectory[1].pose.translation(), Eigen::Vector3d(-4.690294e-02, -2.839928e-02, 8.586941e-01));
  EXPECT_NEAR(trajectory[1].pose.linear()(0, 1), 5.272628e-04, 1e-6);
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    ASSERT_LT(orthonormalityError(trajectory[i].pose), 1e-14) << "pose " << i;
    ASSERT_NEAR(trajectory[i].pose.linear().determinant(), 1.0, 1e-14) << "pose " << i;
    if (i > 0) {
      ASSERT_GT(trajectory[i].stamp, trajectory[i - 1].stamp);
    }
  }
}

TEST(KittiTrajectory, StampsAreLineIndicesWithoutTimesFile) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/KITTI_00_ORB.txt");
  const Trajectory trajectory = readKittiTrajectory(path.string());
  ASSERT_EQ(trajectory.size(), 4541U);
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    ASSERT_EQ(trajectory[i].stamp, static_cast<double>(i));
    ASSERT_LT(orthonormalityError(trajectory[i].pose), 1e-14) << "pose " << i;
  }
  EXPECT_EQ(trajectory[1].pose.translation().z(), 0.666445315);
}

TEST(KittiTrajectory, RoundTripIsExact) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/KITTI_00_gt.txt");
  ENGRAM_REQUIRE_DATA(times, "trajectories/KITTI_00_gt_times.txt");
  const Trajectory original = readKittiTrajectory(path.string(), times.string());
  testing::TemporaryDirectory folder;
  writeKittiTrajectory(original, folder.file("kitti.txt"));
  const Trajectory reread = readKittiTrajectory(folder.file("kitti.txt"), times.string());
  ASSERT_EQ(reread.size(), original.size());
  for (std::size_t i = 0; i < original.size(); ++i) {
    ASSERT_EQ(reread[i].stamp, original[i].stamp);
    ASSERT_EQ(reread[i].pose.translation(), original[i].pose.translation()) << "pose " << i;
    ASSERT_LE(maxRotationDifference(reread[i].pose, original[i].pose), 1e-14) << "pose " << i;
  }
}

TEST(KittiTrajectory, ReorthonormalisesRoundedRotation) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("rounded.txt");
  // A 30 degree yaw written with 3 digits: close to, but not exactly, a rotation.
  writeText(path, "0.866 -0.5 0 1 0.5 0.866 0 2 0 0 1 3\n");
  const Trajectory trajectory = readKittiTrajectory(path);
  ASSERT_EQ(trajectory.size(), 1U);
  EXPECT_LT(orthonormalityError(trajectory[0].pose), 1e-15);
  EXPECT_NEAR(yawOf(trajectory[0].pose), EIGEN_PI / 6.0, 1e-3);
  EXPECT_EQ(trajectory[0].pose.translation(), Eigen::Vector3d(1, 2, 3));
}

// --- association --------------------------------------------------------------------------

TEST(Association, Fr2DeskOrbAgainstGroundTruthGivesTheBenchmarkCount) {
  ENGRAM_REQUIRE_DATA(estimate_path, "trajectories/fr2_desk_ORB.txt");
  ENGRAM_REQUIRE_DATA(ground_truth_path, "trajectories/fr2_desk_groundtruth.txt");
  const std::vector<double> ground_truth = stampsOf(readTumTrajectory(ground_truth_path.string()));
  const std::vector<double> estimate = stampsOf(readTumTrajectory(estimate_path.string()));
  AssociationOptions options;
  options.max_difference = 0.02;
  const IndexPairs pairs = associateByStamp(ground_truth, estimate, options);
  EXPECT_EQ(pairs.size(), 2223U);  // the TUM ATE tool's count for this pair of files
  EXPECT_EQ(associateByStamp(estimate, ground_truth, options).size(), 2223U);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    ASSERT_LT(std::abs(ground_truth[pairs[k].first] - estimate[pairs[k].second]), 0.02);
    if (k > 0) {
      ASSERT_LT(pairs[k - 1].first, pairs[k].first);
    }
  }
}

TEST(Association, ClosestPairsAreTakenFirstAndEachStampOnce) {
  // 1.0 and 1.011 are both near 1.01; 1.011 is closer, so 1.0 falls back to 0.995.
  const std::vector<double> first = {1.0, 1.011, 5.0};
  const std::vector<double> second = {0.995, 1.01, 3.0};
  const IndexPairs expected = {{0, 0}, {1, 1}};
  EXPECT_EQ(associateByStamp(first, second), expected);
}

TEST(Association, MaxDifferenceIsStrict) {
  AssociationOptions options;
  options.max_difference = 0.5;
  EXPECT_TRUE(associateByStamp({1.0}, {1.5}, options).empty());
  EXPECT_EQ(associateByStamp({1.0}, {1.25}, options).size(), 1U);
}

TEST(Association, OffsetShiftsTheSecondSequence) {
  AssociationOptions options;
  options.offset = 10.0;
  const IndexPairs expected = {{0, 1}, {1, 0}};
  EXPECT_EQ(associateByStamp({11.0, 12.0}, {2.0, 1.0}, options), expected);
  EXPECT_TRUE(associateByStamp({1.0, 2.0}, {1.0, 2.0}, options).empty());
}

TEST(Association, EmptyAndNonFiniteInputs) {
  EXPECT_TRUE(associateByStamp({}, {1.0}).empty());
  EXPECT_TRUE(associateByStamp({1.0}, {}).empty());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const IndexPairs expected = {{1, 2}};
  EXPECT_EQ(associateByStamp({nan, 2.0, inf}, {inf, nan, 2.001}), expected);
}

TEST(Association, MatchesBruteForceOnRandomUnsortedStamps) {
  std::mt19937 random(42);
  std::uniform_real_distribution<double> stamp(0.0, 10.0);
  for (int round = 0; round < 20; ++round) {
    std::vector<double> first(200), second(150);
    for (double& s : first) s = stamp(random);
    for (double& s : second) s = stamp(random);
    // Repeated stamps exercise the tie-breaking.
    second[3] = second[4] = first[7];
    AssociationOptions options;
    options.max_difference = 0.05 + 0.01 * round;
    options.offset = round % 2 == 0 ? 0.0 : -0.03;
    ASSERT_EQ(associateByStamp(first, second, options),
              bruteForceAssociation(first, second, options.max_difference, options.offset))
        << "round " << round;
  }
}

TEST(Association, InvalidOptionsAreRejected) {
  AssociationOptions options;
  EXPECT_FALSE(options.validate().has_value());
  options.max_difference = 0.0;
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_NE(options.validate()->find("AssociationOptions::max_difference"), std::string::npos);
  EXPECT_THROW(associateByStamp({1.0}, {1.0}, options), InvalidOptionsError);
  options.max_difference = std::numeric_limits<double>::infinity();
  EXPECT_THROW(associateByStamp({1.0}, {1.0}, options), InvalidOptionsError);
  options.max_difference = 0.02;
  options.offset = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_NE(options.validate()->find("AssociationOptions::offset"), std::string::npos);
  EXPECT_THROW(associateByStamp({1.0}, {1.0}, options), InvalidOptionsError);
}

TEST(Association, StampsOfKeepsOrder) {
  Trajectory trajectory(3);
  trajectory[0].stamp = 3.0;
  trajectory[1].stamp = 1.0;
  trajectory[2].stamp = 2.0;
  EXPECT_EQ(stampsOf(trajectory), (std::vector<double>{3.0, 1.0, 2.0}));
}

// --- malformed input ----------------------------------------------------------------------

TEST(TrajectoryErrors, MissingFileThrowsIoError) {
  testing::TemporaryDirectory folder;
  const std::string missing = folder.file("missing.txt");
  try {
    readTumTrajectory(missing);
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), missing);
  }
  EXPECT_THROW(readKittiTrajectory(missing), IoError);
  writeText(folder.file("poses.txt"), "1 0 0 0 1 0 0 0 1 0 0 0\n");
  EXPECT_THROW(readKittiTrajectory(folder.file("poses.txt"), missing), IoError);
}

TEST(TrajectoryErrors, WrongColumnCountNamesFileAndLine) {
  testing::TemporaryDirectory folder;
  const std::string tum = folder.file("tum.txt");
  writeText(tum, "# header\n1 0 0 0 0 0 0 1\n\n2 0 0 0 0 0 1\n");
  expectParseErrorAt([&] { readTumTrajectory(tum); }, tum, 4);
  const std::string kitti = folder.file("kitti.txt");
  writeText(kitti, "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0 7\n");
  expectParseErrorAt([&] { readKittiTrajectory(kitti); }, kitti, 2);
}

TEST(TrajectoryErrors, NanNamesFileAndLine) {
  testing::TemporaryDirectory folder;
  const std::string tum = folder.file("tum.txt");
  writeText(tum, "1 0 0 0 0 0 0 1\n2 nan 0 0 0 0 0 1\n");
  expectParseErrorAt([&] { readTumTrajectory(tum); }, tum, 2);
  const std::string kitti = folder.file("kitti.txt");
  writeText(kitti, "1 0 0 nan 0 1 0 0 0 0 1 0\n");
  expectParseErrorAt([&] { readKittiTrajectory(kitti); }, kitti, 1);
}

TEST(TrajectoryErrors, TextInNumberFieldNamesFileAndLine) {
  testing::TemporaryDirectory folder;
  const std::string tum = folder.file("tum.txt");
  writeText(tum, "1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n3 0 0 x0.5 0 0 0 1\n");
  expectParseErrorAt([&] { readTumTrajectory(tum); }, tum, 3);
  const std::string times = folder.file("times.txt");
  const std::string kitti = folder.file("kitti.txt");
  writeText(kitti, "1 0 0 0 0 1 0 0 0 0 1 0\n");
  writeText(times, "zero\n");
  expectParseErrorAt([&] { readKittiTrajectory(kitti, times); }, times, 1);
}

TEST(TrajectoryErrors, ZeroQuaternionIsParseErrorNotLogicError) {
  testing::TemporaryDirectory folder;
  const std::string tum = folder.file("tum.txt");
  writeText(tum, "1 0 0 0 0 0 0 1\n2 1 2 3 0 0 0 0\n");
  expectParseErrorAt([&] { readTumTrajectory(tum); }, tum, 2);
  // Components whose squares overflow give an infinite norm: also malformed data.
  writeText(tum, "1 0 0 0 1e300 1e300 0 0\n");
  expectParseErrorAt([&] { readTumTrajectory(tum); }, tum, 1);
}

TEST(TrajectoryErrors, KittiMatrixThatIsNotARotation) {
  testing::TemporaryDirectory folder;
  const std::string kitti = folder.file("kitti.txt");
  writeText(kitti, "1 0 0 0 0 1 0 0 0 0 1 0\n2 0 0 0 0 2 0 0 0 0 2 0\n");
  expectParseErrorAt([&] { readKittiTrajectory(kitti); }, kitti, 2);
  writeText(kitti, "-1 0 0 0 0 1 0 0 0 0 1 0\n");  // a reflection
  expectParseErrorAt([&] { readKittiTrajectory(kitti); }, kitti, 1);
}

TEST(TrajectoryErrors, KittiTimesCountMismatchNamesFileAndLine) {
  testing::TemporaryDirectory folder;
  const std::string kitti = folder.file("kitti.txt");
  const std::string times = folder.file("times.txt");
  writeText(kitti, "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 1\n1 0 0 0 0 1 0 0 0 0 1 2\n");
  writeText(times, "0.0\n0.1\n");
  expectParseErrorAt([&] { readKittiTrajectory(kitti, times); }, kitti, 3);
  writeText(times, "0.0\n0.1\n0.2\n0.3\n");
  expectParseErrorAt([&] { readKittiTrajectory(kitti, times); }, times, 4);
  writeText(times, "0.0\n0.1\n0.2\n");
  EXPECT_EQ(readKittiTrajectory(kitti, times).back().stamp, 0.2);
}

TEST(TrajectoryErrors, WritingRefusesUnwritablePathsAndPoses) {
  testing::TemporaryDirectory folder;
  Trajectory trajectory(1);
  const std::string no_folder = folder.file("no_such_folder/out.txt");
  EXPECT_THROW(writeTumTrajectory(trajectory, no_folder), IoError);
  EXPECT_THROW(writeKittiTrajectory(trajectory, no_folder), IoError);
  trajectory[0].pose.linear() *= 2.0;
  EXPECT_THROW(writeTumTrajectory(trajectory, folder.file("out.txt")), DataError);
  trajectory[0].pose = Transform::Identity();
  trajectory[0].stamp = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(writeKittiTrajectory(trajectory, folder.file("out.txt")), DataError);
}

// --- mutated copies of real files ---------------------------------------------------------

// Each mutated file must either read or throw an engram::Error that names it.
template <typename Read>
void expectReadOrEngramError(const std::vector<std::filesystem::path>& files, Read read) {
  ASSERT_FALSE(files.empty());
  for (const std::filesystem::path& file : files) {
    try {
      read(file.string());
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find(file.string()), std::string::npos)
          << "error does not name " << file << ": " << error.what();
    } catch (const std::exception& error) {
      ADD_FAILURE() << file << ": not an engram::Error: " << error.what();
    } catch (...) {
      ADD_FAILURE() << file << ": unknown exception";
    }
  }
}

TEST(TrajectoryMutation, TumReaderSurvivesMutatedCopies) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/fr2_desk_ORB.txt");
  testing::TemporaryDirectory folder;
  std::vector<std::filesystem::path> files;
  for (std::size_t line : {0U, 1U, 1000U}) {
    const std::filesystem::path subfolder = folder.path() / ("line_" + std::to_string(line));
    std::filesystem::create_directory(subfolder);
    for (const auto& file : testing::writeTextLineMutations(path, subfolder, line)) files.push_back(file);
  }
  for (const auto& file : testing::writeMutatedCopies(path, folder.path(), 10, 8, 1234U)) {
    files.push_back(file);
  }
  expectReadOrEngramError(files, [](const std::string& file) { readTumTrajectory(file); });
}

TEST(TrajectoryMutation, KittiReaderSurvivesMutatedCopies) {
  ENGRAM_REQUIRE_DATA(path, "trajectories/KITTI_00_ORB.txt");
  ENGRAM_REQUIRE_DATA(times, "trajectories/KITTI_00_gt_times.txt");
  testing::TemporaryDirectory folder;
  std::vector<std::filesystem::path> files;
  for (std::size_t line : {0U, 7U, 4000U}) {
    const std::filesystem::path subfolder = folder.path() / ("line_" + std::to_string(line));
    std::filesystem::create_directory(subfolder);
    for (const auto& file : testing::writeTextLineMutations(path, subfolder, line)) files.push_back(file);
  }
  for (const auto& file : testing::writeMutatedCopies(path, folder.path(), 10, 8, 99U)) {
    files.push_back(file);
  }
  expectReadOrEngramError(files, [](const std::string& file) { readKittiTrajectory(file); });
  // With the times file, truncated copies must report the count mismatch.
  expectReadOrEngramError(files, [&](const std::string& file) {
    readKittiTrajectory(file, times.string());
  });
}

}  // namespace
}  // namespace engram::io
