// The recorded sessions engram-map reads: TUM RGB-D folders (as engram-sim writes them) and
// CARMEN laser logs (laser-only mapping).
#pragma once

#include <engram/core/sensor_data.hpp>
#include <engram/io/tum_rgbd.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace mapping {

/// Which frames of a CARMEN log become nodes: a laser log has 5-40 scans per second, most of
/// them of the same place; a frame is processed when the odometry moved this far from the
/// last processed one (slam_toolbox's minimum_travel_distance / minimum_travel_heading).
struct MotionFilter {
  double min_translation = 0.5;  ///< metres
  double min_rotation = 0.5;     ///< radians
};

/// One recorded session: every frame, and which of them go through Rtabmap::process.
class Session {
 public:
  /// A directory is a TUM RGB-D session (every frame processed); a file is a CARMEN log
  /// (.clf, .log, optionally .gz or .bz2), whose front and robot laser lines become laser-only
  /// frames with the odometry of their line, stamped with the logger's clock (the clock of the
  /// benchmark's corrected logs), and processed through `filter`. Throws the readers' errors.
  Session(const std::string& path, const MotionFilter& filter);

  const std::string& path() const { return path_; }
  bool laserOnly() const { return !tum_; }
  std::size_t size() const;
  /// Frame k (decoded on demand for TUM sessions).
  engram::SensorData frame(std::size_t k) const;
  /// Frame k goes through process(); a skipped frame is placed by the last processed one.
  bool processed(std::size_t k) const { return processed_.empty() || processed_[k]; }
  std::size_t processedCount() const;

 private:
  std::string path_;
  std::optional<engram::io::TumRgbdDataset> tum_;
  std::vector<engram::SensorData> laser_frames_;
  std::vector<bool> processed_;  // empty: all
};

/// A CARMEN log by its name: .clf or .log, optionally compressed (.gz, .bz2).
bool isCarmenLog(const std::string& path);

}  // namespace mapping
