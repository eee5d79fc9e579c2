// Registration of two map nodes for loop-closure verification (algorithm notes section 5):
// the visual transform from their words, then, when the robot moves on a plane and both nodes
// carry laser scans, a 2D ICP refinement started from it.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engram/core/sensor_data.hpp"
#include "engram/export.hpp"
#include "engram/registration/correlative_scan_matcher.hpp"
#include "engram/registration/icp.hpp"
#include "engram/registration/registration_result.hpp"
#include "engram/registration/visual_registration.hpp"

namespace engram::registration {

struct ENGRAM_EXPORT RegistrationOptions {
  VisualRegistrationOptions visual;
  IcpOptions icp;
  /// The search that starts ICP on two scans whose guess comes from odometry or the map, not
  /// from a visual transform: the neighbour links' refinement and the proximity loop closures
  /// of Rtabmap (LocalMapOptions).
  CorrelativeOptions correlative;
  /// The robot moves on a plane: the visual transform is projected onto (x, y, yaw) and, with
  /// `icp_refinement`, refined by 2D ICP (default false: a hand-held or flying camera moves
  /// in 6 DoF; set it for wheeled robots, as the paper's experiments do).
  bool planar = false;
  /// With `planar`, refine the visual transform by 2D ICP when both nodes have laser scans
  /// (default true, the paper's). A refinement that fails rejects the pair.
  bool icp_refinement = true;

  std::optional<std::string> validate() const;
};

/// What is known of one node for its registration.
struct ENGRAM_EXPORT NodeGeometry {
  VisualFrame visual;
  LaserScan scan;  ///< Empty when the node has none.
};

/// Every step of a node registration.
struct ENGRAM_EXPORT NodeRegistration {
  RegistrationResult visual;              ///< The visual step.
  std::optional<RegistrationResult> icp;  ///< The ICP refinement, when it ran.
  /// The outcome: accepted when every step that ran accepted; the transform and information
  /// of the last step; when rejected, the message names the step ("visual: ...", "icp: ...").
  RegistrationResult result;

  bool accepted() const { return result.accepted(); }
};

/// Registers node `to` against node `from` (T_from_to) from their word correspondences (index
/// in from, index in to). Throws InvalidOptionsError for invalid options.
ENGRAM_EXPORT NodeRegistration
registerNodes(const NodeGeometry& from, const NodeGeometry& to,
              const std::vector<std::pair<int, int>>& correspondences,
              const RegistrationOptions& options = {});

}  // namespace engram::registration
