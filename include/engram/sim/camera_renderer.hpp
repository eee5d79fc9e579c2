// The simulated RGB-D camera (issue 7): colour and depth by ray casting the floor plan (walls,
// floor, ceiling), with procedural textures.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/sim/export.hpp"
#include "engram/sim/random.hpp"
#include "engram/sim/ray_caster.hpp"

namespace engram::sim {

/// A Kinect-like camera: 640x480, fx = fy = 525, principal point at the image centre, 0.6 m
/// above the floor looking along the robot's x axis (optical frame: z forward, x right, y down).
ENGRAM_SIM_EXPORT CameraModel defaultCamera();

struct ENGRAM_SIM_EXPORT DepthModel {
  double min_depth = 0.5;  ///< metres; nearer is invalid (0)
  double max_depth = 4.5;  ///< metres; farther is invalid (0)
  double noise = 0.0;      ///< standard deviation at 1 m, metres, growing with depth squared
};

struct ENGRAM_SIM_EXPORT RgbdImages {
  cv::Mat rgb;    ///< CV_8UC3, BGR
  cv::Mat depth;  ///< CV_16UC1, millimetres, 0 = invalid
};

/// Renders what `camera` on the robot at T_world_robot sees. Surfaces are textured from
/// `texture_seed` (docs/floor_plan.md): each wall its own smoothly mottled paint with items of
/// its own, and posters, door frames, floor tiles and lamps repeated everywhere (perceptual
/// aliasing); or, when `photos` is given and not empty, walls show photograph (wall index mod
/// count), each spanning the wall's height and repeated along it at its aspect ratio; the ray
/// casting makes the mapping perspective-correct. Exact when depth.noise is 0 (then `random`
/// may be null).
ENGRAM_SIM_EXPORT RgbdImages renderRgbd(const WallRayCaster& caster, const Transform& T_world_robot,
                                        const CameraModel& camera, const DepthModel& depth,
                                        std::uint64_t texture_seed, Random* random,
                                        const std::vector<cv::Mat>* photos = nullptr);

}  // namespace engram::sim
