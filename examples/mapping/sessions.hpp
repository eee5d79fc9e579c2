// The recorded sessions engram-map reads: TUM RGB-D folders (as engram-sim writes them) and
// CARMEN laser logs (laser-only mapping).
#pragma once

#include <engram/core/sensor_data.hpp>
#include <engram/io/tum_rgbd.hpp>
#include <engram/registration/scan_odometry.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mapping {

/// One recorded session.
class Session {
 public:
  /// A directory is a TUM RGB-D session; a file is a CARMEN log (.clf, .log, optionally .gz
  /// or .bz2), whose front and robot laser lines become laser-only frames with the wheel
  /// odometry of their line, stamped with the logger's clock (the clock of the benchmark's
  /// corrected logs). Throws the readers' errors.
  explicit Session(const std::string& path);

  /// The session of `path`, or for a CARMEN log and a non-empty `split_at` (seconds from its
  /// first laser line, increasing) the sessions between the cuts: each starts with its
  /// odometry reset to the identity (the wheel poses re-based on its first frame), as a robot
  /// started again at an unknown place. Throws DataError for a cut outside the log or out of
  /// order, or splitting a TUM folder.
  static std::vector<Session> open(const std::string& path, const std::vector<double>& split_at);

  const std::string& path() const { return path_; }
  bool laserOnly() const { return !tum_; }
  std::size_t size() const;
  /// Frame k (decoded on demand for TUM sessions).
  engram::SensorData frame(std::size_t k) const;

 private:
  Session(std::string path, std::vector<engram::SensorData> laser_frames)
      : path_(std::move(path)), laser_frames_(std::move(laser_frames)) {}

  std::string path_;
  std::optional<engram::io::TumRgbdDataset> tum_;
  std::vector<engram::SensorData> laser_frames_;
};

/// The odometry of a laser log's frames.
enum class LaserOdometry {
  kFused,   ///< scans registered against the submap, gated by and fused with the wheels
  kScans,   ///< scans alone, from a constant-velocity prediction (the log's odometry unused)
  kWheels,  ///< the wheel odometry as it is
};

/// Which frames of a laser log go through Rtabmap::process, and with which odometry: a laser
/// log has 5-40 scans per second, most of them of the same place, so only keyframes become
/// nodes (every `keyframe_translation` / `keyframe_rotation` of motion). With scan odometry
/// each scan is registered against the local submap of the last keyframes
/// (registration::ScanOdometry) and carries that odometry; with the wheels alone, the wheel
/// odometry decides.
class LaserFrontEnd {
 public:
  LaserFrontEnd(LaserOdometry odometry, const engram::registration::ScanOdometryOptions& options);
  /// Gives `frame` (with a scan and wheel odometry) its odometry; true when it is a keyframe.
  bool track(engram::SensorData& frame);
  /// A new session: the odometry starts again.
  void reset();
  std::size_t registered() const { return registered_; }
  std::size_t tracked() const { return tracked_; }

 private:
  LaserOdometry mode_;
  engram::registration::ScanOdometryOptions options_;
  engram::registration::ScanOdometry odometry_;
  std::optional<engram::Transform> last_keyframe_;  // wheel odometry, without scan odometry
  std::size_t registered_ = 0;
  std::size_t tracked_ = 0;
};

/// A CARMEN log by its name: .clf or .log, optionally compressed (.gz, .bz2).
bool isCarmenLog(const std::string& path);

}  // namespace mapping
