// Options of the local map of Rtabmap::process (algorithm notes section 6): joining sessions,
// proximity loop closures and the refinement of neighbour links by scan registration.
#pragma once

#include <optional>
#include <string>

#include "engram/export.hpp"

namespace engram {

/// Options of the local map of process() (notes section 6) and of joining sessions.
struct ENGRAM_EXPORT LocalMapOptions {
  /// A loop closure to a part of the graph that no link joins to the local map yet (another
  /// session's map, or a part of this one cut off by LTM) is accepted only with this many
  /// mutually consistent loop closures between the two parts (>= 1; 1 joins on the first one,
  /// as the paper does). Nothing but the loop closures themselves
  /// fixes two sessions' relative pose, and perceptual aliasing (identical doors, repeated
  /// posters) gives verified loop closures that are wrong; a wrong one that is consistent with
  /// others by chance is rarer the more there are. Default 3 (the temporal consistency of
  /// ORB-SLAM's loop detection, here checked geometrically, as in PCM).
  int join_min_loop_closures = 3;

  /// Proximity loop closures (notes section 5, the reference implementation's proximity by
  /// space): after each frame, the new node's laser scan is registered by 2D ICP
  /// (registration.icp) against the scan of the nearest node of another pass through the
  /// neighbourhood, started from their relative pose in the local map; an ICP that converges
  /// becomes a kProximityLoopClosure, checked by the local map's graph test like any other. This
  /// is what closes loops without images (laser-only mapping). Needs odometry and scans on both
  /// nodes; default false (the paper's system detects loops by appearance only; on the
  /// simulated building, whose 5.6 m laser sees identical corridors, it added wrong loop
  /// closures: docs/experiments.md).
  bool proximity_loop_closures = false;
  /// Candidates lie within this distance of the new node in the local map, metres (> 0;
  /// default 10, the notes' and RTAB-Map's RGBD/LocalRadius).
  double proximity_radius = 10.0;
  /// ... and their heading differs from the new node's by at most this angle, radians: a laser
  /// sees a place from roughly the same side only (> 0; default pi/4, RTAB-Map's
  /// RGBD/ProximityAngle of 45 degrees).
  double proximity_max_angle = 0.7853981633974483;
  /// Registrations tried per frame, nearest pass first (>= 1; default 1). A pass is a run of
  /// consecutive nodes of the new node's session within the radius; the current pass (the
  /// trajectory walked back from the new node for twice the radius) is left out: the odometry
  /// links it already. Other sessions are left out too: their relative pose comes from the
  /// loop closures that joined them, which a larger consensus may still undo.
  int proximity_max_candidates = 1;
  /// Scan loop closures (Hess et al., ICRA 2016): loops that the odometry has drifted too far
  /// from for the proximity search (metres, tens of degrees) or that join another session. For
  /// each new node with a scan, the nearest WM node of its local map outside the current pass,
  /// and the WM node of another (not joined) map whose scan's range histogram is nearest, are
  /// searched by branch and bound (registration::BranchAndBoundMatcher) over the submap of the
  /// candidate and its neighbours, within a window that grows with the path between the two
  /// nodes (every heading for another map), then refined by ICP. A match that explains at
  /// least scan_loop_min_score of the scan becomes a kGlobalLoopClosure, through the same
  /// graph check and session-join consensus as a visual one. Only WM is searched, so the memory
  /// management still bounds the time. Needs scans and odometry; default false.
  bool scan_loop_closures = false;
  /// The window's half-width grows by this much per metre of trajectory between the two
  /// nodes, on x and y in metres and in yaw in radians (> 0; default 0.1: the wheel odometry's
  /// error model, GMapping's srr and str), from the proximity search's window ...
  double scan_loop_window_per_metre = 0.1;
  /// ... up to this, metres (> 0; default 5); another map's candidate is searched over this
  /// window around it, at every heading.
  double scan_loop_max_window = 5.0;
  /// The share of the scan a match must explain (the mean kernel value of its points on the
  /// submap, (0, 1]; default 0.6, Cartographer's global_localization_min_score).
  double scan_loop_min_score = 0.6;

  /// Refine the odometry of each neighbour link by the registration of the two nodes' scans
  /// (correlative search, then ICP: registration.correlative, registration.icp), started from
  /// the odometry (RTAB-Map's RGBD/NeighborLinkRefining): wheel odometry drifts within metres,
  /// the scans do not. The link becomes the product of both measurements
  /// (registration::fuseMotion, with the frame's odometry covariance); a registration that
  /// fails or disagrees with the odometry (icp_odometry_gate) keeps the odometry. Needs scans
  /// and odometry on both nodes; default false, as the reference.
  bool icp_odometry_refinement = false;
  /// The squared Mahalanobis distance above which the registration and the odometry disagree
  /// (> 0; default 16.27, the chi-square quantile of 3 degrees of freedom at 0.999).
  double icp_odometry_gate = 16.27;

  std::optional<std::string> validate() const;
};

}  // namespace engram
