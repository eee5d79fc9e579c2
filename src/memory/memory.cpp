#include "engram/memory/memory.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "engram/core/check.hpp"
#include "engram/core/options.hpp"
#include "memory_impl.hpp"

namespace engram::memory {

std::optional<std::string> MemoryOptions::validate() const {
  if (stm_size <= 0) return optionViolation("MemoryOptions::stm_size", stm_size, "> 0");
  if (!(rehearsal_similarity >= 0.0) || !std::isfinite(rehearsal_similarity)) {
    return optionViolation("MemoryOptions::rehearsal_similarity", rehearsal_similarity, ">= 0, finite");
  }
  if (!(rehearsal_max_translation >= 0.0) || !std::isfinite(rehearsal_max_translation)) {
    return optionViolation("MemoryOptions::rehearsal_max_translation", rehearsal_max_translation, ">= 0, finite");
  }
  if (!(rehearsal_max_rotation >= 0.0) || !std::isfinite(rehearsal_max_rotation)) {
    return optionViolation("MemoryOptions::rehearsal_max_rotation", rehearsal_max_rotation, ">= 0, finite");
  }
  if (!(bad_signature_ratio >= 0.0 && bad_signature_ratio <= 1.0)) {
    return optionViolation("MemoryOptions::bad_signature_ratio", bad_signature_ratio, "in [0, 1]");
  }
  if (!(time_limit_ms >= 0.0) || !std::isfinite(time_limit_ms)) {
    return optionViolation("MemoryOptions::time_limit_ms", time_limit_ms, ">= 0 (0: off), finite");
  }
  if (working_memory_budget < 0) {
    return optionViolation("MemoryOptions::working_memory_budget", working_memory_budget,
                           ">= 0 (0: no budget)");
  }
  if (max_retrieved < 0) return optionViolation("MemoryOptions::max_retrieved", max_retrieved, ">= 0");
  if (retrieval_max_depth < 1) {
    return optionViolation("MemoryOptions::retrieval_max_depth", retrieval_max_depth, ">= 1");
  }
  if (!(recent_wm_ratio >= 0.0 && recent_wm_ratio <= 1.0)) {
    return optionViolation("MemoryOptions::recent_wm_ratio", recent_wm_ratio, "in [0, 1]");
  }
  return std::nullopt;
}

Memory::Impl::Impl(const MemoryOptions& memory_options,
                   const dictionary::DictionaryOptions& dictionary_options, int expected,
                   storage::Storage* ltm)
    : options(memory_options), dictionary(dictionary_options), expected_words(expected),
      owned_storage(ltm ? nullptr : std::make_unique<storage::InMemoryStorage>()),
      storage(ltm ? ltm : owned_storage.get()) {}

Memory::Memory(const MemoryOptions& options, const dictionary::DictionaryOptions& dictionary_options,
               int expected_words, storage::Storage* ltm) {
  requireValid(options);
  impl_ = std::make_unique<Impl>(options, dictionary_options, expected_words, ltm);
  if (impl_->storage->nodeCount() > 0) {
    impl_->resume();
  } else {
    impl_->map_id = impl_->nextMapId(0);
    impl_->startSession();
  }
}

Memory::~Memory() = default;

// Quantises first: a descriptor format the dictionary refuses (DataError) then changes nothing,
// not even the id counter.
Node Memory::Impl::makeNode(const SensorData& data, const features::ImageFeatures& features) {
  Node node;
  const dictionary::WordId first_new_word = dictionary.nextWordId();
  node.words = dictionary.quantize(features.descriptors);
  for (dictionary::WordId word = first_new_word; word < dictionary.nextWordId(); ++word) {
    journal.unsaved_words.insert(word);
  }
  node.id = next_id++;
  node.map_id = map_id;
  node.stamp = data.stamp;
  node.frame_id = data.id;
  node.keypoints = features.keypoints;
  node.points = features.points;
  node.descriptors = features.descriptors;
  for (dictionary::WordId word : node.words) ++node.word_counts[word];
  for (const auto& [word, count] : node.word_counts) dictionary.addReference(word, node.id, count);
  if (data.odometry) node.odometry_pose = data.odometry->T_odom_robot;
  // Notes section 2: too few words for a reliable likelihood.
  node.bad = node.wordCount() < options.bad_signature_ratio * expected_words;
  return node;
}

// A new link between two nodes in RAM, written with the next commit.
void Memory::Impl::link(const Link& link) {
  nodes.at(link.to).links[link.from] = link.inverse();
  nodes.at(link.from).links[link.to] = link;
  const bool loop_closure = link.kind != LinkKind::kNeighbor;
  setAdjacent(link.from, link.to, loop_closure);
  setAdjacent(link.to, link.from, loop_closure);
  changed.insert(link.from);
  changed.insert(link.to);
  journal.batch.new_links.push_back(link);
}

// Makes `node` reachable by id (nodes, node_by_id, adjacency from its links).
void Memory::Impl::insertNode(Node node) {
  const NodeId id = node.id;
  const auto inserted = nodes.emplace(id, std::move(node)).first;
  if (node_by_id.size() <= static_cast<std::size_t>(id)) {
    node_by_id.resize(static_cast<std::size_t>(id) + 1, nullptr);
    adjacency_by_id.resize(static_cast<std::size_t>(id) + 1);
  }
  node_by_id[static_cast<std::size_t>(id)] = &inserted->second;
  auto& adjacent = adjacency_by_id[static_cast<std::size_t>(id)];
  adjacent.clear();
  for (const auto& [other, link] : inserted->second.links) {
    adjacent.emplace_back(other, link.kind != LinkKind::kNeighbor);
  }
  changed.insert(id);
}

void Memory::Impl::enterWorkingMemory(NodeId id) {
  working.push_back(id);
  nodes.at(id).wm_order = next_wm_order++;
  changed.insert(id);
  journal.dirty.insert(id);
}

void Memory::Impl::flushShortTermMemory(std::vector<NodeId>* moved) {
  for (NodeId id : short_term) {
    enterWorkingMemory(id);
    if (moved) moved->push_back(id);
  }
  short_term.clear();
}

// Notes section 1: a new session; STM is flushed into WM and nothing links across maps.
void Memory::Impl::startSession() {
  journal.start_session = true;
  session_has_nodes = false;
  last_odometry.reset();
}

// Mirrors `nodes.at(node).links[other] = ...` (a new link replaces the previous one).
void Memory::Impl::setAdjacent(NodeId node, NodeId other, bool loop_closure) {
  auto& adjacent = adjacency_by_id.at(static_cast<std::size_t>(node));
  const auto found = std::find_if(adjacent.begin(), adjacent.end(),
                                  [other](const auto& entry) { return entry.first == other; });
  if (found != adjacent.end()) {
    found->second = loop_closure;
  } else {
    adjacent.emplace_back(other, loop_closure);
  }
}

void Memory::Impl::removeAdjacent(NodeId node, NodeId other) {
  auto& adjacent = adjacency_by_id.at(static_cast<std::size_t>(node));
  adjacent.erase(std::remove_if(adjacent.begin(), adjacent.end(),
                                [other](const auto& entry) { return entry.first == other; }),
                 adjacent.end());
}

// The node leaves the inverted index; its words left without any reference leave the dictionary.
// Returns the node's words.
std::vector<dictionary::WordId> Memory::Impl::releaseWords(const Node& node) {
  std::vector<dictionary::WordId> words;
  words.reserve(node.word_counts.size());
  for (const auto& [word, count] : node.word_counts) {
    dictionary.removeReferences(word, node.id);
    words.push_back(word);
  }
  dictionary.removeUnreferenced(words);
  return words;
}

// Deletes a node that was never written (rehearsal merged it into the previous one).
void Memory::Impl::removeNode(NodeId id) {
  Node& node = nodes.at(id);
  const std::vector<dictionary::WordId> words = releaseWords(node);
  for (const auto& [other, link] : node.links) {
    const auto found = nodes.find(other);
    if (found != nodes.end()) {
      found->second.links.erase(id);
      removeAdjacent(other, id);
      changed.insert(other);
    }
  }
  for (dictionary::WordId word : words) {
    if (!dictionary.contains(word)) journal.unsaved_words.erase(word);
  }
  auto& links = journal.batch.new_links;
  links.erase(std::remove_if(links.begin(), links.end(),
                             [id](const Link& link) { return link.from == id || link.to == id; }),
              links.end());
  journal.new_nodes.erase(id);
  journal.sensor_data.erase(id);
  journal.dirty.erase(id);
  --stored_nodes;
  short_term.erase(std::remove(short_term.begin(), short_term.end(), id), short_term.end());
  working.erase(std::remove(working.begin(), working.end(), id), working.end());
  node_by_id[static_cast<std::size_t>(id)] = nullptr;
  adjacency_by_id[static_cast<std::size_t>(id)].clear();
  nodes.erase(id);
  changed.insert(id);
}

bool Memory::Impl::robotHasNotMoved(const Node& previous, const Node& current) const {
  // Appearance-only mode: no odometry at all. With odometry on one side only the motion is
  // unknown, and unknown is not "has not moved".
  if (!previous.odometry_pose && !current.odometry_pose) return true;
  if (!previous.odometry_pose || !current.odometry_pose) return false;
  const XyzRpy delta = toXyzRpy(previous.odometry_pose->inverse() * *current.odometry_pose);
  const double t = options.rehearsal_max_translation;
  const double r = options.rehearsal_max_rotation;
  return std::abs(delta.x) <= t && std::abs(delta.y) <= t && std::abs(delta.z) <= t &&
         std::abs(delta.roll) <= r && std::abs(delta.pitch) <= r && std::abs(delta.yaw) <= r;
}

// Rehearsal (notes section 2): similar consecutive nodes gather weight. When the robot has not
// moved the new node is merged into the previous one (returns true) which takes the weight;
// when it moved both stay and the weight moves on to the new node.
bool Memory::Impl::rehearse(Node& previous, Node& current, UpdateResult& result) {
  result.rehearsal_similarity = similarity(previous.word_counts, previous.wordCount(),
                                           current.word_counts, current.wordCount());
  if (result.rehearsal_similarity < options.rehearsal_similarity) return false;
  const int gathered = previous.weight + current.weight + 1;
  if (robotHasNotMoved(previous, current)) {
    previous.weight = gathered;
    return true;
  }
  current.weight = gathered;
  previous.weight = 0;
  return false;
}

bool Memory::Impl::detectNewSession(const SensorData& data) {
  if (!data.odometry) return false;
  const Transform& pose = data.odometry->T_odom_robot;
  const bool reset = last_odometry && !isApprox(*last_odometry, Transform::Identity(), 1e-9, 1e-9) &&
                     isApprox(pose, Transform::Identity(), 1e-9, 1e-9);
  last_odometry = pose;
  return reset && !nodes.empty();
}

UpdateResult Memory::update(const SensorData& data, const features::ImageFeatures& features) {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::update");
  UpdateResult result;
  Node node = memory.makeNode(data, features);
  if (memory.detectNewSession(data)) {
    ++memory.map_id;
    node.map_id = memory.map_id;
    memory.startSession();
    memory.flushShortTermMemory(&result.moved_to_working_memory);
    memory.last_odometry = data.odometry->T_odom_robot;
    result.new_session = true;
  }
  const NodeId previous_id = memory.short_term.empty() ? kInvalidNodeId : memory.short_term.back();
  const NodeId id = node.id;
  memory.insertNode(std::move(node));
  memory.short_term.push_back(id);
  memory.journal.new_nodes.insert(id);
  memory.journal.sensor_data.emplace(id, data);
  memory.session_has_nodes = true;
  ++memory.stored_nodes;
  result.node_id = id;

  if (previous_id != kInvalidNodeId) {
    Node& previous = memory.nodes.at(previous_id);
    Node& current = memory.nodes.at(id);
    Link neighbor;
    neighbor.from = previous_id;
    neighbor.to = id;
    neighbor.kind = LinkKind::kNeighbor;
    if (previous.odometry_pose && current.odometry_pose) {
      neighbor.transform = previous.odometry_pose->inverse() * *current.odometry_pose;
      neighbor.information = data.odometry->covariance.inverse();
    }
    memory.link(neighbor);
    if (memory.options.rehearsal_similarity <= 1.0) {
      const int previous_weight = previous.weight;
      if (memory.rehearse(previous, current, result)) {
        memory.removeNode(id);
        memory.next_id = id;  // Ids count kept nodes: a merged frame takes none.
        result.merged = true;
        result.node_id = previous_id;
      }
      if (previous.weight != previous_weight) memory.journal.dirty.insert(previous_id);
    }
  }
  if (!result.merged) ++memory.added_this_frame;

  while (static_cast<int>(memory.short_term.size()) > memory.options.stm_size) {
    const NodeId oldest = memory.short_term.front();
    memory.short_term.erase(memory.short_term.begin());
    memory.enterWorkingMemory(oldest);
    result.moved_to_working_memory.push_back(oldest);
  }
  return result;
}

void Memory::addLoopClosure(const Link& link) {
  Impl& memory = *impl_;
  ENGRAM_CHECK(memory.nodes.count(link.from) && memory.nodes.count(link.to),
               "loop closure ", link.from, " -> ", link.to, " between nodes not in memory");
  ENGRAM_CHECK(link.from != link.to, "loop closure of node ", link.from, " with itself");
  // One link per pair of nodes: a loop closure never replaces the odometry between neighbours.
  ENGRAM_CHECK(memory.nodes.at(link.from).links.count(link.to) == 0, "nodes ", link.from, " and ",
               link.to, " are already linked");
  memory.link(link);
  // Notes section 2: the newer node takes the weight of the older one.
  Node& newer = memory.nodes.at(std::max(link.from, link.to));
  Node& older = memory.nodes.at(std::min(link.from, link.to));
  newer.weight += older.weight;
  older.weight = 0;
  memory.journal.dirty.insert(newer.id);
  memory.journal.dirty.insert(older.id);
  memory.last_loop_closure_id = older.id;
}

void Memory::removeLoopClosure(NodeId a, NodeId b) {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::removeLoopClosure");
  ENGRAM_CHECK(memory.nodes.count(a) && memory.nodes.count(b), "loop closure ", a, " -> ", b,
               " between nodes not in memory");
  const auto found = memory.nodes.at(a).links.find(b);
  ENGRAM_CHECK(found != memory.nodes.at(a).links.end() &&
                   found->second.kind != LinkKind::kNeighbor &&
                   found->second.kind != LinkKind::kMerged,
               "nodes ", a, " and ", b, " have no loop closure to remove");
  memory.nodes.at(a).links.erase(b);
  memory.nodes.at(b).links.erase(a);
  memory.removeAdjacent(a, b);
  memory.removeAdjacent(b, a);
  memory.changed.insert(a);
  memory.changed.insert(b);
  // Not written yet: it just goes; written: the storage removes it with the frame's batch.
  auto& links = memory.journal.batch.new_links;
  const auto unsaved = std::find_if(links.begin(), links.end(), [&](const Link& link) {
    return (link.from == a && link.to == b) || (link.from == b && link.to == a);
  });
  if (unsaved != links.end()) {
    links.erase(unsaved);
  } else {
    memory.journal.batch.removed_links.emplace_back(a, b);
  }
}

void Memory::refineNeighborLink(NodeId from, NodeId to, const Transform& transform,
                                const Matrix6d& information) {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::refineNeighborLink");
  ENGRAM_CHECK(memory.nodes.count(from) && memory.nodes.count(to), "neighbour link ", from,
               " -> ", to, " between nodes not in memory");
  auto& links = memory.journal.batch.new_links;
  const auto unsaved = std::find_if(links.begin(), links.end(), [&](const Link& link) {
    return link.from == from && link.to == to && link.kind == LinkKind::kNeighbor;
  });
  ENGRAM_CHECK(unsaved != links.end(), "nodes ", from, " and ", to,
               " have no neighbour link made by this frame");
  ENGRAM_CHECK(information.allFinite(), "neighbour link ", from, " -> ", to,
               ": the information is not finite");
  unsaved->transform = transform;
  unsaved->information = information;
  memory.nodes.at(from).links.at(to) = *unsaved;
  memory.nodes.at(to).links.at(from) = unsaved->inverse();
}

void Memory::startNewSession() {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::startNewSession");
  if (!memory.session_has_nodes) return;  // The current session is still empty.
  ++memory.map_id;
  memory.startSession();
  memory.flushShortTermMemory(nullptr);
}

bool Memory::resumed() const { return impl_->resumed; }

std::size_t Memory::longTermMemorySize() const { return impl_->stored_nodes - impl_->nodes.size(); }

NodeId Memory::lastLoopClosureId() const { return impl_->last_loop_closure_id; }

const storage::Storage& Memory::storage() const { return *impl_->storage; }

const Node* Memory::node(NodeId id) const {
  const auto found = impl_->nodes.find(id);
  return found == impl_->nodes.end() ? nullptr : &found->second;
}

const std::vector<NodeId>& Memory::shortTermMemory() const { return impl_->short_term; }

const std::vector<NodeId>& Memory::workingMemory() const { return impl_->working; }

bool Memory::inWorkingMemory(NodeId id) const {
  return std::find(impl_->working.begin(), impl_->working.end(), id) != impl_->working.end();
}

std::size_t Memory::size() const { return impl_->nodes.size(); }

NodeId Memory::lastNodeId() const {
  return impl_->nodes.empty() ? kInvalidNodeId : impl_->nodes.rbegin()->first;
}

MapId Memory::currentMapId() const { return impl_->map_id; }

// Level-synchronous BFS: loop-closure links join nodes at the same depth (the places are the
// same), so each level is first closed over them, then expanded through neighbour links
// (depth + 1). Every node is thus reached first at its shortest depth, like the 0-1 BFS it
// replaces. The depths live in a scratch array indexed by node id, reset after each call, so a
// call allocates only its result.
std::vector<std::pair<NodeId, int>> Memory::neighborhood(NodeId id, int max_depth, int full_depth,
                                                         std::size_t max_nodes) const {
  std::vector<std::pair<NodeId, int>> depths;
  if (!impl_->nodes.count(id)) return depths;
  std::vector<int>& depth_by_id = impl_->scratch_depths;
  depth_by_id.resize(static_cast<std::size_t>(impl_->next_id), -1);
  std::vector<NodeId>& reached = impl_->scratch_reached;
  reached.clear();
  const auto reach = [&](NodeId node, int depth) {
    ENGRAM_CHECK(node > 0 && node < static_cast<NodeId>(depth_by_id.size()), "link to node ", node,
                 " outside the id range");
    int& known = depth_by_id[static_cast<std::size_t>(node)];
    if (known >= 0) return false;
    known = depth;
    reached.push_back(node);
    return true;
  };
  const auto& adjacency = impl_->adjacency_by_id;
  const auto in_ram = [this](NodeId node) {
    return impl_->node_by_id[static_cast<std::size_t>(node)] != nullptr;
  };
  reach(id, 0);
  std::vector<NodeId> level;
  std::vector<NodeId> pending{id};
  for (int depth = 0; !pending.empty(); ++depth) {
    level.clear();
    while (!pending.empty()) {  // Closure over loop-closure links at this depth.
      const NodeId current = pending.back();
      pending.pop_back();
      level.push_back(current);
      for (const auto& [other, loop_closure] : adjacency[static_cast<std::size_t>(current)]) {
        // Outside RAM: listed, not expanded.
        if (loop_closure && reach(other, depth) && in_ram(other)) pending.push_back(other);
      }
    }
    if (depth + 1 > max_depth || (depth >= full_depth && reached.size() >= max_nodes)) break;
    for (NodeId current : level) {
      for (const auto& [other, loop_closure] : adjacency[static_cast<std::size_t>(current)]) {
        const bool reached_now = !loop_closure && reach(other, depth + 1);
        if (reached_now && in_ram(other)) pending.push_back(other);
      }
    }
  }
  depths.reserve(reached.size());
  const auto [lowest, highest] = std::minmax_element(reached.begin(), reached.end());
  const std::size_t first = static_cast<std::size_t>(*lowest);
  const std::size_t last = static_cast<std::size_t>(*highest);
  if (reached.size() * 8 >= last - first + 1) {
    // Dense: scanning the id range beats sorting (loop-dense maps reach thousands of nodes).
    for (std::size_t node = first; node <= last; ++node) {
      int& depth = depth_by_id[node];
      if (depth < 0) continue;
      depths.emplace_back(static_cast<NodeId>(node), depth);
      depth = -1;  // Clean for the next call.
    }
    return depths;
  }
  std::sort(reached.begin(), reached.end());
  for (NodeId node : reached) {
    int& depth = depth_by_id[static_cast<std::size_t>(node)];
    depths.emplace_back(node, depth);
    depth = -1;
  }
  return depths;
}

std::set<NodeId> Memory::takeChangedNodes() { return std::exchange(impl_->changed, {}); }

double Memory::similarity(const std::map<dictionary::WordId, int>& a, int a_count,
                          const std::map<dictionary::WordId, int>& b, int b_count) {
  const int largest = std::max(a_count, b_count);
  if (largest == 0) return 0.0;
  int shared = 0;
  auto ia = a.begin();
  auto ib = b.begin();
  while (ia != a.end() && ib != b.end()) {
    if (ia->first < ib->first) {
      ++ia;
    } else if (ib->first < ia->first) {
      ++ib;
    } else {
      shared += std::min(ia->second, ib->second);
      ++ia;
      ++ib;
    }
  }
  return static_cast<double>(shared) / largest;
}

const dictionary::VisualDictionary& Memory::dictionary() const { return impl_->dictionary; }

const MemoryOptions& Memory::options() const { return impl_->options; }

}  // namespace engram::memory
