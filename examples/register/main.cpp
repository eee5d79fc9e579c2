// engram-register: registers two RGB-D frames (visual words, RANSAC) or two scans of a CARMEN
// log (2D ICP from the odometry guess) and prints the transform T_a_b (b in the frame of a).
//
//   engram-register rgbd A_RGB A_DEPTH B_RGB B_DEPTH --camera FX FY CX CY [--depth-scale S]
//                   [--estimation 3d_to_2d|3d_to_3d] [--max-features N] [--json]
//   engram-register scans LOG --from I --to J [--metric point_to_line|point_to_point] [--json]
//
// Depth images are 16-bit (value * S = metres; default S = 0.001, millimetres) or 32-bit float
// metres. Scan indices count the laser lines of the log from 0. Exit status: 0 when the pair is
// accepted, 1 when it is rejected (the status and message say why), 2 on bad input.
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
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using engram::registration::RegistrationResult;

struct Arguments {
  std::vector<std::string> positional;
  std::optional<std::vector<double>> camera;
  double depth_scale = 0.001;
  std::string estimation = "3d_to_2d";
  std::string metric = "point_to_line";
  int max_features = 0;  // 0: the library's default
  long from = -1;
  long to = -1;
  bool json = false;
};

[[noreturn]] void usage(const std::string& problem) {
  std::fprintf(stderr, "engram-register: %s\nrun 'engram-register --help' for the usage\n",
               problem.c_str());
  std::exit(engram_tools::kExitUsageError);
}

// One subcommand per mode, each with only the options it reads.
Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("Registers two RGB-D frames (visual words, RANSAC) or two scans of a CARMEN log "
               "(2D ICP from the odometry guess) and prints T_a_b. Exit status: 0 accepted, 1 "
               "rejected, 2 bad input.",
               "engram-register");
  engram_tools::configureApp(app);
  std::vector<std::string> files(4);
  std::vector<double> camera;
  long long from = -1, to = -1;
  CLI::App* rgbd = app.add_subcommand("rgbd", "two RGB-D frames");
  for (std::size_t k = 0; k < 4; ++k) {
    const char* names[] = {"A_RGB", "A_DEPTH", "B_RGB", "B_DEPTH"};
    rgbd->add_option(names[k], files[k])->required();
  }
  rgbd->add_option("--camera", camera, "pinhole intrinsics (pixels)")
      ->type_name("FX FY CX CY")
      ->expected(4)
      ->required();
  rgbd->add_option("--depth-scale", arguments.depth_scale,
                   "16-bit depth value * S = metres (default 0.001)")
      ->type_name("S")
      ->check(CLI::PositiveNumber);
  rgbd->add_option("--estimation", arguments.estimation, "3d_to_2d (default) or 3d_to_3d")
      ->type_name("3d_to_2d|3d_to_3d");
  rgbd->add_option("--max-features", arguments.max_features, "features per image")
      ->type_name("N")
      ->check(CLI::Range(1, 100000));
  rgbd->add_flag("--json", arguments.json, "print one JSON object");
  CLI::App* scans = app.add_subcommand("scans", "two scans of a CARMEN log");
  scans->add_option("LOG", files[0], "the CARMEN log")->required();
  scans->add_option("--from", from, "the first scan (laser lines count from 0)")
      ->type_name("I")
      ->required()
      ->check(CLI::Range(0LL, 1000000000000LL));
  scans->add_option("--to", to, "the second scan")
      ->type_name("J")
      ->required()
      ->check(CLI::Range(0LL, 1000000000000LL));
  scans->add_option("--metric", arguments.metric, "point_to_line (default) or point_to_point")
      ->type_name("point_to_line|point_to_point");
  scans->add_flag("--json", arguments.json, "print one JSON object");
  engram_tools::rejectUnknownSubcommand(app, argc, argv, "mode");
  engram_tools::parseOrExit(app, argc, argv);
  const std::vector<CLI::App*> chosen = app.get_subcommands();
  if (chosen.empty()) usage("a mode is required: rgbd or scans");
  const std::string mode = chosen.front()->get_name();
  arguments.positional = {mode};
  if (mode == "rgbd") {
    arguments.positional.insert(arguments.positional.end(), files.begin(), files.end());
    arguments.camera = camera;
  } else {
    arguments.positional.push_back(files[0]);
    arguments.from = static_cast<long>(from);
    arguments.to = static_cast<long>(to);
  }
  return arguments;
}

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

struct Outcome {
  RegistrationResult result;
  double ms = 0.0;          // registration only
  double prepare_ms = 0.0;  // features and words, or reading the log
  std::size_t correspondences = 0;
  const char* rmse_unit = "m";
};

Outcome registerRgbd(const Arguments& arguments) {
  if (arguments.positional.size() != 5) usage("rgbd expects A_RGB A_DEPTH B_RGB B_DEPTH");
  if (!arguments.camera) usage("rgbd needs --camera FX FY CX CY");
  engram::CameraModel camera;
  camera.fx = (*arguments.camera)[0];
  camera.fy = (*arguments.camera)[1];
  camera.cx = (*arguments.camera)[2];
  camera.cy = (*arguments.camera)[3];
  engram::registration::VisualRegistrationOptions options;
  const auto estimation = engram::registration::visualEstimationFromString(arguments.estimation);
  if (!estimation) usage("--estimation expects 3d_to_2d or 3d_to_3d");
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
  if (arguments.positional.size() != 2) usage("scans expects LOG");
  if (arguments.from < 0 || arguments.to < 0) usage("scans needs --from I and --to J");
  engram::registration::IcpOptions options;
  if (arguments.metric == "point_to_line") {
    options.metric = engram::registration::IcpErrorMetric::kPointToLine;
  } else if (arguments.metric == "point_to_point") {
    options.metric = engram::registration::IcpErrorMetric::kPointToPoint;
  } else {
    usage("--metric expects point_to_line or point_to_point");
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

}  // namespace

int main(int argc, char** argv) {
  const Arguments arguments = parseArguments(argc, argv);
  if (arguments.positional.empty()) usage("a mode is required: rgbd or scans");
  const std::string& mode = arguments.positional[0];
  try {
    Outcome outcome;
    if (mode == "rgbd") {
      outcome = registerRgbd(arguments);
    } else if (mode == "scans") {
      outcome = registerScans(arguments);
    } else {
      usage("unknown mode '" + mode + "' (rgbd or scans)");
    }
    print(outcome, mode, arguments.json);
    return outcome.result.accepted() ? 0 : 1;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-register: %s\n", error.what());
    return 2;
  }
}
