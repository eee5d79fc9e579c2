// What registration needs of a node (notes section 5): its keypoints and 3D points from RAM,
// and the camera and laser scan, which the RAM node does not keep. Private to Rtabmap.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engram/core/sensor_data.hpp"
#include "engram/memory/memory.hpp"
#include "engram/registration/node_registration.hpp"
#include "engram/storage/storage.hpp"

namespace engram {

/// The geometry of `keypoints` and `points` (parallel; points may be empty) seen by the
/// camera and laser of `data`: a frame's own sensor data.
registration::NodeGeometry frameGeometry(const std::vector<cv::KeyPoint>& keypoints,
                                         const std::vector<Eigen::Vector3f>& points,
                                         const SensorData& data);

/// The geometry of RAM node `id`, with the camera and scan of its stored sensor data.
registration::NodeGeometry storedGeometry(const memory::Memory& memory,
                                          const storage::Storage& storage, NodeId id);

}  // namespace engram
