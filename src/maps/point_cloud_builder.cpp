#include "engram/maps/point_cloud_builder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <sstream>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::maps {
namespace {

using Color = std::array<std::uint8_t, 3>;
using VoxelKey = std::array<std::int64_t, 3>;

// Beyond this many voxels from the origin the cast of floor(p / voxel_size) to 64 bits could
// overflow (and a double no longer resolves single voxels).
constexpr double kMaxKeyMagnitude = 1e15;

std::string frameText(std::size_t index) {
  return "frame " + std::to_string(index);
}

struct VoxelKeyHash {
  std::size_t operator()(const VoxelKey& key) const {
    // Boost-style combination of the three coordinates' hashes; any spread will do since
    // the output order comes from sorting the keys, not from the table.
    std::size_t seed = 0;
    for (const std::int64_t value : key) {
      seed ^=
          std::hash<std::int64_t>()(value) + 0x9e3779b97f4a7c15ULL + (seed << 6U) + (seed >> 2U);
    }
    return seed;
  }
};

// Sums of the points of one voxel, in the order they were added (deterministic).
struct VoxelSum {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  std::array<double, 3> color = {0.0, 0.0, 0.0};
  std::size_t count = 0;
};

// Receives the points: kept as they come (no filter) or summed per voxel.
class CloudAccumulator {
 public:
  CloudAccumulator(double voxel_size, bool with_colors)
      : voxel_size_(voxel_size), with_colors_(with_colors) {}

  /// Adds a point; false (and nothing added) when it is too far from the origin for a voxel key.
  bool add(const Eigen::Vector3d& point, const Color& color) {
    if (voxel_size_ <= 0.0) {
      cloud_.points.push_back(point.cast<float>());
      if (with_colors_) cloud_.colors.push_back(color);
      return true;
    }
    const Eigen::Vector3d scaled = point / voxel_size_;
    if (!(scaled.cwiseAbs().maxCoeff() <= kMaxKeyMagnitude)) return false;
    const VoxelKey key = {static_cast<std::int64_t>(std::floor(scaled.x())),
                          static_cast<std::int64_t>(std::floor(scaled.y())),
                          static_cast<std::int64_t>(std::floor(scaled.z()))};
    VoxelSum& sum = voxels_[key];
    sum.point += point;
    for (std::size_t channel = 0; channel < 3; ++channel) sum.color[channel] += color[channel];
    ++sum.count;
    return true;
  }

  io::PointCloud finish() && {
    if (voxel_size_ <= 0.0) return std::move(cloud_);
    std::vector<std::pair<VoxelKey, const VoxelSum*>> sorted;
    sorted.reserve(voxels_.size());
    for (const auto& [key, sum] : voxels_) sorted.emplace_back(key, &sum);
    std::sort(sorted.begin(), sorted.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    io::PointCloud cloud;
    cloud.points.reserve(sorted.size());
    if (with_colors_) cloud.colors.reserve(sorted.size());
    for (const auto& [key, sum] : sorted) {
      const double count = static_cast<double>(sum->count);
      cloud.points.push_back((sum->point / count).cast<float>());
      if (!with_colors_) continue;
      Color color{};
      for (std::size_t channel = 0; channel < 3; ++channel) {
        color[channel] = static_cast<std::uint8_t>(std::lround(sum->color[channel] / count));
      }
      cloud.colors.push_back(color);
    }
    return cloud;
  }

 private:
  double voxel_size_;
  bool with_colors_;
  io::PointCloud cloud_;
  std::unordered_map<VoxelKey, VoxelSum, VoxelKeyHash> voxels_;
};

std::string tooFar(const Eigen::Vector3d& point, double voxel_size) {
  std::ostringstream message;
  message << "point (" << point.transpose() << "), violated: within " << kMaxKeyMagnitude
          << " voxels of " << voxel_size << " m of the world origin";
  return message.str();
}

// (r, g, b) of pixel (u, v) of a CV_8UC3 (BGR) or CV_8UC1 (grey) image.
Color colorAt(const cv::Mat& image, int u, int v) {
  if (image.type() == CV_8UC3) {
    const cv::Vec3b& bgr = image.at<cv::Vec3b>(v, u);
    return {bgr[2], bgr[1], bgr[0]};
  }
  const std::uint8_t grey = image.at<std::uint8_t>(v, u);
  return {grey, grey, grey};
}

void checkFrame(const PlacedFrame& placed, std::size_t index) {
  if (placed.data == nullptr) {
    throw DataError(frameText(index) + ": data = null, violated: points to a SensorData");
  }
  if (!isValidRigid(placed.T_world_robot)) {
    throw DataError(frameText(index) + ": T_world_robot, violated: finite rigid transform");
  }
  // validate() already checks that depth comes with an image of its size and a camera.
  if (std::optional<std::string> error = placed.data->validate()) {
    throw DataError(frameText(index) + ": " + *error);
  }
}

}  // namespace

std::optional<std::string> PointCloudOptions::validate() const {
  if (decimation < 1) return optionViolation("PointCloudOptions::decimation", decimation, ">= 1");
  if (!(max_depth > 0.0 && std::isfinite(max_depth))) {
    return optionViolation("PointCloudOptions::max_depth", max_depth, "> 0, finite");
  }
  if (!(voxel_size >= 0.0 && std::isfinite(voxel_size))) {
    return optionViolation("PointCloudOptions::voxel_size", voxel_size, ">= 0, finite");
  }
  return std::nullopt;
}

io::PointCloud buildPointCloud(const std::vector<PlacedFrame>& frames,
                               const PointCloudOptions& options) {
  requireValid(options);
  // Check everything first, so that a bad frame fails before any work is done.
  for (std::size_t index = 0; index < frames.size(); ++index) checkFrame(frames[index], index);

  CloudAccumulator accumulator(options.voxel_size, true);
  for (std::size_t index = 0; index < frames.size(); ++index) {
    const SensorData& data = *frames[index].data;
    if (data.depth.empty()) continue;
    const CameraModel& camera = *data.camera;
    const Transform T_world_camera = frames[index].T_world_robot * camera.T_robot_camera;
    for (int v = 0; v < data.depth.rows; v += options.decimation) {
      for (int u = 0; u < data.depth.cols; u += options.decimation) {
        const double depth = data.depthAt(u, v);
        if (!(depth > 0.0) || depth > options.max_depth) continue;
        const Eigen::Vector3d point = T_world_camera * camera.backProject(u, v, depth);
        if (!accumulator.add(point, colorAt(data.image, u, v))) {
          throw DataError(frameText(index) + ": pixel (" + std::to_string(u) + ", " +
                          std::to_string(v) + "): " + tooFar(point, options.voxel_size) +
                          " (is T_world_robot wrong?)");
        }
      }
    }
  }
  return std::move(accumulator).finish();
}

io::PointCloud voxelFilter(const io::PointCloud& cloud, double voxel_size) {
  if (!(voxel_size >= 0.0 && std::isfinite(voxel_size))) {
    throw InvalidOptionsError(
        optionViolation("voxelFilter: voxel_size", voxel_size, ">= 0, finite"));
  }
  const bool with_colors = !cloud.colors.empty();
  if (with_colors && cloud.colors.size() != cloud.points.size()) {
    throw DataError("point cloud: " + std::to_string(cloud.colors.size()) + " colors for " +
                    std::to_string(cloud.points.size()) +
                    " points, violated: none or one per point");
  }
  if (voxel_size == 0.0) return cloud;
  CloudAccumulator accumulator(voxel_size, with_colors);
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3d point = cloud.points[i].cast<double>();
    if (!point.allFinite() || !accumulator.add(point, with_colors ? cloud.colors[i] : Color{})) {
      throw DataError("point cloud: point " + std::to_string(i) + ": " + tooFar(point, voxel_size));
    }
  }
  return std::move(accumulator).finish();
}

}  // namespace engram::maps
