// Long-term memory (LTM): the pluggable storage behind engram::memory::Memory (algorithm notes
// sections 2 and 7). Every node is written when it is created and kept up to date; RAM (WM and
// STM) is a cache of the nodes that are candidates, so a node transferred to LTM only leaves RAM.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "engram/core/ids.hpp"
#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/export.hpp"

namespace engram::storage {

/// Identifies a visual word (the same type as engram::dictionary::WordId).
using WordId = std::int64_t;

/// Where a node lives.
enum class MemoryLocation : int {
  kLongTerm = 0,   ///< Only in the storage.
  kWorking = 1,    ///< In RAM, a loop-closure candidate.
  kShortTerm = 2,  ///< In RAM, too recent to be a candidate.
};

/// Everything needed to bring a node back into RAM (notes section 7), without its links and
/// its sensor data, which are loaded separately.
struct ENGRAM_EXPORT NodeRecord {
  NodeId id = kInvalidNodeId;
  MapId map_id = 0;
  int weight = 0;
  double stamp = 0.0;
  std::int64_t frame_id = 0;
  std::string label;
  std::optional<Transform> odometry_pose;  ///< T_odom_robot when the frame had odometry.
  bool bad = false;                        ///< Too few words for loop-closure detection.
  MemoryLocation location = MemoryLocation::kShortTerm;
  /// Time of entry in WM (a counter increasing with each entry), 0 when never in WM.
  std::int64_t wm_order = 0;
  /// Per-node features, parallel: the word of each keypoint, the keypoint, its 3D point in
  /// the robot frame (`points` empty without depth) and its own descriptor (one row each,
  /// CV_8UC1 or CV_32FC1; may be empty).
  std::vector<WordId> words;
  std::vector<cv::KeyPoint> keypoints;
  std::vector<Eigen::Vector3f> points;
  cv::Mat descriptors;

  /// Empty when the record is consistent (id > 0, parallel features, known location).
  std::optional<std::string> validate() const;
};

/// A visual word as kept in LTM.
struct ENGRAM_EXPORT WordRecord {
  WordId id = 0;
  cv::Mat descriptor;  ///< One row, CV_8UC1 or CV_32FC1.
};

/// A change of a stored node's mutable state: weight, memory location, WM entry time.
struct NodeStateUpdate {
  NodeId id = kInvalidNodeId;
  int weight = 0;
  MemoryLocation location = MemoryLocation::kWorking;
  std::int64_t wm_order = 0;
};

/// A node's word ids rewritten (a word merged into another when it came back from LTM).
struct NodeWordsUpdate {
  NodeId id = kInvalidNodeId;
  std::vector<WordId> words;  ///< Parallel to the node's keypoints.
};

/// One mapping session.
struct SessionRecord {
  MapId map_id = 0;
  double started_at = 0.0;  ///< Wall-clock time (seconds since the Unix epoch) of its start.
};

/// What one frame did, for reports drawn from a database alone (notes section 7). The stage
/// times are the frame's ProcessResult::times (every stage of kStages, schema version 5 for
/// odometry_refinement_ms, optimization_ms, proximity_ms and storage_ms, 0 in older rows;
/// verification_ms is version 3), except two: total_ms is the frame's time up to its own
/// write, and storage_ms the write of the frame before it (see StageTimes::storage_ms).
struct FrameStatistics : StageTimes {
  std::int64_t frame_index = 0;  ///< 1-based over the whole database (all sessions).
  std::int64_t frame_id = 0;     ///< SensorData::id.
  double stamp = 0.0;
  NodeId node_id = kInvalidNodeId;
  MapId map_id = 0;
  NodeId hypothesis_id = kInvalidNodeId;
  double hypothesis_value = 0.0;
  NodeId loop_closure_id = kInvalidNodeId;
  /// The loop-closure candidate not added: its geometric verification failed, the local map
  /// rejected it, or it waits for a consensus (schema version 3; 0 in older rows).
  NodeId rejected_loop_closure_id = kInvalidNodeId;
  bool rehearsal_merged = false;
  std::int64_t wm_size = 0;
  std::int64_t stm_size = 0;
  std::int64_t ltm_size = 0;
  std::int64_t dictionary_size = 0;
  std::int64_t words = 0;
  std::int64_t retrieved = 0;
  std::int64_t transferred = 0;
  /// Nodes in RAM (WM and STM) connected to the frame's node through links: the local map
  /// (schema version 4; 0 in older rows).
  std::int64_t local_map_size = 0;
  /// The time limit T in force for the frame, ms, 0 when none (schema version 4).
  double time_limit_ms = 0.0;
};

/// The state a Memory needs to resume where it stopped, written when it closes.
struct ResumeState {
  /// Bayes filter posterior over the WM (the virtual place under -1).
  std::map<NodeId, double> posterior;
  /// The older node of the last accepted loop closure (kInvalidNodeId when none).
  NodeId last_loop_closure_id = kInvalidNodeId;
  double previous_hypothesis_value = 0.0;
};

/// Everything one frame changes in LTM: written atomically by Storage::write (one transaction).
struct FrameBatch {
  struct NewNode {
    NodeRecord record;
    std::optional<SensorData> sensor_data;  ///< Images, depth, camera, scan of the node.
  };
  std::optional<SessionRecord> new_session;
  std::vector<WordRecord> new_words;
  std::vector<NewNode> new_nodes;
  /// Loop closures retracted (a session join undone), as (from, to) of a stored link of a
  /// loop-closure kind; removed before `new_links` are added.
  std::vector<std::pair<NodeId, NodeId>> removed_links;
  std::vector<Link> new_links;  ///< Stored once per pair; both ends must exist after the batch.
  std::vector<NodeStateUpdate> node_updates;
  std::vector<NodeWordsUpdate> word_updates;
  std::optional<FrameStatistics> statistics;
  std::optional<ResumeState> resume_state;  ///< Replaces the stored one.

  bool empty() const;
};

/// The long-term memory. Implementations: SqliteStorage (one database file, the default) and
/// InMemoryStorage (tests, and maps that need not survive the process). A storage that is
/// empty when opened starts a new map; otherwise Memory resumes from it.
///
/// Errors: IoError (naming the file) when the medium fails, LogicError when writing a
/// read-only storage or when a batch breaks the rules below; a failed write changes nothing
/// (AsyncStorage reports a background failure at the next call and drops the batches queued
/// behind it, see async_storage.hpp).
class ENGRAM_EXPORT Storage {
 public:
  virtual ~Storage();

  /// Applies the batch atomically. Rules (checked, the same for every backend): new nodes,
  /// words, sessions and statistics do not exist yet; new nodes are valid
  /// (NodeRecord::validate) with images of SensorData's types; words have one descriptor row
  /// of CV_8UC1 or CV_32FC1; removed links are stored loop closures; updated nodes and both
  /// ends of new links exist (in the store or in the batch); a pair of nodes has at most one
  /// link; a word update has one word per feature of its node.
  virtual void write(const FrameBatch& batch) = 0;
  /// Waits until every write() issued so far is applied (a no-op for synchronous storages).
  virtual void flush() {}

  /// The node, or std::nullopt when unknown.
  virtual std::optional<NodeRecord> loadNode(NodeId id) const = 0;
  /// The node's sensor data (id, stamp, image, depth, camera, scan, ground truth), or
  /// std::nullopt when the node is unknown or was stored without it.
  virtual std::optional<SensorData> loadSensorData(NodeId id) const = 0;
  /// Every link of the node, oriented from it (link.from == id), ordered by the other node.
  virtual std::vector<Link> loadLinks(NodeId id) const = 0;
  /// The words among `ids` that exist, in the order of `ids`.
  virtual std::vector<WordRecord> loadWords(const std::vector<WordId>& ids) const = 0;

  /// Nodes in `location`, by WM entry time for kWorking, by id otherwise.
  virtual std::vector<NodeId> nodesIn(MemoryLocation location) const = 0;
  virtual std::int64_t nodeCount() const = 0;
  virtual std::int64_t wordCount() const = 0;
  /// The largest node / word id ever stored (0 when none): ids are never reused.
  virtual NodeId maxNodeId() const = 0;
  virtual WordId maxWordId() const = 0;
  virtual std::vector<SessionRecord> sessions() const = 0;
  /// Frame statistics, by frame_index.
  virtual std::vector<FrameStatistics> statistics() const = 0;
  virtual std::optional<ResumeState> resumeState() const = 0;

  /// True when write() is refused.
  virtual bool readOnly() const { return false; }
  /// What backs the storage, e.g. a database path or "memory", for messages.
  virtual std::string describe() const = 0;
};

/// A storage that lives in RAM only and ends with the object.
class ENGRAM_EXPORT InMemoryStorage final : public Storage {
 public:
  InMemoryStorage();
  ~InMemoryStorage() override;

  void write(const FrameBatch& batch) override;
  std::optional<NodeRecord> loadNode(NodeId id) const override;
  std::optional<SensorData> loadSensorData(NodeId id) const override;
  std::vector<Link> loadLinks(NodeId id) const override;
  std::vector<WordRecord> loadWords(const std::vector<WordId>& ids) const override;
  std::vector<NodeId> nodesIn(MemoryLocation location) const override;
  std::int64_t nodeCount() const override;
  std::int64_t wordCount() const override;
  NodeId maxNodeId() const override;
  WordId maxWordId() const override;
  std::vector<SessionRecord> sessions() const override;
  std::vector<FrameStatistics> statistics() const override;
  std::optional<ResumeState> resumeState() const override;
  std::string describe() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::storage
