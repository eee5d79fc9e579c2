// Scan loop closures (LocalMapOptions::scan_loop_closures; Hess et al., ICRA 2016): the new
// node's scan searched by branch and bound over the submap of a WM node, within a window that
// grows with the path between them, or over another map's submap at every heading. Owns the
// range-histogram descriptors of the WM nodes' scans. Private to Rtabmap.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/local_map/local_map_options.hpp"
#include "engram/memory/memory.hpp"
#include "engram/registration/branch_and_bound_matcher.hpp"
#include "engram/registration/node_registration.hpp"
#include "local_map/proximity.hpp"
#include "scan_matcher.hpp"

namespace engram {

class ScanLoopSearch {
 public:
  ScanLoopSearch(const registration::RegistrationOptions& registration,
                 const LocalMapOptions& options);

  /// The loop closures to try for `node` (scan `scan`, in its local map `local`, links to
  /// `linked` already): at most one in its local map (scanLoopCandidate) and one to a WM node
  /// of another map (the nearest range histogram). Each is a verified link from `node`: the
  /// branch-and-bound match at scan_loop_min_score or better, refined by ICP.
  std::vector<Link> search(const memory::Memory& memory, ScanMatcher& scans, NodeId node,
                           const LaserScan& scan, const std::map<NodeId, PlacedNode>& local,
                           const std::set<NodeId>& linked, bool search_local);

  /// The proximity loop closure from `node` to `candidate` verified as a scan loop closure: the
  /// branch-and-bound match on the candidate's submap within the correlative search's window
  /// around `guess` (T_candidate_node), at scan_loop_min_score and unique, refined by ICP; a
  /// kProximityLoopClosure. What proximity loop closures go through when scan loop closures
  /// are on: ICP alone accepts a corridor's slide or a crowd.
  std::optional<Link> verifyProximity(const memory::Memory& memory, ScanMatcher& scans,
                                      NodeId node, const LaserScan& scan, NodeId candidate,
                                      const Transform& guess) const;

  /// Forgets the descriptors of nodes that left RAM.
  void forget(const std::vector<NodeId>& ids);

 private:
  static constexpr std::size_t kHistogramBins = 30;
  using Descriptor = std::array<float, kHistogramBins>;

  const Descriptor& descriptorOf(NodeId id, ScanMatcher& scans);
  std::vector<NodeId> otherMapCandidates(const memory::Memory& memory, ScanMatcher& scans,
                                         NodeId node, const std::map<NodeId, PlacedNode>& local);
  struct Match {
    Link link;
    double score = 0.0;
  };
  std::optional<Match> match(const memory::Memory& memory, ScanMatcher& scans, NodeId node,
                             const LaserScan& scan, NodeId candidate, const Transform& guess,
                             double linear_window, double angular_window) const;

  registration::RegistrationOptions registration_;
  LocalMapOptions options_;
  registration::BranchAndBoundOptions search_;  // the submaps' search
  std::map<NodeId, Descriptor> descriptors_;
};

}  // namespace engram
