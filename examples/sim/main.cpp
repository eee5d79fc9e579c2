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
  std::fprintf(stderr,
               "engram-sim: %s\n"
               "usage: engram-sim [--sessions N] [--seed S] [--frames N] [--rate HZ] [--plan FILE] "
               "[--size WxH]\n"
               "                  [--textures DIR] [--no-laser] [--no-depth] [--depth-noise M]\n"
               "                  [--laser-noise M] [--odometry-noise SCALE] --out DIR\n",
               problem.c_str());
  std::exit(2);
}

double parseNumber(const std::string& flag, const char* text) {
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(value))
    usage(flag + " expects a number, got '" + text + "'");
  return value;
}

double parseNonNegative(const std::string& flag, const char* text) {
  const double value = parseNumber(flag, text);
  if (value < 0.0) usage(flag + " must be >= 0, got '" + std::string(text) + "'");
  return value;
}

// A whole number in [minimum, maximum]; "2.5", "-1" or "1e30" are refused, not truncated.
unsigned long long parseCount(const std::string& flag, const char* text, unsigned long long minimum,
                              unsigned long long maximum) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long value = std::strtoull(text, &end, 10);
  if (end == text || *end != '\0' || text[0] == '-' || errno == ERANGE || value < minimum ||
      value > maximum) {
    usage(flag + " expects a whole number in [" + std::to_string(minimum) + ", " +
          std::to_string(maximum) + "], got '" + text + "'");
  }
  return value;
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
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    const auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage(flag + " expects a value");
      return argv[++i];
    };
    if (flag == "--sessions") {
      options.sessions = static_cast<int>(parseCount(flag, value(), 1, 1000));
    } else if (flag == "--seed") {
      options.seed = parseCount(flag, value(), 0, std::numeric_limits<std::uint64_t>::max());
    } else if (flag == "--frames") {
      options.max_frames = static_cast<long>(parseCount(flag, value(), 1, 100000000));
    } else if (flag == "--rate") {
      options.motion.rate_hz = parseNumber(flag, value());
      if (!(options.motion.rate_hz > 0.0)) usage("--rate must be > 0");
    } else if (flag == "--plan") {
      plan_file = value();
    } else if (flag == "--size") {
      const std::string size = value();
      int width = 0;
      int height = 0;
      if (std::sscanf(size.c_str(), "%dx%d", &width, &height) != 2 || width < 8 || height < 8) {
        usage("--size expects WxH, e.g. 320x240");
      }
      options.camera = engram::sim::cameraOfSize(options.camera, cv::Size(width, height));
    } else if (flag == "--textures") {
      textures = value();
    } else if (flag == "--no-laser") {
      options.render_laser = false;
    } else if (flag == "--no-depth") {
      options.render_depth = false;
    } else if (flag == "--depth-noise") {
      options.depth.noise = parseNonNegative(flag, value());
    } else if (flag == "--laser-noise") {
      options.laser.range_noise = parseNonNegative(flag, value());
    } else if (flag == "--odometry-noise") {
      const double scale = parseNonNegative(flag, value());
      const engram::sim::OdometryNoise defaults;
      options.odometry = {defaults.translation * scale, defaults.lateral * scale,
                          defaults.rotation * scale, defaults.rotation_per_metre * scale};
    } else if (flag == "--out") {
      out = value();
    } else {
      usage("unknown option " + flag);
    }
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
