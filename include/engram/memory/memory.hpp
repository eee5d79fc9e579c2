// The memory of the map in RAM: short-term memory (STM) and working memory (WM) of nodes,
// their visual words and links, rehearsal and weights (algorithm notes sections 1 and 2).
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/types.hpp>

#include "engram/core/ids.hpp"
#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/export.hpp"
#include "engram/features/feature_extractor.hpp"

namespace engram::memory {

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
  std::map<NodeId, Link> links;            ///< Links from this node (link.from == id).
  bool bad = false;                        ///< Too few words for loop-closure detection.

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

/// STM and WM. Nodes enter STM; when STM holds more than S nodes its oldest moves to WM.
/// Owns the visual dictionary. Not thread-safe.
class ENGRAM_EXPORT Memory {
 public:
  /// `expected_words` is the number of words a good image gives (the feature cap), the base
  /// of the bad-signature rule. Throws InvalidOptionsError for invalid options.
  Memory(const MemoryOptions& options, const dictionary::DictionaryOptions& dictionary_options,
         int expected_words);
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

  /// The node, or nullptr when it is not in RAM.
  const Node* node(NodeId id) const;
  /// Ids in STM, oldest first.
  const std::vector<NodeId>& shortTermMemory() const;
  /// Ids in WM, by time of entry (oldest first).
  std::vector<NodeId> workingMemory() const;
  bool inWorkingMemory(NodeId id) const;
  /// Nodes in RAM (WM and STM).
  std::size_t size() const;
  /// The newest node, kInvalidNodeId when memory is empty.
  NodeId lastNodeId() const;
  MapId currentMapId() const;

  /// Neighbourhood of `id` for the Bayes filter: node -> depth through neighbour links, up to
  /// `max_depth`; loop-closure links join nodes at the same depth (notes section 4).
  std::map<NodeId, int> neighborhood(NodeId id, int max_depth) const;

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
