// Unit tests of engram/features/feature_extractor.hpp, on real images of the shared data.
#include "engram/features/feature_extractor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/transform.hpp"
#include "test_data.hpp"

namespace engram::features {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr FeatureType kAllTypes[] = {FeatureType::kOrb, FeatureType::kGfttOrb, FeatureType::kSift};
constexpr const char* kSampleImage = "lcd/rtabmap_samples/samples/1.jpg";
constexpr const char* kRgbdColor = "rgbd/slambook_ch5/color/1.png";
constexpr const char* kRgbdDepth = "rgbd/slambook_ch5/depth/1.pgm";

FeatureOptions optionsFor(FeatureType type, int max_features = 400) {
  FeatureOptions options;
  options.type = type;
  options.max_features = max_features;
  return options;
}

SensorData imageFrame(const std::filesystem::path& path) {
  SensorData data;
  data.id = 1;
  data.image = cv::imread(path.string(), cv::IMREAD_COLOR);
  return data;
}

// Frame 1 of slambook ch5: Kinect colour, registered 16-bit millimetre depth, its intrinsics.
SensorData rgbdFrame(const std::filesystem::path& color, const std::filesystem::path& depth) {
  SensorData data = imageFrame(color);
  data.depth = cv::imread(depth.string(), cv::IMREAD_ANYDEPTH);
  CameraModel camera;
  camera.fx = 518.0;
  camera.fy = 519.0;
  camera.cx = 325.5;
  camera.cy = 253.5;
  camera.image_size = cv::Size(640, 480);
  data.camera = camera;
  return data;
}

bool sameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.rows != b.rows || a.cols != b.cols || a.type() != b.type()) return false;
  for (int row = 0; row < a.rows; ++row) {
    if (std::memcmp(a.ptr(row), b.ptr(row), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}

bool sameKeypoint(const cv::KeyPoint& a, const cv::KeyPoint& b) {
  return a.pt == b.pt && a.size == b.size && a.angle == b.angle && a.response == b.response &&
         a.octave == b.octave && a.class_id == b.class_id;
}

void expectSameFeatures(const ImageFeatures& a, const ImageFeatures& b) {
  ASSERT_EQ(a.keypoints.size(), b.keypoints.size());
  for (std::size_t i = 0; i < a.keypoints.size(); ++i) {
    ASSERT_TRUE(sameKeypoint(a.keypoints[i], b.keypoints[i])) << "keypoint " << i;
  }
  EXPECT_TRUE(sameBytes(a.descriptors, b.descriptors));
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const bool both_nan = a.points[i].hasNaN() && b.points[i].hasNaN();
    EXPECT_TRUE(both_nan || a.points[i] == b.points[i]) << "point " << i;
  }
}

void expectConsistent(const ImageFeatures& features, FeatureType type) {
  ASSERT_EQ(static_cast<std::size_t>(features.descriptors.rows), features.keypoints.size());
  if (type == FeatureType::kSift) {
    EXPECT_EQ(features.descriptors.type(), CV_32FC1);
    EXPECT_EQ(features.descriptors.cols, 128);
  } else {
    EXPECT_EQ(features.descriptors.type(), CV_8UC1);
    EXPECT_EQ(features.descriptors.cols, 32);
  }
}

// ---------------------------------------------------------------------------------------------
// Options and names

TEST(FeatureOptions, DefaultsAreValid) {
  const FeatureOptions options;
  const std::optional<std::string> error = options.validate();
  EXPECT_FALSE(error.has_value()) << *error;
  EXPECT_EQ(options.type, FeatureType::kGfttOrb);
  EXPECT_EQ(options.max_features, 400);
  EXPECT_NO_THROW(FeatureExtractor{options});
}

TEST(FeatureOptions, BoundaryValuesAreValid) {
  const std::vector<std::function<void(FeatureOptions&)>> valid_changes = {
      [](FeatureOptions& o) { o.max_features = 1; },
      [](FeatureOptions& o) { o.image_scale = 0.01; },
      [](FeatureOptions& o) { o.gftt_min_distance = 0.0; },
      [](FeatureOptions& o) { o.orb_levels = 1; },
      [](FeatureOptions& o) { o.min_depth = 0.5; },
      [](FeatureOptions& o) { o.min_depth = 0.5, o.max_depth = 4.0; },
  };
  for (std::size_t i = 0; i < valid_changes.size(); ++i) {
    FeatureOptions options;
    valid_changes[i](options);
    const std::optional<std::string> error = options.validate();
    EXPECT_FALSE(error.has_value()) << "change " << i << ": " << *error;
  }
}

TEST(FeatureOptions, EachInvalidFieldIsNamed) {
  struct InvalidCase {
    const char* field;
    std::function<void(FeatureOptions&)> change;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double infinity = std::numeric_limits<double>::infinity();
  const std::vector<InvalidCase> cases = {
      {"type", [](FeatureOptions& o) { o.type = static_cast<FeatureType>(7); }},
      {"max_features", [](FeatureOptions& o) { o.max_features = 0; }},
      {"max_features", [](FeatureOptions& o) { o.max_features = -3; }},
      {"image_scale", [](FeatureOptions& o) { o.image_scale = 0.0; }},
      {"image_scale", [](FeatureOptions& o) { o.image_scale = 1.5; }},
      {"image_scale", [nan](FeatureOptions& o) { o.image_scale = nan; }},
      {"gftt_quality_level", [](FeatureOptions& o) { o.gftt_quality_level = 0.0; }},
      {"gftt_quality_level", [](FeatureOptions& o) { o.gftt_quality_level = 1.0; }},
      {"gftt_min_distance", [](FeatureOptions& o) { o.gftt_min_distance = -1.0; }},
      {"gftt_min_distance", [infinity](FeatureOptions& o) { o.gftt_min_distance = infinity; }},
      {"orb_levels", [](FeatureOptions& o) { o.orb_levels = 0; }},
      {"orb_scale_factor", [](FeatureOptions& o) { o.orb_scale_factor = 1.0; }},
      {"orb_scale_factor", [nan](FeatureOptions& o) { o.orb_scale_factor = nan; }},
      {"orb_fast_threshold", [](FeatureOptions& o) { o.orb_fast_threshold = 0; }},
      {"sift_contrast_threshold", [](FeatureOptions& o) { o.sift_contrast_threshold = 0.0; }},
      {"sift_contrast_threshold", [nan](FeatureOptions& o) { o.sift_contrast_threshold = nan; }},
      {"min_depth", [](FeatureOptions& o) { o.min_depth = -0.1; }},
      {"min_depth", [nan](FeatureOptions& o) { o.min_depth = nan; }},
      {"max_depth", [](FeatureOptions& o) { o.max_depth = -1.0; }},
      {"max_depth", [](FeatureOptions& o) { o.min_depth = 2.0, o.max_depth = 1.0; }},
      {"max_depth", [infinity](FeatureOptions& o) { o.max_depth = infinity; }},
  };
  for (const InvalidCase& invalid : cases) {
    SCOPED_TRACE(invalid.field);
    FeatureOptions options;
    invalid.change(options);
    const std::optional<std::string> error = options.validate();
    ASSERT_TRUE(error.has_value());
    const std::string expected = std::string("FeatureOptions::") + invalid.field + " = ";
    EXPECT_EQ(error->rfind(expected, 0), 0U) << *error;
    EXPECT_NE(error->find("violated: "), std::string::npos) << *error;
    try {
      FeatureExtractor extractor(options);
      ADD_FAILURE() << "the constructor accepted invalid options";
    } catch (const InvalidOptionsError& exception) {
      EXPECT_EQ(std::string(exception.what()), *error);
    }
  }
}

TEST(FeatureType, NamesRoundTrip) {
  EXPECT_EQ(toString(FeatureType::kOrb), "orb");
  EXPECT_EQ(toString(FeatureType::kGfttOrb), "gftt_orb");
  EXPECT_EQ(toString(FeatureType::kSift), "sift");
  for (FeatureType type : kAllTypes) EXPECT_EQ(featureTypeFromString(toString(type)), type);
  EXPECT_FALSE(featureTypeFromString("surf").has_value());
  EXPECT_FALSE(featureTypeFromString("ORB").has_value());
  EXPECT_FALSE(featureTypeFromString("").has_value());
}

TEST(FeatureExtractor, ReportsItsOptionsAndDescriptorKind) {
  for (FeatureType type : kAllTypes) {
    const FeatureExtractor extractor(optionsFor(type, 123));
    EXPECT_EQ(extractor.options().type, type);
    EXPECT_EQ(extractor.options().max_features, 123);
    EXPECT_EQ(extractor.binaryDescriptors(), type != FeatureType::kSift);
  }
}

// ---------------------------------------------------------------------------------------------
// Detection on a real image

TEST(FeatureExtractor, Behavior) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const FeatureExtractor extractor(optionsFor(type));
    const auto start = std::chrono::steady_clock::now();
    const ImageFeatures features = extractor.extract(data);
    const std::chrono::duration<double, std::milli> elapsed =
        std::chrono::steady_clock::now() - start;
    std::cout << "[   info   ] " << toString(type) << ": " << features.keypoints.size()
              << " keypoints in " << elapsed.count() << " ms\n";
    EXPECT_GE(features.keypoints.size(), 100U);
    EXPECT_LE(features.keypoints.size(), 400U);
    expectConsistent(features, type);
    EXPECT_TRUE(features.points.empty()) << "no depth, no points";
    for (const cv::KeyPoint& keypoint : features.keypoints) {
      ASSERT_TRUE(keypoint.pt.inside(cv::Rect2f(0.0F, 0.0F, 512.0F, 384.0F))) << keypoint.pt;
      EXPECT_GT(keypoint.size, 0.0F);
    }
    // Strongest first, and responses that really rank (the cap relies on them).
    for (std::size_t i = 1; i < features.keypoints.size(); ++i) {
      ASSERT_GE(features.keypoints[i - 1].response, features.keypoints[i].response) << i;
    }
    EXPECT_GT(features.keypoints.front().response, features.keypoints.back().response);
    EXPECT_GT(features.keypoints.back().response, 0.0F);
  }
}

// Every candidate not in `kept` is at most as strong as the weakest kept keypoint.
void expectStrongestOf(const std::vector<cv::KeyPoint>& kept,
                       const std::vector<cv::KeyPoint>& candidates) {
  float weakest_kept = std::numeric_limits<float>::infinity();
  for (const cv::KeyPoint& keypoint : kept) {
    weakest_kept = std::min(weakest_kept, keypoint.response);
  }
  std::size_t dropped = 0;
  for (const cv::KeyPoint& candidate : candidates) {
    const bool is_kept = std::any_of(kept.begin(), kept.end(), [&](const cv::KeyPoint& k) {
      return sameKeypoint(k, candidate);
    });
    if (is_kept) continue;
    ++dropped;
    EXPECT_LE(candidate.response, weakest_kept) << "dropped keypoint at " << candidate.pt;
  }
  EXPECT_GT(dropped, 0U) << "nothing was dropped: the comparison is vacuous";
}

TEST(FeatureExtractor, CapKeepsTheStrongest) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const ImageFeatures capped = FeatureExtractor(optionsFor(type, 50)).extract(data);
    EXPECT_LE(capped.keypoints.size(), 50U);
    EXPECT_GE(capped.keypoints.size(), 40U);
    expectConsistent(capped, type);
    if (type != FeatureType::kOrb) {
      // GFTT and SIFT rank all their candidates globally: a larger cap only adds weaker ones.
      expectStrongestOf(capped.keypoints,
                        FeatureExtractor(optionsFor(type, 400)).extract(data).keypoints);
    }
  }
}

// ORB shares its budget out between pyramid levels (strongest per level, not overall), so a
// larger cap changes its candidates. With the budget set to the cap, ORB already returns at most
// the cap: the extractor keeps exactly ORB's keypoints.
TEST(FeatureExtractor, OrbCapIsOrbsOwnPerLevelBudget) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  const FeatureOptions options = optionsFor(FeatureType::kOrb, 50);
  const ImageFeatures capped = FeatureExtractor(options).extract(data);
  cv::Mat grey;
  cv::cvtColor(data.image, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::KeyPoint> candidates;
  cv::ORB::create(options.max_features, static_cast<float>(options.orb_scale_factor),
                  options.orb_levels, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                  options.orb_fast_threshold)
      ->detect(grey, candidates);
  ASSERT_EQ(capped.keypoints.size(), candidates.size());
  EXPECT_EQ(capped.keypoints.size(), 50U);
  for (const cv::KeyPoint& keypoint : capped.keypoints) {
    EXPECT_TRUE(std::any_of(candidates.begin(), candidates.end(),
                            [&](const cv::KeyPoint& k) { return sameKeypoint(k, keypoint); }))
        << "kept keypoint at " << keypoint.pt << " is not an ORB keypoint";
  }
}

TEST(FeatureExtractor, ImageScaleReportsFullSizeCoordinates) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    FeatureOptions options = optionsFor(type);
    options.image_scale = 0.5;
    const ImageFeatures features = FeatureExtractor(options).extract(data);
    ASSERT_GE(features.keypoints.size(), 50U);
    expectConsistent(features, type);
    float min_x = 1e9F, max_x = -1e9F, min_y = 1e9F, max_y = -1e9F;
    for (const cv::KeyPoint& keypoint : features.keypoints) {
      ASSERT_TRUE(keypoint.pt.inside(cv::Rect2f(0.0F, 0.0F, 512.0F, 384.0F))) << keypoint.pt;
      min_x = std::min(min_x, keypoint.pt.x), max_x = std::max(max_x, keypoint.pt.x);
      min_y = std::min(min_y, keypoint.pt.y), max_y = std::max(max_y, keypoint.pt.y);
      // ORB describes a 31-pixel patch of the half-size image: 62 full-size pixels.
      if (type != FeatureType::kSift) {
        EXPECT_GE(keypoint.size, 62.0F - 1e-3F);
      }
    }
    EXPECT_GT(max_x - min_x, 256.0F);
    EXPECT_GT(max_y - min_y, 192.0F);
  }
}

TEST(FeatureExtractor, ImageScaleMatchesDetectionOnTheResizedImage) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  // The extractor converts to grey before resizing; resizing BGR first would round differently.
  SensorData half = data;
  cv::Mat grey;
  cv::cvtColor(data.image, grey, cv::COLOR_BGR2GRAY);
  cv::resize(grey, half.image, cv::Size(256, 192), 0.0, 0.0, cv::INTER_AREA);
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    FeatureOptions options = optionsFor(type);
    const ImageFeatures reference = FeatureExtractor(options).extract(half);
    options.image_scale = 0.5;
    const ImageFeatures scaled = FeatureExtractor(options).extract(data);
    ASSERT_EQ(scaled.keypoints.size(), reference.keypoints.size());
    for (std::size_t i = 0; i < scaled.keypoints.size(); ++i) {
      // Pixel centres correspond: half-size pixel i covers full-size pixels 2i and 2i + 1.
      EXPECT_NEAR(scaled.keypoints[i].pt.x, reference.keypoints[i].pt.x * 2.0F + 0.5F, 1e-3);
      EXPECT_NEAR(scaled.keypoints[i].pt.y, reference.keypoints[i].pt.y * 2.0F + 0.5F, 1e-3);
      EXPECT_NEAR(scaled.keypoints[i].size, reference.keypoints[i].size * 2.0F, 1e-3);
    }
    EXPECT_TRUE(sameBytes(scaled.descriptors, reference.descriptors));
  }
}

TEST(FeatureExtractor, IsDeterministic) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const FeatureExtractor extractor(optionsFor(type));
    const ImageFeatures first = extractor.extract(data);
    ASSERT_FALSE(first.keypoints.empty());
    expectSameFeatures(first, extractor.extract(data));
    expectSameFeatures(first, FeatureExtractor(optionsFor(type)).extract(data));
  }
}

TEST(FeatureExtractor, ConcurrentExtractionsGiveTheSerialResult) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData data = imageFrame(path);
  ASSERT_FALSE(data.image.empty()) << path;
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const FeatureExtractor extractor(optionsFor(type));
    const ImageFeatures serial = extractor.extract(data);
    std::vector<ImageFeatures> results(2);
    std::vector<std::thread> threads;
    threads.reserve(results.size());
    for (ImageFeatures& result : results) {
      threads.emplace_back([&extractor, &data, &result] { result = extractor.extract(data); });
    }
    for (std::thread& thread : threads) thread.join();
    for (const ImageFeatures& result : results) expectSameFeatures(serial, result);
  }
}

TEST(FeatureExtractor, GreyAndBgrGiveTheSameFeatures) {
  ENGRAM_REQUIRE_DATA(path, kSampleImage);
  const SensorData bgr = imageFrame(path);
  ASSERT_FALSE(bgr.image.empty()) << path;
  SensorData grey = bgr;
  cv::cvtColor(bgr.image, grey.image, cv::COLOR_BGR2GRAY);
  ASSERT_EQ(grey.image.type(), CV_8UC1);
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const FeatureExtractor extractor(optionsFor(type));
    const ImageFeatures from_bgr = extractor.extract(bgr);
    ASSERT_FALSE(from_bgr.keypoints.empty());
    expectSameFeatures(from_bgr, extractor.extract(grey));
  }
}

// ---------------------------------------------------------------------------------------------
// Degenerate and inconsistent input

TEST(FeatureExtractor, EmptyOrFeaturelessImageGivesNoFeatures) {
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const FeatureExtractor extractor(optionsFor(type));
    SensorData empty;
    ImageFeatures features = extractor.extract(empty);
    EXPECT_TRUE(features.keypoints.empty());
    EXPECT_EQ(features.descriptors.rows, 0);
    EXPECT_TRUE(features.points.empty());

    SensorData uniform;
    uniform.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(90, 120, 150));
    features = extractor.extract(uniform);
    EXPECT_TRUE(features.keypoints.empty());
    expectConsistent(features, type);
  }
}

TEST(FeatureExtractor, TinyImagesDoNotFail) {
  cv::Mat noise(64, 64, CV_8UC1);
  cv::RNG generator(42);
  generator.fill(noise, cv::RNG::UNIFORM, 0, 256);
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    for (double scale : {1.0, 0.01}) {
      FeatureOptions options = optionsFor(type);
      options.image_scale = scale;
      const FeatureExtractor extractor(options);
      for (int side : {1, 2, 8, 20, 33, 64}) {
        SensorData data;
        data.image = noise(cv::Rect(0, 0, side, side)).clone();
        ImageFeatures features;
        ASSERT_NO_THROW(features = extractor.extract(data)) << side << " px, scale " << scale;
        expectConsistent(features, type);
        for (const cv::KeyPoint& keypoint : features.keypoints) {
          EXPECT_TRUE(keypoint.pt.inside(
              cv::Rect2f(0.0F, 0.0F, static_cast<float>(side), static_cast<float>(side))));
        }
      }
    }
  }
}

TEST(FeatureExtractor, RejectsInconsistentFrames) {
  const FeatureExtractor extractor;
  SensorData wrong_type;
  wrong_type.id = 7;
  wrong_type.image = cv::Mat(100, 100, CV_16UC1, cv::Scalar(3));
  EXPECT_THROW(extractor.extract(wrong_type), DataError);

  SensorData wrong_depth;
  wrong_depth.id = 8;
  wrong_depth.image = cv::Mat(100, 100, CV_8UC1, cv::Scalar(3));
  wrong_depth.depth = cv::Mat(50, 50, CV_16UC1, cv::Scalar(1000));
  wrong_depth.camera = CameraModel{100.0, 100.0, 50.0, 50.0, cv::Size(100, 100)};
  try {
    (void)extractor.extract(wrong_depth);
    ADD_FAILURE() << "a depth image of another size was accepted";
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("frame 8"), std::string::npos) << error.what();
  }
}

// ---------------------------------------------------------------------------------------------
// 3D points from a real RGB-D frame

TEST(FeatureExtractor, PointsReprojectOntoTheirKeypoints) {
  ENGRAM_REQUIRE_DATA(color, kRgbdColor);
  ENGRAM_REQUIRE_DATA(depth, kRgbdDepth);
  const SensorData data = rgbdFrame(color, depth);
  ASSERT_EQ(data.image.size(), cv::Size(640, 480));
  ASSERT_EQ(data.depth.type(), CV_16UC1);
  ASSERT_FALSE(data.validate().has_value()) << *data.validate();
  for (FeatureType type : kAllTypes) {
    SCOPED_TRACE(std::string(toString(type)));
    const ImageFeatures features = FeatureExtractor(optionsFor(type)).extract(data);
    ASSERT_GE(features.keypoints.size(), 100U);
    ASSERT_EQ(features.points.size(), features.keypoints.size());
    std::size_t finite = 0;
    for (std::size_t i = 0; i < features.points.size(); ++i) {
      const cv::KeyPoint& keypoint = features.keypoints[i];
      const float depth_at = data.depthAt(cvRound(keypoint.pt.x), cvRound(keypoint.pt.y));
      if (!features.points[i].allFinite()) {
        EXPECT_TRUE(features.points[i].hasNaN());
        EXPECT_EQ(depth_at, 0.0F) << "valid depth but no point at " << keypoint.pt;
        continue;
      }
      ++finite;
      EXPECT_EQ(features.points[i].z(), depth_at);
      const std::optional<Eigen::Vector2d> pixel =
          data.camera->project(features.points[i].cast<double>());
      ASSERT_TRUE(pixel.has_value());
      EXPECT_NEAR(pixel->x(), keypoint.pt.x, 1e-3);
      EXPECT_NEAR(pixel->y(), keypoint.pt.y, 1e-3);
    }
    // A third of this Kinect frame has no depth (the top rows, far walls, object outlines, where
    // corners gather): about half of the keypoints get a point on it.
    EXPECT_GT(finite, features.points.size() * 2 / 5) << finite << " of " << features.points.size();
  }
}

TEST(FeatureExtractor, PointsAreInTheRobotFrame) {
  ENGRAM_REQUIRE_DATA(color, kRgbdColor);
  ENGRAM_REQUIRE_DATA(depth, kRgbdDepth);
  const SensorData optical = rgbdFrame(color, depth);
  SensorData mounted = optical;
  // A camera looking along the robot's x axis, 0.5 m up: the usual optical-to-body rotation.
  mounted.camera->T_robot_camera = makeTransform(0.2, -0.1, 0.5, -kPi / 2.0, 0.0, -kPi / 2.0);
  const FeatureExtractor extractor;
  const ImageFeatures in_camera = extractor.extract(optical);
  const ImageFeatures in_robot = extractor.extract(mounted);
  ASSERT_EQ(in_robot.points.size(), in_camera.points.size());
  ASSERT_FALSE(in_camera.points.empty());
  for (std::size_t i = 0; i < in_camera.points.size(); ++i) {
    if (in_camera.points[i].hasNaN()) {
      EXPECT_TRUE(in_robot.points[i].hasNaN());
      continue;
    }
    const Eigen::Vector3d expected =
        mounted.camera->T_robot_camera * in_camera.points[i].cast<double>();
    EXPECT_LT((in_robot.points[i].cast<double>() - expected).norm(), 1e-5) << "point " << i;
    // Depth along the optical axis becomes distance forward along the robot's x.
    EXPECT_NEAR(in_robot.points[i].x(), 0.2F + in_camera.points[i].z(), 1e-5);
  }
}

TEST(FeatureExtractor, MissingDepthGivesNaNPoints) {
  ENGRAM_REQUIRE_DATA(color, kRgbdColor);
  ENGRAM_REQUIRE_DATA(depth, kRgbdDepth);
  const SensorData data = rgbdFrame(color, depth);
  SensorData holed = data;
  holed.depth = data.depth.clone();
  holed.depth.colRange(0, 320).setTo(0);
  const FeatureExtractor extractor;
  const ImageFeatures reference = extractor.extract(data);
  const ImageFeatures features = extractor.extract(holed);
  ASSERT_EQ(features.points.size(), reference.points.size());
  std::size_t in_hole = 0;
  for (std::size_t i = 0; i < features.points.size(); ++i) {
    if (cvRound(features.keypoints[i].pt.x) < 320) {
      ++in_hole;
      EXPECT_TRUE(features.points[i].hasNaN()) << features.keypoints[i].pt;
    } else if (!reference.points[i].hasNaN()) {
      EXPECT_EQ(features.points[i], reference.points[i]);
    }
  }
  EXPECT_GT(in_hole, 10U);

  // Float depth in metres with NaN holes: same points, NaN where the depth is NaN.
  SensorData metric = holed;
  holed.depth.convertTo(metric.depth, CV_32FC1, 0.001);
  metric.depth.setTo(std::numeric_limits<float>::quiet_NaN(), holed.depth == 0);
  const ImageFeatures from_metres = extractor.extract(metric);
  ASSERT_EQ(from_metres.points.size(), features.points.size());
  for (std::size_t i = 0; i < features.points.size(); ++i) {
    ASSERT_EQ(from_metres.points[i].hasNaN(), features.points[i].hasNaN()) << i;
    if (!features.points[i].hasNaN()) {
      EXPECT_LT((from_metres.points[i] - features.points[i]).norm(), 1e-5F);
    }
  }
}

TEST(FeatureExtractor, DepthRangeFiltersPoints) {
  ENGRAM_REQUIRE_DATA(color, kRgbdColor);
  ENGRAM_REQUIRE_DATA(depth, kRgbdDepth);
  const SensorData data = rgbdFrame(color, depth);
  FeatureOptions options;
  options.min_depth = 1.5;
  options.max_depth = 3.0;
  const ImageFeatures features = FeatureExtractor(options).extract(data);
  std::size_t kept = 0, too_far = 0, too_near = 0;
  for (std::size_t i = 0; i < features.points.size(); ++i) {
    const float depth_at =
        data.depthAt(cvRound(features.keypoints[i].pt.x), cvRound(features.keypoints[i].pt.y));
    const bool in_range = depth_at >= 1.5F && depth_at <= 3.0F;
    EXPECT_EQ(features.points[i].allFinite(), in_range) << "depth " << depth_at;
    kept += in_range ? 1 : 0;
    too_far += depth_at > 3.0F ? 1 : 0;
    too_near += depth_at > 0.0F && depth_at < 1.5F ? 1 : 0;
  }
  // The frame must exercise every branch for this test to mean something.
  EXPECT_GT(kept, 10U);
  EXPECT_GT(too_far, 10U);
  EXPECT_GT(too_near, 10U);
}

TEST(FeatureExtractor, NoPointsWithoutDepthOrCamera) {
  ENGRAM_REQUIRE_DATA(color, kRgbdColor);
  ENGRAM_REQUIRE_DATA(depth, kRgbdDepth);
  const SensorData data = rgbdFrame(color, depth);
  const FeatureExtractor extractor;
  SensorData no_depth = data;
  no_depth.depth = cv::Mat();
  SensorData no_camera = data;
  no_camera.camera.reset();
  const ImageFeatures with_depth = extractor.extract(data);
  ASSERT_FALSE(with_depth.points.empty());
  for (const SensorData& frame : {no_depth, no_camera}) {
    const ImageFeatures features = extractor.extract(frame);
    EXPECT_TRUE(features.points.empty());
    ASSERT_EQ(features.keypoints.size(), with_depth.keypoints.size());
    EXPECT_TRUE(sameBytes(features.descriptors, with_depth.descriptors));
  }
}

}  // namespace
}  // namespace engram::features
