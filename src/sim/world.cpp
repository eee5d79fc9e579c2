#include "engram/sim/world.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/io/loop_closure_ground_truth.hpp"
#include "engram/io/trajectory_io.hpp"
#include "engram/io/tum_rgbd.hpp"

namespace engram::sim {
namespace {

std::string stampName(double stamp) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6f", stamp);
  return text;
}

void writeImage(const std::filesystem::path& path, const cv::Mat& image) {
  if (!cv::imwrite(path.string(), image)) throw IoError(path.string(), "cannot write the image");
}

std::ofstream openText(const std::filesystem::path& path) {
  std::ofstream file(path);
  if (!file) throw IoError(path.string(), "cannot write");
  file.precision(9);
  return file;
}

}  // namespace

cv::Mat loopClosureMatrix(const std::vector<PoseSample>& frames, const std::vector<int>& sessions,
                          const WorldOptions& options) {
  ENGRAM_CHECK(sessions.size() == frames.size(), "loopClosureMatrix: ", sessions.size(),
               " sessions for ", frames.size(), " frames");
  const auto n = static_cast<int>(frames.size());
  cv::Mat matrix(n, n, CV_8UC1, cv::Scalar(0));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) {  // the lcd/ format: the later frame's row only
      const PoseSample& a = frames[static_cast<std::size_t>(i)];
      const PoseSample& b = frames[static_cast<std::size_t>(j)];
      const bool same_session =
          sessions[static_cast<std::size_t>(i)] == sessions[static_cast<std::size_t>(j)];
      if (same_session && std::abs(a.stamp - b.stamp) < options.loop_min_gap_s) continue;
      const double distance =
          (a.T_world_robot.translation() - b.T_world_robot.translation()).head<2>().norm();
      const double heading =
          std::abs(normalizeAngle(yawOf(a.T_world_robot) - yawOf(b.T_world_robot)));
      if (distance <= options.loop_distance && heading <= options.loop_heading)
        matrix.at<std::uint8_t>(i, j) = 255;
    }
  }
  return matrix;
}

CameraModel cameraOfSize(const CameraModel& camera, cv::Size size) {
  CameraModel scaled = camera;
  const double sx = static_cast<double>(size.width) / camera.image_size.width;
  const double sy = static_cast<double>(size.height) / camera.image_size.height;
  scaled.fx *= sx;
  scaled.fy *= sy;
  scaled.cx = (camera.cx + 0.5) * sx - 0.5;
  scaled.cy = (camera.cy + 0.5) * sy - 0.5;
  scaled.image_size = size;
  return scaled;
}

WorldSummary writeWorld(const FloorPlan& plan, const WorldOptions& options,
                        const std::string& out) {
  ENGRAM_CHECK(
      options.sessions >= 1 && static_cast<std::size_t>(options.sessions) <= plan.sessions.size(),
      "writeWorld: ", options.sessions, " sessions asked, the plan has ", plan.sessions.size());
  const WallRayCaster caster(plan);
  const std::filesystem::path root(out);
  std::filesystem::create_directories(root);
  if (!(plan.height > options.camera.T_robot_camera.translation().z())) {
    throw DataError("the plan's ceiling height " + std::to_string(plan.height) +
                    " m is not above the camera (" +
                    std::to_string(options.camera.T_robot_camera.translation().z()) +
                    " m above the floor)");
  }
  WorldSummary summary;
  std::vector<PoseSample> all_frames;
  std::vector<int> frame_sessions;
  double start_stamp = 1000.0;
  for (int s = 0; s < options.sessions; ++s) {
    // One random stream per session and sensor: turning a sensor off or cutting a session
    // short changes nothing else.
    const auto session = static_cast<std::uint64_t>(s);
    Random odometry_random(options.seed, 1, session);
    Random depth_random(options.seed, 2, session);
    Random laser_random(options.seed, 3, session);
    const auto& waypoints = plan.sessions[static_cast<std::size_t>(s)];
    std::vector<PoseSample> truth = samplePath(waypoints, options.motion, start_stamp);
    if (options.max_frames > 0 && static_cast<long>(truth.size()) > options.max_frames) {
      truth.resize(static_cast<std::size_t>(options.max_frames));
    }
    for (std::size_t k = 1; k < truth.size(); ++k) {
      summary.path_length_m +=
          (truth[k].T_world_robot.translation() - truth[k - 1].T_world_robot.translation()).norm();
    }
    // The next session starts at the next whole thousand seconds after this one.
    start_stamp = 1000.0 * (std::floor(truth.back().stamp / 1000.0) + 1.0);
    const std::vector<Transform> odometry =
        integrateOdometry(truth, options.odometry, odometry_random);
    const std::filesystem::path folder = root / ("session_" + std::to_string(s + 1));
    std::filesystem::create_directories(folder / "rgb");
    if (options.render_depth) std::filesystem::create_directories(folder / "depth");
    std::ofstream rgb_index = openText(folder / "rgb.txt");
    rgb_index << "# timestamp filename\n";
    std::ofstream depth_index;
    if (options.render_depth) {
      depth_index = openText(folder / "depth.txt");
      depth_index << "# timestamp filename\n";
    }
    std::ofstream laser_file;
    if (options.render_laser) laser_file = openText(folder / "laser.txt");
    io::Trajectory ground_truth;
    io::Trajectory odometry_trajectory;
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const double stamp = truth[k].stamp;
      const std::string name = stampName(stamp) + ".png";
      const RgbdImages images =
          renderRgbd(caster, truth[k].T_world_robot, options.camera, options.depth, options.seed,
                     &depth_random, &options.wall_photos);
      writeImage(folder / "rgb" / name, images.rgb);
      rgb_index << stampName(stamp) << " rgb/" << name << "\n";
      if (options.render_depth) {
        writeImage(folder / "depth" / name, images.depth);
        depth_index << stampName(stamp) << " depth/" << name << "\n";
      }
      if (options.render_laser) {
        const LaserScan scan =
            renderLaser(caster, truth[k].T_world_robot, options.laser, &laser_random);
        laser_file << stampName(stamp) << ' ' << scan.angle_min << ' ' << scan.angle_increment
                   << ' ' << scan.range_min << ' ' << scan.range_max << ' ' << scan.ranges.size();
        for (float range : scan.ranges) laser_file << ' ' << range;
        laser_file << "\n";
      }
      // TUM ground truth is the colour camera's pose (io::TumRgbdDataset removes the mount).
      ground_truth.push_back({stamp, truth[k].T_world_robot * options.camera.T_robot_camera});
      odometry_trajectory.push_back({stamp, odometry[k]});
      all_frames.push_back(truth[k]);
      frame_sessions.push_back(s);
    }
    io::writeTumTrajectory(ground_truth, (folder / "groundtruth.txt").string());
    io::writeTumTrajectory(odometry_trajectory, (folder / "odometry.txt").string());
    io::CameraCalibration calibration;
    calibration.camera = options.camera;
    calibration.depth_scale = 1000.0;
    io::writeCameraCalibration(calibration, (folder / "calibration.txt").string());
    summary.frames_per_session.push_back(static_cast<long>(truth.size()));
  }

  // Ground-truth loop closures over every frame of every session.
  const cv::Mat matrix = loopClosureMatrix(all_frames, frame_sessions, options);
  for (int i = 0; i < matrix.rows; ++i)
    summary.frames_with_loop_closure += cv::countNonZero(matrix.row(i)) > 0 ? 1 : 0;
  io::writeLoopClosureGroundTruth(io::LoopClosureGroundTruth(matrix),
                                  (root / "loop_closures.png").string());
  return summary;
}

}  // namespace engram::sim
