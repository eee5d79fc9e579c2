// TUM RGB-D dataset folders: rgb.txt, depth.txt, optional groundtruth.txt, odometry.txt and
// laser.txt, with the camera model from calibration.txt.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/export.hpp"

namespace engram::io {

/// The camera calibration file of a dataset folder ("calibration.txt"): lines "key value",
/// '#' comments. Keys: fx fy cx cy width height (required), depth_scale (depth PNG units per
/// metre; default 5000 as in the TUM datasets) and optionally
/// T_robot_camera "x y z qx qy qz qw" (default: the optical frame of a camera looking
/// forward from the robot origin: z_camera = x_robot, x_camera = -y_robot, y_camera = -z_robot).
struct ENGRAM_EXPORT CameraCalibration {
  CameraModel camera;
  double depth_scale = 5000.0;
};

/// Reads a calibration file; throws ParseError naming the file, line and key (unknown key,
/// duplicate, missing required key, bad number).
ENGRAM_EXPORT CameraCalibration readCameraCalibration(const std::string& path);
ENGRAM_EXPORT void writeCameraCalibration(const CameraCalibration& calibration, const std::string& path);

/// The optical-frame convention transform used when a calibration gives none.
ENGRAM_EXPORT Transform defaultRobotToOpticalTransform();

/// Options of TumRgbdDataset.
struct ENGRAM_EXPORT TumRgbdOptions {
  /// Largest stamp difference when associating rgb with depth, ground truth and odometry,
  /// seconds (> 0; default 0.02, the TUM tools' default).
  double max_difference = 0.02;
  /// Name of the odometry file in the folder (TUM trajectory format), used when present.
  std::string odometry_file = "odometry.txt";
  /// Name of the laser file: "stamp angle_min angle_increment range_min range_max n r1..rn".
  std::string laser_file = "laser.txt";
  /// Name of the calibration file (see CameraCalibration).
  std::string calibration_file = "calibration.txt";

  std::optional<std::string> validate() const;
};

/// A TUM RGB-D layout folder opened for reading frame by frame. Frames are the rgb images that
/// have a depth image within max_difference (or all rgb images when there is no depth.txt);
/// ground truth, odometry and laser are attached when found within max_difference.
class ENGRAM_EXPORT TumRgbdDataset {
 public:
  /// Reads the index files; throws IoError / ParseError naming the file.
  explicit TumRgbdDataset(const std::string& folder, const TumRgbdOptions& options = {});

  std::size_t size() const { return frames_.size(); }
  const CameraCalibration& calibration() const { return calibration_; }

  /// Loads frame `index` (0-based): image (BGR), depth (CV_16UC1 as stored when depth_scale is
  /// 1000, i.e. millimetres; otherwise converted to CV_32FC1 metres, 0 = invalid), camera,
  /// odometry, laser, ground truth; `id` = index + 1. Throws IoError naming an unreadable or
  /// wrongly typed image file.
  SensorData frame(std::size_t index) const;

  /// Index entry of one frame: stamps and file names relative to the folder.
  struct Entry {
    double stamp = 0.0;
    std::string rgb_file;
    std::optional<std::string> depth_file;
    std::optional<Transform> ground_truth;
    std::optional<Transform> odometry;
    std::optional<LaserScan> scan;
  };
  const std::vector<Entry>& entries() const { return frames_; }

 private:
  std::string folder_;
  CameraCalibration calibration_;
  std::vector<Entry> frames_;
};

}  // namespace engram::io
