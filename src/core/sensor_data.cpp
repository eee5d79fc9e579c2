#include "engram/core/sensor_data.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>
#include <opencv2/core.hpp>

namespace engram {
namespace {
std::string sizeText(const cv::Size& size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

std::string frameText(const SensorData& data) {
  std::ostringstream text;
  text << "frame " << data.id << " (stamp " << data.stamp << ")";
  return text.str();
}

bool isFiniteMatrix(const Matrix6d& matrix) { return matrix.allFinite(); }
}  // namespace

std::optional<std::string> CameraModel::validate() const {
  if (!(fx > 0.0) || !std::isfinite(fx)) return "CameraModel::fx = " + std::to_string(fx) + ", violated: > 0";
  if (!(fy > 0.0) || !std::isfinite(fy)) return "CameraModel::fy = " + std::to_string(fy) + ", violated: > 0";
  if (!std::isfinite(cx) || !std::isfinite(cy)) return std::string("CameraModel::cx/cy, violated: finite");
  if (image_size.width <= 0 || image_size.height <= 0) {
    return "CameraModel::image_size = " + sizeText(image_size) + ", violated: > 0";
  }
  if (!isValidRigid(T_robot_camera)) return std::string("CameraModel::T_robot_camera, violated: rigid transform");
  return std::nullopt;
}

Eigen::Vector3d CameraModel::backProject(double u, double v, double depth) const {
  return {(u - cx) * depth / fx, (v - cy) * depth / fy, depth};
}

std::optional<Eigen::Vector2d> CameraModel::project(const Eigen::Vector3d& point_camera) const {
  if (!(point_camera.z() > 0.0)) return std::nullopt;
  return Eigen::Vector2d(fx * point_camera.x() / point_camera.z() + cx,
                         fy * point_camera.y() / point_camera.z() + cy);
}

std::vector<Eigen::Vector2f> LaserScan::toPoints() const {
  if (!points.empty()) return points;
  std::vector<Eigen::Vector2f> converted;
  converted.reserve(ranges.size());
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const float range = ranges[i];
    if (!std::isfinite(range) || range < range_min || range > range_max) continue;
    const float angle = angle_min + static_cast<float>(i) * angle_increment;
    converted.emplace_back(range * std::cos(angle), range * std::sin(angle));
  }
  return converted;
}

std::vector<Eigen::Vector3d> LaserScan::toRobotFrame() const {
  std::vector<Eigen::Vector3d> robot_points;
  for (const Eigen::Vector2f& p : toPoints()) {
    robot_points.push_back(T_robot_laser * Eigen::Vector3d(p.x(), p.y(), 0.0));
  }
  return robot_points;
}

std::optional<std::string> LaserScan::validate() const {
  if (!points.empty() && !ranges.empty()) {
    return std::string("LaserScan: points and ranges both set, violated: one form only");
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) return "LaserScan::points[" + std::to_string(i) + "], violated: finite";
  }
  if (!ranges.empty()) {
    if (!std::isfinite(angle_min)) return std::string("LaserScan::angle_min, violated: finite");
    if (!std::isfinite(angle_increment) || angle_increment == 0.0F) {
      return "LaserScan::angle_increment = " + std::to_string(angle_increment) + ", violated: finite, != 0";
    }
    if (!(range_min >= 0.0F) || !(range_max > range_min) || !std::isfinite(range_max)) {
      return "LaserScan::range_min/range_max = " + std::to_string(range_min) + "/" +
             std::to_string(range_max) + ", violated: 0 <= range_min < range_max, finite";
    }
  }
  if (!isValidRigid(T_robot_laser)) return std::string("LaserScan::T_robot_laser, violated: rigid transform");
  return std::nullopt;
}

std::optional<std::string> SensorData::validate() const {
  const auto fail = [this](const std::string& what) { return frameText(*this) + ": " + what; };
  if (id < 0) return fail("id = " + std::to_string(id) + ", violated: >= 0");
  if (!std::isfinite(stamp)) return fail("stamp, violated: finite");
  if (!image.empty() && image.type() != CV_8UC1 && image.type() != CV_8UC3) {
    return fail("image type " + cv::typeToString(image.type()) + ", violated: CV_8UC1 or CV_8UC3");
  }
  if (!depth.empty()) {
    if (depth.type() != CV_16UC1 && depth.type() != CV_32FC1) {
      return fail("depth type " + cv::typeToString(depth.type()) + ", violated: CV_16UC1 (mm) or CV_32FC1 (m)");
    }
    if (image.empty()) return fail("depth without image, violated: depth is registered to an image");
    if (depth.size() != image.size()) {
      return fail("depth size " + sizeText(depth.size()) + " != image size " + sizeText(image.size()));
    }
    if (!camera) return fail("depth without camera model, violated: depth needs calibration");
  }
  if (camera) {
    if (auto error = camera->validate()) return fail(*error);
    if (!image.empty() && camera->image_size != image.size()) {
      return fail("camera image_size " + sizeText(camera->image_size) + " != image size " +
                  sizeText(image.size()));
    }
  }
  if (auto error = scan.validate()) return fail(*error);
  if (odometry) {
    if (!isValidRigid(odometry->T_odom_robot)) return fail("odometry pose, violated: rigid transform");
    if (!isFiniteMatrix(odometry->covariance)) return fail("odometry covariance, violated: finite");
    if (!odometry->covariance.isApprox(odometry->covariance.transpose(), 1e-9)) {
      return fail("odometry covariance, violated: symmetric");
    }
    if ((odometry->covariance.diagonal().array() <= 0.0).any()) {
      return fail("odometry covariance diagonal, violated: > 0");
    }
    // Its inverse is the information of the neighbour link.
    if (Eigen::LLT<Matrix6d>(odometry->covariance).info() != Eigen::Success) {
      return fail("odometry covariance, violated: positive definite");
    }
  }
  if (ground_truth && !isValidRigid(*ground_truth)) return fail("ground_truth, violated: rigid transform");
  return std::nullopt;
}

float SensorData::depthAt(int u, int v) const {
  if (depth.empty() || u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) return 0.0F;
  if (depth.type() == CV_16UC1) return static_cast<float>(depth.at<std::uint16_t>(v, u)) * 0.001F;
  const float value = depth.at<float>(v, u);
  return std::isfinite(value) && value > 0.0F ? value : 0.0F;
}

}  // namespace engram
