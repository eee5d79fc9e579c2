#include "session_join.hpp"

#include <algorithm>
#include <deque>

namespace engram {
namespace {

// The shortest chain of links (any kind but merged-node traces) from `start` to `goal` through
// `allowed` nodes; empty when there is none.
std::vector<NodeId> shortestPath(const memory::Memory& memory, NodeId start, NodeId goal,
                                 const std::set<NodeId>& allowed) {
  std::map<NodeId, NodeId> parent{{start, start}};
  std::deque<NodeId> pending{start};
  while (!pending.empty() && !parent.count(goal)) {
    const NodeId id = pending.front();
    pending.pop_front();
    for (const auto& [next, link] : memory.node(id)->links) {
      if (link.kind == LinkKind::kMerged || !allowed.count(next) || parent.count(next)) continue;
      parent.emplace(next, id);
      pending.push_back(next);
    }
  }
  if (!parent.count(goal)) return {};
  std::vector<NodeId> path{goal};
  while (path.back() != start) path.push_back(parent.at(path.back()));
  std::reverse(path.begin(), path.end());
  return path;
}

// Adds the nodes of `path` (poses moved by `T`) and the links along it to `graph`.
void addPath(const memory::Memory& memory, const std::vector<NodeId>& path,
             const std::map<NodeId, Transform>& poses, const Transform& T, PoseGraph& graph) {
  for (std::size_t k = 0; k < path.size(); ++k) {
    graph.poses.emplace(path[k], T * poses.at(path[k]));
    if (k > 0) graph.links.push_back(memory.node(path[k - 1])->links.at(path[k]));
  }
}

// The largest clique of `adjacent` among `candidates` (Bron-Kerbosch with pivoting; the
// proposals are few, tens at most).
void largestClique(const std::vector<std::set<std::size_t>>& adjacent, std::set<std::size_t> clique,
                   std::set<std::size_t> candidates, std::set<std::size_t> excluded,
                   std::set<std::size_t>& best) {
  if (candidates.empty() && excluded.empty()) {
    if (clique.size() > best.size()) best = clique;
    return;
  }
  if (clique.size() + candidates.size() <= best.size()) return;
  std::size_t pivot = candidates.empty() ? *excluded.begin() : *candidates.begin();
  for (std::size_t u : candidates) {
    if (adjacent[u].size() > adjacent[pivot].size()) pivot = u;
  }
  const std::set<std::size_t> snapshot = candidates;
  for (std::size_t v : snapshot) {
    if (adjacent[pivot].count(v)) continue;
    std::set<std::size_t> next_candidates, next_excluded;
    for (std::size_t w : candidates) {
      if (adjacent[v].count(w)) next_candidates.insert(w);
    }
    for (std::size_t w : excluded) {
      if (adjacent[v].count(w)) next_excluded.insert(w);
    }
    std::set<std::size_t> grown = clique;
    grown.insert(v);
    largestClique(adjacent, grown, next_candidates, next_excluded, best);
    candidates.erase(v);
    excluded.insert(v);
  }
}

}  // namespace

// The cycle a.from ~> b.from -b-> b.to ~> a.to -a^-1-> a.from, with the other map placed by a:
// b is consistent with a when the optimizer does not reject it as the cycle's new link.
bool SessionJoin::consistent(const memory::Memory& memory, const Link& a, const Link& b,
                             const MapSide& local, const MapSide& other,
                             const graph::Optimizer& optimizer, GraphDimension dimension) {
  const auto key = std::make_pair(Key{a.from, a.to}, Key{b.from, b.to});
  if (const auto cached = consistency_.find(key); cached != consistency_.end())
    return cached->second;
  const std::vector<NodeId> local_path = shortestPath(memory, a.from, b.from, *local.nodes);
  const std::vector<NodeId> other_path = shortestPath(memory, a.to, b.to, *other.nodes);
  bool agrees = false;
  if (!local_path.empty() && !other_path.empty()) {
    const Transform alignment =
        local.poses->at(a.from) * a.transform * other.poses->at(a.to).inverse();
    PoseGraph cycle;
    cycle.dimension = dimension;
    addPath(memory, local_path, *local.poses, Transform::Identity(), cycle);
    addPath(memory, other_path, *other.poses, alignment, cycle);
    cycle.links.push_back(a);
    cycle.links.push_back(b);
    agrees = optimizer.optimize(cycle, a.from, {cycle.links.size() - 1}).rejected_links.empty();
  }
  // No path in RAM now is no verdict: a retrieval may bring it back.
  if (!local_path.empty() && !other_path.empty()) consistency_.emplace(key, agrees);
  return agrees;
}

// Adds `proposal` to `proposals` (forgetting those whose nodes left RAM) and returns the
// largest mutually consistent set of the proposals between the two sides that holds it.
std::vector<Link> SessionJoin::largestConsistentSet(std::vector<Link>& proposals,
                                                    const memory::Memory& memory,
                                                    const Link& proposal, const MapSide& local,
                                                    const MapSide& other,
                                                    const graph::Optimizer& optimizer,
                                                    GraphDimension dimension) {
  const auto in_ram = [&memory](const Link& link) {
    return memory.node(link.from) != nullptr && memory.node(link.to) != nullptr;
  };
  proposals.erase(std::remove_if(proposals.begin(), proposals.end(),
                                 [&](const Link& link) {
                                   const bool gone = !in_ram(link) || (link.from == proposal.from &&
                                                                       link.to == proposal.to);
                                   if (gone) forgetVerdicts({link.from, link.to});
                                   return gone;
                                 }),
                  proposals.end());
  proposals.push_back(proposal);

  // The proposals between the same two sides, the new one last.
  std::vector<const Link*> between;
  for (const Link& link : proposals) {
    if (local.nodes->count(link.from) && other.nodes->count(link.to)) between.push_back(&link);
  }
  if (between.empty() || between.back() != &proposals.back()) return {};
  const std::size_t newest = between.size() - 1;
  std::vector<std::set<std::size_t>> adjacent(between.size());
  for (std::size_t i = 0; i < between.size(); ++i) {
    for (std::size_t j = i + 1; j < between.size(); ++j) {
      if (consistent(memory, *between[i], *between[j], local, other, optimizer, dimension)) {
        adjacent[i].insert(j);
        adjacent[j].insert(i);
      }
    }
  }
  // The largest consistent set with the new proposal: it alone can have made one bigger.
  std::set<std::size_t> best;
  largestClique(adjacent, {newest}, adjacent[newest], {}, best);
  std::vector<Link> set;
  for (std::size_t index : best) set.push_back(*between[index]);
  return set;
}

std::vector<Link> SessionJoin::propose(const memory::Memory& memory, const Link& loop_closure,
                                       const MapSide& local, const MapSide& other,
                                       const graph::Optimizer& optimizer, GraphDimension dimension,
                                       std::size_t min_loop_closures) {
  std::vector<Link> set =
      largestConsistentSet(pending_, memory, loop_closure, local, other, optimizer, dimension);
  if (set.size() < std::max<std::size_t>(min_loop_closures, 1)) return {};
  return set;
}

std::vector<Link> SessionJoin::proposeRival(const memory::Memory& memory, const Link& loop_closure,
                                            const MapSide& session, const MapSide& other,
                                            const graph::Optimizer& optimizer,
                                            GraphDimension dimension) {
  return largestConsistentSet(rivals_, memory, loop_closure, session, other, optimizer, dimension);
}

void SessionJoin::recordJoin(MapId session, MapId other_frame, std::set<NodeId> other) {
  join_ = JoinRecord{session, other_frame, std::move(other)};
  rivals_.clear();
}

void SessionJoin::retractJoin(const std::vector<Link>& rival_set) {
  join_.reset();
  rivals_.clear();
  for (const Link& link : rival_set) {
    forget(link);
    pending_.push_back(link);
  }
}

// A proposal replaced (its pair proposed again, with another transform) or gone.
void SessionJoin::forgetVerdicts(const Key& proposal) {
  for (auto it = consistency_.begin(); it != consistency_.end();) {
    if (it->first.first == proposal || it->first.second == proposal) {
      it = consistency_.erase(it);
    } else {
      ++it;
    }
  }
}

void SessionJoin::forget(const Link& loop_closure) {
  pending_.erase(std::remove_if(pending_.begin(), pending_.end(),
                                [&](const Link& link) {
                                  return link.from == loop_closure.from &&
                                         link.to == loop_closure.to;
                                }),
                 pending_.end());
}

void SessionJoin::forgetBetween(const std::set<NodeId>& local, const std::set<NodeId>& other) {
  pending_.erase(std::remove_if(pending_.begin(), pending_.end(),
                                [&](const Link& link) {
                                  return local.count(link.from) && other.count(link.to);
                                }),
                 pending_.end());
}

}  // namespace engram
