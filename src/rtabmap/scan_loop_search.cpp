#include "scan_loop_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Geometry>

#include "engram/registration/branch_and_bound_matcher.hpp"
#include "engram/registration/icp.hpp"
#include "engram/registration/scan_submap.hpp"

namespace engram {
namespace {

constexpr double kPi = 3.14159265358979323846;
// The submap of a candidate: its scan and those of its neighbours up to this many links away
// on each side (about 2 m of trajectory at engram-map's 0.5 m keyframes).
constexpr int kSubmapHops = 2;
// Another map's candidates searched per frame (by range histogram).
constexpr std::size_t kOtherMapCandidates = 3;

std::vector<Eigen::Vector2f> robotPoints(const LaserScan& scan) {
  std::vector<Eigen::Vector2f> points;
  for (const Eigen::Vector3d& point : scan.toRobotFrame())
    points.push_back(point.head<2>().cast<float>());
  return points;
}

}  // namespace

ScanLoopSearch::ScanLoopSearch(const registration::RegistrationOptions& registration,
                               const LocalMapOptions& options)
    : registration_(registration), options_(options) {
  // At twice the cell of the correlative search: a quarter of the cells and half the
  // rotations; ICP refines the pose.
  search_.resolution = 2.0 * registration.correlative.resolution;
  search_.max_range = registration.correlative.max_range;
  search_.min_score = options.scan_loop_min_score;
}

void ScanLoopSearch::forget(const std::vector<NodeId>& ids) {
  for (const NodeId id : ids) descriptors_.erase(id);
}

// The histogram of the scan's ranges in 1 m bins, normalised: a place seen from about the same
// spot reads about the same distances, whatever the heading (for a full turn of beams).
const ScanLoopSearch::Descriptor& ScanLoopSearch::descriptorOf(NodeId id, ScanMatcher& scans) {
  auto found = descriptors_.find(id);
  if (found != descriptors_.end()) return found->second;
  Descriptor histogram{};
  const std::vector<Eigen::Vector2f> points = scans.scanOf(id).toPoints();
  for (const Eigen::Vector2f& point : points) {
    const auto bin = static_cast<std::size_t>(point.norm());
    if (bin < kHistogramBins) histogram[bin] += 1.0F;
  }
  if (!points.empty()) {
    for (float& value : histogram) value /= static_cast<float>(points.size());
  }
  return descriptors_.emplace(id, histogram).first->second;
}

// The WM nodes of other maps whose range histograms are nearest the node's, nearest first:
// at most kOtherMapCandidates, each from another stretch of trajectory (kSubmapHops apart
// and more), so that an aliased place shows as two matches.
std::vector<NodeId> ScanLoopSearch::otherMapCandidates(const memory::Memory& memory,
                                                       ScanMatcher& scans, NodeId node,
                                                       const std::map<NodeId, PlacedNode>& local) {
  const Descriptor query = descriptorOf(node, scans);
  std::vector<std::pair<float, NodeId>> ranked;
  for (const NodeId id : memory.workingMemory()) {
    const memory::Node* candidate = memory.node(id);
    if (local.count(id) || candidate == nullptr || !candidate->odometry_pose) continue;
    if (scans.scanOf(id).empty()) continue;
    const Descriptor& other = descriptorOf(id, scans);
    float distance = 0.0F;
    for (std::size_t bin = 0; bin < kHistogramBins; ++bin)
      distance += std::abs(query[bin] - other[bin]);
    ranked.emplace_back(distance, id);
  }
  std::sort(ranked.begin(), ranked.end());
  std::vector<NodeId> chosen;
  for (const auto& [distance, id] : ranked) {
    if (chosen.size() == kOtherMapCandidates) break;
    const bool apart = std::all_of(chosen.begin(), chosen.end(), [id = id](NodeId other) {
      return std::abs(static_cast<long long>(other) - static_cast<long long>(id)) >
             2 * kSubmapHops;
    });
    if (apart) chosen.push_back(id);
  }
  return chosen;
}

std::optional<ScanLoopSearch::Match> ScanLoopSearch::match(const memory::Memory& memory, ScanMatcher& scans,
                                          NodeId node, const LaserScan& scan, NodeId candidate,
                                          const Transform& guess, double linear_window,
                                          double angular_window) const {
  // The candidate's submap in its frame: its scan and its neighbours' along the links.
  std::vector<registration::PlacedScan> placed;
  std::map<NodeId, Transform> reached{{candidate, Transform::Identity()}};
  std::vector<NodeId> frontier{candidate};
  for (int hop = 0; hop < kSubmapHops; ++hop) {
    std::vector<NodeId> next;
    for (const NodeId id : frontier) {
      const memory::Node* from = memory.node(id);
      if (from == nullptr) continue;
      for (const auto& [other, link] : from->links) {
        if (link.kind != LinkKind::kNeighbor || reached.count(other)) continue;
        reached.emplace(other, reached.at(id) * link.transform);
        next.push_back(other);
      }
    }
    frontier = std::move(next);
  }
  for (const auto& [id, pose] : reached) {
    const LaserScan& neighbour = scans.scanOf(id);
    if (!neighbour.empty()) placed.push_back({pose, robotPoints(neighbour)});
  }
  const std::vector<Eigen::Vector2f> submap = registration::mergeScans(
      placed, Transform::Identity(), registration_.correlative.resolution);
  if (submap.size() < 3) return std::nullopt;
  const std::vector<Eigen::Vector2f> points = robotPoints(scan);
  const std::optional<registration::CorrelativeMatch> found =
      registration::BranchAndBoundMatcher(submap, search_)
          .match(points, guess, linear_window, angular_window);
  if (!found) return std::nullopt;
  // ICP from the match, node to candidate as every loop closure from the new node.
  const double reach =
      std::max(registration_.correlative.linear_window, registration_.correlative.resolution);
  const registration::RegistrationResult icp = registration::registerScans2d(
      points, registration::cropToScan(submap, points, found->transform, reach),
      found->transform.inverse(), registration_.icp);
  if (!icp.accepted()) return std::nullopt;
  return Match{scanLoopLink(node, candidate, LinkKind::kGlobalLoopClosure, icp), found->score};
}

std::optional<Link> ScanLoopSearch::verifyProximity(const memory::Memory& memory,
                                                   ScanMatcher& scans, NodeId node,
                                                   const LaserScan& scan, NodeId candidate,
                                                   const Transform& guess) const {
  std::optional<Match> found =
      match(memory, scans, node, scan, candidate, guess, registration_.correlative.linear_window,
            registration_.correlative.angular_window);
  if (!found) return std::nullopt;
  found->link.kind = LinkKind::kProximityLoopClosure;
  return found->link;
}

std::vector<Link> ScanLoopSearch::search(const memory::Memory& memory, ScanMatcher& scans,
                                         NodeId node, const LaserScan& scan,
                                         const std::map<NodeId, PlacedNode>& local,
                                         const std::set<NodeId>& linked, bool search_local) {
  std::vector<Link> links;
  if (search_local && local.count(node)) {
    const std::optional<ScanLoopCandidate> candidate = scanLoopCandidate(
        local, node, linked, options_, registration_.correlative.linear_window,
        registration_.correlative.angular_window);
    if (candidate) {
      // T_candidate_node in the local map: where the search window is centred.
      const Transform guess = local.at(candidate->id).pose.inverse() * local.at(node).pose;
      if (std::optional<Match> found = match(memory, scans, node, scan, candidate->id, guess,
                                             candidate->linear_window, candidate->angular_window))
        links.push_back(found->link);
    }
  }
  // Another map: no relative pose at all; the scan anywhere near each candidate, any heading.
  // Two candidates that place the node at distinct poses of their map, both explaining the
  // scan about as well, are an aliased place (a symmetric corridor): neither is kept.
  std::vector<std::pair<Match, Transform>> found;  // with T_odom_node in the candidate's map
  for (const NodeId other : otherMapCandidates(memory, scans, node, local)) {
    if (std::optional<Match> match_found = match(memory, scans, node, scan, other,
                                                 Transform::Identity(),
                                                 options_.scan_loop_max_window, kPi)) {
      const Transform placed =
          *memory.node(other)->odometry_pose * match_found->link.transform.inverse();
      found.emplace_back(*match_found, placed);
    }
  }
  std::sort(found.begin(), found.end(),
            [](const auto& a, const auto& b) { return a.first.score > b.first.score; });
  if (!found.empty()) {
    // The matcher's own uniqueness test, across the candidates' submaps: a rival in another
    // map, or at a distinct pose of the same map, scoring nearly as well.
    const bool aliased = std::any_of(found.begin() + 1, found.end(), [&](const auto& rival) {
      if (rival.first.score < search_.uniqueness_ratio * found[0].first.score) return false;
      if (memory.node(rival.first.link.to)->map_id != memory.node(found[0].first.link.to)->map_id)
        return true;
      const Transform offset = found[0].second.inverse() * rival.second;
      return offset.translation().norm() > search_.distinct_translation ||
             Eigen::AngleAxisd(offset.linear()).angle() > search_.distinct_rotation;
    });
    if (!aliased) links.push_back(found[0].first.link);
  }
  return links;
}

}  // namespace engram
