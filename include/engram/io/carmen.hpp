// CARMEN robot logs (Radish / Freiburg SLAM benchmark): ODOM, FLASER, RLASER, ROBOTLASER1 and
// PARAM lines, from plain, gzip (.gz) or bzip2 (.bz2) files.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram::io {

/// An ODOM line: the robot's odometry pose (planar) and velocities.
struct CarmenOdometry {
  double stamp = 0.0;         ///< The line's ipc timestamp (the first one after the data), seconds.
  double logger_stamp = 0.0;  ///< The logger's clock (the last field), seconds from log start.
  Transform T_odom_robot = Transform::Identity();
  double translational_velocity = 0.0;  ///< m/s
  double rotational_velocity = 0.0;     ///< rad/s
};

/// A laser line (FLASER, RLASER or ROBOTLASER1).
struct CarmenLaser {
  enum class Source { kFrontLaser, kRearLaser, kRobotLaser };
  Source source = Source::kFrontLaser;
  double stamp = 0.0;  ///< The line's ipc timestamp, seconds.
  /// The logger's clock, seconds from the start of the log. The corrected logs of the Freiburg
  /// benchmark (laser/corrected) keep it as both of their timestamps: match them on it.
  double logger_stamp = 0.0;
  /// Ranges with the beam geometry; `scan.T_robot_laser` is the laser's pose relative to the
  /// robot pose of the same line (from the two poses the line carries).
  LaserScan scan;
  /// Pose of the laser in the log's world frame, as written (for corrected logs, the corrected
  /// pose).
  Transform T_world_laser = Transform::Identity();
  /// Robot odometry pose written on the same line.
  Transform T_odom_robot = Transform::Identity();
};

/// Options of readCarmenLog.
struct ENGRAM_EXPORT CarmenReadOptions {
  /// Readings >= this value (metres) are "no return" and marked invalid (scan.range_max is
  /// set just below it). CARMEN logs write max range, often 80 m or 81.9 m, for no return.
  /// > 0; default 80.
  double max_valid_range = 80.0;
  /// Message types other than ODOM, FLASER, RLASER, ROBOTLASER1 and PARAM that the CARMEN
  /// toolkit defines (RAWLASER1-4, TRUEPOS, SYNC, NEFF, SONAR, ...) are skipped and counted;
  /// any other tag is an error unless this is true (default false).
  bool skip_unknown_messages = false;

  std::optional<std::string> validate() const;
};

/// The content of a CARMEN log, in file order per message type.
struct CarmenLog {
  std::vector<CarmenOdometry> odometry;
  std::vector<CarmenLaser> lasers;
  std::map<std::string, std::string> params;  ///< PARAM name -> value.
  std::size_t skipped_messages = 0;           ///< Lines of known but unused message types.
};

/// Reads a CARMEN log. FLASER beams (n values) cover 180 degrees from -90 degrees unless PARAMs
/// `laser_front_laser_fov` / `laser_front_laser_resolution` (degrees) say otherwise: step
/// pi/180 for 180 or 181 beams, pi/360 for 360 or 361, else pi/(n-1). ROBOTLASER1 lines carry
/// their own start angle, field of view and resolution.
/// Throws IoError (file, compression) or ParseError (file and line: truncated line, wrong count,
/// NaN, unknown tag).
ENGRAM_EXPORT CarmenLog readCarmenLog(const std::string& path,
                                      const CarmenReadOptions& options = {});

}  // namespace engram::io
