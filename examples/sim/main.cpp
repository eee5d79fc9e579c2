// engram-sim: renders the simulated multi-session building (RGB-D, a 2D laser, drifting
// odometry, ground truth) into TUM RGB-D session folders plus the loop-closure ground truth.
//
//   engram-sim [--sessions N] [--seed S] [--frames N] [--rate HZ] [--plan FILE] [--size WxH]
//              [--textures DIR] [--no-laser] [--no-depth] [--depth-noise M]
//              [--laser-noise M] [--odometry-noise SCALE] --out DIR
//
// Defaults: the built-in plan's five sessions (about 750 m), seed 1, 1 Hz, 640x480, no depth
// noise, 1 cm laser noise, the odometry drift of sim::OdometryNoise (SCALE multiplies it; 0
// gives perfect odometry).
// Exit status: 0 on success, 2 on bad input.
#include <engram/core/errors.hpp>
#include <engram/sim/world.hpp>

#include <opencv2/imgcodecs.hpp>

#include "command_line.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <limits>
#include <string>

namespace {

[[noreturn]] void usage(const std::string& problem) {
  std::fprintf(stderr, "engram-sim: %s\nrun 'engram-sim --help' for the usage\n", problem.c_str());
  std::exit(engram_tools::kExitUsageError);
}

bool isImageFile(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".png" || extension == ".jpg" || extension == ".jpeg" || extension == ".bmp";
}

}  // namespace

int main(int argc, char** argv) {
  engram::sim::WorldOptions options;
  std::string out;
  std::string plan_file;
  std::string textures;
  CLI::App app("Renders the simulated multi-session building (RGB-D, a 2D laser, drifting "
               "odometry, ground truth) into TUM RGB-D session folders and the loop-closure "
               "ground truth.",
               "engram-sim");
  engram_tools::configureApp(app);
  std::string size;
  double odometry_noise = 1.0;
  bool no_laser = false, no_depth = false;
  // Required, checked after parsing: an unknown option is reported first, as it always was.
  app.add_option("--out", out, "the world folder (session_N/, loop-closure ground truth; required)")
      ->type_name("DIR");
  app.add_option("--sessions", options.sessions, "the plan's first N sessions (default 5)")
      ->type_name("N")
      ->check(CLI::Range(1, 1000));
  app.add_option("--seed", options.seed, "random seed (default 1)")->type_name("S");
  app.add_option("--frames", options.max_frames, "at most N frames per session")
      ->type_name("N")
      ->check(CLI::Range(1L, 100000000L));
  app.add_option("--rate", options.motion.rate_hz, "frame rate (default 1)")
      ->type_name("HZ")
      ->check(CLI::PositiveNumber);
  app.add_option("--plan", plan_file, "a floor plan (docs/floor_plan.md) instead of the built-in one")
      ->type_name("FILE");
  app.add_option("--size", size, "image size (default 640x480)")->type_name("WxH");
  app.add_option("--textures", textures, "wall photos (.png, .jpg, .bmp) instead of the built-in")
      ->type_name("DIR");
  app.add_flag("--no-laser", no_laser, "no laser scans");
  app.add_flag("--no-depth", no_depth, "no depth images");
  app.add_option("--depth-noise", options.depth.noise, "depth noise (m, default 0)")
      ->type_name("M")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--laser-noise", options.laser.range_noise, "laser range noise (m, default 0.01)")
      ->type_name("M")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--odometry-noise", odometry_noise,
                 "scales the odometry drift of sim::OdometryNoise (0: perfect odometry)")
      ->type_name("SCALE")
      ->check(CLI::NonNegativeNumber);
  engram_tools::parseOrExit(app, argc, argv);
  if (!size.empty()) {
    int width = 0;
    int height = 0;
    char rest = '\0';
    if (std::sscanf(size.c_str(), "%dx%d%c", &width, &height, &rest) != 2 || width < 8 ||
        height < 8) {
      usage("--size expects WxH, e.g. 320x240, got '" + size + "'");
    }
    options.camera = engram::sim::cameraOfSize(options.camera, cv::Size(width, height));
  }
  if (no_laser) options.render_laser = false;
  if (no_depth) options.render_depth = false;
  if (app.count("--odometry-noise") > 0) {
    const engram::sim::OdometryNoise defaults;
    options.odometry = {defaults.translation * odometry_noise, defaults.lateral * odometry_noise,
                        defaults.rotation * odometry_noise,
                        defaults.rotation_per_metre * odometry_noise};
  }
  if (out.empty()) usage("--out DIR is required");
  try {
    const engram::sim::FloorPlan plan =
        plan_file.empty() ? engram::sim::defaultFloorPlan() : engram::sim::readFloorPlan(plan_file);
    if (options.sessions < 1 || static_cast<std::size_t>(options.sessions) > plan.sessions.size()) {
      usage("--sessions must be in [1, " + std::to_string(plan.sessions.size()) +
            "] for this plan");
    }
    if (!textures.empty()) {
      std::vector<std::filesystem::path> files;
      for (const auto& entry : std::filesystem::directory_iterator(textures)) {
        if (entry.is_regular_file() && isImageFile(entry.path())) files.push_back(entry.path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& file : files) {
        cv::Mat photo = cv::imread(file.string(), cv::IMREAD_COLOR);
        if (photo.empty()) throw engram::IoError(file.string(), "cannot read the image");
        options.wall_photos.push_back(photo);
      }
      if (options.wall_photos.empty())
        usage("--textures " + textures + " holds no .png, .jpg or .bmp image");
    }
    const auto start = std::chrono::steady_clock::now();
    const double camera_height = options.camera.T_robot_camera.translation().z();
    if (!(plan.height > camera_height)) {
      throw engram::DataError((plan_file.empty() ? std::string("the built-in plan") : plan_file) +
                              ": ceiling height " + std::to_string(plan.height) +
                              " m is not above the camera (" + std::to_string(camera_height) +
                              " m)");
    }
    const engram::sim::WorldSummary summary = engram::sim::writeWorld(plan, options, out);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    long frames = 0;
    for (std::size_t s = 0; s < summary.frames_per_session.size(); ++s) {
      std::printf("session %zu: %ld frames\n", s + 1, summary.frames_per_session[s]);
      frames += summary.frames_per_session[s];
    }
    std::printf(
        "%ld frames, %.0f m of path, %ld frames with a loop closure; %.1f s (%.1f frames/s)\nwrote "
        "%s\n",
        frames, summary.path_length_m, summary.frames_with_loop_closure, seconds, frames / seconds,
        out.c_str());
    return 0;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-sim: %s\n", error.what());
    return 2;
  }
}
