// engram-map's run: every session through Rtabmap::process (CARMEN logs through the laser
// front end), the summary line, and the --export of the global map.
#pragma once

#include <engram/registration/scan_odometry.hpp>
#include <engram/rtabmap.hpp>

#include "sessions.hpp"

#include <optional>
#include <string>
#include <vector>

namespace mapping {

/// The command line, as parsed in main.cpp.
struct Arguments {
  std::vector<std::string> sessions;
  std::optional<std::string> export_folder;
  // CARMEN logs: keyframes and scan odometry (LaserFrontEnd).
  engram::registration::ScanOdometryOptions scan_odometry;
  LaserOdometry laser_odometry = LaserOdometry::kFused;
  /// --split-at: each CARMEN log cut into sessions at these seconds from its start.
  std::vector<double> split_at;
  bool realtime = false;
  bool localization = false;
  bool quiet = false;
  bool print_options = false;
  engram::RtabmapOptions options;
};

/// Maps the sessions into the database and prints the summary, then the database (and the
/// export folder) on the last lines.
void run(const Arguments& arguments);

}  // namespace mapping
