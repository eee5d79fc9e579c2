// Robot motion along a session's waypoints and its drifting wheel odometry.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "engram/core/transform.hpp"
#include "engram/sim/export.hpp"
#include "engram/sim/random.hpp"

namespace engram::sim {

struct ENGRAM_SIM_EXPORT MotionOptions {
  double speed = 0.8;        ///< m/s, walking speed on straight legs
  double turn_rate = 0.8;    ///< rad/s, the highest yaw rate (it slows the robot on arcs)
  double turn_radius = 0.5;  ///< m, corners are rounded by arcs of this radius (0: on the spot)
  double rate_hz = 1.0;      ///< frames per second (the paper's 1 Hz)
};

struct ENGRAM_SIM_EXPORT PoseSample {
  double stamp = 0.0;  ///< seconds
  Transform T_world_robot = Transform::Identity();
};

/// The robot's poses at `rate_hz` while it drives the waypoints: it starts at the first one
/// facing the first leg and drives the legs straight at `speed`, rounding each corner by an arc
/// tangent to both legs, of radius `turn_radius` up to a quarter turn and tighter beyond (the
/// arc starts at most `turn_radius` and half a leg before the corner; a U-turn is made on the
/// spot). On arcs the speed drops so that the yaw rate stays <= `turn_rate`. The heading is
/// continuous and always the direction of motion. Stamps start at `start_stamp`, one every
/// 1 / rate_hz; the last frame is the first at or after the arrival, at the last waypoint.
/// Preconditions (checked): at least two waypoints, no two consecutive ones equal, positive speed,
/// turn rate and rate, turn_radius >= 0.
ENGRAM_SIM_EXPORT std::vector<PoseSample> samplePath(const std::vector<Eigen::Vector2d>& waypoints,
                                                     const MotionOptions& options,
                                                     double start_stamp = 0.0);

/// Wheel odometry drift: each increment between frames, (dx, dy, dtheta) in the robot frame,
/// is measured as (dx + a sqrt|dx| n1, dy + b sqrt|dx| n2, dtheta + c sqrt|dtheta| n3 +
/// d sqrt|dx| n4) with independent standard normals n: random walks whose variance grows with
/// the distance driven and the angle turned, so the drift does not depend on the frame rate.
/// After D metres straight the length error has deviation a sqrt(D), the heading error
/// d sqrt(D); after turning A radians, c sqrt(A).
struct ENGRAM_SIM_EXPORT OdometryNoise {
  double translation = 0.02;          ///< a: m per sqrt(m), length error (2 cm after 1 m)
  double lateral = 0.01;              ///< b: m per sqrt(m), sideways slip (1 cm after 1 m)
  double rotation = 0.02;             ///< c: rad per sqrt(rad), error of the angle turned
  double rotation_per_metre = 0.005;  ///< d: rad per sqrt(m), heading drift (5 mrad after 1 m)
};

/// The odometry poses of one session: the identity at its first frame (odometry is reset at
/// each session start), then the noisy increments of `truth` composed.
ENGRAM_SIM_EXPORT std::vector<Transform> integrateOdometry(const std::vector<PoseSample>& truth,
                                                           const OdometryNoise& noise,
                                                           Random& random);

}  // namespace engram::sim
