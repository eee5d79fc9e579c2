#include "engram/maps/point_cloud_builder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"

namespace engram::maps {
namespace {

constexpr int kWidth = 32;
constexpr int kHeight = 24;
constexpr double kFocal = 100.0;
constexpr double kCx = 16.0;
constexpr double kCy = 12.0;

/// The camera looks along the robot's x axis from 0.1 m ahead and 0.3 m above the robot origin:
/// optical z = robot x, optical x = -robot y, optical y = -robot z.
Transform robotCamera() {
  Transform T_robot_camera = Transform::Identity();
  T_robot_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T_robot_camera.translation() = Eigen::Vector3d(0.1, 0.0, 0.3);
  return T_robot_camera;
}

CameraModel camera(const Transform& T_robot_camera) {
  CameraModel model;
  model.fx = kFocal;
  model.fy = kFocal;
  model.cx = kCx;
  model.cy = kCy;
  model.image_size = cv::Size(kWidth, kHeight);
  model.T_robot_camera = T_robot_camera;
  return model;
}

/// A frame seeing a fronto-parallel plane at `depth` metres (CV_32FC1), with BGR pixel
/// (b, g, r) = (u, v, 200).
SensorData planeFrame(double depth, const Transform& T_robot_camera = robotCamera()) {
  SensorData data;
  data.id = 1;
  data.image.create(kHeight, kWidth, CV_8UC3);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      data.image.at<cv::Vec3b>(v, u) =
          cv::Vec3b(static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(v), 200);
    }
  }
  data.depth = cv::Mat(kHeight, kWidth, CV_32FC1, cv::Scalar(depth));
  data.camera = camera(T_robot_camera);
  return data;
}

/// Where pixel (u, v) at depth d lands in the robot frame of robotCamera(), written out by hand.
Eigen::Vector3d expectedRobotPoint(int u, int v, double d) {
  return {0.1 + d, -(u - kCx) * d / kFocal, 0.3 - (v - kCy) * d / kFocal};
}

PointCloudOptions noFilter(int decimation = 1) {
  PointCloudOptions options;
  options.decimation = decimation;
  options.voxel_size = 0.0;
  return options;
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

TEST(PointCloudBuilder, PlanePointsLandWhereTheCameraSawThem) {
  const SensorData data = planeFrame(2.0);
  const Transform T_world_robot = makeTransform(1.0, 2.0, 0.5, 0.0, 0.0, 0.3);
  const io::PointCloud cloud = buildPointCloud({{T_world_robot, &data}}, noFilter());
  ASSERT_EQ(cloud.points.size(), static_cast<std::size_t>(kWidth * kHeight));
  ASSERT_EQ(cloud.colors.size(), cloud.points.size());
  // The plane: 2.1 m ahead of the robot along its x axis, in the world.
  const Eigen::Vector3d normal = T_world_robot.linear() * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d on_plane = T_world_robot * Eigen::Vector3d(2.1, 0.0, 0.0);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * kWidth + u);
      const Eigen::Vector3d point = cloud.points[i].cast<double>();
      EXPECT_NEAR(normal.dot(point - on_plane), 0.0, 1e-5) << u << ", " << v;
      EXPECT_LT((point - T_world_robot * expectedRobotPoint(u, v, 2.0)).norm(), 1e-5)
          << u << ", " << v;
      const std::array<std::uint8_t, 3> rgb = {200, static_cast<std::uint8_t>(v),
                                               static_cast<std::uint8_t>(u)};
      EXPECT_EQ(cloud.colors[i], rgb) << u << ", " << v;
    }
  }
}

TEST(PointCloudBuilder, GreyImagesGiveGreyPointsAndMillimetreDepthIsRead) {
  SensorData data = planeFrame(0.0);
  data.image = cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(77));
  data.depth = cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(1500));
  const io::PointCloud cloud = buildPointCloud({{Transform::Identity(), &data}}, noFilter(8));
  ASSERT_EQ(cloud.points.size(), 4U * 3U);
  for (const auto& color : cloud.colors)
    EXPECT_EQ(color, (std::array<std::uint8_t, 3>{77, 77, 77}));
  EXPECT_LT((cloud.points[0].cast<double>() - expectedRobotPoint(0, 0, 1.5)).norm(), 1e-5);
}

TEST(PointCloudBuilder, DecimationKeepsEveryNthPixelFromTheFirst) {
  const SensorData data = planeFrame(2.0);
  const io::PointCloud every4 = buildPointCloud({{Transform::Identity(), &data}}, noFilter(4));
  ASSERT_EQ(every4.points.size(), 8U * 6U);
  EXPECT_LT((every4.points[1].cast<double>() - expectedRobotPoint(4, 0, 2.0)).norm(), 1e-5);
  EXPECT_LT((every4.points[8].cast<double>() - expectedRobotPoint(0, 4, 2.0)).norm(), 1e-5);
  EXPECT_EQ(every4.colors[9], (std::array<std::uint8_t, 3>{200, 4, 4}));
  // 32 x 24 pixels every 5th: columns 0..30 (7), rows 0..20 (5).
  const io::PointCloud every5 = buildPointCloud({{Transform::Identity(), &data}}, noFilter(5));
  EXPECT_EQ(every5.points.size(), 7U * 5U);
}

TEST(PointCloudBuilder, InvalidAndFarDepthIsSkipped) {
  SensorData data = planeFrame(2.0);
  data.depth.at<float>(0, 0) = 0.0F;
  data.depth.at<float>(0, 1) = std::numeric_limits<float>::quiet_NaN();
  data.depth.at<float>(0, 2) = 4.5F;  // beyond the default max_depth of 4 m
  data.depth.at<float>(0, 3) = -1.0F;
  const std::size_t all = static_cast<std::size_t>(kWidth * kHeight);
  EXPECT_EQ(buildPointCloud({{Transform::Identity(), &data}}, noFilter()).points.size(), all - 4);
  PointCloudOptions far = noFilter();
  far.max_depth = 5.0;
  const io::PointCloud cloud = buildPointCloud({{Transform::Identity(), &data}}, far);
  ASSERT_EQ(cloud.points.size(), all - 3);
  EXPECT_LT((cloud.points[0].cast<double>() - expectedRobotPoint(2, 0, 4.5)).norm(), 1e-5);
}

TEST(PointCloudBuilder, FramesWithoutDepthAreSkipped) {
  const SensorData with_depth = planeFrame(2.0);
  SensorData image_only = planeFrame(2.0);
  image_only.depth.release();
  SensorData empty;
  const io::PointCloud cloud = buildPointCloud({{Transform::Identity(), &image_only},
                                                {Transform::Identity(), &with_depth},
                                                {Transform::Identity(), &empty}},
                                               noFilter(4));
  EXPECT_EQ(cloud.points.size(), 8U * 6U);
  EXPECT_TRUE(buildPointCloud({}).points.empty());
}

TEST(PointCloudBuilder, VoxelFilterKeepsTheCentroidAndMeanColour) {
  // Identity camera: pixels (16..17, 12..13) at 2.5 m fall in voxel (0, 0, 2) of 1 m, pixel
  // (0, 0) at (-0.4, -0.3, 2.5) in voxel (-1, -1, 2).
  SensorData data = planeFrame(2.5, Transform::Identity());
  data.depth.setTo(0.0F);
  const int block[4][2] = {{16, 12}, {17, 12}, {16, 13}, {17, 13}};
  const cv::Vec3b colors[4] = {{10, 20, 30}, {20, 30, 40}, {30, 40, 50}, {40, 50, 61}};
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i = 0; i < 4; ++i) {
    data.depth.at<float>(block[i][1], block[i][0]) = 2.5F;
    data.image.at<cv::Vec3b>(block[i][1], block[i][0]) = colors[i];
    centroid += data.camera->backProject(block[i][0], block[i][1], 2.5) / 4.0;
  }
  data.depth.at<float>(0, 0) = 2.5F;
  PointCloudOptions options;
  options.decimation = 1;
  options.voxel_size = 1.0;
  const io::PointCloud cloud = buildPointCloud({{Transform::Identity(), &data}}, options);
  ASSERT_EQ(cloud.points.size(), 2U);
  ASSERT_EQ(cloud.colors.size(), 2U);
  // Sorted by voxel key: (-1, -1, 2) first.
  EXPECT_LT((cloud.points[0].cast<double>() - Eigen::Vector3d(-0.4, -0.3, 2.5)).norm(), 1e-6);
  EXPECT_EQ(cloud.colors[0], (std::array<std::uint8_t, 3>{200, 0, 0}));
  EXPECT_LT((cloud.points[1].cast<double>() - centroid).norm(), 1e-6);
  // Mean of r = 30, 40, 50, 61 is 45.25; of g = 20..50 is 35; of b = 10..40 is 25.
  EXPECT_EQ(cloud.colors[1], (std::array<std::uint8_t, 3>{45, 35, 25}));
}

TEST(PointCloudBuilder, VoxelFilterReducesAPlaneDeterministically) {
  const SensorData data = planeFrame(2.0);
  const Transform T_world_robot = makeTransform(-3.0, 0.5, 0.0, 0.0, 0.0, 1.1);
  PointCloudOptions options;
  options.decimation = 1;
  options.voxel_size = 0.1;
  const io::PointCloud cloud = buildPointCloud({{T_world_robot, &data}}, options);
  // The 32 x 24 pixels cover 0.64 m x 0.48 m of the plane: far fewer 10 cm voxels.
  EXPECT_GT(cloud.points.size(), 10U);
  EXPECT_LT(cloud.points.size(), 200U);
  const Eigen::Vector3d normal = T_world_robot.linear() * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d on_plane = T_world_robot * Eigen::Vector3d(2.1, 0.0, 0.0);
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    // A centroid of points on the plane is on the plane, and in its own voxel.
    EXPECT_NEAR(normal.dot(cloud.points[i].cast<double>() - on_plane), 0.0, 1e-5);
    if (i > 0) {
      const Eigen::Vector3f a = (cloud.points[i - 1] / 0.1F).array().floor();
      const Eigen::Vector3f b = (cloud.points[i] / 0.1F).array().floor();
      EXPECT_TRUE(std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3))
          << "voxels out of order at " << i;
    }
  }
  // The same input twice, or the frame given twice, gives the same voxels.
  const io::PointCloud again = buildPointCloud({{T_world_robot, &data}}, options);
  EXPECT_EQ(again.points, cloud.points);
  EXPECT_EQ(again.colors, cloud.colors);
  const io::PointCloud doubled =
      buildPointCloud({{T_world_robot, &data}, {T_world_robot, &data}}, options);
  ASSERT_EQ(doubled.points.size(), cloud.points.size());
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    EXPECT_LT((doubled.points[i] - cloud.points[i]).norm(), 1e-5F);
  }
}

TEST(VoxelFilter, MatchesTheBuildersFilterAndKeepsCentroids) {
  const SensorData data = planeFrame(2.0);
  const Transform T_world_robot = makeTransform(0.4, -1.2, 0.1, 0.0, 0.0, -0.7);
  PointCloudOptions options;
  options.decimation = 1;
  options.voxel_size = 0.1;
  const io::PointCloud built = buildPointCloud({{T_world_robot, &data}}, options);
  options.voxel_size = 0.0;
  const io::PointCloud raw = buildPointCloud({{T_world_robot, &data}}, options);
  const io::PointCloud filtered = voxelFilter(raw, 0.1);
  // The same voxels; centroids agree up to the float rounding of the raw points.
  ASSERT_EQ(filtered.points.size(), built.points.size());
  ASSERT_EQ(filtered.colors.size(), built.colors.size());
  for (std::size_t i = 0; i < built.points.size(); ++i) {
    EXPECT_LT((filtered.points[i] - built.points[i]).norm(), 1e-5F) << i;
    for (std::size_t channel = 0; channel < 3; ++channel) {
      EXPECT_NEAR(filtered.colors[i][channel], built.colors[i][channel], 1) << i;
    }
  }
  EXPECT_EQ(voxelFilter(raw, 0.0).points, raw.points);
}

TEST(VoxelFilter, UncolouredCloudsAndBadInput) {
  io::PointCloud cloud;
  cloud.points = {Eigen::Vector3f(0.1F, 0.1F, 0.1F), Eigen::Vector3f(0.3F, 0.2F, 0.1F),
                  Eigen::Vector3f(-0.5F, 0.2F, 0.1F)};
  const io::PointCloud filtered = voxelFilter(cloud, 1.0);
  ASSERT_EQ(filtered.points.size(), 2U);
  EXPECT_TRUE(filtered.colors.empty());
  EXPECT_LT((filtered.points[0] - Eigen::Vector3f(-0.5F, 0.2F, 0.1F)).norm(), 1e-6F);
  EXPECT_LT((filtered.points[1] - Eigen::Vector3f(0.2F, 0.15F, 0.1F)).norm(), 1e-6F);

  EXPECT_THROW(voxelFilter(cloud, -1.0), InvalidOptionsError);
  EXPECT_THROW(voxelFilter(cloud, std::nan("")), InvalidOptionsError);
  io::PointCloud wrong_colors = cloud;
  wrong_colors.colors.resize(1);
  expectThrowWith<DataError>([&] { voxelFilter(wrong_colors, 0.1); }, {"1 colors for 3 points"});
  cloud.points[2].x() = std::numeric_limits<float>::infinity();
  expectThrowWith<DataError>([&] { voxelFilter(cloud, 0.1); }, {"point 2"});
}

TEST(PointCloudBuilder, BadFramesThrowDataErrorNamingTheFrame) {
  const SensorData good = planeFrame(2.0);
  Transform nan_pose = Transform::Identity();
  nan_pose(1, 3) = std::numeric_limits<double>::quiet_NaN();
  expectThrowWith<DataError>(
      [&] {
        buildPointCloud({{Transform::Identity(), &good}, {nan_pose, &good}});
      },
      {"frame 1", "T_world_robot"});
  expectThrowWith<DataError>(
      [&] {
        buildPointCloud({{Transform::Identity(), nullptr}});
      },
      {"frame 0", "null"});
  SensorData no_camera = planeFrame(2.0);
  no_camera.camera.reset();
  expectThrowWith<DataError>(
      [&] {
        buildPointCloud({{Transform::Identity(), &good}, {Transform::Identity(), &no_camera}});
      },
      {"frame 1", "camera"});
  SensorData no_image = planeFrame(2.0);
  no_image.image.release();
  expectThrowWith<DataError>(
      [&] {
        buildPointCloud({{Transform::Identity(), &no_image}});
      },
      {"frame 0", "image"});
}

TEST(PointCloudOptions, ValidateNamesTheField) {
  EXPECT_FALSE(PointCloudOptions{}.validate());
  PointCloudOptions options;
  options.decimation = 0;
  EXPECT_NE(options.validate().value_or("").find("decimation = 0"), std::string::npos);
  options = {};
  options.max_depth = 0.0;
  EXPECT_NE(options.validate().value_or("").find("max_depth"), std::string::npos);
  options.max_depth = std::numeric_limits<double>::infinity();
  EXPECT_NE(options.validate().value_or("").find("max_depth"), std::string::npos);
  options = {};
  options.voxel_size = -0.01;
  EXPECT_NE(options.validate().value_or("").find("voxel_size"), std::string::npos);
  options.voxel_size = std::nan("");
  EXPECT_NE(options.validate().value_or("").find("voxel_size"), std::string::npos);
  options.voxel_size = 0.0;
  EXPECT_FALSE(options.validate());
  options.decimation = -3;
  EXPECT_THROW(buildPointCloud({}, options), InvalidOptionsError);
}

}  // namespace
}  // namespace engram::maps
