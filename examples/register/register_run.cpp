#include "register_run.hpp"

#include <engram/core/errors.hpp>
#include <engram/dictionary/visual_dictionary.hpp>
#include <engram/features/feature_extractor.hpp>
#include <engram/io/carmen.hpp>
#include <engram/registration/icp.hpp>
#include <engram/registration/visual_registration.hpp>

#include <opencv2/imgcodecs.hpp>

#include "command_line.hpp"
#include "tool_output.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace register_tool {
namespace {

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

cv::Mat readImage(const std::string& path, int flags) {
  cv::Mat image = cv::imread(path, flags);
  if (image.empty())
    throw engram::IoError(path, "cannot read the image (missing file or unknown format)");
  return image;
}

engram::SensorData readFrame(const std::string& rgb, const std::string& depth_path,
                             const engram::CameraModel& camera, double depth_scale) {
  engram::SensorData data;
  data.id = 1;
  data.image = readImage(rgb, cv::IMREAD_COLOR);
  const cv::Mat depth = readImage(depth_path, cv::IMREAD_UNCHANGED);
  if (depth.type() == CV_16UC1) {
    depth.convertTo(data.depth, CV_32FC1, depth_scale);
  } else if (depth.type() == CV_32FC1) {
    data.depth = depth;
  } else {
    throw engram::DataError(depth_path +
                            ": depth must be a 16-bit or 32-bit float single-channel image");
  }
  data.camera = camera;
  data.camera->image_size = data.image.size();
  if (std::optional<std::string> error = data.validate())
    throw engram::DataError(rgb + ": " + *error);
  return data;
}


}  // namespace

Outcome registerRgbd(const Arguments& arguments) {
  if (arguments.positional.size() != 5) throw engram_tools::UsageError("rgbd expects A_RGB A_DEPTH B_RGB B_DEPTH");
  if (!arguments.camera) throw engram_tools::UsageError("rgbd needs --camera FX FY CX CY");
  engram::CameraModel camera;
  camera.fx = (*arguments.camera)[0];
  camera.fy = (*arguments.camera)[1];
  camera.cx = (*arguments.camera)[2];
  camera.cy = (*arguments.camera)[3];
  engram::registration::VisualRegistrationOptions options;
  const auto estimation = engram::registration::visualEstimationFromString(arguments.estimation);
  if (!estimation) throw engram_tools::UsageError("--estimation expects 3d_to_2d or 3d_to_3d");
  options.estimation = *estimation;

  const auto start = std::chrono::steady_clock::now();
  const engram::SensorData a =
      readFrame(arguments.positional[1], arguments.positional[2], camera, arguments.depth_scale);
  const engram::SensorData b =
      readFrame(arguments.positional[3], arguments.positional[4], camera, arguments.depth_scale);
  engram::features::FeatureOptions feature_options;
  if (arguments.max_features > 0) feature_options.max_features = arguments.max_features;
  const engram::features::FeatureExtractor extractor(feature_options);
  const engram::features::ImageFeatures features_a = extractor.extract(a);
  const engram::features::ImageFeatures features_b = extractor.extract(b);
  // Words as Rtabmap makes them: one incremental dictionary, b's descriptors joining a's words.
  engram::dictionary::VisualDictionary dictionary;
  const auto words_a = dictionary.quantize(features_a.descriptors);
  const auto words_b = dictionary.quantize(features_b.descriptors);
  const auto correspondences = engram::registration::uniqueWordCorrespondences(words_a, words_b);
  const auto toFrame = [&](const engram::features::ImageFeatures& features) {
    engram::registration::VisualFrame frame;
    for (const cv::KeyPoint& keypoint : features.keypoints)
      frame.pixels.emplace_back(keypoint.pt.x, keypoint.pt.y);
    frame.points = features.points;
    frame.camera = a.camera;
    return frame;
  };
  const engram::registration::VisualFrame frame_a = toFrame(features_a);
  const engram::registration::VisualFrame frame_b = toFrame(features_b);
  Outcome outcome;
  outcome.prepare_ms = millisecondsSince(start);
  outcome.correspondences = correspondences.size();
  if (options.estimation == engram::registration::VisualEstimation::k3dTo2d)
    outcome.rmse_unit = "px";
  const auto registration_start = std::chrono::steady_clock::now();
  outcome.result = engram::registration::registerVisual(frame_a, frame_b, correspondences, options);
  outcome.ms = millisecondsSince(registration_start);
  return outcome;
}

Outcome registerScans(const Arguments& arguments) {
  if (arguments.positional.size() != 2) throw engram_tools::UsageError("scans expects LOG");
  if (arguments.from < 0 || arguments.to < 0) throw engram_tools::UsageError("scans needs --from I and --to J");
  engram::registration::IcpOptions options;
  if (arguments.metric == "point_to_line") {
    options.metric = engram::registration::IcpErrorMetric::kPointToLine;
  } else if (arguments.metric == "point_to_point") {
    options.metric = engram::registration::IcpErrorMetric::kPointToPoint;
  } else {
    throw engram_tools::UsageError("--metric expects point_to_line or point_to_point");
  }
  const auto start = std::chrono::steady_clock::now();
  const std::string& path = arguments.positional[1];
  engram::io::CarmenReadOptions read_options;
  read_options.skip_unknown_messages = true;
  const engram::io::CarmenLog log = engram::io::readCarmenLog(path, read_options);
  const auto count = static_cast<long>(log.lasers.size());
  for (const long index : {arguments.from, arguments.to}) {
    if (index >= count) {
      throw engram::DataError(path + ": scan " + std::to_string(index) +
                              " requested, the log has " + std::to_string(count) + " laser lines");
    }
  }
  const engram::io::CarmenLaser& a = log.lasers[static_cast<std::size_t>(arguments.from)];
  const engram::io::CarmenLaser& b = log.lasers[static_cast<std::size_t>(arguments.to)];
  // The odometry increment between the two robot poses is the guess (robot to robot).
  const engram::Transform guess = a.T_odom_robot.inverse() * b.T_odom_robot;
  Outcome outcome;
  outcome.prepare_ms = millisecondsSince(start);
  const auto registration_start = std::chrono::steady_clock::now();
  outcome.result = engram::registration::registerScans2d(a.scan, b.scan, guess, options);
  outcome.ms = millisecondsSince(registration_start);
  return outcome;
}

void print(const Outcome& outcome, const std::string& mode, bool json) {
  const engram::XyzRpy pose = engram::toXyzRpy(outcome.result.transform);
  const std::string status(engram::registration::toString(outcome.result.status));
  if (json) {  // 6 decimals for the pose and the rmse, 3 for the times
    using engram_tools::roundedToDecimals;
    engram_tools::Json object;
    object["mode"] = mode;
    object["status"] = status;
    object["x"] = roundedToDecimals(pose.x, 6);
    object["y"] = roundedToDecimals(pose.y, 6);
    object["z"] = roundedToDecimals(pose.z, 6);
    object["roll"] = roundedToDecimals(pose.roll, 6);
    object["pitch"] = roundedToDecimals(pose.pitch, 6);
    object["yaw"] = roundedToDecimals(pose.yaw, 6);
    object["inliers"] = outcome.result.inliers;
    object["rmse"] = roundedToDecimals(outcome.result.inlier_rmse, 6);
    object["rmse_unit"] = outcome.rmse_unit;
    object["ms"] = roundedToDecimals(outcome.ms, 3);
    object["prepare_ms"] = roundedToDecimals(outcome.prepare_ms, 3);
    object["message"] = outcome.result.message;
    std::printf("%s\n", engram_tools::formatJsonLine(object).c_str());
    return;
  }
  std::printf("status      %s%s%s\n", status.c_str(), outcome.result.message.empty() ? "" : ": ",
              outcome.result.message.c_str());
  std::printf("transform   x %.4f y %.4f z %.4f m, roll %.3f pitch %.3f yaw %.3f deg\n", pose.x,
              pose.y, pose.z, pose.roll * 180.0 / M_PI, pose.pitch * 180.0 / M_PI,
              pose.yaw * 180.0 / M_PI);
  if (mode == "rgbd")
    std::printf("matches     %zu word correspondences\n", outcome.correspondences);
  std::printf("inliers     %d (rmse %.4f %s)\n", outcome.result.inliers, outcome.result.inlier_rmse,
              outcome.rmse_unit);
  std::printf("time        %.3f ms registration, %.1f ms %s\n", outcome.ms, outcome.prepare_ms,
              mode == "rgbd" ? "features and words" : "reading the log");
}


}  // namespace register_tool
