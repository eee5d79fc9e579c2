// The recorded sessions engram-map reads: TUM RGB-D folders (as engram-sim writes them) and
// CARMEN laser logs (laser-only mapping).
#pragma once

#include <engram/core/sensor_data.hpp>
#include <engram/io/tum_rgbd.hpp>
#include <engram/registration/scan_odometry.hpp>

#include <cstddef>
#include <optional>
#include <string>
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

  const std::string& path() const { return path_; }
  bool laserOnly() const { return !tum_; }
  std::size_t size() const;
  /// Frame k (decoded on demand for TUM sessions).
  engram::SensorData frame(std::size_t k) const;

 private:
  std::string path_;
  std::optional<engram::io::TumRgbdDataset> tum_;
  std::vector<engram::SensorData> laser_frames_;
};

/// Which frames of a laser log go through Rtabmap::process, and with which odometry: a laser
/// log has 5-40 scans per second, most of them of the same place, so only keyframes become
/// nodes (every `keyframe_translation` / `keyframe_rotation` of motion). With scan odometry
/// each scan is registered against the last keyframe (registration::ScanOdometry) and
/// carries that odometry; without, the wheel odometry decides.
class LaserFrontEnd {
 public:
  LaserFrontEnd(bool scan_odometry, const engram::registration::ScanOdometryOptions& options);
  /// Gives `frame` (with a scan and wheel odometry) its odometry; true when it is a keyframe.
  bool track(engram::SensorData& frame);
  /// A new session: the odometry starts again.
  void reset();
  std::size_t registered() const { return registered_; }
  std::size_t tracked() const { return tracked_; }

 private:
  bool scan_odometry_;
  engram::registration::ScanOdometryOptions options_;
  engram::registration::ScanOdometry odometry_;
  std::optional<engram::Transform> last_keyframe_;  // wheel odometry, without scan odometry
  std::size_t registered_ = 0;
  std::size_t tracked_ = 0;
};

/// A CARMEN log by its name: .clf or .log, optionally compressed (.gz, .bz2).
bool isCarmenLog(const std::string& path);

}  // namespace mapping
