// Scan matching for the local map (notes section 5): neighbour links refined by the
// registration of the two nodes' scans, and the registration of proximity loop closures. Owns
// the laser scans of the nodes in RAM, which the memory does not keep. Private to Rtabmap.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/local_map/local_map_options.hpp"
#include "engram/memory/memory.hpp"
#include "engram/registration/node_registration.hpp"
#include "engram/storage/storage.hpp"

namespace engram {

/// The loop closure of kind `kind` from `node` to `candidate` that an accepted scan
/// registration measured (T_node_candidate and its information).
Link scanLoopLink(NodeId node, NodeId candidate, LinkKind kind,
                  const registration::RegistrationResult& registration);

class ScanMatcher {
 public:
  ScanMatcher(const storage::Storage& storage,
              const registration::RegistrationOptions& registration,
              const LocalMapOptions& options);

  /// Keeps `scan` as the scan of node `id` (the frame's own) while the node is in RAM, when
  /// scan matching is on (icp_odometry_refinement or proximity_loop_closures).
  void remember(NodeId id, const LaserScan& scan);
  /// Forgets the scans of nodes that left RAM.
  void forget(const std::vector<NodeId>& ids);

  /// LocalMapOptions::icp_odometry_refinement: the neighbour link from `node`'s previous node,
  /// started from the odometry, becomes the fusion of the odometry and the registration of the
  /// two scans (`data` is the frame of `node`) when they agree. Returns whether it did.
  bool refineNeighborLink(memory::Memory& memory, NodeId node, const SensorData& data);

  /// The proximity loop closure from `node` (scan `scan`) to `candidate`, registered from
  /// `guess` (T_node_candidate in the local map); absent when the registration fails.
  std::optional<Link> registerProximity(NodeId node, const LaserScan& scan, NodeId candidate,
                                        const Transform& guess);

  /// The scan of node `id`: the frame's own while in RAM, else loaded from the storage once
  /// (empty when the node has none).
  const LaserScan& scanOf(NodeId id);

 private:

  const storage::Storage& storage_;
  registration::RegistrationOptions registration_;
  LocalMapOptions options_;
  // The frame's own scan, else loaded from the storage once.
  std::map<NodeId, LaserScan> scans_;
};

}  // namespace engram
