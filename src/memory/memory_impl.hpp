// Memory::Impl, shared by memory.cpp (STM, WM, rehearsal, neighbourhoods) and
// long_term_memory.cpp (transfer, retrieval, persistence). Private to the memory module.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "engram/memory/memory.hpp"
#include "engram/storage/storage.hpp"
#include "transfer_budget.hpp"

namespace engram::memory {

/// What changed since the last commitFrame(): the content of the next storage batch.
struct FrameJournal {
  std::set<NodeId> new_nodes;                    // created, not written yet (still in RAM)
  std::map<NodeId, SensorData> sensor_data;      // of the new nodes (images shared, not copied)
  std::set<dictionary::WordId> unsaved_words;    // created by quantize(), not written yet
  std::set<NodeId> dirty;                        // weight / location / WM entry changed
  storage::FrameBatch batch;                     // records already final (transferred nodes, ...)
  bool start_session = false;
};

struct Memory::Impl {
  Impl(const MemoryOptions& memory_options, const dictionary::DictionaryOptions& dictionary_options,
       int expected, storage::Storage* ltm);

  MemoryOptions options;
  dictionary::VisualDictionary dictionary;
  int expected_words;
  std::unique_ptr<storage::Storage> owned_storage;  // when none was given
  storage::Storage* storage;
  std::map<NodeId, Node> nodes;               // every node in RAM (WM and STM)
  std::vector<const Node*> node_by_id;        // id -> &nodes[id] or nullptr: O(1) BFS lookups
  // id -> (other node, is a loop closure) for every link of a node in RAM: a flat copy of
  // Node::links so that the neighbourhood BFS does not walk trees of large Link values.
  std::vector<std::vector<std::pair<NodeId, bool>>> adjacency_by_id;
  std::vector<NodeId> short_term;             // oldest first
  std::vector<NodeId> working;                // by time of entry, oldest first
  std::set<NodeId> changed;
  // neighborhood()'s scratch: depth by node id (-1: not reached) and the nodes it reached.
  mutable std::vector<int> scratch_depths;
  mutable std::vector<NodeId> scratch_reached;
  NodeId next_id = 1;
  MapId map_id = 0;
  std::int64_t next_wm_order = 1;
  std::optional<Transform> last_odometry;     // of the previous frame, for reset detection
  NodeId last_loop_closure_id = kInvalidNodeId;
  std::size_t stored_nodes = 0;               // nodes in the storage or about to be written
  bool resumed = false;
  bool session_has_nodes = false;
  // Set when a storage read or write failed: RAM is then ahead of the storage, and the memory
  // refuses to go on rather than write a map with holes (see Memory::failed()).
  std::optional<std::string> failure;

  // This frame.
  FrameJournal journal;
  std::set<NodeId> immunized;
  int added_this_frame = 0;
  int retrieved_this_frame = 0;
  // TransferPolicy::kTimeBudget's model of the frame time (created with the first transfer).
  std::optional<TransferBudget> transfer_budget;

  // memory.cpp
  Node makeNode(const SensorData& data, const features::ImageFeatures& features);
  void insertNode(Node node);
  void link(const Link& link);
  void setAdjacent(NodeId node, NodeId other, bool loop_closure);
  void removeAdjacent(NodeId node, NodeId other);
  std::vector<dictionary::WordId> releaseWords(const Node& node);
  void removeNode(NodeId id);
  void enterWorkingMemory(NodeId id);
  void flushShortTermMemory(std::vector<NodeId>* moved);
  bool robotHasNotMoved(const Node& previous, const Node& current) const;
  bool rehearse(Node& previous, Node& current, UpdateResult& result);
  bool detectNewSession(const SensorData& data);
  void startSession();
  // One above every session of the storage and `at_least - 1` (a map id never reused).
  MapId nextMapId(MapId at_least) const;
  // LogicError naming `where` once a storage operation has failed.
  void requireHealthy(const char* where) const;
  // Runs a storage operation; a failure (any exception) marks the memory failed, then rethrows.
  template <typename Operation>
  auto guarded(Operation&& operation) -> decltype(operation()) {
    try {
      return operation();
    } catch (const std::exception& error) {
      failure = std::string(error.what());
      throw;
    }
  }

  // long_term_memory.cpp
  void resume();
  storage::NodeRecord recordOf(const Node& node, storage::MemoryLocation location) const;
  void recordNewNode(NodeId id, storage::MemoryLocation location);
  Node nodeFromRecord(const storage::NodeRecord& record, const std::vector<Link>& links) const;
  void loadIntoRam(Node node);
  void evict(NodeId id);
  std::vector<NodeId> transferCandidates(std::size_t count) const;
  std::vector<NodeId> linkedNodes(NodeId id) const;
  struct Returning;
  std::vector<NodeId> searchLongTermMemory(NodeId hypothesis);
  std::vector<Returning> readReturning(const std::vector<NodeId>& ids) const;
  void bringBack(const Returning& returning, RetrievalResult& result);
  storage::MemoryLocation locationOf(NodeId id) const;
};

}  // namespace engram::memory
