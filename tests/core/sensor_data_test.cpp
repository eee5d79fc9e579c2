// Unit tests of engram/core/sensor_data.hpp.
#include "engram/core/sensor_data.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace engram {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

CameraModel makeCamera(int width = 640, int height = 480) {
  CameraModel camera;
  camera.fx = 525.0;
  camera.fy = 520.0;
  camera.cx = 319.5;
  camera.cy = 239.5;
  camera.image_size = cv::Size(width, height);
  return camera;
}

// A consistent RGB-D frame: 640x480 BGR image, registered CV_16UC1 depth, matching camera.
SensorData makeFrame() {
  SensorData data;
  data.id = 12;
  data.stamp = 3.5;
  data.image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  data.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(1500));
  data.camera = makeCamera();
  return data;
}

LaserScan makeRangeScan() {
  LaserScan scan;
  scan.ranges = {1.0F, 2.0F, 3.0F};
  scan.angle_min = -0.5F;
  scan.angle_increment = 0.5F;
  scan.range_min = 0.1F;
  scan.range_max = 10.0F;
  return scan;
}

// Expects `data.validate()` to fail with a message naming the frame and containing `parts`.
void expectInvalid(const SensorData& data, std::initializer_list<const char*> parts) {
  const std::optional<std::string> error = data.validate();
  ASSERT_TRUE(error.has_value());
  const std::string frame = "frame " + std::to_string(data.id);
  EXPECT_EQ(error->rfind(frame, 0), 0U) << "message does not start with \"" << frame << "\": " << *error;
  for (const char* part : parts) {
    EXPECT_NE(error->find(part), std::string::npos) << "missing \"" << part << "\" in: " << *error;
  }
}

// ---------------------------------------------------------------------------------------------
// SensorData::validate

TEST(SensorData, ValidateAcceptsAConsistentFrame) {
  const SensorData data = makeFrame();
  const std::optional<std::string> error = data.validate();
  EXPECT_FALSE(error.has_value()) << *error;
}

TEST(SensorData, ValidateAcceptsOtherConsistentForms) {
  SensorData empty;
  EXPECT_FALSE(empty.validate().has_value()) << "a frame with nothing optional is consistent";

  SensorData grey = makeFrame();
  grey.image = cv::Mat(480, 640, CV_8UC1, cv::Scalar(0));
  grey.depth = cv::Mat(480, 640, CV_32FC1, cv::Scalar(1.5));
  EXPECT_FALSE(grey.validate().has_value()) << *grey.validate();

  SensorData full = makeFrame();
  full.scan = makeRangeScan();
  full.odometry = Odometry{};
  full.ground_truth = makeTransform(1, 2, 3, 0.1, 0.2, 0.3);
  EXPECT_FALSE(full.validate().has_value()) << *full.validate();

  SensorData points = makeFrame();
  points.scan.points = {Eigen::Vector2f(1.0F, 2.0F)};
  EXPECT_FALSE(points.validate().has_value()) << *points.validate();
}

TEST(SensorData, ValidateNamesFrameIdAndStamp) {
  SensorData data = makeFrame();
  data.camera.reset();
  const std::optional<std::string> error = data.validate();
  ASSERT_TRUE(error.has_value());
  EXPECT_NE(error->find("frame 12 (stamp 3.5)"), std::string::npos) << *error;
}

TEST(SensorData, ValidateRejectsDepthSizeMismatch) {
  SensorData data = makeFrame();
  data.depth = cv::Mat(240, 320, CV_16UC1, cv::Scalar(0));
  expectInvalid(data, {"depth size", "320x240", "640x480"});
}

TEST(SensorData, ValidateRejectsDepthWithoutCamera) {
  SensorData data = makeFrame();
  data.camera.reset();
  expectInvalid(data, {"depth", "camera"});
}

TEST(SensorData, ValidateRejectsDepthWithoutImage) {
  SensorData data = makeFrame();
  data.image.release();
  expectInvalid(data, {"depth without image"});
}

TEST(SensorData, ValidateRejectsWrongImageType) {
  SensorData data = makeFrame();
  data.image = cv::Mat(480, 640, CV_32FC3, cv::Scalar(0, 0, 0));
  expectInvalid(data, {"image type", "CV_32FC3"});
  data.image = cv::Mat(480, 640, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  expectInvalid(data, {"image type", "CV_8UC4"});
}

TEST(SensorData, ValidateRejectsWrongDepthType) {
  SensorData data = makeFrame();
  data.depth = cv::Mat(480, 640, CV_8UC1, cv::Scalar(0));
  expectInvalid(data, {"depth type", "CV_8UC1"});
  data.depth = cv::Mat(480, 640, CV_64FC1, cv::Scalar(0));
  expectInvalid(data, {"depth type", "CV_64FC1"});
}

TEST(SensorData, ValidateRejectsNonPositiveFocalLength) {
  SensorData data = makeFrame();
  data.camera->fx = 0.0;
  expectInvalid(data, {"CameraModel::fx", "> 0"});
  data.camera->fx = -525.0;
  expectInvalid(data, {"CameraModel::fx"});
  data = makeFrame();
  data.camera->fy = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(data, {"CameraModel::fy"});
}

TEST(SensorData, ValidateRejectsCameraImageSizeMismatch) {
  SensorData data = makeFrame();
  data.camera->image_size = cv::Size(320, 240);
  expectInvalid(data, {"camera image_size", "320x240", "640x480"});
  data.camera->image_size = cv::Size(0, 480);
  expectInvalid(data, {"CameraModel::image_size"});
}

TEST(SensorData, ValidateRejectsLaserWithPointsAndRanges) {
  SensorData data = makeFrame();
  data.scan = makeRangeScan();
  data.scan.points = {Eigen::Vector2f(1.0F, 0.0F)};
  expectInvalid(data, {"LaserScan", "points and ranges"});
}

TEST(SensorData, ValidateRejectsZeroAngleIncrement) {
  SensorData data = makeFrame();
  data.scan = makeRangeScan();
  data.scan.angle_increment = 0.0F;
  expectInvalid(data, {"LaserScan::angle_increment"});
  data.scan.angle_increment = kNaN;
  expectInvalid(data, {"LaserScan::angle_increment"});
}

TEST(SensorData, ValidateRejectsEmptyRangeInterval) {
  SensorData data = makeFrame();
  data.scan = makeRangeScan();
  data.scan.range_max = data.scan.range_min;
  expectInvalid(data, {"LaserScan::range_min/range_max"});
  data.scan.range_max = 0.05F;
  expectInvalid(data, {"LaserScan::range_min/range_max"});
  data.scan = makeRangeScan();
  data.scan.range_min = -1.0F;
  expectInvalid(data, {"LaserScan::range_min/range_max"});
}

TEST(SensorData, ValidateRejectsNonFiniteLaserPoint) {
  SensorData data = makeFrame();
  data.scan.points = {Eigen::Vector2f(1.0F, 0.0F), Eigen::Vector2f(kNaN, 0.0F)};
  expectInvalid(data, {"LaserScan::points[1]", "finite"});
}

TEST(SensorData, ValidateRejectsNaNOdometryPose) {
  SensorData data = makeFrame();
  data.odometry = Odometry{};
  data.odometry->T_odom_robot.translation().y() = std::numeric_limits<double>::quiet_NaN();
  expectInvalid(data, {"odometry pose"});
}

TEST(SensorData, ValidateRejectsNonPositiveCovarianceDiagonal) {
  SensorData data = makeFrame();
  data.odometry = Odometry{};
  data.odometry->covariance(3, 3) = 0.0;
  expectInvalid(data, {"odometry covariance diagonal", "> 0"});
  data.odometry->covariance(3, 3) = -1e-4;
  expectInvalid(data, {"odometry covariance diagonal"});
}

TEST(SensorData, ValidateRejectsASingularCovariance) {
  SensorData data = makeFrame();
  data.odometry = Odometry{};
  data.odometry->covariance = Matrix6d::Constant(1e-4);  // rank 1: no information matrix
  expectInvalid(data, {"odometry covariance", "positive definite"});
}

TEST(SensorData, ValidateRejectsBadOdometryCovariance) {
  SensorData data = makeFrame();
  data.odometry = Odometry{};
  data.odometry->covariance(0, 1) = 0.5;
  expectInvalid(data, {"odometry covariance", "symmetric"});
  data.odometry->covariance(0, 1) = std::numeric_limits<double>::infinity();
  expectInvalid(data, {"odometry covariance", "finite"});
}

TEST(SensorData, ValidateRejectsNegativeId) {
  SensorData data = makeFrame();
  data.id = -3;
  expectInvalid(data, {"frame -3", "id = -3"});
}

TEST(SensorData, ValidateRejectsBadGroundTruthAndStamp) {
  SensorData data = makeFrame();
  data.ground_truth = Transform::Identity();
  data.ground_truth->linear() *= 2.0;
  expectInvalid(data, {"ground_truth"});
  data = makeFrame();
  data.stamp = std::numeric_limits<double>::infinity();
  expectInvalid(data, {"stamp"});
}

// ---------------------------------------------------------------------------------------------
// CameraModel

TEST(CameraModel, ValidateDefaultsAreInvalidAndACalibrationIsValid) {
  EXPECT_TRUE(CameraModel{}.validate().has_value());
  EXPECT_FALSE(makeCamera().validate().has_value());
  CameraModel camera = makeCamera();
  camera.T_robot_camera.linear() *= 1.5;
  ASSERT_TRUE(camera.validate().has_value());
  EXPECT_NE(camera.validate()->find("T_robot_camera"), std::string::npos);
}

TEST(CameraModel, BackProjectIsThePinholeModel) {
  const CameraModel camera = makeCamera();
  EXPECT_TRUE(camera.backProject(319.5, 239.5, 2.0).isApprox(Eigen::Vector3d(0.0, 0.0, 2.0)));
  // One focal length right and half a focal length down at 1 m: (1, 0.5, 1); doubled at 2 m.
  EXPECT_TRUE(camera.backProject(319.5 + 525.0, 239.5 + 260.0, 1.0).isApprox(Eigen::Vector3d(1.0, 0.5, 1.0)));
  EXPECT_TRUE(camera.backProject(319.5 + 525.0, 239.5 + 260.0, 2.0).isApprox(Eigen::Vector3d(2.0, 1.0, 2.0)));
}

TEST(CameraModel, ProjectInvertsBackProject) {
  const CameraModel camera = makeCamera();
  std::mt19937 rng(99U);
  std::uniform_real_distribution<double> u(0.0, 640.0);
  std::uniform_real_distribution<double> v(0.0, 480.0);
  std::uniform_real_distribution<double> depth(0.2, 20.0);
  for (int i = 0; i < 200; ++i) {
    const double pu = u(rng);
    const double pv = v(rng);
    const double d = depth(rng);
    const Eigen::Vector3d point = camera.backProject(pu, pv, d);
    EXPECT_DOUBLE_EQ(point.z(), d);
    const std::optional<Eigen::Vector2d> pixel = camera.project(point);
    ASSERT_TRUE(pixel.has_value());
    EXPECT_NEAR(pixel->x(), pu, 1e-9) << "sample " << i;
    EXPECT_NEAR(pixel->y(), pv, 1e-9) << "sample " << i;
  }
}

TEST(CameraModel, ProjectRejectsPointsBehindTheCamera) {
  const CameraModel camera = makeCamera();
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0.1, 0.2, 0.0)).has_value());
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0.1, 0.2, -1.0)).has_value());
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0.1, 0.2, std::numeric_limits<double>::quiet_NaN())).has_value());
  EXPECT_TRUE(camera.project(Eigen::Vector3d(0.1, 0.2, 1e-3)).has_value());
}

// ---------------------------------------------------------------------------------------------
// LaserScan

TEST(LaserScan, Empty) {
  LaserScan scan;
  EXPECT_TRUE(scan.empty());
  EXPECT_TRUE(scan.toPoints().empty());
  EXPECT_FALSE(scan.validate().has_value());
  scan.ranges = {1.0F};
  EXPECT_FALSE(scan.empty());
  scan = LaserScan{};
  scan.points = {Eigen::Vector2f(0.0F, 1.0F)};
  EXPECT_FALSE(scan.empty());
}

TEST(LaserScan, ToPointsDropsInvalidRangesAndKeepsBeamAngles) {
  LaserScan scan;
  scan.angle_min = -1.0F;
  scan.angle_increment = 0.25F;
  scan.range_min = 0.1F;
  scan.range_max = 10.0F;
  scan.ranges = {1.0F,  kNaN, 0.05F, 2.0F, 50.0F, std::numeric_limits<float>::infinity(),
                 10.0F, 0.1F, -1.0F};
  ASSERT_FALSE(scan.validate().has_value()) << *scan.validate();
  const std::vector<Eigen::Vector2f> points = scan.toPoints();
  // Kept: beams 0, 3, 6 (= range_max) and 7 (= range_min), at angle_min + i * increment.
  const int kept[] = {0, 3, 6, 7};
  ASSERT_EQ(points.size(), 4U);
  for (std::size_t k = 0; k < points.size(); ++k) {
    const int i = kept[k];
    const double angle = -1.0 + 0.25 * i;
    const double range = scan.ranges[static_cast<std::size_t>(i)];
    EXPECT_NEAR(points[k].x(), range * std::cos(angle), 1e-5) << "beam " << i;
    EXPECT_NEAR(points[k].y(), range * std::sin(angle), 1e-5) << "beam " << i;
  }
}

TEST(LaserScan, ToPointsSweepsCounterClockwise) {
  LaserScan scan;
  scan.angle_min = 0.0F;
  scan.angle_increment = static_cast<float>(kPi / 2.0);
  scan.range_min = 0.0F;
  scan.range_max = 5.0F;
  scan.ranges = {1.0F, 2.0F, 3.0F};
  const std::vector<Eigen::Vector2f> points = scan.toPoints();
  ASSERT_EQ(points.size(), 3U);
  EXPECT_TRUE(points[0].isApprox(Eigen::Vector2f(1.0F, 0.0F), 1e-6F));
  EXPECT_NEAR(points[1].x(), 0.0F, 1e-6F);
  EXPECT_NEAR(points[1].y(), 2.0F, 1e-6F);
  EXPECT_NEAR(points[2].x(), -3.0F, 1e-6F);
  EXPECT_NEAR(points[2].y(), 0.0F, 1e-6F);
}

TEST(LaserScan, ToPointsReturnsGivenPoints) {
  LaserScan scan;
  scan.points = {Eigen::Vector2f(1.0F, 2.0F), Eigen::Vector2f(-3.0F, 0.5F)};
  const std::vector<Eigen::Vector2f> points = scan.toPoints();
  ASSERT_EQ(points.size(), 2U);
  EXPECT_EQ(points[0], scan.points[0]);
  EXPECT_EQ(points[1], scan.points[1]);
}

TEST(LaserScan, ToRobotFrameAppliesTheMountingTransform) {
  LaserScan scan;
  scan.angle_min = 0.0F;
  scan.angle_increment = 0.1F;
  scan.range_min = 0.0F;
  scan.range_max = 5.0F;
  scan.ranges = {1.0F, kNaN};
  // Laser 0.2 m ahead and 0.3 m up, turned 90 deg left: its x axis is the robot's y axis.
  scan.T_robot_laser = makeTransform(0.2, 0.0, 0.3, 0.0, 0.0, kPi / 2.0);
  const std::vector<Eigen::Vector3d> robot = scan.toRobotFrame();
  ASSERT_EQ(robot.size(), 1U);
  EXPECT_NEAR(robot[0].x(), 0.2, 1e-6);
  EXPECT_NEAR(robot[0].y(), 1.0, 1e-6);
  EXPECT_NEAR(robot[0].z(), 0.3, 1e-6);

  LaserScan points;
  points.points = {Eigen::Vector2f(1.0F, 2.0F)};
  points.T_robot_laser = makeTransform(1.0, 1.0, 1.0, kPi, 0.0, 0.0);  // Mounted upside down.
  const std::vector<Eigen::Vector3d> flipped = points.toRobotFrame();
  ASSERT_EQ(flipped.size(), 1U);
  EXPECT_TRUE(flipped[0].isApprox(Eigen::Vector3d(2.0, -1.0, 1.0), 1e-12)) << flipped[0].transpose();
}

TEST(LaserScan, ValidateRejectsNonRigidMounting) {
  LaserScan scan = makeRangeScan();
  scan.T_robot_laser.linear() *= 0.5;
  ASSERT_TRUE(scan.validate().has_value());
  EXPECT_NE(scan.validate()->find("T_robot_laser"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// SensorData::depthAt

TEST(SensorData, DepthAt16UIsMillimetres) {
  SensorData data;
  data.depth = cv::Mat(4, 6, CV_16UC1, cv::Scalar(0));
  data.depth.at<std::uint16_t>(1, 5) = 1500;  // row v = 1, column u = 5
  data.depth.at<std::uint16_t>(3, 0) = 65535;
  EXPECT_FLOAT_EQ(data.depthAt(5, 1), 1.5F);
  EXPECT_FLOAT_EQ(data.depthAt(0, 3), 65.535F);
  EXPECT_EQ(data.depthAt(0, 0), 0.0F) << "0 = no depth";
  EXPECT_EQ(data.depthAt(1, 5), 0.0F) << "(u, v) = (1, 5) is outside the 6x4 image";
}

TEST(SensorData, DepthAt32FIsMetresAndNaNIsZero) {
  SensorData data;
  data.depth = cv::Mat(4, 6, CV_32FC1, cv::Scalar(0));
  data.depth.at<float>(2, 4) = 2.25F;
  data.depth.at<float>(0, 1) = kNaN;
  data.depth.at<float>(3, 5) = -1.0F;
  data.depth.at<float>(1, 1) = std::numeric_limits<float>::infinity();
  EXPECT_FLOAT_EQ(data.depthAt(4, 2), 2.25F);
  EXPECT_EQ(data.depthAt(1, 0), 0.0F);
  EXPECT_EQ(data.depthAt(5, 3), 0.0F);
  EXPECT_EQ(data.depthAt(1, 1), 0.0F);
  EXPECT_EQ(data.depthAt(0, 0), 0.0F);
}

TEST(SensorData, DepthAtOutsideTheImageIsZero) {
  SensorData data;
  EXPECT_EQ(data.depthAt(0, 0), 0.0F) << "no depth image";
  data.depth = cv::Mat(4, 6, CV_16UC1, cv::Scalar(1000));
  EXPECT_FLOAT_EQ(data.depthAt(0, 0), 1.0F);
  EXPECT_FLOAT_EQ(data.depthAt(5, 3), 1.0F);
  EXPECT_EQ(data.depthAt(-1, 0), 0.0F);
  EXPECT_EQ(data.depthAt(0, -1), 0.0F);
  EXPECT_EQ(data.depthAt(6, 0), 0.0F);
  EXPECT_EQ(data.depthAt(0, 4), 0.0F);
  EXPECT_EQ(data.depthAt(1000, 1000), 0.0F);
}

}  // namespace
}  // namespace engram
