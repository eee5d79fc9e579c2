// The simulated RGB-D camera: depth agrees with the plan's geometry, invalid outside the
// depth range, deterministic textures with corners to detect.
#include "engram/sim/camera_renderer.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <set>
#include <sstream>
#include <tuple>

#include <opencv2/imgproc.hpp>

namespace engram::sim {
namespace {

FloorPlan room() {
  std::istringstream input(
      "height 2.5\n"
      "wall 0 0 10 0\n"
      "wall 10 0 10 6\n"
      "wall 10 6 0 6\n"
      "wall 0 6 0 0\n");
  return parseFloorPlan(input, "room");
}

TEST(RenderRgbd, DepthAgreesWithThePlanGeometry) {
  const WallRayCaster caster(room());
  const CameraModel camera = defaultCamera();
  const Transform pose =
      makePlanarTransform(7.0, 3.0, 0.0);  // facing +x: the wall x = 10 is 3 m ahead
  const RgbdImages images = renderRgbd(caster, pose, camera, DepthModel{}, 1, nullptr);
  ASSERT_EQ(images.depth.type(), CV_16UC1);
  ASSERT_EQ(images.rgb.type(), CV_8UC3);
  ASSERT_EQ(images.depth.size(), camera.image_size);
  // Every pixel whose back-projected point lies on the wall x = 10 (or the floor, or the
  // ceiling) has the depth of that surface, to the millimetre of the encoding.
  const Transform T_world_camera = pose * camera.T_robot_camera;
  int checked = 0;
  for (int v = 0; v < camera.image_size.height; v += 7) {
    for (int u = 0; u < camera.image_size.width; u += 7) {
      const std::uint16_t millimetres = images.depth.at<std::uint16_t>(v, u);
      if (millimetres == 0) continue;
      const Eigen::Vector3d p = T_world_camera * camera.backProject(u, v, millimetres / 1000.0);
      const double to_surface =
          std::min({std::abs(p.x() - 10.0), std::abs(p.y()), std::abs(p.y() - 6.0), std::abs(p.z()),
                    std::abs(p.z() - 2.5)});
      // Rounding the depth to 1 mm moves the point by at most 0.5 mm times |ray| / z <= 1.25.
      EXPECT_LT(to_surface, 0.0007) << u << " " << v << ": " << p.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 3000);
  // The optical axis meets the wall 3 m ahead.
  EXPECT_NEAR(images.depth.at<std::uint16_t>(240, 320) / 1000.0, 3.0, 0.002);
}

TEST(RenderRgbd, DepthOutsideTheRangeIsInvalid) {
  const WallRayCaster caster(room());
  const Transform close = makePlanarTransform(9.7, 3.0, 0.0);  // 0.3 m from the wall
  const RgbdImages images = renderRgbd(caster, close, defaultCamera(), DepthModel{}, 1, nullptr);
  EXPECT_EQ(images.depth.at<std::uint16_t>(240, 320), 0) << "nearer than 0.5 m";
  const Transform far = makePlanarTransform(0.5, 3.0, 0.0);  // 9.5 m from the wall
  const RgbdImages distant = renderRgbd(caster, far, defaultCamera(), DepthModel{}, 1, nullptr);
  EXPECT_EQ(distant.depth.at<std::uint16_t>(240, 320), 0) << "farther than 4.5 m";
  EXPECT_NE(cv::norm(distant.rgb.at<cv::Vec3b>(240, 320)), 0.0) << "colour is still drawn";
}

TEST(RenderRgbd, IsDeterministicAndTexturedEnoughForCorners) {
  const WallRayCaster caster(defaultFloorPlan());
  const Transform pose =
      makePlanarTransform(8.75, 15.0, M_PI / 2.0);  // in the west corridor, facing north
  const auto start = std::chrono::steady_clock::now();
  const RgbdImages a = renderRgbd(caster, pose, defaultCamera(), DepthModel{}, 42, nullptr);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const RgbdImages b = renderRgbd(caster, pose, defaultCamera(), DepthModel{}, 42, nullptr);
  EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  const RgbdImages other = renderRgbd(caster, pose, defaultCamera(), DepthModel{}, 43, nullptr);
  EXPECT_GT(cv::norm(a.rgb, other.rgb, cv::NORM_L1), 0.0) << "another seed, other textures";
  cv::Mat grey;
  cv::cvtColor(a.rgb, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, 1000, 0.01, 5.0);
  std::printf("640x480 RGB-D frame rendered in %.1f ms; %zu GFTT corners\n", ms, corners.size());
  EXPECT_GT(corners.size(), 200u);
}

TEST(RenderRgbd, TheSamePosterHangsOnDifferentWalls) {
  // Perceptual aliasing by construction: the first bay of walls 0 (y = 0) and 2 (y = 6) holds
  // the same poster (u in [1.0, 2.2] m, z in [0.9, 1.9] m). Seen face-on from 3 m, it fills the
  // same pixels in both views, while the painted walls around it differ.
  const WallRayCaster caster(room());
  const CameraModel camera = defaultCamera();
  const RgbdImages south = renderRgbd(caster, makePlanarTransform(1.6, 3.0, -M_PI / 2.0), camera,
                                      DepthModel{}, 42, nullptr);
  const RgbdImages north = renderRgbd(caster, makePlanarTransform(8.4, 3.0, M_PI / 2.0), camera,
                                      DepthModel{}, 42, nullptr);
  const cv::Rect poster(230, 25, 180, 150);  // inside the poster's 210 x 175 pixels
  const auto sameFraction = [&](const RgbdImages& a, const RgbdImages& b) {
    cv::Mat same;
    cv::compare(a.rgb(poster).reshape(1), b.rgb(poster).reshape(1), same, cv::CMP_EQ);
    return static_cast<double>(cv::countNonZero(same)) / static_cast<double>(same.total());
  };
  // Pixels on the poster's cell borders may round to either cell; the rest match.
  EXPECT_GT(sameFraction(south, north), 0.95) << "the same poster";
  const RgbdImages other_design = renderRgbd(caster, makePlanarTransform(7.6, 3.0, -M_PI / 2.0),
                                             camera, DepthModel{}, 42, nullptr);
  EXPECT_LT(sameFraction(south, other_design), 0.5) << "the next bay's poster is another design";
  const cv::Rect paint(20, 330, 600, 100);  // the wall below the poster
  EXPECT_GT(cv::norm(south.rgb(paint), north.rgb(paint), cv::NORM_L1), 0.0) << "other walls";
}

TEST(RenderRgbd, PhotographsCoverTheWallsWhenGiven) {
  const WallRayCaster caster(room());
  // A photograph of four coloured quadrants: the wall ahead shows its colours.
  cv::Mat photo(100, 100, CV_8UC3);
  photo(cv::Rect(0, 0, 50, 50)).setTo(cv::Scalar(255, 0, 0));
  photo(cv::Rect(50, 0, 50, 50)).setTo(cv::Scalar(0, 255, 0));
  photo(cv::Rect(0, 50, 50, 50)).setTo(cv::Scalar(0, 0, 255));
  photo(cv::Rect(50, 50, 50, 50)).setTo(cv::Scalar(255, 255, 0));
  const std::vector<cv::Mat> photos = {photo};
  const Transform pose = makePlanarTransform(7.0, 3.0, 0.0);
  const RgbdImages images =
      renderRgbd(caster, pose, defaultCamera(), DepthModel{}, 1, nullptr, &photos);
  std::set<std::tuple<int, int, int>> seen;
  for (int u = 200; u < 440; u += 4) {
    for (int v = 120; v < 360; v += 4) {
      const cv::Vec3b c = images.rgb.at<cv::Vec3b>(v, u);
      seen.insert({c[0], c[1], c[2]});
    }
  }
  for (const auto& colour : {std::make_tuple(255, 0, 0), std::make_tuple(0, 255, 0),
                             std::make_tuple(0, 0, 255), std::make_tuple(255, 255, 0)}) {
    EXPECT_TRUE(seen.count(colour))
        << std::get<0>(colour) << " " << std::get<1>(colour) << " " << std::get<2>(colour);
  }
}

}  // namespace
}  // namespace engram::sim
