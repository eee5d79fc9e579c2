// A whole simulated multi-session run written to disk (issue 7): per session a TUM RGB-D
// folder with odometry, laser and ground truth, and the loop-closure ground truth over every
// frame of every session.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/sim/camera_renderer.hpp"
#include "engram/sim/export.hpp"
#include "engram/sim/floor_plan.hpp"
#include "engram/sim/ray_caster.hpp"
#include "engram/sim/trajectory.hpp"

namespace engram::sim {

struct ENGRAM_SIM_EXPORT WorldOptions {
  int sessions = 5;        ///< The plan's first sessions to run (>= 1)
  std::uint64_t seed = 1;  ///< Textures and noise
  long max_frames = 0;     ///< Frames per session at most (0: the whole path)
  MotionOptions motion;
  OdometryNoise odometry;
  CameraModel camera = defaultCamera();
  DepthModel depth;
  /// The URG-04LX with its ~1 cm range noise.
  LaserModel laser = [] {
    LaserModel model;
    model.range_noise = 0.01;
    return model;
  }();
  /// Photographs (BGR) for the walls instead of procedural textures (engram-sim --textures).
  std::vector<cv::Mat> wall_photos;
  bool render_depth = true;
  bool render_laser = true;
  /// Frames i, j close a loop when their true positions are within `loop_distance` metres and
  /// their headings within `loop_heading` radians (then the camera views overlap), and they
  /// are not from the same stretch of one session (frames of one session must be at least
  /// `loop_min_gap_s` seconds apart).
  double loop_distance = 1.0;
  double loop_heading = 0.35;
  double loop_min_gap_s = 30.0;
};

struct ENGRAM_SIM_EXPORT WorldSummary {
  std::vector<long> frames_per_session;
  double path_length_m = 0.0;  ///< driven by the recorded frames (chords between frames)
  long frames_with_loop_closure = 0;
};

/// The ground-truth loop-closure matrix of frames with these true poses and stamps, from these
/// sessions (parallel to `frames`), by the criteria of `options` (loop_distance, loop_heading,
/// and loop_min_gap_s within a session). CV_8UC1 in the format of lcd/: entry (i, j) = 255,
/// below the diagonal only, when frame i (the later) closes a loop with frame j.
ENGRAM_SIM_EXPORT cv::Mat loopClosureMatrix(const std::vector<PoseSample>& frames,
                                            const std::vector<int>& sessions,
                                            const WorldOptions& options);

/// The camera with its intrinsics scaled to `size` (the default's 640x480 field of view).
ENGRAM_SIM_EXPORT CameraModel cameraOfSize(const CameraModel& camera, cv::Size size);

/// Writes `out`/session_1 ... session_N (rgb/, depth/, rgb.txt, depth.txt, groundtruth.txt:
/// the colour camera's optical-frame pose as TUM's, odometry.txt: T_odom_robot, laser.txt,
/// calibration.txt) and `out`/loop_closures.png (frames numbered over the sessions in order).
/// Session 1 starts at stamp 1000 s, each next one at the next whole thousand seconds after the
/// previous one ends. The noise of each session and sensor comes from its own stream of
/// `options.seed`. `out` is created; files in it are overwritten. Throws IoError naming a
/// file that cannot be written, DataError when the ceiling is not above the camera.
ENGRAM_SIM_EXPORT WorldSummary writeWorld(const FloorPlan& plan, const WorldOptions& options,
                                          const std::string& out);

}  // namespace engram::sim
