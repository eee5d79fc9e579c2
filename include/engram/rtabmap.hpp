// engram::Rtabmap, the library's facade: feed it SensorData frame by frame with process().
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/export.hpp"
#include "engram/features/feature_extractor.hpp"
#include "engram/graph/optimizer.hpp"
#include "engram/local_map/local_map_options.hpp"
#include "engram/loop/bayes_filter.hpp"
#include "engram/loop/loop_closure_options.hpp"
#include "engram/memory/memory.hpp"
#include "engram/registration/node_registration.hpp"
#include "engram/storage/storage.hpp"
#include "engram/storage/storage_options.hpp"

namespace engram {

/// Options of the whole system: one struct per module, each module receives only its own.
/// Graph options join when that module lands.
struct ENGRAM_EXPORT RtabmapOptions {
  features::FeatureOptions features;
  dictionary::DictionaryOptions dictionary;
  memory::MemoryOptions memory;
  loop::BayesFilterOptions bayes;
  loop::LoopClosureOptions loop;
  registration::RegistrationOptions registration;
  storage::StorageOptions storage;
  /// The pose-graph optimizer: the local map of process() and optimizeGlobalMap().
  graph::OptimizerOptions graph;
  /// The local map of process() and the joining of sessions.
  LocalMapOptions local_map;

  /// Empty when every sub-struct is valid, else the first violation found.
  std::optional<std::string> validate() const;
};

// StageTimes (the wall time of each stage of process()) is in engram/core/stage_times.hpp,
// included here, so that storage can carry it without depending on the facade.

/// What process() did with one frame.
struct ProcessResult {
  /// Number of frames accepted so far by this object, this one included.
  std::size_t frames_processed = 0;
  /// The session the frame belongs to.
  MapId map_id = 0;
  /// The node standing for the frame (the node it was merged into after rehearsal).
  NodeId node_id = kInvalidNodeId;
  /// Id of the accepted loop-closure node, kInvalidNodeId when none.
  NodeId loop_closure_id = kInvalidNodeId;
  /// The loop-closure candidate's registration, T_node_loop with inliers and information, when
  /// it succeeded: the accepted loop closure's, or the one the local map's graph rejected;
  /// absent in appearance-only mode (neither node has depth: no metric transform).
  std::optional<registration::RegistrationResult> loop_closure_registration;
  /// A hypothesis that passed the Bayes filter but was not added: its registration failed,
  /// the local map's graph contradicted it, or it waits for a consensus to join a part of the
  /// graph not joined yet; `rejection_reason` says which and why.
  NodeId rejected_loop_closure_id = kInvalidNodeId;
  std::string rejection_reason;
  /// The place with the highest posterior and the hypothesis value (1 - p(virtual place));
  /// kInvalidNodeId and 0 when the frame had no detection (bad signature or empty WM).
  NodeId hypothesis_id = kInvalidNodeId;
  double hypothesis_value = 0.0;
  /// Rehearsal merged the frame into the previous node; similarity with that node.
  bool rehearsal_merged = false;
  double rehearsal_similarity = 0.0;
  /// The frame had too few words: no loop-closure detection for it.
  bool bad_signature = false;
  /// Sizes after the frame.
  std::size_t working_memory_size = 0;
  std::size_t short_term_memory_size = 0;
  std::size_t dictionary_size = 0;
  std::size_t long_term_memory_size = 0;
  /// Nodes retrieved from LTM (around the hypothesis) and transferred to LTM by this frame.
  std::vector<NodeId> retrieved;
  std::vector<NodeId> transferred;
  /// Visual words (keypoints) of the frame.
  std::size_t words = 0;
  /// With odometry: the robot's T_map_robot from the optimised local map, and the correction
  /// T_map_odom to apply to the odometry (pose = map_to_odometry * T_odom_robot). A session's
  /// map frame starts as its odometry frame; the local map's oldest placed node keeps its pose
  /// when a loop closure is optimised, so the correction moves the robot, not the map; a loop
  /// closure to another session brings that session into this one's frame. Absent (and the
  /// identity) in appearance-only mode.
  std::optional<Transform> pose;
  Transform map_to_odometry = Transform::Identity();
  /// Every loop closure this frame added: the frame's own (to `loop_closure_id`) and, when it
  /// completed the consensus that joins another session (LocalMapOptions), the earlier ones
  /// of that consensus.
  std::vector<Link> loop_closures;
  /// Loop closures this frame removed: the links of a session join that a larger consensus of
  /// loop closures contradicted (LocalMapOptions); that consensus is then proposed to join
  /// the sessions again (`loop_closures` lists it when it did).
  std::vector<Link> retracted_loop_closures;
  /// The nodes that proximity loop closures (LocalMapOptions) linked to the frame's node; their
  /// links are also in `loop_closures`.
  std::vector<NodeId> proximity_loop_closures;
  /// The nodes that scan loop closures (LocalMapOptions::scan_loop_closures) linked to the
  /// frame's node; their links are also in `loop_closures`.
  std::vector<NodeId> scan_loop_closures;
  /// The frame's neighbour link is the ICP of the two scans, not the odometry
  /// (LocalMapOptions::icp_odometry_refinement).
  bool odometry_refined = false;
  StageTimes times;
};

/// What Rtabmap::addLoopClosure() did with a loop closure.
struct LoopClosureCheck {
  /// Added to the map (with `added`, the consensus that joined another session, if it did).
  bool accepted = false;
  /// It joins a session not joined yet and waits for consistent others (LocalMapOptions).
  bool pending = false;
  std::string reason;  ///< Why it was not added.
  std::vector<Link> added;
  std::vector<Link> retracted;  ///< As ProcessResult::retracted_loop_closures.
};

/// Online multi-session graph SLAM with appearance-based loop closure detection and STM/WM/LTM
/// memory management (Labbé & Michaud, IROS 2014). Not thread-safe: call its methods from one
/// thread at a time.
///
/// The long-term memory is `options.storage` (a database file, or RAM) or a storage given to
/// the constructor. A storage that already holds a map is continued: a new session whose
/// loop closures reach the stored WM, with the dictionary, weights and Bayes posterior as they
/// were at close().
class ENGRAM_EXPORT Rtabmap {
 public:
  /// Opens the LTM of `options.storage`. Throws InvalidOptionsError when `options.validate()`
  /// fails, IoError when the database cannot be opened (see SqliteStorage).
  explicit Rtabmap(const RtabmapOptions& options = {});
  /// Uses `ltm` as the long-term memory (any Storage; `options.storage` is ignored).
  /// Preconditions (checked): `ltm` is not null and not read-only (read a database read-only
  /// with SqliteStorage itself).
  Rtabmap(const RtabmapOptions& options, std::unique_ptr<storage::Storage> ltm);
  ~Rtabmap();
  Rtabmap(const Rtabmap&) = delete;
  Rtabmap& operator=(const Rtabmap&) = delete;
  /// A moved-from Rtabmap may only be destroyed or assigned to.
  Rtabmap(Rtabmap&&) noexcept;
  Rtabmap& operator=(Rtabmap&&) noexcept;

  /// Processes one frame through the named stages (see docs/architecture.md). Throws
  /// DataError, naming the frame and the field, when `data.validate()` fails or the frame has
  /// no image and not both a laser scan and odometry; nothing of the map changes then. A frame
  /// with a scan and odometry but no image is laser-only: it has no words (no appearance
  /// detection), and its loop closures come from the proximity search (LocalMapOptions,
  /// proximity_loop_closures), its neighbour links optionally from ICP
  /// (icp_odometry_refinement). Without odometry the system runs in
  /// appearance-only mode: a hypothesis >= H is accepted without a metric transform. When
  /// either node has depth, the hypothesis becomes a link only if the two nodes' registration
  /// succeeds (visual, then with registration.planar ICP on their scans; notes section 5); with
  /// odometry but no depth on either node it is rejected, as it cannot be verified. With
  /// odometry the node is placed in the local map, which a loop closure optimises rooted at
  /// the newest node; a loop closure the optimised graph contradicts (beyond
  /// graph.rejection_sigmas) is rejected (notes section 6). `ProcessResult::pose` is the
  /// node's optimised pose.
  /// Throws LogicError after close() or after a storage failure.
  ProcessResult process(const SensorData& data);

  /// Adds a loop closure found outside process() (another detector, a fiducial, an operator):
  /// `link` from a node of the local map (the RAM nodes joined to the newest node) to a node in
  /// RAM, T_from_to with its information. It is checked as process() checks its own: the local
  /// map is optimised with it rooted at the newest node, and it is rejected (the poses kept)
  /// when the optimised graph contradicts it (graph.rejection_sigmas); to another session it
  /// waits for a consensus (LocalMapOptions). An accepted link is written to the LTM at once.
  /// Throws DataError naming the link when it is invalid (Link::validate, a kind other than a
  /// loop closure, a node not in RAM, nodes already linked), LogicError after close(), in
  /// localization mode, or when the nodes have no odometry (appearance-only mode has no poses
  /// to check it against).
  LoopClosureCheck addLoopClosure(const Link& link);
  /// Localization mode (on): process() recognises the frame's place among the map's WM nodes
  /// and places the robot in the map, without adding anything to it: no node, word, link or
  /// statistics row, nothing written. The frame's words are looked up in the dictionary; a
  /// hypothesis >= H that registers gives `ProcessResult::loop_closure_id`, the robot's `pose`
  /// (from the global optimisation of the stored map, computed when the mode is switched on)
  /// and `map_to_odometry`, which then places the frames in between by their odometry.
  /// `node_id` stays kInvalidNodeId. The recognised places are those of the part of the map
  /// joined to the newest node, among the nodes in WM (no retrieval from LTM in this mode).
  /// Laser-only frames have no words: they are placed by the odometry's correction only.
  /// Off (the default) returns to mapping with the posterior the map had, as a new session
  /// (the odometry since the last mapped frame is not known). Throws LogicError after close();
  /// when switching on fails (the global optimisation throws), the mode stays off.
  void setLocalization(bool enabled);
  bool localization() const;
  /// Starts a new mapping session now (as an odometry reset does): new map id, STM flushed
  /// into WM; the next frame is its first node. No-op while the current session is empty. In
  /// localization mode: forgets the odometry's correction until the next recognised place.
  void startNewSession();

  /// Writes what the next process needs to resume (posterior, last loop closure) and waits for
  /// pending writes; the storage stays open for reading until destruction. Idempotent; the
  /// destructor calls it (and logs instead of throwing). After a storage failure (process()
  /// threw an IoError, later calls a LogicError) nothing more is written: the storage keeps
  /// the map up to the last frame it wrote.
  void close();
  bool isClosed() const;

  /// The offline global optimisation of the whole map: every node and link stored (LTM, WM and
  /// STM alike), rooted at the newest node and started from poses chained along the tree's
  /// links (graph::optimizeGlobalGraph), by the optimizer (options.graph unless replaced by
  /// setOptimizer). Sessions not joined to the newest one keep their odometry poses. `graph`
  /// receives the loaded graph when not null. Waits for the pending background writes first
  /// (a failed one is then reported here, and process() refuses to go on); throws LogicError
  /// after a storage failure. Works after close() too. Meaningful with odometry: in
  /// appearance-only mode the links carry no metric transform. Like every other call, not to
  /// be run concurrently with another call on the same Rtabmap.
  graph::OptimizationResult optimizeGlobalMap(PoseGraph* graph = nullptr);
  /// The local map as it is now: the nodes in RAM joined to the newest node, at their
  /// optimised poses (T_map_node of the current session's map frame), and every link between
  /// them (neighbours, loop closures; merge traces left out), each once, from the smaller id.
  /// Empty in appearance-only mode (no poses) or before the first frame. Write it with
  /// io::writePoseGraph; the whole stored map is optimizeGlobalMap(&graph).
  PoseGraph localMap() const;
  /// Replaces the pose-graph optimizer (e.g. a wrapper of another solver). Precondition
  /// (checked): `optimizer` is not null.
  void setOptimizer(std::unique_ptr<graph::Optimizer> optimizer);

  /// The memory (STM, WM, LTM) and the posterior of the last frame, for tools and tests.
  const memory::Memory& memory() const;
  /// The long-term memory (statistics, sessions, stored nodes); readable after close() too.
  const storage::Storage& storage() const;
  /// The current session.
  MapId mapId() const;
  const std::map<NodeId, double>& posterior() const;

  /// Frames accepted by process() since construction.
  std::size_t framesProcessed() const;
  const RtabmapOptions& options() const;

 private:
  void closeQuietly() noexcept;

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram
