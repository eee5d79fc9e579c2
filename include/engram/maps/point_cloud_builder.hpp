// A coloured 3D point cloud built from RGB-D frames placed at (optimised) robot poses, with an
// optional voxel-grid filter.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"
#include "engram/io/point_cloud_io.hpp"

namespace engram::maps {

struct ENGRAM_EXPORT PointCloudOptions {
  /// Use every n-th pixel in u and in v, starting at pixel (0, 0) (>= 1). Default 4.
  int decimation = 4;
  /// Metres (> 0, finite); pixels with a larger depth are skipped (depth noise grows with the
  /// square of the depth). Default 4.
  double max_depth = 4.0;
  /// Edge of the voxels, metres (>= 0, finite): each occupied voxel gives one point, the
  /// centroid of its points with their mean colour; 0 = no filter. Default 0.05.
  double voxel_size = 0.05;

  /// Empty when valid, else "PointCloudOptions::field = value, violated: constraint".
  std::optional<std::string> validate() const;
};

/// One frame at the pose of the robot that took it. The data is not owned; it must outlive the
/// call.
struct PlacedFrame {
  Transform T_world_robot = Transform::Identity();
  const SensorData* data = nullptr;
};

/// Builds the cloud of `frames`: each pixel (u, v) of the decimated depth with a valid depth
/// d <= max_depth (SensorData::depthAt) becomes the world point
/// T_world_robot * T_robot_camera * backProject(u, v, d), coloured from the image at (u, v)
/// (BGR becomes r, g, b; a grey value g gives (g, g, g)); so `colors` always has one entry per
/// point. Frames without depth are skipped. Without voxel filter the points come in frame,
/// then row, then column order; with it, one point per voxel (key floor(p / voxel_size)) in
/// increasing (x, y, z) key order, which does not depend on how the points were hashed.
///
/// Throws InvalidOptionsError for invalid options; DataError naming the frame index and field
/// for a null frame, a pose that is not a finite rigid transform, an inconsistent frame
/// (SensorData::validate(): e.g. depth without image or camera), or a point too far from the
/// world origin for 64-bit voxel keys. Time O(pixels used); memory O(points) without the
/// filter, O(voxels) with it.
ENGRAM_EXPORT io::PointCloud buildPointCloud(const std::vector<PlacedFrame>& frames,
                                             const PointCloudOptions& options = {});

/// The voxel filter of buildPointCloud() on its own, e.g. over clouds built in batches: one
/// point per voxel of edge `voxel_size` metres (key floor(p / voxel_size)), the centroid of its
/// points with their mean colour, in increasing (x, y, z) key order. A cloud without colours
/// gives one without colours. Each input point weighs the same, so filtering already-filtered
/// clouds again averages their centroids unweighted: to keep exact centroids, build the batches
/// with voxel_size = 0 and filter once. voxel_size = 0 returns the cloud unchanged.
///
/// Throws InvalidOptionsError when voxel_size is negative or not finite; DataError when colors
/// is neither empty nor one per point, or a point is not finite or too far from the origin for
/// 64-bit voxel keys (the message names the point index). Memory O(voxels).
ENGRAM_EXPORT io::PointCloud voxelFilter(const io::PointCloud& cloud, double voxel_size);

}  // namespace engram::maps
