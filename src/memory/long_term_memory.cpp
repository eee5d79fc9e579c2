// The long-term memory side of Memory: resuming a stored map, transfer WM -> LTM, retrieval
// LTM -> WM, and the per-frame batch written to the storage (algorithm notes sections 2 and 7).
#include <algorithm>
#include <chrono>
#include <string>
#include <utility>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "memory_impl.hpp"

namespace engram::memory {
namespace {

double wallClockSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// The descriptors of `words` (stored in this order) as one matrix, one row per word.
cv::Mat stackDescriptors(const std::vector<storage::WordRecord>& words) {
  cv::Mat rows;
  for (const storage::WordRecord& word : words) rows.push_back(word.descriptor);
  return rows;
}

}  // namespace

MapId Memory::Impl::nextMapId(MapId at_least) const {
  MapId next = at_least;
  for (const storage::SessionRecord& session : storage->sessions()) {
    next = std::max(next, session.map_id + 1);
  }
  return next;
}

void Memory::Impl::requireHealthy(const char* where) const {
  if (failure) {
    throw LogicError(std::string(where) + ": the long-term memory " + storage->describe() +
                     " failed earlier (" + *failure +
                     "); it holds the map up to the last frame written, open it again to go on");
  }
}

storage::MemoryLocation Memory::Impl::locationOf(NodeId id) const {
  if (!nodes.count(id)) return storage::MemoryLocation::kLongTerm;
  const bool in_stm = std::find(short_term.begin(), short_term.end(), id) != short_term.end();
  return in_stm ? storage::MemoryLocation::kShortTerm : storage::MemoryLocation::kWorking;
}

storage::NodeRecord Memory::Impl::recordOf(const Node& node,
                                           storage::MemoryLocation location) const {
  storage::NodeRecord record;
  record.id = node.id;
  record.map_id = node.map_id;
  record.weight = node.weight;
  record.stamp = node.stamp;
  record.frame_id = node.frame_id;
  record.odometry_pose = node.odometry_pose;
  record.bad = node.bad;
  record.location = location;
  record.wm_order = node.wm_order;
  record.words = node.words;
  record.keypoints = node.keypoints;
  record.points = node.points;
  record.descriptors = node.descriptors;
  return record;
}

// Moves a node created since the last commit into the batch, with its sensor data and the
// words it created (a word is written with the first node that keeps it).
void Memory::Impl::recordNewNode(NodeId id, storage::MemoryLocation location) {
  const Node& node = nodes.at(id);
  storage::FrameBatch& batch = journal.batch;
  for (const auto& [word, count] : node.word_counts) {
    if (journal.unsaved_words.erase(word) > 0) {
      batch.new_words.push_back({word, dictionary.descriptor(word)});
    }
  }
  storage::FrameBatch::NewNode entry;
  entry.record = recordOf(node, location);
  const auto data = journal.sensor_data.find(id);
  if (data != journal.sensor_data.end()) entry.sensor_data = std::move(data->second);
  batch.new_nodes.push_back(std::move(entry));
  journal.sensor_data.erase(id);
  journal.new_nodes.erase(id);
  journal.dirty.erase(id);
}

Node Memory::Impl::nodeFromRecord(const storage::NodeRecord& record,
                                  const std::vector<Link>& links) const {
  if (std::optional<std::string> error = record.validate()) {
    throw DataError(storage->describe() + ": " + *error);
  }
  Node node;
  node.id = record.id;
  node.map_id = record.map_id;
  node.weight = record.weight;
  node.stamp = record.stamp;
  node.frame_id = record.frame_id;
  node.words = record.words;
  node.keypoints = record.keypoints;
  node.points = record.points;
  node.descriptors = record.descriptors;
  node.odometry_pose = record.odometry_pose;
  node.bad = record.bad;
  node.wm_order = record.wm_order;
  for (dictionary::WordId word : node.words) ++node.word_counts[word];
  for (const Link& link : links) node.links[link.to] = link;
  return node;
}

// Puts a node read from the storage into RAM; its words must be in the dictionary.
void Memory::Impl::loadIntoRam(Node node) {
  for (const auto& [word, count] : node.word_counts) {
    if (!dictionary.contains(word)) {
      throw DataError(storage->describe() + ": node " + std::to_string(node.id) +
                      " references word " + std::to_string(word) + " which is not stored");
    }
    dictionary.addReference(word, node.id, count);
  }
  insertNode(std::move(node));
}

// Notes section 1: reopening a map is a new session; the stored WM and STM come back to WM.
void Memory::Impl::resume() {
  resumed = true;
  next_id = storage->maxNodeId() + 1;
  dictionary.reserveIdsUpTo(storage->maxWordId());
  stored_nodes = static_cast<std::size_t>(storage->nodeCount());
  MapId last_map = -1;  // of the nodes in RAM; nextMapId() adds the stored sessions

  std::vector<NodeId> ids = storage->nodesIn(storage::MemoryLocation::kWorking);
  const std::size_t working_count = ids.size();
  for (NodeId id : storage->nodesIn(storage::MemoryLocation::kShortTerm)) ids.push_back(id);
  std::vector<storage::NodeRecord> records;
  records.reserve(ids.size());
  std::set<dictionary::WordId> word_ids;
  for (NodeId id : ids) {
    std::optional<storage::NodeRecord> record = storage->loadNode(id);
    if (!record) {
      throw DataError(storage->describe() + ": node " + std::to_string(id) +
                      " is listed but not stored");
    }
    word_ids.insert(record->words.begin(), record->words.end());
    last_map = std::max(last_map, record->map_id);
    records.push_back(std::move(*record));
  }
  // The dictionary as it was: the words of the nodes in RAM, in id order.
  const std::vector<storage::WordRecord> words =
      storage->loadWords(std::vector<dictionary::WordId>(word_ids.begin(), word_ids.end()));
  std::vector<dictionary::WordId> found_ids;
  found_ids.reserve(words.size());
  for (const storage::WordRecord& word : words) found_ids.push_back(word.id);
  dictionary.restore(found_ids, stackDescriptors(words));

  for (std::size_t i = 0; i < records.size(); ++i) {
    const NodeId id = records[i].id;
    loadIntoRam(nodeFromRecord(records[i], storage->loadLinks(id)));
    if (i < working_count) {
      working.push_back(id);
      next_wm_order = std::max(next_wm_order, records[i].wm_order + 1);
    }
  }
  for (std::size_t i = working_count; i < records.size(); ++i) enterWorkingMemory(records[i].id);
  if (std::optional<storage::ResumeState> state = storage->resumeState()) {
    last_loop_closure_id = state->last_loop_closure_id;
  }
  map_id = nextMapId(last_map + 1);
  startSession();
}

// Leaves RAM: the storage keeps the node; its words lose its references and those left with
// none leave the dictionary index. Links of RAM nodes to it stay (they point into LTM).
void Memory::Impl::evict(NodeId id) {
  if (journal.new_nodes.count(id)) {
    recordNewNode(id, storage::MemoryLocation::kLongTerm);
  } else {
    const Node& node = nodes.at(id);
    journal.batch.node_updates.push_back(
        {id, node.weight, storage::MemoryLocation::kLongTerm, node.wm_order});
    journal.dirty.erase(id);
  }
  const Node& node = nodes.at(id);
  releaseWords(node);
  for (const auto& [other, link] : node.links) {
    if (nodes.count(other)) changed.insert(other);
  }
  working.erase(std::remove(working.begin(), working.end(), id), working.end());
  node_by_id[static_cast<std::size_t>(id)] = nullptr;
  adjacency_by_id[static_cast<std::size_t>(id)].clear();
  nodes.erase(id);
  changed.insert(id);
}

// Notes section 2: lowest weight, then oldest entry in WM, then smallest id, among the WM nodes
// that are not protected.
std::vector<NodeId> Memory::Impl::transferCandidates(std::size_t count) const {
  std::set<NodeId> protected_nodes = immunized;
  for (NodeId id : short_term) {
    for (const auto& [other, link] : nodes.at(id).links) protected_nodes.insert(other);
  }
  if (last_loop_closure_id != kInvalidNodeId) {
    protected_nodes.insert(last_loop_closure_id);
    if (locationOf(last_loop_closure_id) == storage::MemoryLocation::kWorking) {
      // The place the robot came back to and what it saw since (newer ids; a node retrieved
      // meanwhile is not "since"): kept while that part of WM is small, so that the next loop
      // closures of a revisit find their neighbourhood in WM.
      std::vector<NodeId> newer;
      for (NodeId id : working) {
        if (id > last_loop_closure_id) newer.push_back(id);
      }
      if (static_cast<double>(newer.size()) <
          options.recent_wm_ratio * static_cast<double>(working.size())) {
        protected_nodes.insert(newer.begin(), newer.end());
      }
    }
  }
  std::map<MapId, std::size_t> per_session;
  for (NodeId id : working) ++per_session[nodes.at(id).map_id];

  // `working` is by entry time, so a stable sort by weight gives the whole order.
  std::vector<const Node*> ordered;
  ordered.reserve(working.size());
  for (NodeId id : working) {
    if (!protected_nodes.count(id)) ordered.push_back(&nodes.at(id));
  }
  std::stable_sort(ordered.begin(), ordered.end(),
                   [](const Node* a, const Node* b) { return a->weight < b->weight; });
  std::vector<NodeId> chosen;
  for (const Node* node : ordered) {
    if (chosen.size() >= count) break;
    std::size_t& left = per_session[node->map_id];
    if (options.keep_one_node_per_session && left <= 1) continue;
    --left;
    chosen.push_back(node->id);
  }
  return chosen;
}

std::string_view toString(TransferPolicy policy) {
  switch (policy) {
    case TransferPolicy::kPaper: return "paper";
    case TransferPolicy::kTimeBudget: return "time_budget";
  }
  return "unknown";
}

std::vector<NodeId> Memory::transfer(double frame_time_ms) {
  return transfer(FrameCost{frame_time_ms, 0.0});
}

std::vector<NodeId> Memory::transfer(const FrameCost& cost) {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::transfer");
  std::size_t count = 0;
  const double time_limit = memory.options.time_limit_ms;
  if (time_limit > 0.0 && cost.total_ms > time_limit) {
    count = static_cast<std::size_t>(memory.added_this_frame + memory.retrieved_this_frame + 1);
  }
  if (time_limit > 0.0 && memory.options.transfer_policy == TransferPolicy::kTimeBudget) {
    if (!memory.transfer_budget) memory.transfer_budget.emplace(time_limit);
    // The WM the frame's likelihood and posterior ran on: before this frame's retrievals.
    const std::size_t retrieved = static_cast<std::size_t>(memory.retrieved_this_frame);
    const std::size_t scored =
        memory.working.size() > retrieved ? memory.working.size() - retrieved : 0;
    memory.transfer_budget->record(cost, scored);
    // The budget is the WM the next frame's stages may run on, and the next frame's node from
    // STM enters WM before them: one node less now. The nodes this frame added or retrieved,
    // and a tenth of the rest of the excess (the cost model's own time constant): a budget
    // that dips for a few frames (one slow retrieval) costs WM a few nodes, not all it holds,
    // and one that stays is reached in tens of frames.
    if (const std::optional<std::size_t> budget = memory.transfer_budget->budget();
        budget && memory.working.size() + 1 > *budget) {
      const std::size_t excess = memory.working.size() + 1 - *budget;
      const auto arrived =
          static_cast<std::size_t>(memory.added_this_frame + memory.retrieved_this_frame);
      const std::size_t rest = excess > arrived ? excess - arrived : 0;
      const std::size_t frames = TransferBudget::kConvergenceFrames;
      count = std::max(count, std::min(excess, arrived + (rest + frames - 1) / frames));
    }
  }
  const auto budget = static_cast<std::size_t>(memory.options.working_memory_budget);
  if (budget > 0 && memory.working.size() > budget) {
    count = std::max(count, memory.working.size() - budget);
  }
  if (count == 0) return {};
  const std::vector<NodeId> chosen = memory.transferCandidates(count);
  for (NodeId id : chosen) memory.evict(id);
  return chosen;
}

// The other ends of a node's links: from RAM, or read from the storage for an LTM node.
std::vector<NodeId> Memory::Impl::linkedNodes(NodeId id) const {
  std::vector<NodeId> others;
  if (nodes.count(id)) {
    for (const auto& [other, loop_closure] : adjacency_by_id[static_cast<std::size_t>(id)]) {
      others.push_back(other);
    }
  } else {
    for (const Link& link : storage->loadLinks(id)) others.push_back(link.to);
  }
  return others;
}

// A node on its way back from LTM, read completely before anything in RAM changes.
struct Memory::Impl::Returning {
  storage::NodeRecord record;
  std::vector<Link> links;
  std::vector<storage::WordRecord> words;  // its words that are not in the dictionary
};

RetrievalResult Memory::retrieve(NodeId hypothesis) {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::retrieve");
  RetrievalResult result;
  if (hypothesis == kInvalidNodeId || !memory.nodes.count(hypothesis)) return result;
  // Every node in RAM and nothing ever transferred: the walk could neither find an LTM node nor
  // protect one from a transfer, and in a loop-dense map it visits thousands of nodes.
  const bool transfers =
      memory.options.time_limit_ms > 0.0 || memory.options.working_memory_budget > 0;
  if (!transfers && memory.stored_nodes == memory.nodes.size()) return result;
  const std::vector<NodeId> found =
      memory.guarded([&] { return memory.searchLongTermMemory(hypothesis); });
  const std::vector<Impl::Returning> returning =
      memory.guarded([&] { return memory.readReturning(found); });
  for (const Impl::Returning& node : returning) {
    memory.bringBack(node, result);
    result.retrieved.push_back(node.record.id);
  }
  memory.retrieved_this_frame += static_cast<int>(result.retrieved.size());
  return result;
}

// Breadth-first from the hypothesis, nearest first and most recent first at equal depth; the
// WM nodes walked through are immunized. Returns the LTM nodes to bring back.
std::vector<NodeId> Memory::Impl::searchLongTermMemory(NodeId hypothesis) {
  immunized.insert(hypothesis);
  const auto limit = static_cast<std::size_t>(options.max_retrieved);
  std::vector<NodeId> found;
  std::set<NodeId> visited{hypothesis};
  std::vector<NodeId> frontier{hypothesis};
  for (int depth = 1;
       depth <= options.retrieval_max_depth && !frontier.empty() && found.size() < limit; ++depth) {
    std::vector<NodeId> next;
    for (NodeId node : frontier) {
      for (NodeId other : linkedNodes(node)) {
        if (visited.insert(other).second) next.push_back(other);
      }
    }
    std::sort(next.rbegin(), next.rend());  // Most recent first at equal depth.
    for (NodeId node : next) {
      if (nodes.count(node)) {
        if (locationOf(node) == storage::MemoryLocation::kWorking) immunized.insert(node);
      } else if (found.size() < limit) {
        found.push_back(node);
      }
    }
    frontier = std::move(next);
  }
  return found;
}

std::vector<Memory::Impl::Returning> Memory::Impl::readReturning(
    const std::vector<NodeId>& ids) const {
  std::vector<Returning> returning;
  for (NodeId id : ids) {
    std::optional<storage::NodeRecord> record = storage->loadNode(id);
    if (!record) {
      throw DataError(storage->describe() + ": node " + std::to_string(id) +
                      " is linked but not stored");
    }
    std::set<dictionary::WordId> missing;
    for (dictionary::WordId word : record->words) {
      if (!dictionary.contains(word)) missing.insert(word);
    }
    Returning node;
    node.words =
        storage->loadWords(std::vector<dictionary::WordId>(missing.begin(), missing.end()));
    if (node.words.size() != missing.size()) {
      throw DataError(storage->describe() + ": node " + std::to_string(id) +
                      " references words that are not stored");
    }
    node.links = storage->loadLinks(id);
    node.record = std::move(*record);
    returning.push_back(std::move(node));
  }
  return returning;
}

// Words that left the dictionary come back; one the place now shares with an active word
// merges into it (notes section 2), and the node's stored features follow.
void Memory::Impl::bringBack(const Returning& returning, RetrievalResult& result) {
  storage::NodeRecord record = returning.record;
  // A word shared with a node brought back just before is active again by now.
  std::vector<storage::WordRecord> words;
  for (const storage::WordRecord& word : returning.words) {
    if (!dictionary.contains(word.id)) words.push_back(word);
  }
  std::vector<dictionary::WordId> word_ids;
  for (const storage::WordRecord& word : words) word_ids.push_back(word.id);
  const std::vector<dictionary::WordId> now =
      dictionary.reactivate(word_ids, stackDescriptors(words));
  std::map<dictionary::WordId, dictionary::WordId> merged;
  for (std::size_t i = 0; i < now.size(); ++i) {
    if (now[i] != word_ids[i]) merged.emplace(word_ids[i], now[i]);
  }
  result.words_reactivated += word_ids.size() - merged.size();
  result.words_merged += merged.size();
  if (!merged.empty()) {
    for (dictionary::WordId& word : record.words) {
      const auto into = merged.find(word);
      if (into != merged.end()) word = into->second;
    }
    journal.batch.word_updates.push_back({record.id, record.words});
  }
  Node node = nodeFromRecord(record, returning.links);
  for (const auto& [other, link] : node.links) {
    if (nodes.count(other)) changed.insert(other);
  }
  const NodeId id = node.id;
  loadIntoRam(std::move(node));
  enterWorkingMemory(id);
  immunized.insert(id);
}

void Memory::commitFrame(const std::optional<storage::FrameStatistics>& statistics) {
  Impl& memory = *impl_;
  memory.requireHealthy("Memory::commitFrame");
  FrameJournal& journal = memory.journal;
  for (NodeId id : std::vector<NodeId>(journal.new_nodes.begin(), journal.new_nodes.end())) {
    memory.recordNewNode(id, memory.locationOf(id));
  }
  for (NodeId id : journal.dirty) {
    const auto found = memory.nodes.find(id);
    if (found == memory.nodes.end()) continue;
    journal.batch.node_updates.push_back(
        {id, found->second.weight, memory.locationOf(id), found->second.wm_order});
  }
  journal.dirty.clear();
  journal.batch.statistics = statistics;
  // A session is written with its first node, so a map opened and closed without a frame
  // leaves no empty session behind. Its first batch also clears the resume state of the
  // previous session: after a crash, the next process must not resume from an older close.
  const bool write_session = journal.start_session && memory.session_has_nodes;
  if (write_session) {
    journal.batch.new_session = storage::SessionRecord{memory.map_id, wallClockSeconds()};
    if (!journal.batch.resume_state) journal.batch.resume_state = storage::ResumeState{};
  }
  if (!journal.batch.empty()) memory.guarded([&] { memory.storage->write(journal.batch); });
  const bool session_pending = journal.start_session && !write_session;
  journal = FrameJournal{};
  journal.start_session = session_pending;
  memory.immunized.clear();
  memory.added_this_frame = 0;
  memory.retrieved_this_frame = 0;
}

void Memory::close(const storage::ResumeState& state) {
  if (impl_->failure) return;  // Nothing more can be written consistently.
  impl_->journal.batch.resume_state = state;
  commitFrame();
  impl_->guarded([&] { impl_->storage->flush(); });
}

void Memory::flushStorage() {
  impl_->requireHealthy("Memory::flushStorage");
  impl_->guarded([&] { impl_->storage->flush(); });
}

const std::optional<std::string>& Memory::failure() const {
  return impl_->failure;
}

}  // namespace engram::memory
