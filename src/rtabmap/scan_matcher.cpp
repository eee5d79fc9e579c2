#include "scan_matcher.hpp"

#include <utility>

#include "engram/registration/correlative_scan_matcher.hpp"
#include "engram/registration/scan_odometry.hpp"

namespace engram {

Link scanLoopLink(NodeId node, NodeId candidate, LinkKind kind,
                  const registration::RegistrationResult& registration) {
  Link link;
  link.from = node;
  link.to = candidate;
  link.kind = kind;
  link.transform = registration.transform;
  link.information = registration.information;
  return link;
}

ScanMatcher::ScanMatcher(const storage::Storage& storage,
                         const registration::RegistrationOptions& registration,
                         const LocalMapOptions& options)
    : storage_(storage), registration_(registration), options_(options) {}

void ScanMatcher::remember(NodeId id, const LaserScan& scan) {
  if (options_.icp_odometry_refinement || options_.proximity_loop_closures ||
      options_.scan_loop_closures)
    scans_[id] = scan;
}

void ScanMatcher::forget(const std::vector<NodeId>& ids) {
  for (const NodeId id : ids) scans_.erase(id);
}

const LaserScan& ScanMatcher::scanOf(NodeId id) {
  auto found = scans_.find(id);
  if (found != scans_.end()) return found->second;
  std::optional<SensorData> stored = storage_.loadSensorData(id);
  return scans_.emplace(id, stored ? std::move(stored->scan) : LaserScan()).first->second;
}

// Wheel odometry drifts, above all in rotation, while consecutive scans of the same walls do
// not; the odometry starts the search and gates its result.
bool ScanMatcher::refineNeighborLink(memory::Memory& memory, NodeId node, const SensorData& data) {
  if (!options_.icp_odometry_refinement || data.scan.empty() || !data.odometry) return false;
  for (const auto& [previous, link] : memory.node(node)->links) {  // link: node -> previous
    if (link.kind != LinkKind::kNeighbor || previous > node) continue;
    // Without the previous node's odometry the link is a placeholder, not a motion.
    if (!memory.node(previous)->odometry_pose) return false;
    const LaserScan& previous_scan = scanOf(previous);
    if (previous_scan.empty()) return false;
    const registration::RegistrationResult icp =
        registration::registerScansSearched(previous_scan, data.scan, link.transform.inverse(),
                                            registration_.correlative, registration_.icp);
    if (!icp.accepted()) return false;
    const std::optional<registration::FusedMotion> fused = registration::fuseMotion(
        link.transform.inverse(), data.odometry->covariance, icp, options_.icp_odometry_gate);
    if (!fused) return false;
    memory.refineNeighborLink(previous, node, fused->motion, fused->covariance.inverse());
    return true;
  }
  return false;
}

std::optional<Link> ScanMatcher::registerProximity(NodeId node, const LaserScan& scan,
                                                   NodeId candidate, const Transform& guess) {
  const LaserScan& candidate_scan = scanOf(candidate);
  if (candidate_scan.empty()) return std::nullopt;
  const registration::RegistrationResult icp = registration::registerScansSearched(
      scan, candidate_scan, guess, registration_.correlative, registration_.icp);
  if (!icp.accepted()) return std::nullopt;
  return scanLoopLink(node, candidate, LinkKind::kProximityLoopClosure, icp);
}

}  // namespace engram
