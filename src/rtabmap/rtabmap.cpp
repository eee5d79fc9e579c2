#include "engram/rtabmap.hpp"

#include <cmath>
#include <limits>
#include <set>
#include <utility>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/log.hpp"
#include "engram/core/options.hpp"
#include "engram/graph/components.hpp"
#include "engram/graph/stored_graph.hpp"
#include "engram/loop/likelihood.hpp"
#include "localization.hpp"
#include "rtabmap_impl.hpp"

namespace engram {
namespace {
// The pixels and 3D points of a signature, for registration (the caller sets its camera).
registration::VisualFrame visualFrameOf(const std::vector<cv::KeyPoint>& keypoints,
                                        const std::vector<Eigen::Vector3f>& points) {
  registration::VisualFrame frame;
  for (const cv::KeyPoint& keypoint : keypoints)
    frame.pixels.emplace_back(keypoint.pt.x, keypoint.pt.y);
  frame.points = points;
  return frame;
}

std::unique_ptr<storage::Storage> requireWritable(std::unique_ptr<storage::Storage> ltm) {
  ENGRAM_CHECK(ltm != nullptr, "Rtabmap: the long-term memory is null");
  ENGRAM_CHECK(!ltm->readOnly(), "Rtabmap: the long-term memory ", ltm->describe(),
               " is read-only; a map needs a writable one");
  return ltm;
}

}  // namespace

std::optional<std::string> RtabmapOptions::validate() const {
  if (auto error = features.validate()) return error;
  if (auto error = dictionary.validate()) return error;
  if (auto error = memory.validate()) return error;
  if (auto error = bayes.validate()) return error;
  if (auto error = loop.validate()) return error;
  if (auto error = registration.validate()) return error;
  if (auto error = graph.validate()) return error;
  if (auto error = local_map.validate()) return error;
  return storage.validate();
}

std::optional<std::string> LocalMapOptions::validate() const {
  if (join_min_loop_closures < 1) {
    return "local_map.join_min_loop_closures must be >= 1, got " +
           std::to_string(join_min_loop_closures);
  }
  if (!(proximity_radius > 0.0) || !std::isfinite(proximity_radius))
    return optionViolation("LocalMapOptions::proximity_radius", proximity_radius, "> 0, finite");
  if (!(proximity_max_angle > 0.0) || !std::isfinite(proximity_max_angle)) {
    return optionViolation("LocalMapOptions::proximity_max_angle", proximity_max_angle,
                           "> 0, finite");
  }
  if (!(icp_odometry_gate > 0.0) || !std::isfinite(icp_odometry_gate)) {
    return optionViolation("LocalMapOptions::icp_odometry_gate", icp_odometry_gate, "> 0, finite");
  }
  if (proximity_max_candidates < 1) {
    return optionViolation("LocalMapOptions::proximity_max_candidates", proximity_max_candidates,
                           ">= 1");
  }
  return std::nullopt;
}

Rtabmap::Impl::Impl(const RtabmapOptions& opts, std::unique_ptr<storage::Storage> ltm)
    : options(opts),
      storage(requireWritable(std::move(ltm))),
      extractor(opts.features),
      memory(opts.memory, opts.dictionary, opts.features.max_features, storage.get()),
      filter(opts.bayes),
      optimizer(std::make_unique<graph::PoseGraphOptimizer>(opts.graph)) {
  if (memory.resumed()) resumeFilter();
}

// A reopened map continues the posterior of its last frame (notes section 7).
void Rtabmap::Impl::resumeFilter() {
  const std::vector<storage::FrameStatistics> statistics = storage->statistics();
  if (!statistics.empty()) frame_index = statistics.back().frame_index;
  if (std::optional<storage::ResumeState> state = storage->resumeState()) {
    filter.restore(state->posterior);
    previous_hypothesis_value = state->previous_hypothesis_value;
  }
}

features::ImageFeatures Rtabmap::Impl::extractFeatures(const SensorData& data,
                                                       ProcessResult& result) const {
  const Stopwatch stopwatch;
  features::ImageFeatures features = extractor.extract(data);
  result.words = features.keypoints.size();
  result.times.features_ms = stopwatch.elapsedMs();
  return features;
}

memory::UpdateResult Rtabmap::Impl::updateMemory(const SensorData& data,
                                                 const features::ImageFeatures& features,
                                                 ProcessResult& result) {
  const Stopwatch stopwatch;
  memory::UpdateResult update = memory.update(data, features);
  result.node_id = update.node_id;
  result.map_id = memory.currentMapId();
  result.rehearsal_merged = update.merged;
  result.rehearsal_similarity = update.rehearsal_similarity;
  result.bad_signature = memory.node(update.node_id)->bad;
  result.times.memory_ms = stopwatch.elapsedMs();
  return update;
}

// Notes section 4: raw TF-IDF (or similarity) scores of the non-bad WM nodes, adjusted with
// the virtual place. Empty when the frame's node is bad or WM is empty: no detection then.
std::map<NodeId, double> Rtabmap::Impl::computeLikelihood(NodeId query,
                                                          ProcessResult& result) const {
  const Stopwatch stopwatch;
  const memory::Node& node = *memory.node(query);
  std::map<NodeId, double> likelihood =
      likelihoodOverWorkingMemory(node.word_counts, node.bad, memory.size());
  result.times.likelihood_ms = stopwatch.elapsedMs();
  return likelihood;
}

// The adjusted likelihood of the non-bad WM nodes for a signature of `words` (notes section
// 4); empty when the signature is bad or WM has no candidate. `total_nodes` is N, the
// signature's own node included.
std::map<NodeId, double> Rtabmap::Impl::likelihoodOverWorkingMemory(
    const std::map<dictionary::WordId, int>& words, bool bad, std::size_t total_nodes) const {
  std::vector<NodeId> candidates;
  if (!bad) {
    for (NodeId id : memory.workingMemory()) {
      if (!memory.node(id)->bad) candidates.push_back(id);
    }
  }
  if (candidates.empty()) return {};
  loop::LikelihoodInput input;
  input.query_words = &words;
  input.candidates = &candidates;
  input.references = [this](dictionary::WordId word) -> const dictionary::WordReferences& {
    return memory.dictionary().references(word);
  };
  input.word_count = [this](NodeId id) { return memory.node(id)->wordCount(); };
  input.total_nodes = total_nodes;
  return loop::adjustLikelihood(loop::computeRawLikelihood(options.loop.likelihood, input));
}

// Returns false when the frame has no likelihood (bad signature, empty WM): no detection then.
bool Rtabmap::Impl::updatePosterior(const std::map<NodeId, double>& likelihood,
                                    ProcessResult& result) {
  const Stopwatch stopwatch;
  if (!likelihood.empty()) {
    const loop::NeighborhoodFunction neighborhood = [this](NodeId id, int max_depth) {
      return memory.neighborhood(id, max_depth);
    };
    filter.update(memory.workingMemory(), likelihood, neighborhood, memory.takeChangedNodes());
  }
  result.times.posterior_ms = stopwatch.elapsedMs();
  return !likelihood.empty();
}

// Notes section 4: the hypothesis is a loop-closure candidate when its value is >= H (and
// passes the optional ratio test). A hypothesis already linked to the frame's node (its
// odometry neighbour, possible with S = 1) is the previous place, not a loop closure.
// Returns the candidate, kInvalidNodeId when there is none.
NodeId Rtabmap::Impl::selectLoopHypothesis(NodeId query, bool detected, ProcessResult& result) {
  const Stopwatch stopwatch;
  NodeId candidate = kInvalidNodeId;
  if (detected) {  // Otherwise the posterior is the previous frame's: no hypothesis for this one.
    const loop::Hypothesis hypothesis = loop::selectHypothesis(filter.posterior());
    result.hypothesis_id = hypothesis.id;
    result.hypothesis_value = hypothesis.value;
    const bool passes_ratio =
        hypothesis.value >= options.loop.loop_ratio * previous_hypothesis_value;
    const bool already_linked =
        hypothesis.id != kInvalidNodeId && memory.node(query)->links.count(hypothesis.id) > 0;
    if (!result.bad_signature && hypothesis.id != kInvalidNodeId && !already_linked &&
        hypothesis.value >= options.loop.loop_threshold && passes_ratio) {
      candidate = hypothesis.id;
    }
    previous_hypothesis_value = hypothesis.value;
  }
  result.times.hypothesis_ms = stopwatch.elapsedMs();
  return candidate;
}

// The words, 3D points, camera and scan of a node: the frame's own sensor data for the node
// it created, the stored sensor data for an older one (notes section 5 needs the camera and
// the scan, which the RAM node does not keep).
registration::NodeGeometry Rtabmap::Impl::geometryOf(NodeId id, const SensorData& data,
                                                     const memory::UpdateResult& update) const {
  if (id != update.node_id || update.merged) return storedGeometryOf(id);
  const memory::Node& node = *memory.node(id);
  registration::NodeGeometry geometry;
  geometry.visual = visualFrameOf(node.keypoints, node.points);
  geometry.visual.camera = data.camera;
  geometry.scan = data.scan;
  return geometry;
}

registration::NodeGeometry Rtabmap::Impl::storedGeometryOf(NodeId id) const {
  const memory::Node& node = *memory.node(id);
  registration::NodeGeometry geometry;
  geometry.visual = visualFrameOf(node.keypoints, node.points);
  if (std::optional<SensorData> stored = storage->loadSensorData(id)) {
    geometry.visual.camera = stored->camera;
    geometry.scan = std::move(stored->scan);
  }
  return geometry;
}

// Localization mode: the stages of process() up to the verified hypothesis, on the frame's
// words looked up in the dictionary; the recognised place gives the robot's pose in the map
// and the odometry's correction, which places the frames in between. Nothing of the map
// changes; the posterior the map had is put back when the mode ends (setLocalization).
ProcessResult Rtabmap::Impl::localize(const SensorData& data) {
  const Stopwatch stopwatch;
  ProcessResult result;
  result.map_id = memory.currentMapId();
  const features::ImageFeatures features = extractFeatures(data, result);
  const QueryWords query = lookUpWords(memory.dictionary(), features);
  // The memory's rule for a bad signature (notes section 2), on the frame's words.
  const bool bad = static_cast<double>(query.words.size()) <
                   options.memory.bad_signature_ratio * options.features.max_features;
  result.bad_signature = bad;
  const std::map<NodeId, double> likelihood =
      likelihoodOverWorkingMemory(query.counts, bad, memory.size() + 1);
  if (updatePosterior(likelihood, result)) {
    const loop::Hypothesis hypothesis = loop::selectHypothesis(filter.posterior());
    result.hypothesis_id = hypothesis.id;
    result.hypothesis_value = hypothesis.value;
    if (hypothesis.id != kInvalidNodeId && hypothesis.value >= options.loop.loop_threshold &&
        map_poses.count(hypothesis.id)) {
      registration::NodeGeometry frame;
      frame.visual = visualFrameOf(features.keypoints, features.points);
      frame.visual.camera = data.camera;
      frame.scan = data.scan;
      const registration::NodeRegistration registration = registration::registerNodes(
          frame, storedGeometryOf(hypothesis.id),
          registration::uniqueWordCorrespondences(query.words, memory.node(hypothesis.id)->words),
          options.registration);
      if (registration.accepted()) {
        result.loop_closure_id = hypothesis.id;
        result.loop_closure_registration = registration.result;
        result.pose = map_poses.at(hypothesis.id) * registration.result.transform.inverse();
        if (data.odometry)
          localization_correction = *result.pose * data.odometry->T_odom_robot.inverse();
      } else {
        result.rejected_loop_closure_id = hypothesis.id;
        result.rejection_reason = registration.result.message;
      }
    }
  }
  if (!result.pose && localization_correction && data.odometry)
    result.pose = *localization_correction * data.odometry->T_odom_robot;
  if (localization_correction) result.map_to_odometry = *localization_correction;
  finishFrame(stopwatch.elapsedMs(), result);
  return result;
}

// The counts and sizes every ProcessResult ends with.
void Rtabmap::Impl::finishFrame(double frame_time_ms, ProcessResult& result) {
  result.frames_processed = ++frames_processed;
  result.working_memory_size = memory.workingMemory().size();
  result.short_term_memory_size = memory.shortTermMemory().size();
  result.dictionary_size = memory.dictionary().size();
  result.long_term_memory_size = memory.longTermMemorySize();
  result.times.total_ms = frame_time_ms;
}

// Notes section 5: a candidate becomes a link only when the two nodes' geometry agrees. When
// neither node has depth and neither has odometry, the link is appearance-only (no metric
// transform); with odometry such a candidate is rejected. Returns the verified link, which the
// local map then checks (optimizeLocalMap).
std::optional<Link> Rtabmap::Impl::verifyLoopClosure(const SensorData& data,
                                                     const memory::UpdateResult& update,
                                                     NodeId candidate, ProcessResult& result) {
  const Stopwatch stopwatch;
  std::optional<Link> verified;
  if (candidate != kInvalidNodeId) {
    Link link;
    link.from = update.node_id;
    link.to = candidate;
    link.kind = LinkKind::kGlobalLoopClosure;
    const memory::Node& query = *memory.node(update.node_id);
    const memory::Node& loop = *memory.node(candidate);
    // The visual step needs depth on one side; scans alone give no guess to start ICP from.
    const bool has_geometry = !query.points.empty() || !loop.points.empty();
    // With odometry the map is metric: a link without a transform would pull the two poses
    // together in the graph, so an unverifiable candidate is rejected, not linked.
    const bool metric = query.odometry_pose.has_value() || loop.odometry_pose.has_value();
    bool accepted = !metric;
    if (has_geometry) {
      const registration::NodeRegistration registration = registration::registerNodes(
          geometryOf(update.node_id, data, update), geometryOf(candidate, data, update),
          registration::uniqueWordCorrespondences(query.words, loop.words), options.registration);
      accepted = registration.accepted();
      if (accepted) {
        link.transform = registration.result.transform;
        link.information = registration.result.information;
        result.loop_closure_registration = registration.result;
      } else {
        result.rejection_reason = registration.result.message;
      }
    } else if (metric) {
      result.rejection_reason = "neither node has depth: the loop closure cannot be verified";
    }
    if (!accepted) result.rejected_loop_closure_id = candidate;
    if (accepted) verified = link;
  }
  result.times.verification_ms = stopwatch.elapsedMs();
  return verified;
}

// Notes section 6: the local map (RAM nodes joined to the newest node) is optimised rooted at
// the newest node when a loop closure comes; one the optimised graph contradicts (error above
// k sigma) is rejected and the poses stay. Appearance-only mode has no poses: a verified link
// is kept as it is.
void Rtabmap::Impl::optimizeLocalMap(const memory::UpdateResult& update,
                                     const std::optional<Link>& loop, NodeId candidate,
                                     const SensorData& data, ProcessResult& result) {
  const Stopwatch stopwatch;
  const LocalMapUpdate placed =
      placeInLocalMap(update.node_id, loop, result.retracted_loop_closures);
  if (loop && placed.loop_closure_rejected) {
    result.rejected_loop_closure_id = candidate;
    result.rejection_reason = placed.rejection_reason;
  } else if (loop && placed.loop_closure_pending) {
    // Not rejected: it stays a proposal and may join the sessions with later ones.
    result.rejected_loop_closure_id = candidate;
    result.rejection_reason =
        "waiting for " + std::to_string(options.local_map.join_min_loop_closures) +
        " consistent loop closures to join a part of the graph not joined yet";
  } else if (loop) {
    for (const Link& link : placed.loop_closures) memory.addLoopClosure(link);
    result.loop_closures = placed.loop_closures;
    result.loop_closure_id = candidate;
  }
  // The correction of the node's odometry; the robot is where its odometry says, corrected
  // (after a rehearsal merge the node is the previous place, not the robot).
  const std::optional<Transform>& node_odometry = memory.node(update.node_id)->odometry_pose;
  if (placed.pose && node_odometry && data.odometry) {
    result.map_to_odometry = *placed.pose * node_odometry->inverse();
    result.pose = result.map_to_odometry * data.odometry->T_odom_robot;
  }
  result.times.optimization_ms = stopwatch.elapsedMs();
}

// The local map's update with the frame's node and loop closure; when the loop closure undoes
// a wrong session join (LocalMapUpdate::join_retracted), the join's loop closures leave the
// memory (and the storage with the frame) and the loop closure is placed again, joining the
// sessions on the consensus that outnumbered them.
LocalMapUpdate Rtabmap::Impl::placeInLocalMap(NodeId node, const std::optional<Link>& loop,
                                              std::vector<Link>& retracted) {
  const GraphDimension dimension =
      options.registration.planar ? GraphDimension::k2D : GraphDimension::k3D;
  const auto min_join = static_cast<std::size_t>(options.local_map.join_min_loop_closures);
  LocalMapUpdate placed = local_map.update(memory, node, loop, *optimizer, dimension, min_join);
  if (!placed.join_retracted) return placed;
  for (const Link& link : placed.retracted_loop_closures) {
    memory.removeLoopClosure(link.from, link.to);
    retracted.push_back(link);
  }
  return local_map.update(memory, node, loop, *optimizer, dimension, min_join);
}

// Notes section 2: the places around the highest hypothesis come back from LTM, so that the
// next frames can recognise the neighbourhood the robot is returning to.
void Rtabmap::Impl::retrieveFromLongTermMemory(ProcessResult& result) {
  const Stopwatch stopwatch;
  result.retrieved = memory.retrieve(result.hypothesis_id).retrieved;
  result.times.retrieval_ms = stopwatch.elapsedMs();
}

// Notes section 2: the time limit T (and the WM budget) bound the next frames' work.
void Rtabmap::Impl::transferToLongTermMemory(double frame_time_ms, ProcessResult& result) {
  const Stopwatch stopwatch;
  result.transferred = memory.transfer(frame_time_ms);
  for (const NodeId id : result.transferred) scans.erase(id);
  result.times.transfer_ms = stopwatch.elapsedMs();
}

// The local map of the frame: the nodes in RAM that links join to its node (neighbour and loop
// closure links of any length; nodes in LTM cut the paths).
std::set<NodeId> Rtabmap::Impl::localMapNodes(NodeId node) const {
  std::set<NodeId> nodes;
  for (const auto& [id, depth] : memory.neighborhood(node, std::numeric_limits<int>::max())) {
    if (memory.node(id) != nullptr) nodes.insert(id);
  }
  return nodes;
}

std::size_t Rtabmap::Impl::localMapSize(NodeId node) const {
  return localMapNodes(node).size();
}

// One storage batch per frame; the statistics time is the frame's up to this write, its
// storage time the previous frame's write (StageTimes::storage_ms).
void Rtabmap::Impl::saveFrame(const SensorData& data, double frame_time_ms, ProcessResult& result) {
  const Stopwatch stopwatch;
  storage::FrameStatistics statistics;
  statistics.frame_index = ++frame_index;
  statistics.frame_id = data.id;
  statistics.stamp = data.stamp;
  statistics.node_id = result.node_id;
  statistics.map_id = result.map_id;
  statistics.hypothesis_id = result.hypothesis_id;
  statistics.hypothesis_value = result.hypothesis_value;
  statistics.loop_closure_id = result.loop_closure_id;
  statistics.rejected_loop_closure_id = result.rejected_loop_closure_id;
  statistics.rehearsal_merged = result.rehearsal_merged;
  statistics.wm_size = static_cast<std::int64_t>(memory.workingMemory().size());
  statistics.stm_size = static_cast<std::int64_t>(memory.shortTermMemory().size());
  statistics.ltm_size = static_cast<std::int64_t>(memory.longTermMemorySize());
  statistics.dictionary_size = static_cast<std::int64_t>(memory.dictionary().size());
  statistics.words = static_cast<std::int64_t>(result.words);
  statistics.retrieved = static_cast<std::int64_t>(result.retrieved.size());
  statistics.transferred = static_cast<std::int64_t>(result.transferred.size());
  // Every stage time at once (engram/core/stage_times.hpp); the two this row cannot hold
  // as they will be are replaced: the write's, still to come, and the total, still running.
  static_cast<StageTimes&>(statistics) = result.times;
  statistics.storage_ms = previous_storage_ms;
  statistics.total_ms = frame_time_ms;
  statistics.local_map_size = static_cast<std::int64_t>(localMapSize(result.node_id));
  statistics.time_limit_ms = options.memory.time_limit_ms;
  memory.commitFrame(statistics);
  result.times.storage_ms = stopwatch.elapsedMs();
  previous_storage_ms = result.times.storage_ms;
}

Rtabmap::Rtabmap(const RtabmapOptions& options) {
  requireValid(options);
  impl_ = std::make_unique<Impl>(options, storage::openStorage(options.storage));
}

Rtabmap::Rtabmap(const RtabmapOptions& options, std::unique_ptr<storage::Storage> ltm) {
  requireValid(options);
  impl_ = std::make_unique<Impl>(options, std::move(ltm));
}

// A destructor must not throw: a failed close is logged, and what it could not write is lost.
void Rtabmap::closeQuietly() noexcept {
  if (!impl_) return;  // moved from
  try {
    close();
  } catch (const std::exception& error) {
    log(LogLevel::kError, std::string("Rtabmap: closing the map failed: ") + error.what());
  }
}

Rtabmap::~Rtabmap() {
  closeQuietly();
}

Rtabmap::Rtabmap(Rtabmap&&) noexcept = default;

Rtabmap& Rtabmap::operator=(Rtabmap&& other) noexcept {
  if (this != &other) {
    closeQuietly();
    impl_ = std::move(other.impl_);
  }
  return *this;
}

ProcessResult Rtabmap::process(const SensorData& data) {
  const Stopwatch stopwatch;
  Impl& system = *impl_;
  if (system.closed) throw LogicError("Rtabmap::process: the map was closed");
  if (std::optional<std::string> error = data.validate()) throw DataError(*error);
  if (data.image.empty() && (data.scan.empty() || !data.odometry)) {
    throw DataError("frame " + std::to_string(data.id) +
                    ": image is empty, violated: every frame has an image, or a laser scan and "
                    "odometry (laser-only mapping)");
  }
  if (system.localization) return system.localize(data);
  ProcessResult result;
  const features::ImageFeatures features = system.extractFeatures(data, result);
  const memory::UpdateResult update = system.updateMemory(data, features, result);
  system.refineOdometry(data, update, result);
  const std::map<NodeId, double> likelihood = system.computeLikelihood(update.node_id, result);
  const bool detected = system.updatePosterior(likelihood, result);
  const NodeId candidate = system.selectLoopHypothesis(update.node_id, detected, result);
  const std::optional<Link> loop = system.verifyLoopClosure(data, update, candidate, result);
  system.optimizeLocalMap(update, loop, candidate, data, result);
  system.detectProximityLoopClosures(data, update, result);
  system.retrieveFromLongTermMemory(result);
  system.transferToLongTermMemory(stopwatch.elapsedMs(), result);
  system.saveFrame(data, stopwatch.elapsedMs(), result);

  system.finishFrame(stopwatch.elapsedMs(), result);
  return result;
}

LoopClosureCheck Rtabmap::addLoopClosure(const Link& link) {
  Impl& system = *impl_;
  if (system.closed) throw LogicError("Rtabmap::addLoopClosure: the map was closed");
  if (system.localization)
    throw LogicError("Rtabmap::addLoopClosure: localization mode changes nothing in the map");
  const std::string name =
      "loop closure " + std::to_string(link.from) + " -> " + std::to_string(link.to);
  if (std::optional<std::string> error = link.validate()) throw DataError(name + ": " + *error);
  if (link.kind != LinkKind::kGlobalLoopClosure && link.kind != LinkKind::kProximityLoopClosure)
    throw DataError(name + ": kind " + std::string(toString(link.kind)) +
                    ", violated: a loop closure");
  const memory::Node* from = system.memory.node(link.from);
  const memory::Node* to = system.memory.node(link.to);
  if (from == nullptr || to == nullptr)
    throw DataError(name + ": a node is not in RAM (WM or STM), violated: both are");
  if (from->links.count(link.to) > 0) throw DataError(name + ": the nodes are already linked");
  if (!from->odometry_pose || !to->odometry_pose)
    throw LogicError(name + ": the nodes have no odometry: no poses to check it against");
  LoopClosureCheck check;
  const LocalMapUpdate placed =
      system.placeInLocalMap(system.memory.lastNodeId(), link, check.retracted);
  check.pending = placed.loop_closure_pending;
  if (!check.retracted.empty()) system.memory.commitFrame();  // the removals, written at once
  if (placed.loop_closure_rejected) {
    check.reason = placed.rejection_reason;
  } else if (placed.loop_closure_pending) {
    check.reason =
        "waiting for consistent loop closures to join a part of the graph not joined yet";
  } else {
    for (const Link& added : placed.loop_closures) system.memory.addLoopClosure(added);
    system.memory.commitFrame();
    check.accepted = true;
    check.added = placed.loop_closures;
  }
  return check;
}

void Rtabmap::setLocalization(bool enabled) {
  Impl& system = *impl_;
  if (system.closed) throw LogicError("Rtabmap::setLocalization: the map was closed");
  if (enabled == system.localization) return;
  system.localization = enabled;
  system.localization_correction.reset();
  system.map_poses.clear();
  if (!enabled) {
    // The map's own posterior comes back, and mapping goes on as a new session: the odometry
    // between the last mapped node and the next frame is not known.
    system.filter.restore(system.mapping_posterior);
    system.previous_hypothesis_value = system.mapping_previous_hypothesis_value;
    system.memory.startNewSession();
    return;
  }
  system.mapping_posterior = system.filter.posterior();
  system.mapping_previous_hypothesis_value = system.previous_hypothesis_value;
  // The map's frame: the global optimisation of every stored node (the paper's global map),
  // the part joined to the newest node (other sessions keep their own odometry frames).
  system.memory.flushStorage();
  const PoseGraph graph = graph::loadStoredGraph(*system.storage);
  if (graph.poses.empty()) return;
  const std::map<NodeId, Transform> poses =
      graph::optimizeGlobalGraph(graph, *system.optimizer).poses;
  for (const NodeId id : graph::connectedComponent(graph, graph::newestNode(graph)))
    system.map_poses.emplace(id, poses.at(id));
}

bool Rtabmap::localization() const {
  return impl_->localization;
}

void Rtabmap::startNewSession() {
  if (impl_->closed) throw LogicError("Rtabmap::startNewSession: the map was closed");
  if (impl_->localization) {  // the odometry starts again: its correction is unknown
    impl_->localization_correction.reset();
    return;
  }
  impl_->memory.startNewSession();
}

void Rtabmap::close() {
  Impl& system = *impl_;
  if (system.closed) return;
  system.closed = true;
  if (system.localization) {  // the map resumes as it was mapped, not as it was localized in
    system.filter.restore(system.mapping_posterior);
    system.previous_hypothesis_value = system.mapping_previous_hypothesis_value;
  }
  storage::ResumeState state;
  state.posterior = system.filter.posterior();
  state.last_loop_closure_id = system.memory.lastLoopClosureId();
  state.previous_hypothesis_value = system.previous_hypothesis_value;
  system.memory.close(state);
}

bool Rtabmap::isClosed() const {
  return impl_->closed;
}

std::size_t Rtabmap::framesProcessed() const {
  return impl_->frames_processed;
}

const RtabmapOptions& Rtabmap::options() const {
  return impl_->options;
}

const memory::Memory& Rtabmap::memory() const {
  return impl_->memory;
}

const storage::Storage& Rtabmap::storage() const {
  return *impl_->storage;
}

graph::OptimizationResult Rtabmap::optimizeGlobalMap(PoseGraph* graph) {
  // The storage must hold every frame, and a failed background write must reach the memory
  // (which then refuses to write a map with holes) rather than only this call.
  if (!impl_->closed) impl_->memory.flushStorage();
  PoseGraph loaded = graph::loadStoredGraph(*impl_->storage);
  graph::OptimizationResult result = graph::optimizeGlobalGraph(loaded, *impl_->optimizer);
  if (graph != nullptr) *graph = std::move(loaded);
  return result;
}

PoseGraph Rtabmap::localMap() const {
  const Impl& system = *impl_;
  PoseGraph graph;
  graph.dimension = system.options.registration.planar ? GraphDimension::k2D : GraphDimension::k3D;
  const NodeId newest = system.memory.lastNodeId();
  if (newest == kInvalidNodeId || system.memory.node(newest) == nullptr) return graph;
  const std::set<NodeId> nodes = system.localMapNodes(newest);
  for (const NodeId id : nodes) {
    const auto pose = system.local_map.poses().find(id);
    if (pose != system.local_map.poses().end()) graph.poses.emplace(id, pose->second);
  }
  for (const auto& [id, pose] : graph.poses) {
    for (const auto& [other, link] : system.memory.node(id)->links) {
      if (link.kind != LinkKind::kMerged && other > id && graph.poses.count(other))
        graph.links.push_back(link);
    }
  }
  return graph;
}

void Rtabmap::setOptimizer(std::unique_ptr<graph::Optimizer> optimizer) {
  ENGRAM_CHECK(optimizer != nullptr, "Rtabmap::setOptimizer: the optimizer is null");
  impl_->optimizer = std::move(optimizer);
}

MapId Rtabmap::mapId() const {
  return impl_->memory.currentMapId();
}

const std::map<NodeId, double>& Rtabmap::posterior() const {
  return impl_->filter.posterior();
}

}  // namespace engram
