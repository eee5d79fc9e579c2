#include "proximity.hpp"

#include <algorithm>
#include <limits>
#include <optional>
#include <utility>

#include <Eigen/Geometry>

#include "engram/core/check.hpp"

namespace engram {
namespace {

// The current pass: the nodes of the session reached by walking back from `node` along the
// trajectory (decreasing ids; a node in LTM is stepped over, the straight line across it
// counted) for up to twice the radius. A loop shorter than that is not worth closing; a
// longer one comes back to nodes past it.
std::set<NodeId> currentPass(const std::map<NodeId, PlacedNode>& nodes, NodeId node,
                             double path_length) {
  std::set<NodeId> pass{node};
  const MapId session = nodes.at(node).map_id;
  double travelled = 0.0;
  auto it = nodes.find(node);
  while (it != nodes.begin()) {
    const auto previous = std::prev(it);
    if (previous->second.map_id != session) break;
    travelled += (it->second.pose.translation() - previous->second.pose.translation()).norm();
    if (travelled > path_length) break;
    pass.insert(previous->first);
    it = previous;
  }
  return pass;
}

}  // namespace

std::vector<NodeId> proximityCandidates(const std::map<NodeId, PlacedNode>& nodes, NodeId node,
                                        const std::set<NodeId>& excluded,
                                        const LocalMapOptions& options) {
  const auto found = nodes.find(node);
  ENGRAM_CHECK(found != nodes.end(), "proximity: node ", node, " is not in the local map");
  const Transform& pose = found->second.pose;
  const MapId session = found->second.map_id;
  const std::set<NodeId> current = currentPass(nodes, node, 2.0 * options.proximity_radius);
  // The neighbourhood in id order (std::map), so that a pass is a run of consecutive ids.
  std::vector<std::pair<NodeId, double>> near;
  for (const auto& [id, placed] : nodes) {
    if (placed.map_id != session || current.count(id)) continue;
    const double distance = (placed.pose.translation() - pose.translation()).norm();
    if (distance <= options.proximity_radius) near.emplace_back(id, distance);
  }
  std::vector<std::pair<double, NodeId>> nearest_of_passes;
  std::size_t begin = 0;
  while (begin < near.size()) {
    std::size_t end = begin + 1;
    while (end < near.size() && near[end].first == near[end - 1].first + 1) ++end;
    std::optional<std::pair<double, NodeId>> nearest;
    for (std::size_t k = begin; k < end; ++k) {
      const auto [id, distance] = near[k];
      if (excluded.count(id)) continue;
      const double angle =
          Eigen::AngleAxisd(pose.linear().transpose() * nodes.at(id).pose.linear()).angle();
      if (angle > options.proximity_max_angle) continue;
      if (!nearest || distance < nearest->first) nearest = std::make_pair(distance, id);
    }
    if (nearest) nearest_of_passes.push_back(*nearest);
    begin = end;
  }
  std::sort(nearest_of_passes.begin(), nearest_of_passes.end());
  std::vector<NodeId> candidates;
  for (const auto& [distance, id] : nearest_of_passes) {
    if (candidates.size() == static_cast<std::size_t>(options.proximity_max_candidates)) break;
    candidates.push_back(id);
  }
  return candidates;
}

std::optional<ScanLoopCandidate> scanLoopCandidate(const std::map<NodeId, PlacedNode>& nodes,
                                                   NodeId node, const std::set<NodeId>& excluded,
                                                   const LocalMapOptions& options,
                                                   double min_linear_window,
                                                   double min_angular_window) {
  constexpr double kPi = 3.14159265358979323846;
  const auto found = nodes.find(node);
  ENGRAM_CHECK(found != nodes.end(), "scan loop search: node ", node, " is not in the local map");
  const Transform& pose = found->second.pose;
  const MapId session = found->second.map_id;
  const std::set<NodeId> current = currentPass(nodes, node, 2.0 * options.proximity_radius);
  // The path from each node of the session to `node`, walked back along the trajectory (a
  // node in LTM is stepped over, the straight line across it counted).
  std::map<NodeId, double> path;
  double travelled = 0.0;
  for (auto it = found; it != nodes.begin();) {
    const auto previous = std::prev(it);
    if (previous->second.map_id != session) break;
    travelled += (it->second.pose.translation() - previous->second.pose.translation()).norm();
    path[previous->first] = travelled;
    it = previous;
  }
  std::optional<ScanLoopCandidate> best;
  std::pair<double, double> best_key;  // (distance less window, distance)
  for (const auto& [id, placed] : nodes) {
    if (id == node || current.count(id) || excluded.count(id)) continue;
    const auto length = path.find(id);
    const double grown = length != path.end()
                             ? options.scan_loop_window_per_metre * length->second
                             : std::numeric_limits<double>::infinity();
    const double linear = std::clamp(grown, min_linear_window,
                                     std::max(min_linear_window, options.scan_loop_max_window));
    const double angular = std::clamp(grown, min_angular_window, kPi);
    const double distance = (placed.pose.translation() - pose.translation()).norm();
    if (distance > options.proximity_radius + linear) continue;
    const double angle = Eigen::AngleAxisd(pose.linear().transpose() * placed.pose.linear()).angle();
    if (angle > options.proximity_max_angle + angular) continue;
    const std::pair<double, double> key{std::max(0.0, distance - linear), distance};
    if (!best || key < best_key) {
      best = ScanLoopCandidate{id, linear, angular};
      best_key = key;
    }
  }
  return best;
}

}  // namespace engram
