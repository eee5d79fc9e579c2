// The scan-matching stages of Rtabmap::process: neighbour links refined by the registration
// of the two scans, and proximity loop closures (notes section 5).
#include <optional>
#include <set>
#include <utility>

#include "engram/registration/correlative_scan_matcher.hpp"
#include "engram/registration/scan_odometry.hpp"
#include "proximity.hpp"
#include "rtabmap_impl.hpp"

namespace engram {

bool Rtabmap::Impl::scanMatching() const {
  return options.local_map.icp_odometry_refinement || options.local_map.proximity_loop_closures;
}

const LaserScan& Rtabmap::Impl::scanOf(NodeId id) {
  auto found = scans.find(id);
  if (found != scans.end()) return found->second;
  std::optional<SensorData> stored = storage->loadSensorData(id);
  return scans.emplace(id, stored ? std::move(stored->scan) : LaserScan()).first->second;
}

// The neighbour link of the frame's node gets the 2D ICP of the two nodes' scans instead of
// the odometry it started from (LocalMapOptions::icp_odometry_refinement): wheel odometry
// drifts, above all in rotation, while consecutive scans of the same walls do not.
void Rtabmap::Impl::refineOdometry(const SensorData& data, const memory::UpdateResult& update,
                                   ProcessResult& result) {
  const Stopwatch stopwatch;
  if (scanMatching() && !update.merged && !data.scan.empty()) scans[update.node_id] = data.scan;
  if (options.local_map.icp_odometry_refinement && !update.merged && !data.scan.empty() &&
      data.odometry) {
    const memory::Node& node = *memory.node(update.node_id);
    for (const auto& [previous, link] : node.links) {  // link: node -> previous
      if (link.kind != LinkKind::kNeighbor || previous > update.node_id) continue;
      // Without the previous node's odometry the link is a placeholder, not a motion.
      if (!memory.node(previous)->odometry_pose) break;
      const LaserScan& previous_scan = scanOf(previous);
      if (previous_scan.empty()) break;
      const registration::RegistrationResult icp = registration::registerScansSearched(
          previous_scan, data.scan, link.transform.inverse(), options.registration.correlative,
          options.registration.icp);
      if (!icp.accepted()) break;
      const std::optional<registration::FusedMotion> fused =
          registration::fuseMotion(link.transform.inverse(), data.odometry->covariance, icp,
                                   options.local_map.icp_odometry_gate);
      if (fused) {
        memory.refineNeighborLink(previous, update.node_id, fused->motion,
                                  fused->covariance.inverse());
        result.odometry_refined = true;
      }
      break;
    }
  }
  result.times.odometry_refinement_ms = stopwatch.elapsedMs();
}

// Notes section 5, proximity by space: the new node's scan against the nearest node of each
// other pass through the place, started from their poses in the local map; a registration
// that converges is a loop closure, checked by the local map's graph test as the global ones.
void Rtabmap::Impl::detectProximityLoopClosures(const SensorData& data,
                                                const memory::UpdateResult& update,
                                                ProcessResult& result) {
  const Stopwatch stopwatch;
  const NodeId node = update.node_id;
  if (options.local_map.proximity_loop_closures && !update.merged && !data.scan.empty() &&
      result.pose) {
    std::map<NodeId, PlacedNode> placed;
    for (const NodeId id : localMapNodes(node)) {
      const auto pose = local_map.poses().find(id);
      if (pose != local_map.poses().end())
        placed.emplace(id, PlacedNode{pose->second, memory.node(id)->map_id});
    }
    std::set<NodeId> linked;
    for (const auto& [other, link] : memory.node(node)->links) linked.insert(other);
    for (const NodeId candidate : proximityCandidates(placed, node, linked, options.local_map)) {
      const LaserScan& scan = scanOf(candidate);
      if (scan.empty()) continue;
      // The poses may have moved with a loop closure of this frame: read them again.
      const Transform guess =
          local_map.poses().at(node).inverse() * local_map.poses().at(candidate);
      const registration::RegistrationResult icp = registration::registerScansSearched(
          data.scan, scan, guess, options.registration.correlative, options.registration.icp);
      if (!icp.accepted()) continue;
      Link link;
      link.from = node;
      link.to = candidate;
      link.kind = LinkKind::kProximityLoopClosure;
      link.transform = icp.transform;
      link.information = icp.information;
      const LocalMapUpdate checked = placeInLocalMap(node, link, result.retracted_loop_closures);
      if (checked.loop_closure_rejected || checked.loop_closure_pending) continue;
      for (const Link& added : checked.loop_closures) memory.addLoopClosure(added);
      result.loop_closures.insert(result.loop_closures.end(), checked.loop_closures.begin(),
                                  checked.loop_closures.end());
      result.proximity_loop_closures.push_back(candidate);
      const std::optional<Transform>& odometry = memory.node(node)->odometry_pose;
      if (checked.pose && odometry && data.odometry) {
        result.map_to_odometry = *checked.pose * odometry->inverse();
        result.pose = result.map_to_odometry * data.odometry->T_odom_robot;
      }
    }
  }
  result.times.proximity_ms = stopwatch.elapsedMs();
}

}  // namespace engram
