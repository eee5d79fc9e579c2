#include "engram/local_map/local_map_options.hpp"

#include <cmath>

#include "engram/core/options.hpp"

namespace engram {

std::optional<std::string> LocalMapOptions::validate() const {
  if (join_min_loop_closures < 1) {
    return "local_map.join_min_loop_closures must be >= 1, got " +
           std::to_string(join_min_loop_closures);
  }
  if (!(proximity_radius > 0.0) || !std::isfinite(proximity_radius))
    return optionViolation("LocalMapOptions::proximity_radius", proximity_radius, "> 0, finite");
  if (!(proximity_max_angle > 0.0) || !std::isfinite(proximity_max_angle)) {
    return optionViolation("LocalMapOptions::proximity_max_angle", proximity_max_angle,
                           "> 0, finite");
  }
  if (!(icp_odometry_gate > 0.0) || !std::isfinite(icp_odometry_gate)) {
    return optionViolation("LocalMapOptions::icp_odometry_gate", icp_odometry_gate, "> 0, finite");
  }
  if (proximity_max_candidates < 1) {
    return optionViolation("LocalMapOptions::proximity_max_candidates", proximity_max_candidates,
                           ">= 1");
  }
  if (!(scan_loop_window_per_metre > 0.0) || !std::isfinite(scan_loop_window_per_metre)) {
    return optionViolation("LocalMapOptions::scan_loop_window_per_metre",
                           scan_loop_window_per_metre, "> 0, finite");
  }
  if (!(scan_loop_max_window > 0.0) || !std::isfinite(scan_loop_max_window)) {
    return optionViolation("LocalMapOptions::scan_loop_max_window", scan_loop_max_window,
                           "> 0, finite");
  }
  if (!(scan_loop_min_score > 0.0 && scan_loop_min_score <= 1.0)) {
    return optionViolation("LocalMapOptions::scan_loop_min_score", scan_loop_min_score,
                           "in (0, 1]");
  }
  return std::nullopt;
}

}  // namespace engram
