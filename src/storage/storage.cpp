#include "engram/storage/storage.hpp"

#include <algorithm>
#include <set>
#include <utility>

#include "batch_rules.hpp"

namespace engram::storage {

std::optional<std::string> NodeRecord::validate() const {
  const std::string node = "node " + std::to_string(id);
  if (id <= kInvalidNodeId) return node + ": id must be > 0";
  if (keypoints.size() != words.size()) {
    return node + ": " + std::to_string(keypoints.size()) + " keypoints for " +
           std::to_string(words.size()) + " words";
  }
  if (!points.empty() && points.size() != words.size()) {
    return node + ": " + std::to_string(points.size()) + " points for " +
           std::to_string(words.size()) + " words";
  }
  if (!descriptors.empty() && static_cast<std::size_t>(descriptors.rows) != words.size()) {
    return node + ": " + std::to_string(descriptors.rows) + " descriptor rows for " +
           std::to_string(words.size()) + " words";
  }
  if (!descriptors.empty() && descriptors.type() != CV_8UC1 && descriptors.type() != CV_32FC1) {
    return node + ": descriptors must be CV_8UC1 or CV_32FC1";
  }
  const int location_value = static_cast<int>(location);
  if (location_value < 0 || location_value > 2) {
    return node + ": unknown memory location " + std::to_string(location_value);
  }
  return std::nullopt;
}

bool FrameBatch::empty() const {
  return !new_session && new_words.empty() && new_nodes.empty() && removed_links.empty() &&
         new_links.empty() &&
         node_updates.empty() && word_updates.empty() && !statistics && !resume_state;
}

Storage::~Storage() = default;

namespace {

// A pair of nodes, smallest id first: the key of the one link between them.
std::pair<NodeId, NodeId> pairOf(const Link& link) {
  return std::minmax(link.from, link.to);
}

}  // namespace

// The store answers the batch rules' questions itself (batch_rules.hpp).
struct InMemoryStorage::Impl final : StoredContent {
  std::map<NodeId, NodeRecord> nodes;
  std::map<NodeId, SensorData> sensor_data;
  std::map<std::pair<NodeId, NodeId>, Link> links;  // stored as given
  std::map<NodeId, std::set<NodeId>> linked;        // node -> other ends
  std::map<WordId, WordRecord> words;
  std::map<MapId, SessionRecord> sessions;
  std::map<std::int64_t, FrameStatistics> statistics;
  std::optional<ResumeState> resume_state;
  NodeId max_node_id = kInvalidNodeId;
  WordId max_word_id = 0;

  bool hasNode(NodeId id) const override { return nodes.count(id) > 0; }
  bool hasWord(WordId id) const override { return words.count(id) > 0; }
  bool hasSession(MapId map_id) const override { return sessions.count(map_id) > 0; }
  std::optional<LinkKind> storedLinkKind(NodeId a, NodeId b) const override {
    const auto found = links.find(std::minmax(a, b));
    if (found == links.end()) return std::nullopt;
    return found->second.kind;
  }
  std::size_t storedWordCount(NodeId id) const override { return nodes.at(id).words.size(); }
  bool hasStatistics(std::int64_t frame_index) const override {
    return statistics.count(frame_index) > 0;
  }
};

InMemoryStorage::InMemoryStorage() : impl_(std::make_unique<Impl>()) {}
InMemoryStorage::~InMemoryStorage() = default;

void InMemoryStorage::write(const FrameBatch& batch) {
  Impl& store = *impl_;
  checkBatch(batch, store, "InMemoryStorage");
  if (batch.new_session) store.sessions[batch.new_session->map_id] = *batch.new_session;
  for (const WordRecord& word : batch.new_words) {
    store.words[word.id] = WordRecord{word.id, word.descriptor.clone()};
    store.max_word_id = std::max(store.max_word_id, word.id);
  }
  for (const FrameBatch::NewNode& node : batch.new_nodes) {
    NodeRecord record = node.record;
    record.descriptors = node.record.descriptors.clone();
    store.nodes[record.id] = std::move(record);
    store.max_node_id = std::max(store.max_node_id, node.record.id);
    if (node.sensor_data) {
      SensorData data = *node.sensor_data;
      data.image = node.sensor_data->image.clone();
      data.depth = node.sensor_data->depth.clone();
      data.odometry.reset();
      store.sensor_data[node.record.id] = std::move(data);
    }
  }
  for (const auto& [from, to] : batch.removed_links) {
    store.links.erase(std::minmax(from, to));
    store.linked[from].erase(to);
    store.linked[to].erase(from);
  }
  for (const Link& link : batch.new_links) {
    store.links[pairOf(link)] = link;
    store.linked[link.from].insert(link.to);
    store.linked[link.to].insert(link.from);
  }
  for (const NodeStateUpdate& update : batch.node_updates) {
    NodeRecord& record = store.nodes.at(update.id);
    record.weight = update.weight;
    record.location = update.location;
    record.wm_order = update.wm_order;
  }
  for (const NodeWordsUpdate& update : batch.word_updates)
    store.nodes.at(update.id).words = update.words;
  if (batch.statistics) store.statistics[batch.statistics->frame_index] = *batch.statistics;
  if (batch.resume_state) store.resume_state = batch.resume_state;
}

std::optional<NodeRecord> InMemoryStorage::loadNode(NodeId id) const {
  const auto found = impl_->nodes.find(id);
  if (found == impl_->nodes.end()) return std::nullopt;
  NodeRecord record = found->second;
  record.descriptors = found->second.descriptors.clone();
  return record;
}

std::optional<SensorData> InMemoryStorage::loadSensorData(NodeId id) const {
  const auto found = impl_->sensor_data.find(id);
  if (found == impl_->sensor_data.end()) return std::nullopt;
  SensorData data = found->second;
  data.image = found->second.image.clone();
  data.depth = found->second.depth.clone();
  return data;
}

std::vector<Link> InMemoryStorage::loadLinks(NodeId id) const {
  std::vector<Link> result;
  const auto others = impl_->linked.find(id);
  if (others == impl_->linked.end()) return result;
  for (NodeId other : others->second) {
    const Link& stored = impl_->links.at(std::minmax(id, other));
    result.push_back(stored.from == id ? stored : stored.inverse());
  }
  return result;
}

std::vector<WordRecord> InMemoryStorage::loadWords(const std::vector<WordId>& ids) const {
  std::vector<WordRecord> result;
  result.reserve(ids.size());
  for (WordId id : ids) {
    const auto found = impl_->words.find(id);
    if (found != impl_->words.end()) result.push_back({id, found->second.descriptor.clone()});
  }
  return result;
}

std::vector<NodeId> InMemoryStorage::nodesIn(MemoryLocation location) const {
  std::vector<std::pair<std::int64_t, NodeId>> ordered;
  for (const auto& [id, record] : impl_->nodes) {
    if (record.location != location) continue;
    ordered.emplace_back(location == MemoryLocation::kWorking ? record.wm_order : 0, id);
  }
  std::sort(ordered.begin(), ordered.end());
  std::vector<NodeId> ids;
  ids.reserve(ordered.size());
  for (const auto& entry : ordered) ids.push_back(entry.second);
  return ids;
}

std::int64_t InMemoryStorage::nodeCount() const {
  return static_cast<std::int64_t>(impl_->nodes.size());
}
std::int64_t InMemoryStorage::wordCount() const {
  return static_cast<std::int64_t>(impl_->words.size());
}
NodeId InMemoryStorage::maxNodeId() const {
  return impl_->max_node_id;
}
WordId InMemoryStorage::maxWordId() const {
  return impl_->max_word_id;
}

std::vector<SessionRecord> InMemoryStorage::sessions() const {
  std::vector<SessionRecord> result;
  for (const auto& entry : impl_->sessions) result.push_back(entry.second);
  return result;
}

std::vector<FrameStatistics> InMemoryStorage::statistics() const {
  std::vector<FrameStatistics> result;
  result.reserve(impl_->statistics.size());
  for (const auto& entry : impl_->statistics) result.push_back(entry.second);
  return result;
}

std::optional<ResumeState> InMemoryStorage::resumeState() const {
  return impl_->resume_state;
}

std::string InMemoryStorage::describe() const {
  return "memory";
}

}  // namespace engram::storage
