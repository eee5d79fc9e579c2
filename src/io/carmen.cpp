// Reader of CARMEN robot logs (see engram/io/carmen.hpp for the line formats).
#include "engram/io/carmen.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string_view>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "internal/line_reader.hpp"
#include "text_fields.hpp"

namespace engram::io {

std::optional<std::string> CarmenReadOptions::validate() const {
  if (!(max_valid_range > 0.0) || !std::isfinite(max_valid_range)) {
    return optionViolation("CarmenReadOptions::max_valid_range", max_valid_range, "> 0, finite");
  }
  return std::nullopt;
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadiansPerDegree = kPi / 180.0;
// Angles written in a log beyond this are corrupt; bounding them also keeps the conversion to
// the float fields of LaserScan well defined.
constexpr double kLargestAngle = 2.0 * kPi + 1e-6;

// Message types of the CARMEN toolkit (and of the Freiburg logs built on it, e.g. NEFF from
// GMapping) that this reader does not convert. They are skipped and counted, so that a
// misspelt or foreign tag can still be reported as an error.
// clang-format off
constexpr std::array<std::string_view, 35> kSkippedTags = {
    "SYNC", "TRUEPOS", "NEFF", "SCANMARK", "POSITIONLASER",
    "RAWLASER1", "RAWLASER2", "RAWLASER3", "RAWLASER4", "RAWLASER5",
    "ROBOTLASER0", "ROBOTLASER2", "ROBOTLASER3", "ROBOTLASER4",
    "LASER3", "LASER4", "LASER5",
    "REMISSIONFLASER", "REMISSIONRLASER", "REMISSIONLASER3", "REMISSIONLASER4",
    "SONAR", "BUMPER", "IMU", "ARM",
    "GPSNMEA", "GPSGGA", "GPSRMC", "NMEAGGA", "NMEARMC",
    "VELOCITY", "ROBOTVELOCITY", "BASEVELOCITY", "VECTORMOVE", "FOLLOWTRAJECTORY"};
// clang-format on

bool isSkippedTag(std::string_view tag) {
  return std::find(kSkippedTags.begin(), kSkippedTags.end(), tag) != kSkippedTags.end();
}

/// Beam geometry of one laser set by PARAM lines, already in radians.
struct LaserParams {
  std::optional<double> field_of_view;
  std::optional<double> resolution;
};

/// What earlier lines of the file tell about later ones.
struct ReaderState {
  LaserParams front_laser;
  LaserParams rear_laser;
};

struct BeamGeometry {
  double start_angle = 0.0;
  double increment = 0.0;
};

/// The angle step CARMEN assumes for a 180-degree laser that writes `beam_count` readings.
double defaultIncrement(std::int64_t beam_count) {
  if (beam_count == 180 || beam_count == 181) return kPi / 180.0;
  if (beam_count == 360 || beam_count == 361) return kPi / 360.0;
  // With fewer than two beams the step is never used, but LaserScan needs it != 0.
  if (beam_count < 2) return kPi / 180.0;
  return kPi / static_cast<double>(beam_count - 1);
}

BeamGeometry laserGeometry(std::int64_t beam_count, const LaserParams& params) {
  BeamGeometry geometry;
  const double field_of_view = params.field_of_view.value_or(kPi);
  geometry.start_angle = -0.5 * field_of_view;
  if (params.resolution) {
    geometry.increment = *params.resolution;
  } else if (params.field_of_view && beam_count >= 2) {
    // A field of view without a resolution: spread the beams evenly over it.
    geometry.increment = field_of_view / static_cast<double>(beam_count - 1);
  } else {
    geometry.increment = defaultIncrement(beam_count);
  }
  return geometry;
}

/// The largest float strictly below `limit` (> 0, finite): readings >= limit then compare
/// greater than it, so LaserScan::toPoints drops them as "no return".
float floatJustBelow(double limit) {
  constexpr float kLargestFloat = std::numeric_limits<float>::max();
  float candidate =
      limit >= static_cast<double>(kLargestFloat) ? kLargestFloat : static_cast<float>(limit);
  while (candidate > 0.0F && static_cast<double>(candidate) >= limit) {
    candidate = std::nextafter(candidate, 0.0F);
  }
  // A limit below the smallest float would leave range_max == range_min, an invalid scan.
  return std::max(candidate, std::numeric_limits<float>::denorm_min());
}

/// `value` as a float on the same side of `range_max` as `value` is of `limit`, so rounding to
/// float never turns a valid reading into "no return" or back.
float storedRange(double value, double limit, float range_max) {
  constexpr double kLargestFloat = std::numeric_limits<float>::max();
  const float rounded = static_cast<float>(std::clamp(value, -kLargestFloat, kLargestFloat));
  if (value >= limit) {
    return std::max(rounded, std::nextafter(range_max, std::numeric_limits<float>::infinity()));
  }
  return std::min(rounded, range_max);
}

/// The beam (or remission) count at `index`, checked against the fields of the line before
/// anything is allocated for it.
std::int64_t countField(const TextFields& fields, std::size_t index, std::string_view what) {
  const std::int64_t count = fields.integer(index, what);
  if (count < 0) {
    fields.fail(std::string(what) + ": negative count " + std::to_string(count) + " in field " +
                std::to_string(index + 1));
  }
  const std::size_t remaining = fields.size() - index - 1;
  if (static_cast<std::uint64_t>(count) > remaining) {
    fields.fail(std::string(what) + ": count " + std::to_string(count) + " in field " +
                std::to_string(index + 1) + " but only " + std::to_string(remaining) +
                " fields follow");
  }
  return count;
}

/// Fills scan.ranges from `count` fields starting at `first`; readings >= `limit` stay in the
/// scan but lie above scan.range_max.
void readRanges(const TextFields& fields, std::size_t first, std::int64_t count, double limit,
                std::string_view what, LaserScan& scan) {
  scan.range_min = 0.0F;
  scan.range_max = floatJustBelow(limit);
  scan.ranges.resize(static_cast<std::size_t>(count));
  for (std::size_t beam = 0; beam < scan.ranges.size(); ++beam) {
    const double value = fields.finiteDouble(first + beam, what);
    scan.ranges[beam] = storedRange(value, limit, scan.range_max);
  }
}

void setBeamGeometry(const BeamGeometry& geometry, LaserScan& scan) {
  scan.angle_min = static_cast<float>(geometry.start_angle);
  scan.angle_increment = static_cast<float>(geometry.increment);
}

/// The planar pose (x, y, theta) in the three fields from `index`.
Transform readPose(const TextFields& fields, std::size_t index, std::string_view what) {
  const double x = fields.finiteDouble(index, what);
  const double y = fields.finiteDouble(index + 1, what);
  const double theta = fields.finiteDouble(index + 2, what);
  return makePlanarTransform(x, y, theta);
}

/// The trailing "ipc_timestamp hostname logger_timestamp" from `index`: the time the message
/// was sent, and the logger's clock (seconds since the log started).
struct Timestamps {
  double ipc = 0.0;
  double logger = 0.0;
};

Timestamps readTimestamps(const TextFields& fields, std::size_t index, std::string_view what) {
  return {fields.finiteDouble(index, what), fields.finiteDouble(index + 2, what)};
}

/// The laser and robot poses of a laser line from `index` (laser pose first), and the stamp.
void readLaserPoses(const TextFields& fields, std::size_t index, std::string_view what,
                    CarmenLaser& laser) {
  laser.T_world_laser = readPose(fields, index, what);
  laser.T_odom_robot = readPose(fields, index + 3, what);
  // Both poses are in the same frame, so their difference is the mounting of the laser.
  laser.scan.T_robot_laser = laser.T_odom_robot.inverse() * laser.T_world_laser;
}

// ODOM x y theta tv rv accel ipc_timestamp hostname logger_timestamp
CarmenOdometry parseOdometry(const TextFields& fields) {
  constexpr std::string_view kWhat = "ODOM";
  fields.requireCount(10, kWhat);
  CarmenOdometry odometry;
  odometry.T_odom_robot = readPose(fields, 1, kWhat);
  odometry.translational_velocity = fields.finiteDouble(4, kWhat);
  odometry.rotational_velocity = fields.finiteDouble(5, kWhat);
  fields.finiteDouble(6, kWhat);  // Acceleration: checked, not kept.
  const Timestamps stamps = readTimestamps(fields, 7, kWhat);
  odometry.stamp = stamps.ipc;
  odometry.logger_stamp = stamps.logger;
  return odometry;
}

// FLASER / RLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp hostname
// logger_timestamp
CarmenLaser parseFrontOrRearLaser(const TextFields& fields, CarmenLaser::Source source,
                                  const LaserParams& params, const CarmenReadOptions& options) {
  const std::string_view what = fields[0];
  fields.requireAtLeast(2, what);
  const std::int64_t beam_count = countField(fields, 1, what);
  const std::size_t beams = static_cast<std::size_t>(beam_count);
  fields.requireCount(beams + 11, what);

  CarmenLaser laser;
  laser.source = source;
  setBeamGeometry(laserGeometry(beam_count, params), laser.scan);
  readRanges(fields, 2, beam_count, options.max_valid_range, what, laser.scan);
  readLaserPoses(fields, 2 + beams, what, laser);
  const Timestamps stamps = readTimestamps(fields, 8 + beams, what);
  laser.stamp = stamps.ipc;
  laser.logger_stamp = stamps.logger;
  return laser;
}

/// The angle geometry fields of a ROBOTLASER1 line (fields 3 and 5), range-checked.
BeamGeometry robotLaserGeometry(const TextFields& fields, std::string_view what) {
  BeamGeometry geometry;
  geometry.start_angle = fields.finiteDouble(2, what);
  fields.finiteDouble(3, what);  // The field of view follows from the count and the step.
  geometry.increment = fields.finiteDouble(4, what);
  if (std::abs(geometry.start_angle) > kLargestAngle) {
    fields.fail(std::string(what) + ": start angle " + std::to_string(geometry.start_angle) +
                " outside [-2 pi, 2 pi]");
  }
  if (!(geometry.increment > 0.0) || geometry.increment > kLargestAngle) {
    fields.fail(std::string(what) + ": angular resolution " + std::to_string(geometry.increment) +
                " outside (0, 2 pi]");
  }
  return geometry;
}

// ROBOTLASER1 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
// n r1..rn n_remissions rem1..rem_k laser_x laser_y laser_theta robot_x robot_y robot_theta
// tv rv forward_safety_dist side_safety_dist turn_axis ipc_timestamp hostname logger_timestamp
CarmenLaser parseRobotLaser(const TextFields& fields, const CarmenReadOptions& options) {
  constexpr std::string_view kWhat = "ROBOTLASER1";
  fields.requireAtLeast(9, kWhat);
  fields.integer(1, kWhat);  // Laser type.
  const BeamGeometry geometry = robotLaserGeometry(fields, kWhat);
  const double max_range = fields.finiteDouble(5, kWhat);
  if (!(max_range > 0.0)) {
    fields.fail(std::string(kWhat) + ": max range " + std::to_string(max_range) + " is not > 0");
  }
  fields.finiteDouble(6, kWhat);  // Accuracy.
  fields.integer(7, kWhat);       // Remission mode.
  const std::int64_t beam_count = countField(fields, 8, kWhat);
  const std::size_t beams = static_cast<std::size_t>(beam_count);
  fields.requireAtLeast(beams + 10, kWhat);
  const std::size_t remissions = static_cast<std::size_t>(countField(fields, 9 + beams, kWhat));
  fields.requireCount(beams + remissions + 24, kWhat);

  CarmenLaser laser;
  laser.source = CarmenLaser::Source::kRobotLaser;
  setBeamGeometry(geometry, laser.scan);
  // The laser's own max range also means "no return" when it is below the option.
  const double limit = std::min(options.max_valid_range, max_range);
  readRanges(fields, 9, beam_count, limit, kWhat, laser.scan);
  // Remissions have no place in LaserScan; they must still be numbers.
  for (std::size_t index = 10 + beams; index < 10 + beams + remissions; ++index) {
    fields.finiteDouble(index, kWhat);
  }
  const std::size_t poses = 10 + beams + remissions;
  readLaserPoses(fields, poses, kWhat, laser);
  for (std::size_t index = poses + 6; index < poses + 11; ++index) {
    fields.finiteDouble(index, kWhat);  // tv rv forward_safety side_safety turn_axis.
  }
  const Timestamps stamps = readTimestamps(fields, poses + 11, kWhat);
  laser.stamp = stamps.ipc;
  laser.logger_stamp = stamps.logger;
  return laser;
}

/// A laser angle PARAM in degrees, as radians. Some logs (csail-corrected) write the field of
/// view in radians ("3.14159"); no laser used with CARMEN has a field of view of a few
/// degrees, so values up to 2 pi are taken as radians.
double angleParam(const TextFields& fields, bool may_be_radians) {
  const double value = fields.finiteDouble(2, "PARAM");
  if (!(value > 0.0) || value > 360.0) {
    fields.fail("PARAM " + std::string(fields[1]) + ": value " + std::string(fields[2]) +
                " outside (0, 360] degrees");
  }
  if (may_be_radians && value <= kLargestAngle) return value;
  return value * kRadiansPerDegree;
}

// PARAM name value [ipc_timestamp hostname logger_timestamp]
void parseParam(const TextFields& fields, ReaderState& state, CarmenLog& log) {
  fields.requireAtLeast(3, "PARAM");
  const std::string_view name = fields[1];
  if (name == "laser_front_laser_fov") {
    state.front_laser.field_of_view = angleParam(fields, true);
  } else if (name == "laser_front_laser_resolution") {
    state.front_laser.resolution = angleParam(fields, false);
  } else if (name == "laser_rear_laser_fov") {
    state.rear_laser.field_of_view = angleParam(fields, true);
  } else if (name == "laser_rear_laser_resolution") {
    state.rear_laser.resolution = angleParam(fields, false);
  }
  log.params[std::string(name)] = std::string(fields[2]);
}

void parseLine(const TextFields& fields, const CarmenReadOptions& options, ReaderState& state,
               CarmenLog& log) {
  const std::string_view tag = fields[0];
  if (tag == "ODOM") {
    log.odometry.push_back(parseOdometry(fields));
  } else if (tag == "FLASER") {
    log.lasers.push_back(parseFrontOrRearLaser(fields, CarmenLaser::Source::kFrontLaser,
                                               state.front_laser, options));
  } else if (tag == "RLASER") {
    log.lasers.push_back(
        parseFrontOrRearLaser(fields, CarmenLaser::Source::kRearLaser, state.rear_laser, options));
  } else if (tag == "ROBOTLASER1") {
    log.lasers.push_back(parseRobotLaser(fields, options));
  } else if (tag == "PARAM") {
    parseParam(fields, state, log);
  } else if (isSkippedTag(tag)) {
    ++log.skipped_messages;
  } else if (!options.skip_unknown_messages) {
    // A binary or corrupted line can make the "tag" arbitrarily long; keep the message short.
    constexpr std::size_t kShownLength = 40;
    const std::string shown(tag.substr(0, kShownLength));
    fields.fail("unknown tag '" + shown + (tag.size() > kShownLength ? "...'" : "'"));
  }
}

}  // namespace

CarmenLog readCarmenLog(const std::string& path, const CarmenReadOptions& options) {
  requireValid(options);
  LineReader reader(path);
  CarmenLog log;
  ReaderState state;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, reader.path(), reader.lineNumber());
    if (fields.empty()) continue;  // Defensive: isBlankOrComment already skips such lines.
    parseLine(fields, options, state, log);
  }
  return log;
}

}  // namespace engram::io
