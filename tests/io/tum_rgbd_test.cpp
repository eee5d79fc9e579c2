// Tests of TumRgbdDataset and the calibration file, on a TUM-layout folder built in a temporary
// directory from the real slambook_ch5 RGB-D frames.
#include "engram/io/tum_rgbd.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "test_data.hpp"

namespace engram::io {
namespace {

constexpr int kFrameCount = 5;

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The slambook intrinsics, with the depth scale and extra lines a test chooses.
std::string calibrationText(double depth_scale, const std::string& extra_lines = "") {
  std::ostringstream text;
  text << "# slambook ch5 Kinect\nfx 518.0\nfy 519.0\ncx 325.5\ncy 253.5\nwidth 640\nheight 480\n"
       << "depth_scale " << depth_scale << "\n"
       << extra_lines;
  return text.str();
}

// A TUM-layout folder: rgb/N.png, depth/N.pgm, rgb.txt (stamps 1..5), depth.txt (4 ms later),
// groundtruth.txt from pose.txt (2 ms later, plus decoy poses 15 ms later), calibration.txt.
class TumRgbdFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    ENGRAM_REQUIRE_DATA(pose_file, "rgbd/slambook_ch5/pose.txt");
    source_ = pose_file.parent_path();
    std::filesystem::create_directory(folder_.path() / "rgb");
    std::filesystem::create_directory(folder_.path() / "depth");
    std::ostringstream rgb_list, depth_list, ground_truth;
    rgb_list << "# color images\n# timestamp filename\n";
    depth_list << "# depth maps\n# timestamp filename\n";
    ground_truth << "# timestamp tx ty tz qx qy qz qw\n";
    std::ifstream poses(pose_file);
    for (int n = 1; n <= kFrameCount; ++n) {
      const std::string name = std::to_string(n);
      std::filesystem::copy_file(source_ / "color" / (name + ".png"), folder_.path() / "rgb" / (name + ".png"));
      std::filesystem::copy_file(source_ / "depth" / (name + ".pgm"), folder_.path() / "depth" / (name + ".pgm"));
      rgb_list << n << ".000000 rgb/" << name << ".png\n";
      depth_list << n << ".004000 depth/" << name << ".pgm\n";
      std::string pose_line;
      ASSERT_TRUE(std::getline(poses, pose_line)) << "pose.txt has fewer than 5 lines";
      std::istringstream numbers(pose_line);
      double x, y, z, qx, qy, qz, qw;
      ASSERT_TRUE(numbers >> x >> y >> z >> qx >> qy >> qz >> qw);
      camera_poses_.push_back(makeTransformFromQuaternion(x, y, z, qx, qy, qz, qw));
      ground_truth << n << ".002 " << pose_line << "\n" << n << ".015 0 0 0 0 0 0 1\n";
    }
    writeText(file("rgb.txt"), rgb_list.str());
    writeText(file("depth.txt"), depth_list.str());
    writeText(file("groundtruth.txt"), ground_truth.str());
    writeText(file("calibration.txt"), calibrationText(1000.0));
  }

  std::string file(const std::string& name) const { return folder_.file(name); }
  std::string folder() const { return folder_.path().string(); }
  cv::Mat sourceDepth(int n) const {
    return cv::imread((source_ / "depth" / (std::to_string(n) + ".pgm")).string(), cv::IMREAD_ANYDEPTH);
  }

  testing::TemporaryDirectory folder_;
  std::filesystem::path source_;
  std::vector<Transform> camera_poses_;  // T_world_camera from pose.txt
};

TEST_F(TumRgbdFolder, LoadsFiveFramesWithImagesDepthAndGroundTruth) {
  const TumRgbdDataset dataset(folder());
  ASSERT_EQ(dataset.size(), static_cast<std::size_t>(kFrameCount));
  const CameraModel& camera = dataset.calibration().camera;
  EXPECT_EQ(camera.fx, 518.0);
  EXPECT_EQ(camera.fy, 519.0);
  EXPECT_EQ(camera.cx, 325.5);
  EXPECT_EQ(camera.cy, 253.5);
  EXPECT_EQ(camera.image_size, cv::Size(640, 480));
  EXPECT_EQ(dataset.calibration().depth_scale, 1000.0);
  EXPECT_TRUE(camera.T_robot_camera.isApprox(defaultRobotToOpticalTransform()));
  for (int i = 0; i < kFrameCount; ++i) {
    const std::string name = std::to_string(i + 1);
    const TumRgbdDataset::Entry& entry = dataset.entries()[static_cast<std::size_t>(i)];
    EXPECT_EQ(entry.stamp, i + 1.0);
    EXPECT_EQ(entry.rgb_file, "rgb/" + name + ".png");
    EXPECT_EQ(entry.depth_file, std::optional<std::string>("depth/" + name + ".pgm"));
    EXPECT_FALSE(entry.odometry.has_value());
    EXPECT_FALSE(entry.scan.has_value());

    const SensorData data = dataset.frame(static_cast<std::size_t>(i));
    EXPECT_EQ(data.id, i + 1);
    EXPECT_EQ(data.stamp, i + 1.0);
    EXPECT_EQ(data.image.type(), CV_8UC3);
    EXPECT_EQ(data.image.size(), cv::Size(640, 480));
    EXPECT_EQ(data.depth.type(), CV_16UC1);
    EXPECT_EQ(data.depth.size(), cv::Size(640, 480));
    EXPECT_EQ(cv::norm(data.depth, sourceDepth(i + 1), cv::NORM_INF), 0.0);  // millimetres as stored
    EXPECT_GT(cv::countNonZero(data.depth), 640 * 480 / 2);
    ASSERT_TRUE(data.camera.has_value());
    EXPECT_EQ(data.camera->fx, 518.0);
    EXPECT_FALSE(data.validate().has_value()) << *data.validate();
    // The ground truth is the camera pose of pose.txt (not the decoy 13 ms further) with the
    // camera mount removed: T_world_robot = T_world_camera * T_robot_camera^-1.
    ASSERT_TRUE(data.ground_truth.has_value());
    const Transform expected = camera_poses_[static_cast<std::size_t>(i)] * camera.T_robot_camera.inverse();
    EXPECT_TRUE(isApprox(*data.ground_truth, expected, 1e-12, 1e-12)) << "frame " << i;
    EXPECT_TRUE(isApprox(*entry.ground_truth, expected, 1e-12, 1e-12)) << "frame " << i;
  }
}

TEST_F(TumRgbdFolder, GroundTruthIsTheFilePoseWithAnIdentityCameraMount) {
  writeText(file("calibration.txt"), calibrationText(1000.0, "T_robot_camera 0 0 0 0 0 0 1\n"));
  const TumRgbdDataset dataset(folder());
  ASSERT_EQ(dataset.size(), static_cast<std::size_t>(kFrameCount));
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const SensorData data = dataset.frame(i);
    ASSERT_TRUE(data.ground_truth.has_value());
    EXPECT_TRUE(isApprox(*data.ground_truth, camera_poses_[i], 1e-15, 1e-15)) << "frame " << i;
  }
}

TEST_F(TumRgbdFolder, DepthScale5000GivesMetres) {
  writeText(file("calibration.txt"), calibrationText(5000.0));
  const TumRgbdDataset dataset(folder());
  const SensorData data = dataset.frame(0);
  ASSERT_EQ(data.depth.type(), CV_32FC1);
  EXPECT_FALSE(data.validate().has_value()) << *data.validate();
  const cv::Mat raw = sourceDepth(1);
  int zeros = 0;
  for (int v = 0; v < raw.rows; v += 7) {
    for (int u = 0; u < raw.cols; u += 5) {
      const std::uint16_t stored = raw.at<std::uint16_t>(v, u);
      const float metres = data.depth.at<float>(v, u);
      if (stored == 0) {
        ++zeros;
        ASSERT_EQ(metres, 0.0F) << "no-depth pixel " << u << "," << v;
      } else {
        ASSERT_NEAR(metres, stored / 5000.0, 1e-6) << "pixel " << u << "," << v;
      }
    }
  }
  EXPECT_GT(zeros, 0);  // Kinect frames always have holes: the test covers the 0 case
}

TEST_F(TumRgbdFolder, MissingDepthImageThrowsIoErrorNamingIt) {
  const std::string missing = (folder_.path() / "depth" / "3.pgm").string();
  std::filesystem::remove(missing);
  const TumRgbdDataset dataset(folder());
  EXPECT_NO_THROW(dataset.frame(0));
  try {
    dataset.frame(2);
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), missing);
    EXPECT_TRUE(contains(error.what(), missing)) << error.what();
  }
}

TEST_F(TumRgbdFolder, BadCalibrationKeyThrowsParseError) {
  const std::string calibration = file("calibration.txt");
  writeText(calibration, calibrationText(1000.0, "focal_length 518\n"));
  try {
    const TumRgbdDataset dataset(folder());
    ADD_FAILURE() << "no ParseError";
  } catch (const ParseError& error) {
    EXPECT_EQ(error.path(), calibration);
    EXPECT_EQ(error.line(), 9U);
    EXPECT_TRUE(contains(error.what(), calibration + ":9:")) << error.what();
    EXPECT_TRUE(contains(error.what(), "focal_length")) << error.what();
  }
}

TEST_F(TumRgbdFolder, FramesAreRgbImagesWithADepthMatch) {
  // Image 3's depth is 30 ms off, beyond max_difference: frame 3 is dropped.
  writeText(file("depth.txt"),
            "1.004 depth/1.pgm\n2.004 depth/2.pgm\n3.030 depth/3.pgm\n4.004 depth/4.pgm\n5.004 depth/5.pgm\n");
  const TumRgbdDataset dataset(folder());
  ASSERT_EQ(dataset.size(), 4U);
  EXPECT_EQ(dataset.entries()[2].stamp, 4.0);
  EXPECT_EQ(dataset.frame(2).id, 3);  // ids number the frames, not the rgb lines
  // A looser max_difference keeps it.
  TumRgbdOptions options;
  options.max_difference = 0.05;
  EXPECT_EQ(TumRgbdDataset(folder(), options).size(), 5U);
}

TEST_F(TumRgbdFolder, WithoutDepthListEveryRgbImageIsAFrame) {
  std::filesystem::remove(file("depth.txt"));
  std::filesystem::remove(file("groundtruth.txt"));
  const TumRgbdDataset dataset(folder());
  ASSERT_EQ(dataset.size(), static_cast<std::size_t>(kFrameCount));
  const SensorData data = dataset.frame(4);
  EXPECT_FALSE(dataset.entries()[4].depth_file.has_value());
  EXPECT_TRUE(data.depth.empty());
  EXPECT_FALSE(data.ground_truth.has_value());
  EXPECT_FALSE(data.image.empty());
  EXPECT_FALSE(data.validate().has_value()) << *data.validate();
}

TEST_F(TumRgbdFolder, OdometryAndLaserAreAttachedByStamp) {
  writeText(file("odom.txt"), "# odometry\n1.001 0.1 0 0 0 0 0 1\n2.001 0.2 0 0 0 0 0 1\n3.001 0.3 0 0 0 0 0 1\n");
  writeText(file("scans.txt"), "2.003 -1.5 0.5 0.1 10 7 1 2 3 inf nan 0.05 4\n4.01 0 0.1 0.1 5 0\n");
  TumRgbdOptions options;
  options.odometry_file = "odom.txt";
  options.laser_file = "scans.txt";
  const TumRgbdDataset dataset(folder(), options);
  ASSERT_EQ(dataset.size(), static_cast<std::size_t>(kFrameCount));
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    EXPECT_EQ(dataset.entries()[i].odometry.has_value(), i < 3) << "frame " << i;
    EXPECT_EQ(dataset.entries()[i].scan.has_value(), i == 1 || i == 3) << "frame " << i;
    EXPECT_FALSE(dataset.frame(i).validate().has_value()) << *dataset.frame(i).validate();
  }
  const SensorData second = dataset.frame(1);
  ASSERT_TRUE(second.odometry.has_value());
  EXPECT_EQ(second.odometry->T_odom_robot.translation().x(), 0.2);
  ASSERT_EQ(second.scan.ranges.size(), 7U);
  EXPECT_EQ(second.scan.angle_min, -1.5F);
  EXPECT_EQ(second.scan.angle_increment, 0.5F);
  EXPECT_EQ(second.scan.range_min, 0.1F);
  EXPECT_EQ(second.scan.range_max, 10.0F);
  EXPECT_EQ(second.scan.ranges[2], 3.0F);
  EXPECT_EQ(second.scan.toPoints().size(), 4U);  // inf, nan and 0.05 < range_min are no returns
  EXPECT_TRUE(dataset.frame(3).scan.ranges.empty());
}

TEST_F(TumRgbdFolder, ImageSizeDifferentFromCalibrationThrowsDataError) {
  writeText(file("calibration.txt"),
            "fx 518.0\nfy 519.0\ncx 325.5\ncy 253.5\nwidth 320\nheight 240\ndepth_scale 1000\n");
  const TumRgbdDataset dataset(folder());
  try {
    dataset.frame(0);
    ADD_FAILURE() << "no DataError";
  } catch (const DataError& error) {
    EXPECT_TRUE(contains(error.what(), (folder_.path() / "rgb" / "1.png").string())) << error.what();
  }
}

TEST_F(TumRgbdFolder, EightBitDepthImageThrowsIoErrorNamingIt) {
  writeText(file("depth.txt"), "1.0 rgb/1.png\n");
  const TumRgbdDataset dataset(folder());
  ASSERT_EQ(dataset.size(), 1U);
  try {
    dataset.frame(0);
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), (folder_.path() / "rgb" / "1.png").string());
  }
}

TEST_F(TumRgbdFolder, MalformedIndexFilesThrowParseErrorNamingFileAndLine) {
  writeText(file("rgb.txt"), "# header\n1.0 rgb/1.png\n2.0\n");
  try {
    const TumRgbdDataset dataset(folder());
    ADD_FAILURE() << "no ParseError";
  } catch (const ParseError& error) {
    EXPECT_TRUE(contains(error.what(), file("rgb.txt") + ":3:")) << error.what();
  }
  writeText(file("rgb.txt"), "1.0 rgb/1.png\n");
  writeText(file("laser.txt"), "1.0 0 0.1 0.1 5 3 1 2\n");  // says 3 ranges, has 2
  try {
    const TumRgbdDataset dataset(folder());
    ADD_FAILURE() << "no ParseError";
  } catch (const ParseError& error) {
    EXPECT_TRUE(contains(error.what(), file("laser.txt") + ":1:")) << error.what();
  }
  writeText(file("laser.txt"), "1.0 0 0 0.1 5 2 1 2\n");  // zero angle step
  EXPECT_THROW(TumRgbdDataset{folder()}, ParseError);
  std::filesystem::remove(file("laser.txt"));
  writeText(file("groundtruth.txt"), "1.0 0 0 0 0 0 0 0\n");  // zero quaternion
  EXPECT_THROW(TumRgbdDataset{folder()}, ParseError);
}

TEST_F(TumRgbdFolder, MissingRequiredFilesThrowIoError) {
  std::filesystem::remove(file("calibration.txt"));
  EXPECT_THROW(TumRgbdDataset{folder()}, IoError);
  writeText(file("calibration.txt"), calibrationText(1000.0));
  std::filesystem::remove(file("rgb.txt"));
  try {
    const TumRgbdDataset dataset(folder());
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), file("rgb.txt"));
  }
}

TEST_F(TumRgbdFolder, FrameIndexOutOfRangeIsALogicError) {
  const TumRgbdDataset dataset(folder());
  EXPECT_THROW(dataset.frame(dataset.size()), LogicError);
}

// --- options and calibration (no shared data needed) ---------------------------------------

TEST(TumRgbdOptionsValidation, ValidateNamesTheField) {
  TumRgbdOptions options;
  EXPECT_FALSE(options.validate().has_value());
  options.max_difference = -1.0;
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_TRUE(contains(*options.validate(), "TumRgbdOptions::max_difference"));
  EXPECT_THROW(TumRgbdDataset("/nonexistent", options), InvalidOptionsError);
  options = TumRgbdOptions();
  options.calibration_file.clear();
  ASSERT_TRUE(options.validate().has_value());
  EXPECT_TRUE(contains(*options.validate(), "TumRgbdOptions::calibration_file"));
  options = TumRgbdOptions();
  options.odometry_file.clear();
  EXPECT_TRUE(options.validate().has_value());
  options = TumRgbdOptions();
  options.laser_file.clear();
  EXPECT_TRUE(options.validate().has_value());
}

TEST(CameraCalibrationFile, DefaultRobotToOpticalTransformMapsOpticalAxes) {
  const Transform transform = defaultRobotToOpticalTransform();
  EXPECT_TRUE(isValidRigid(transform, 1e-15));
  EXPECT_EQ(transform.translation(), Eigen::Vector3d::Zero());
  EXPECT_EQ(transform.linear() * Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitY());
  EXPECT_EQ(transform.linear() * Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitZ());
  EXPECT_EQ(transform.linear() * Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
}

TEST(CameraCalibrationFile, DefaultsAndRoundTrip) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("calibration.txt");
  writeText(path, "fx 500\nfy 501\ncx 320.25\ncy 240.75\nwidth 640\nheight 480\n");
  const CameraCalibration read = readCameraCalibration(path);
  EXPECT_EQ(read.depth_scale, 5000.0);
  EXPECT_TRUE(read.camera.T_robot_camera.isApprox(defaultRobotToOpticalTransform()));

  CameraCalibration calibration;
  calibration.camera.fx = 517.3;
  calibration.camera.fy = 516.5;
  calibration.camera.cx = 318.6;
  calibration.camera.cy = 255.3;
  calibration.camera.image_size = cv::Size(640, 480);
  calibration.camera.T_robot_camera =
      makeTransform(0.1, -0.02, 0.3, 0.01, -0.02, 0.03) * defaultRobotToOpticalTransform();
  calibration.depth_scale = 5208.0;
  writeCameraCalibration(calibration, path);
  const CameraCalibration reread = readCameraCalibration(path);
  EXPECT_EQ(reread.camera.fx, calibration.camera.fx);
  EXPECT_EQ(reread.camera.fy, calibration.camera.fy);
  EXPECT_EQ(reread.camera.cx, calibration.camera.cx);
  EXPECT_EQ(reread.camera.cy, calibration.camera.cy);
  EXPECT_EQ(reread.camera.image_size, calibration.camera.image_size);
  EXPECT_EQ(reread.depth_scale, calibration.depth_scale);
  EXPECT_EQ(reread.camera.T_robot_camera.translation(), calibration.camera.T_robot_camera.translation());
  EXPECT_TRUE(isApprox(reread.camera.T_robot_camera, calibration.camera.T_robot_camera, 0.0, 1e-14));

  calibration.camera.fx = 0.0;
  EXPECT_THROW(writeCameraCalibration(calibration, path), DataError);
}

// Checks that reading `text` as a calibration throws a ParseError at `line` naming `key`.
void expectCalibrationError(const std::string& text, std::size_t line, const std::string& key) {
  testing::TemporaryDirectory folder;
  const std::string path = folder.file("calibration.txt");
  writeText(path, text);
  try {
    readCameraCalibration(path);
    ADD_FAILURE() << "no ParseError for:\n" << text;
  } catch (const ParseError& error) {
    EXPECT_EQ(error.path(), path);
    EXPECT_EQ(error.line(), line) << error.what();
    EXPECT_TRUE(contains(error.what(), path)) << error.what();
    EXPECT_TRUE(contains(error.what(), key)) << error.what();
    if (line > 0) {
      EXPECT_TRUE(contains(error.what(), ":" + std::to_string(line) + ":")) << error.what();
    }
  }
}

TEST(CameraCalibrationFile, MalformedFilesNameFileLineAndKey) {
  const std::string valid = "fx 500\nfy 501\ncx 320\ncy 240\nwidth 640\nheight 480\n";
  expectCalibrationError(valid + "colour_order bgr\n", 7, "colour_order");
  expectCalibrationError(valid + "fy 502\n", 7, "fy");
  expectCalibrationError("fx 500\nfy 501\ncx 320\n# no cy\nwidth 640\nheight 480\n", 0, "cy");
  expectCalibrationError("fx 500\nfy 501\ncx 320\ncy 240\nwidth 640\n", 0, "height");
  expectCalibrationError("fx abc\n", 1, "fx");
  expectCalibrationError("fx 500 501\n", 1, "fx");
  expectCalibrationError("fx -500\n", 1, "fx");
  expectCalibrationError("width 640.5\n", 1, "width");
  expectCalibrationError("height 0\n", 1, "height");
  expectCalibrationError(valid + "depth_scale nan\n", 7, "depth_scale");
  expectCalibrationError(valid + "T_robot_camera 0 0 0 0 0 0 0\n", 7, "T_robot_camera");
  expectCalibrationError(valid + "T_robot_camera 0 0 0 1\n", 7, "T_robot_camera");
}

}  // namespace
}  // namespace engram::io
