// SensorData: one frame of a robot's sensors, the input of Rtabmap::process().
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram {

/// A pinhole camera. Image coordinates: u right, v down, pixels; the optical frame has z
/// forward, x right, y down. `T_robot_camera` maps optical-frame points into the robot frame.
struct ENGRAM_EXPORT CameraModel {
  double fx = 0.0;  ///< Focal length along u, pixels (> 0).
  double fy = 0.0;  ///< Focal length along v, pixels (> 0).
  double cx = 0.0;  ///< Principal point u, pixels.
  double cy = 0.0;  ///< Principal point v, pixels.
  cv::Size image_size;  ///< Width and height in pixels (> 0).
  Transform T_robot_camera = Transform::Identity();

  /// Empty when valid, else names the field and the constraint.
  std::optional<std::string> validate() const;

  /// The optical-frame point seen at pixel (u, v) with depth `depth` metres along z.
  Eigen::Vector3d backProject(double u, double v, double depth) const;
  /// Pixel coordinates of an optical-frame point; std::nullopt when z <= 0.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& point_camera) const;
};

/// A 2D laser scan, in one of two forms: `points` (x, y in the laser frame, metres), or
/// `ranges` with the angle of the first beam, the angle step and the valid range interval.
/// Ranges outside [range_min, range_max] or not finite are invalid readings (no return).
/// `T_robot_laser` maps laser-frame points into the robot frame.
struct ENGRAM_EXPORT LaserScan {
  std::vector<Eigen::Vector2f> points;
  std::vector<float> ranges;
  float angle_min = 0.0F;        ///< Angle of ranges[0], radians, counter-clockwise from x.
  float angle_increment = 0.0F;  ///< Angle between consecutive beams, radians (!= 0).
  float range_min = 0.0F;        ///< Shortest valid range, metres.
  float range_max = 0.0F;        ///< Longest valid range, metres (> range_min).
  Transform T_robot_laser = Transform::Identity();

  bool empty() const { return points.empty() && ranges.empty(); }
  /// Valid returns as points in the laser frame (ranges converted, invalid readings dropped).
  std::vector<Eigen::Vector2f> toPoints() const;
  /// Valid returns as 3D points in the robot frame.
  std::vector<Eigen::Vector3d> toRobotFrame() const;
  /// Empty when valid; else names the field (both forms given, bad angle step, NaN point, ...).
  std::optional<std::string> validate() const;
};

/// Odometry: the robot's pose in the odometry frame and the covariance of that estimate's
/// increment, 6x6 in the order (x, y, z, rx, ry, rz). An odometry reset (identity pose after a
/// non-identity one) starts a new mapping session.
struct ENGRAM_EXPORT Odometry {
  Transform T_odom_robot = Transform::Identity();
  Matrix6d covariance = Matrix6d::Identity() * 1e-4;
};

/// One frame of sensor data. Everything but `id` and `stamp` is optional; what is present
/// must be consistent, which validate() checks.
///
/// Images: `image` is CV_8UC1 (grey) or CV_8UC3 (BGR). `depth` is registered to `image`
/// (same size), CV_16UC1 in millimetres or CV_32FC1 in metres, 0 or NaN = no depth, and
/// requires `camera`.
struct ENGRAM_EXPORT SensorData {
  std::int64_t id = 0;  ///< Frame id from the source (>= 0; 0 = unset).
  double stamp = 0.0;   ///< Acquisition time, seconds.
  cv::Mat image;
  cv::Mat depth;
  std::optional<CameraModel> camera;
  LaserScan scan;
  std::optional<Odometry> odometry;
  std::optional<Transform> ground_truth;  ///< T_world_robot when known (for evaluation only).

  /// Empty when consistent; otherwise a message that names the frame (id and stamp) and the
  /// inconsistent field, e.g. "frame 12 (stamp 3.5): depth size 320x240 != image size 640x480".
  std::optional<std::string> validate() const;

  /// Depth in metres at pixel (u, v) of `depth`; 0 when invalid or out of the image.
  float depthAt(int u, int v) const;
};

}  // namespace engram
