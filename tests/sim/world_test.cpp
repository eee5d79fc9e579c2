// A simulated run written to disk: the same seed gives the same bytes, the io readers read
// every session folder, and the loop-closure matrix holds the revisits the paths were built with.
#include "engram/sim/world.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "engram/io/loop_closure_ground_truth.hpp"
#include "engram/io/tum_rgbd.hpp"
#include "test_data.hpp"

namespace engram::sim {
namespace {

// A 10 m x 4 m room driven twice along x, the second time 20 cm to the side.
FloorPlan corridor() {
  std::istringstream input(
      "wall 0 0 10 0\nwall 10 0 10 4\nwall 10 4 0 4\nwall 0 4 0 0\n"
      "session 1 2 9 2\n"
      "session 1 2.2 9 2.2\n");
  return parseFloorPlan(input, "corridor");
}

WorldOptions smallOptions() {
  WorldOptions options;
  options.sessions = 2;
  options.camera = cameraOfSize(defaultCamera(), cv::Size(80, 60));
  options.loop_min_gap_s = 5.0;
  return options;
}

std::string contents(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << file.rdbuf();
  return bytes.str();
}

TEST(WriteWorld, TheSameSeedGivesTheSameBytes) {
  testing::TemporaryDirectory first;
  testing::TemporaryDirectory second;
  writeWorld(corridor(), smallOptions(), first.path().string());
  writeWorld(corridor(), smallOptions(), second.path().string());
  int files = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(first.path())) {
    if (!entry.is_regular_file()) continue;
    const std::filesystem::path relative = std::filesystem::relative(entry.path(), first.path());
    EXPECT_EQ(contents(entry.path()), contents(second.path() / relative)) << relative;
    ++files;
  }
  EXPECT_GT(files, 40);
  WorldOptions other = smallOptions();
  other.seed = 2;
  testing::TemporaryDirectory third;
  writeWorld(corridor(), other, third.path().string());
  EXPECT_NE(contents(first.path() / "session_1" / "odometry.txt"),
            contents(third.path() / "session_1" / "odometry.txt"));
  // Each sensor and session draws from its own stream: no laser, the same odometry.
  WorldOptions no_laser = smallOptions();
  no_laser.render_laser = false;
  testing::TemporaryDirectory fourth;
  writeWorld(corridor(), no_laser, fourth.path().string());
  for (const char* session : {"session_1", "session_2"}) {
    EXPECT_EQ(contents(first.path() / session / "odometry.txt"),
              contents(fourth.path() / session / "odometry.txt"))
        << session;
    EXPECT_FALSE(std::filesystem::exists(fourth.path() / session / "laser.txt"));
  }
}

TEST(WriteWorld, SessionsAreReadableTumRgbdFoldersAndTheLoopMatrixHasTheRevisits) {
  testing::TemporaryDirectory out;
  const WorldSummary summary = writeWorld(corridor(), smallOptions(), out.path().string());
  ASSERT_EQ(summary.frames_per_session.size(), 2u);
  long total = 0;
  for (int s = 0; s < 2; ++s) {
    const io::TumRgbdDataset dataset((out.path() / ("session_" + std::to_string(s + 1))).string());
    ASSERT_EQ(static_cast<long>(dataset.size()),
              summary.frames_per_session[static_cast<std::size_t>(s)]);
    const SensorData first = dataset.frame(0);
    EXPECT_EQ(first.image.size(), cv::Size(80, 60));
    EXPECT_EQ(first.depth.type(), CV_16UC1);
    ASSERT_TRUE(first.odometry);
    EXPECT_TRUE(first.odometry->T_odom_robot.isApprox(Transform::Identity()))
        << "odometry reset per session";
    ASSERT_TRUE(first.ground_truth);
    EXPECT_TRUE(isApprox(*first.ground_truth, makePlanarTransform(1.0, s == 0 ? 2.0 : 2.2, 0.0),
                         1e-9, 1e-9))
        << "the reader gives back the robot's true pose";
    EXPECT_EQ(first.scan.ranges.size(), 683u);
    total += static_cast<long>(dataset.size());
  }
  const io::LoopClosureGroundTruth truth =
      io::readLoopClosureGroundTruth((out.path() / "loop_closures.png").string());
  ASSERT_EQ(static_cast<long>(truth.frameCount()), total);
  // Every frame of the second pass is within 20 cm of, and heads like, a frame of the first.
  const auto first_count = static_cast<std::size_t>(summary.frames_per_session[0]);
  for (std::size_t i = first_count; i < truth.frameCount(); ++i) {
    const std::vector<std::size_t> matches = truth.matchesOf(i);
    ASSERT_FALSE(matches.empty()) << "frame " << i;
    EXPECT_LT(matches.front(), first_count) << "matches the first session";
  }
  EXPECT_EQ(summary.frames_with_loop_closure, static_cast<long>(truth.frameCount() - first_count));
  EXPECT_EQ(static_cast<long>(truth.framesWithLoopClosure()), summary.frames_with_loop_closure)
      << "rows below the diagonal only, as in lcd/";
}

// The built-in sessions were laid out to revisit each other's corridors in the same direction:
// the ground truth joins all five into one map.
TEST(LoopClosureMatrix, JoinsTheFiveBuiltInSessions) {
  const FloorPlan plan = defaultFloorPlan();
  const WorldOptions options;
  std::vector<PoseSample> frames;
  std::vector<int> session_of;
  for (int s = 0; s < 5; ++s) {
    for (const PoseSample& sample :
         samplePath(plan.sessions[static_cast<std::size_t>(s)], options.motion, 1000.0 * (s + 1))) {
      frames.push_back(sample);
      session_of.push_back(s);
    }
  }
  const cv::Mat matrix = loopClosureMatrix(frames, session_of, options);
  ASSERT_EQ(matrix.rows, static_cast<int>(frames.size()));
  std::vector<int> group = {0, 1, 2, 3, 4};
  const std::function<int(int)> find = [&](int s) {
    return group[static_cast<std::size_t>(s)] == s ? s : find(group[static_cast<std::size_t>(s)]);
  };
  int inter_session = 0;
  std::vector<int> revisits(5, 0);  // pairs of a session's frames with an earlier session's
  for (int i = 0; i < matrix.rows; ++i) {
    for (int j = 0; j < matrix.cols; ++j) {
      if (matrix.at<std::uint8_t>(i, j) == 0) continue;
      ASSERT_LT(j, i) << "the lcd format: entries below the diagonal only";
      const int a = session_of[static_cast<std::size_t>(i)];
      const int b = session_of[static_cast<std::size_t>(j)];
      if (a != b) {
        ASSERT_GT(a, b);
        ++inter_session;
        ++revisits[static_cast<std::size_t>(a)];
        group[static_cast<std::size_t>(find(a))] = find(b);
      }
    }
  }
  for (int s = 1; s < 5; ++s)
    EXPECT_GT(revisits[static_cast<std::size_t>(s)], 0) << "session " << s + 1 << " revisits";
  std::printf("%d frames, %d inter-session loop-closure pairs\n", matrix.rows, inter_session);
  for (int s = 1; s < 5; ++s)
    EXPECT_EQ(find(s), find(0)) << "session " << s + 1 << " is not joined";
}

}  // namespace
}  // namespace engram::sim
