#include "node_geometry.hpp"

#include <optional>
#include <utility>

namespace engram {
namespace {

registration::VisualFrame visualFrameOf(const std::vector<cv::KeyPoint>& keypoints,
                                        const std::vector<Eigen::Vector3f>& points) {
  registration::VisualFrame frame;
  for (const cv::KeyPoint& keypoint : keypoints)
    frame.pixels.emplace_back(keypoint.pt.x, keypoint.pt.y);
  frame.points = points;
  return frame;
}

}  // namespace

registration::NodeGeometry frameGeometry(const std::vector<cv::KeyPoint>& keypoints,
                                         const std::vector<Eigen::Vector3f>& points,
                                         const SensorData& data) {
  registration::NodeGeometry geometry;
  geometry.visual = visualFrameOf(keypoints, points);
  geometry.visual.camera = data.camera;
  geometry.scan = data.scan;
  return geometry;
}

registration::NodeGeometry storedGeometry(const memory::Memory& memory,
                                          const storage::Storage& storage, NodeId id) {
  const memory::Node& node = *memory.node(id);
  registration::NodeGeometry geometry;
  geometry.visual = visualFrameOf(node.keypoints, node.points);
  if (std::optional<SensorData> stored = storage.loadSensorData(id)) {
    geometry.visual.camera = stored->camera;
    geometry.scan = std::move(stored->scan);
  }
  return geometry;
}

}  // namespace engram
