// The memory of the map: short-term memory (STM) and working memory (WM) of nodes in RAM, their
// visual words and links, rehearsal and weights, and the long-term memory (LTM) behind them:
// transfer, retrieval and persistence (algorithm notes sections 1, 2 and 7).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engram/core/ids.hpp"
#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/export.hpp"
#include "engram/features/feature_extractor.hpp"
#include "engram/storage/storage.hpp"

namespace engram::memory {

/// How many WM nodes move to LTM when T is set (MemoryOptions::time_limit_ms).
enum class TransferPolicy {
  /// The paper's rule: after a frame over T, (nodes added or retrieved this frame) + 1. It
  /// cannot catch up when most frames retrieve, nor when WM's cost grows per node.
  kPaper,
  /// After every frame, WM down to the size that fits T by the frames measured so far: their
  /// time as a fixed part, planned at its 95th percentile, plus a cost per WM node of the
  /// likelihood and the posterior; at least the paper's count after a frame over T. The
  /// paper's rule until 20 frames are measured, and while the fixed part alone reaches T.
  kTimeBudget,
};

ENGRAM_EXPORT std::string_view toString(TransferPolicy policy);

/// What a frame cost, for the transfer (Memory::transfer).
struct FrameCost {
  double total_ms = 0.0;  ///< The frame up to the transfer.
  /// Of it, the stages whose cost is proportional to the WM size: the likelihood and the
  /// posterior over WM (0: not measured).
  double wm_scaling_ms = 0.0;
};

struct ENGRAM_EXPORT MemoryOptions {
  /// S: nodes kept in short-term memory, never loop-closure candidates (> 0; default 10, the
  /// paper's).
  int stm_size = 10;
  /// Y: rehearsal similarity threshold, [0, 1] (default 0.45, the paper's). A value above 1
  /// disables rehearsal.
  double rehearsal_similarity = 0.45;
  /// The robot "has not moved" between two nodes when every |dx|, |dy|, |dz| <= this (m) ...
  double rehearsal_max_translation = 0.1;
  /// ... and every |droll|, |dpitch|, |dyaw| <= this (rad); defaults 0.1 and 0.1 (notes 2).
  double rehearsal_max_rotation = 0.1;
  /// A node with fewer valid words than this fraction of the expected count (the feature cap)
  /// is "bad" and not used for loop-closure detection, [0, 1] (default 0.25, the lower end
  /// of the notes' 0.25-0.5).
  double bad_signature_ratio = 0.25;

  /// T: after a frame whose processing took longer than this (ms), nodes move from WM to LTM
  /// (>= 0; default 0 = off, as the reference implementation; the paper's experiments use 700).
  double time_limit_ms = 0.0;
  /// How many nodes move to LTM under T (default kPaper, the paper's rule; kTimeBudget holds
  /// the 2520-frame stream closer to T but on the demo's scaled T took WM to 197 nodes,
  /// where false loop closures get through: not the default until that is understood).
  TransferPolicy transfer_policy = TransferPolicy::kPaper;
  /// After any frame, nodes move from WM to LTM until WM holds at most this many (>= 0;
  /// default 0 = no budget).
  int working_memory_budget = 0;
  /// Retrieval: at most this many LTM nodes come back to WM per frame (>= 0; default 2, the
  /// reference's; 0 = no retrieval) ...
  int max_retrieved = 2;
  /// ... found breadth-first around the highest hypothesis up to this graph depth (>= 1;
  /// default 17, notes section 2).
  int retrieval_max_depth = 17;
  /// While the WM nodes newer than the last loop-closure node (larger ids) are fewer than this
  /// fraction of WM, they are not transferred, [0, 1] (default 0.2, notes section 2).
  double recent_wm_ratio = 0.2;
  /// Never transfer the last WM node of a session, so that an old session always has a place
  /// through which it can be recognised and retrieved (default true; the paper's proposal in
  /// its discussion, not done by the reference).
  bool keep_one_node_per_session = true;

  std::optional<std::string> validate() const;
};

/// A node (place) of the map. Class invariant: `words`, `keypoints` (and `points` when not
/// empty) are parallel; `word_counts` counts `words`; `links` are keyed by the other node.
struct Node {
  NodeId id = kInvalidNodeId;
  MapId map_id = 0;
  int weight = 0;
  double stamp = 0.0;
  std::int64_t frame_id = 0;  ///< SensorData::id of the frame that created the node.
  std::vector<dictionary::WordId> words;
  std::vector<cv::KeyPoint> keypoints;
  std::vector<Eigen::Vector3f> points;  ///< Robot frame; empty without depth.
  std::map<dictionary::WordId, int> word_counts;
  std::optional<Transform> odometry_pose;  ///< T_odom_robot when the frame had odometry.
  std::map<NodeId, Link> links;            ///< Links from this node (link.from == id), to
                                           ///< nodes in RAM or in LTM.
  bool bad = false;                        ///< Too few words for loop-closure detection.
  cv::Mat descriptors;                     ///< One row per keypoint (its own descriptor).
  std::int64_t wm_order = 0;               ///< Time of entry in WM (0 while in STM).

  int wordCount() const { return static_cast<int>(words.size()); }
};

/// What Memory::update() did with a frame.
struct UpdateResult {
  /// The node that stands for the frame: the new node, or the node it was merged into.
  NodeId node_id = kInvalidNodeId;
  /// Rehearsal merged the frame into the previous node (the frame made no node).
  bool merged = false;
  /// Similarity with the previous node (0 when there was none).
  double rehearsal_similarity = 0.0;
  /// The frame started a new mapping session (odometry reset).
  bool new_session = false;
  /// Nodes moved from STM to WM by this update.
  std::vector<NodeId> moved_to_working_memory;
};

/// What Memory::retrieve() did.
struct RetrievalResult {
  std::vector<NodeId> retrieved;      ///< Nodes brought back from LTM to WM, in order of retrieval.
  std::size_t words_reactivated = 0;  ///< Returning words put back into the dictionary ...
  std::size_t words_merged = 0;       ///< ... and those merged into an active word instead.
};

/// STM, WM and LTM. Nodes enter STM; when STM holds more than S nodes its oldest moves to WM;
/// transfer() moves WM nodes to LTM and retrieve() brings them back. Every node is written to
/// the storage by the commitFrame() after its creation and kept up to date there, so the
/// storage always holds the whole map. Owns the visual dictionary. Not thread-safe.
class ENGRAM_EXPORT Memory {
 public:
  /// `expected_words` is the number of words a good image gives (the feature cap), the base
  /// of the bad-signature rule. `ltm` is the long-term memory (not owned; it must outlive the
  /// Memory); without one an InMemoryStorage is used. When `ltm` already holds a map, the
  /// memory resumes it (notes section 1): a new session (map id above every stored one), the
  /// stored WM and STM back in WM (STM flushed), the dictionary as it was (the words of
  /// those nodes), weights, and the last loop-closure node of the resume state.
  /// Throws InvalidOptionsError for invalid options and DataError when the stored map is
  /// inconsistent (e.g. a node referencing a word that is not stored).
  Memory(const MemoryOptions& options, const dictionary::DictionaryOptions& dictionary_options,
         int expected_words, storage::Storage* ltm = nullptr);
  ~Memory();
  Memory(const Memory&) = delete;
  Memory& operator=(const Memory&) = delete;

  /// Adds the frame as a new node in STM: quantises its descriptors, links it to the previous
  /// node of the session (odometry increment, or identity without odometry), then rehearsal
  /// with the previous node: when similarity >= Y and the robot has not moved (or there is no
  /// odometry) the new node is merged into the previous one, whose weight becomes
  /// w_old + w_new + 1; when it moved the new node stays and takes that weight (the previous
  /// node's becomes 0). Finally moves STM overflow to WM.
  UpdateResult update(const SensorData& data, const features::ImageFeatures& features);

  /// Adds a loop-closure link between `newer` and `older` (T_newer_older in `link`) and moves
  /// the weight: w_newer += w_older, w_older = 0. Preconditions (checked): both nodes in
  /// memory, distinct and not linked yet.
  void addLoopClosure(const Link& link);
  /// Retracts the loop closure between `a` and `b` (both in RAM; checked), e.g. a session join
  /// that a larger consensus contradicts; the storage removes it with the frame's batch. The
  /// weights it moved stay where they are.
  void removeLoopClosure(NodeId a, NodeId b);
  /// Replaces the transform (T_from_to) and information of the neighbour link `from` -> `to`
  /// that this frame's update() made by a measured one, e.g. the registration of the two nodes'
  /// scans; the nodes keep the odometry poses they were given. Preconditions (checked): both
  /// nodes in RAM, linked by a neighbour link from `from` to `to` that is not written yet,
  /// `information` finite.
  void refineNeighborLink(NodeId from, NodeId to, const Transform& transform,
                          const Matrix6d& information);

  /// Retrieval (notes section 2): walks the graph breadth-first from `hypothesis` (a WM node)
  /// up to retrieval_max_depth, nearest first and most recent first at equal depth, and
  /// brings the first max_retrieved LTM nodes found back to WM with their words. The WM nodes
  /// it walks through are immunized against this frame's transfer. No-op for kInvalidNodeId.
  RetrievalResult retrieve(NodeId hypothesis);

  /// Transfer to LTM (notes section 2), after the frame: when `frame_time_ms` exceeded T,
  /// (nodes added or retrieved this frame) + 1 nodes; when WM exceeds its budget, at least
  /// the excess. Chosen by lowest weight, then oldest entry in WM, then smallest id, among the
  /// WM nodes not protected: immunized this frame, linked to an STM node, the last
  /// loop-closure node, the nodes newer than it while they are under recent_wm_ratio of WM,
  /// and (option) the last WM node of a session. Returns the transferred nodes in order.
  /// Under TransferPolicy::kTimeBudget also down to the WM size that fits T (see there).
  std::vector<NodeId> transfer(const FrameCost& cost);
  /// transfer({frame_time_ms, 0}): without a WM cost measured, the paper's count.
  std::vector<NodeId> transfer(double frame_time_ms);

  /// Writes what changed since the last commit (new nodes with their sensor data and words,
  /// links, weights, memory locations, `statistics`) to the storage in one batch, and starts
  /// the next frame (clears this frame's immunizations and counts).
  void commitFrame(const std::optional<storage::FrameStatistics>& statistics = std::nullopt);
  /// Commits, then writes `state` (what the caller needs to resume) and flushes the storage.
  /// Does nothing once failure() is set.
  void close(const storage::ResumeState& state);
  /// Waits until every write issued so far reached the storage (AsyncStorage writes in the
  /// background), so that reads of the storage itself see the whole map; a failed write sets
  /// failure() and throws. Throws LogicError once failure() is set.
  void flushStorage();
  /// Set (with the error message) once a read or write of the storage failed. RAM is then
  /// ahead of the storage, which still holds a consistent map up to the last frame it wrote;
  /// every later update(), retrieve(), transfer() or commitFrame() throws LogicError rather
  /// than write a map with holes. Reopen the storage to go on from what it holds.
  const std::optional<std::string>& failure() const;

  /// Starts a new mapping session now: next map id, STM flushed into WM (as an odometry
  /// reset does). No-op while the current session has no node yet.
  void startNewSession();
  /// True when the memory resumed a stored map at construction.
  bool resumed() const;
  /// Nodes stored in LTM only (not in RAM).
  std::size_t longTermMemorySize() const;
  /// The older node of the last accepted loop closure (kInvalidNodeId when none).
  NodeId lastLoopClosureId() const;
  const storage::Storage& storage() const;

  /// The node, or nullptr when it is not in RAM.
  const Node* node(NodeId id) const;
  /// Ids in STM, oldest first.
  const std::vector<NodeId>& shortTermMemory() const;
  /// Ids in WM, by time of entry (oldest first).
  /// Valid until the next change of the memory.
  const std::vector<NodeId>& workingMemory() const;
  bool inWorkingMemory(NodeId id) const;
  /// Nodes in RAM (WM and STM).
  std::size_t size() const;
  /// The newest node, kInvalidNodeId when memory is empty.
  NodeId lastNodeId() const;
  MapId currentMapId() const;

  /// Neighbourhood of `id` for the Bayes filter: node -> depth through neighbour links, up to
  /// `max_depth`; loop-closure links join nodes at the same depth (notes section 4).
  /// (node, depth) pairs sorted by node id; empty when `id` is not in RAM. Past `full_depth`,
  /// the walk stops after the first depth at which it has reached `max_nodes` nodes (the
  /// filter's column bound).
  std::vector<std::pair<NodeId, int>> neighborhood(
      NodeId id, int max_depth, int full_depth = std::numeric_limits<int>::max(),
      std::size_t max_nodes = std::numeric_limits<std::size_t>::max()) const;

  /// Nodes whose links or memory state changed since the last call (and clears the set).
  std::set<NodeId> takeChangedNodes();

  /// Rehearsal similarity of two word lists: sum over w of min(c_a(w), c_b(w)) /
  /// max(|a|, |b|); 0 when both are empty.
  static double similarity(const std::map<dictionary::WordId, int>& a, int a_count,
                           const std::map<dictionary::WordId, int>& b, int b_count);

  const dictionary::VisualDictionary& dictionary() const;
  const MemoryOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::memory
