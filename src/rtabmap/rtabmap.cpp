#include "engram/rtabmap.hpp"

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/log.hpp"
#include "engram/core/options.hpp"
#include "engram/graph/components.hpp"
#include "engram/graph/global_graph.hpp"
#include "engram/storage/stored_graph.hpp"
#include "rtabmap_impl.hpp"
#include "stopwatch.hpp"

namespace engram {
namespace {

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

Rtabmap::Impl::Impl(const RtabmapOptions& opts, std::unique_ptr<storage::Storage> ltm)
    : options(opts),
      storage(requireWritable(std::move(ltm))),
      extractor(opts.features),
      memory(opts.memory, opts.dictionary, opts.features.max_features, storage.get()),
      optimizer(std::make_unique<graph::PoseGraphOptimizer>(opts.graph)),
      recognition(opts.bayes, opts.loop, opts.registration),
      loop_closures(memory, opts.local_map, opts.registration.planar),
      scan_matcher(*storage, opts.registration, opts.local_map),
      scan_loops(opts.registration, opts.local_map) {
  if (!memory.resumed()) return;
  // A reopened map continues the posterior of its last frame (notes section 7).
  const std::vector<storage::FrameStatistics> statistics = storage->statistics();
  if (!statistics.empty()) frame_index = statistics.back().frame_index;
  if (std::optional<storage::ResumeState> state = storage->resumeState())
    recognition.restore(RecognitionState{state->posterior, state->previous_hypothesis_value});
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
  if (system.localizer.active()) return system.localize(data);
  FrameContext frame(data);
  system.extractFeatures(frame);
  system.updateMemory(frame);
  system.refineOdometry(frame);
  system.computeLikelihood(frame);
  system.updatePosterior(frame);
  system.selectLoopHypothesis(frame);
  system.verifyLoopClosure(frame);
  system.optimizeLocalMap(frame);
  system.detectProximityLoopClosures(frame);
  system.retrieveFromLongTermMemory(frame);
  system.transferToLongTermMemory(frame, stopwatch.elapsedMs());
  system.saveFrame(frame, stopwatch.elapsedMs());
  return system.finishFrame(frame, stopwatch.elapsedMs());
}

LoopClosureCheck Rtabmap::addLoopClosure(const Link& link) {
  Impl& system = *impl_;
  if (system.closed) throw LogicError("Rtabmap::addLoopClosure: the map was closed");
  if (system.localizer.active())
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
  const LoopClosureDecision decision =
      system.loop_closures.place(system.memory.lastNodeId(), link, *system.optimizer);
  // What it added or undid is written at once, as one batch.
  if (decision.accepted || !decision.retracted.empty()) system.memory.commitFrame();
  LoopClosureCheck check;
  check.accepted = decision.accepted;
  check.pending = decision.pending;
  check.reason = decision.reason;
  check.added = decision.added;
  check.retracted = decision.retracted;
  return check;
}

void Rtabmap::setLocalization(bool enabled) {
  Impl& system = *impl_;
  if (system.closed) throw LogicError("Rtabmap::setLocalization: the map was closed");
  if (enabled == system.localizer.active()) return;
  if (!enabled) {
    // The map's own posterior comes back, and mapping goes on as a new session: the odometry
    // between the last mapped node and the next frame is not known.
    system.recognition.restore(system.localizer.stop());
    system.memory.startNewSession();
    return;
  }
  // The map's frame: the global optimisation of every stored node (the paper's global map),
  // the part joined to the newest node (other sessions keep their own odometry frames).
  system.memory.flushStorage();
  const PoseGraph graph = storage::loadStoredGraph(*system.storage);
  std::map<NodeId, Transform> map_poses;
  if (!graph.poses.empty()) {
    const std::map<NodeId, Transform> poses =
        graph::optimizeGlobalGraph(graph, *system.optimizer).poses;
    for (const NodeId id : graph::connectedComponent(graph, graph::newestNode(graph)))
      map_poses.emplace(id, poses.at(id));
  }
  system.localizer.start(std::move(map_poses), system.recognition.state());
}

bool Rtabmap::localization() const {
  return impl_->localizer.active();
}

void Rtabmap::startNewSession() {
  if (impl_->closed) throw LogicError("Rtabmap::startNewSession: the map was closed");
  if (impl_->localizer.active()) {  // the odometry starts again: its correction is unknown
    impl_->localizer.forgetCorrection();
    return;
  }
  impl_->memory.startNewSession();
}

void Rtabmap::close() {
  Impl& system = *impl_;
  if (system.closed) return;
  system.closed = true;
  // The map resumes as it was mapped, not as it was localized in (the mode itself stays on:
  // localization() still says so after close()).
  if (system.localizer.active()) system.recognition.restore(system.localizer.mappingState());
  const RecognitionState recognition = system.recognition.state();
  storage::ResumeState state;
  state.posterior = recognition.posterior;
  state.last_loop_closure_id = system.memory.lastLoopClosureId();
  state.previous_hypothesis_value = recognition.previous_hypothesis_value;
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
  PoseGraph loaded = storage::loadStoredGraph(*impl_->storage);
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
  for (const auto& [id, placed] : system.loop_closures.placedNodes(newest))
    graph.poses.emplace(id, placed.pose);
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
  return impl_->recognition.posterior();
}

}  // namespace engram
