// The stages of Rtabmap::process, in order (docs/architecture.md, "Per-frame data flow"). Each
// reads the outputs of earlier stages from the frame's context, asks the components, and
// writes its own output and time.
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "local_map/proximity.hpp"
#include "node_geometry.hpp"
#include "rtabmap_impl.hpp"
#include "stopwatch.hpp"

namespace engram {
namespace {

// What became of the frame's loop-closure candidate: accepted, or rejected (by its
// verification or by the local map) with the reason.
struct CandidateOutcome {
  NodeId accepted = kInvalidNodeId;
  NodeId rejected = kInvalidNodeId;
  std::string reason;
};

CandidateOutcome outcomeOf(const FrameContext& frame) {
  CandidateOutcome outcome;
  if (frame.candidate == kInvalidNodeId) return outcome;
  if (!frame.verification.link) {
    outcome.rejected = frame.candidate;
    outcome.reason = frame.verification.rejection_reason;
  } else if (frame.candidate_decision.accepted) {
    outcome.accepted = frame.candidate;
  } else {
    outcome.rejected = frame.candidate;
    outcome.reason = frame.candidate_decision.reason;
  }
  return outcome;
}

// The frame's pose and odometry correction after `decision` placed its node.
void applyCorrection(FrameContext& frame, const LoopClosureAcceptor& acceptor,
                     const LoopClosureDecision& decision) {
  if (const std::optional<OdometryCorrection> correction =
          acceptor.correction(decision, frame.update.node_id, frame.data)) {
    frame.map_to_odometry = correction->map_to_odometry;
    frame.pose = correction->pose;
  }
}

}  // namespace

void Rtabmap::Impl::extractFeatures(FrameContext& frame) const {
  const Stopwatch stopwatch;
  frame.features = extractor.extract(frame.data);
  frame.times.features_ms = stopwatch.elapsedMs();
}

void Rtabmap::Impl::updateMemory(FrameContext& frame) {
  const Stopwatch stopwatch;
  frame.update = memory.update(frame.data, frame.features);
  frame.map_id = memory.currentMapId();
  frame.bad_signature = memory.node(frame.update.node_id)->bad;
  frame.times.memory_ms = stopwatch.elapsedMs();
}

// LocalMapOptions::icp_odometry_refinement; the frame's scan is kept for later frames' scan
// matching while its node is in RAM.
void Rtabmap::Impl::refineOdometry(FrameContext& frame) {
  const Stopwatch stopwatch;
  if (!frame.update.merged && !frame.data.scan.empty()) {
    scan_matcher.remember(frame.update.node_id, frame.data.scan);
    frame.odometry_refined =
        scan_matcher.refineNeighborLink(memory, frame.update.node_id, frame.data);
  }
  frame.times.odometry_refinement_ms = stopwatch.elapsedMs();
}

// Notes section 4: raw TF-IDF (or similarity) scores of the non-bad WM nodes, adjusted with
// the virtual place. Empty when the frame's node is bad or WM is empty: no detection then.
void Rtabmap::Impl::computeLikelihood(FrameContext& frame) const {
  const Stopwatch stopwatch;
  const memory::Node& node = *memory.node(frame.update.node_id);
  frame.likelihood = recognition.likelihood(memory, node.word_counts, node.bad, memory.size());
  frame.times.likelihood_ms = stopwatch.elapsedMs();
}

void Rtabmap::Impl::updatePosterior(FrameContext& frame) {
  const Stopwatch stopwatch;
  frame.detected = recognition.updatePosterior(memory, frame.likelihood);
  frame.times.posterior_ms = stopwatch.elapsedMs();
}

// Notes section 4: the hypothesis is a loop-closure candidate when its value is >= H (and
// passes the optional ratio test). A hypothesis already linked to the frame's node (its
// odometry neighbour, possible with S = 1) is the previous place, not a loop closure. Without
// a detection the posterior is the previous frame's: no hypothesis for this one.
void Rtabmap::Impl::selectLoopHypothesis(FrameContext& frame) {
  const Stopwatch stopwatch;
  if (frame.detected) {
    frame.hypothesis = recognition.hypothesis();
    const NodeId id = frame.hypothesis.id;
    const bool already_linked =
        id != kInvalidNodeId && memory.node(frame.update.node_id)->links.count(id) > 0;
    if (recognition.acceptAsCandidate(frame.hypothesis, !frame.bad_signature && !already_linked))
      frame.candidate = id;
  }
  frame.times.hypothesis_ms = stopwatch.elapsedMs();
}

// Notes section 5: a candidate becomes a link only when the two nodes' geometry agrees. When
// neither node has depth and neither has odometry, the link is appearance-only (no metric
// transform); with odometry such a candidate is rejected.
void Rtabmap::Impl::verifyLoopClosure(FrameContext& frame) const {
  const Stopwatch stopwatch;
  if (frame.candidate != kInvalidNodeId) {
    const NodeId id = frame.update.node_id;
    Link link;
    link.from = id;
    link.to = frame.candidate;
    link.kind = LinkKind::kGlobalLoopClosure;
    const memory::Node& query = *memory.node(id);
    const memory::Node& loop = *memory.node(frame.candidate);
    // The visual step needs depth on one side; scans alone give no guess to start ICP from.
    const bool has_geometry = !query.points.empty() || !loop.points.empty();
    // With odometry the map is metric: a link without a transform would pull the two poses
    // together in the graph, so an unverifiable candidate is rejected, not linked.
    const bool metric = query.odometry_pose.has_value() || loop.odometry_pose.has_value();
    if (has_geometry) {
      // The frame's own sensor data for its new node, the stored one for an older node.
      const registration::NodeGeometry query_geometry =
          frame.update.merged ? storedGeometry(memory, *storage, id)
                              : frameGeometry(query.keypoints, query.points, frame.data);
      const registration::NodeRegistration registration =
          recognition.verify(query_geometry, query.words,
                             storedGeometry(memory, *storage, frame.candidate), loop.words);
      if (registration.accepted()) {
        link.transform = registration.result.transform;
        link.information = registration.result.information;
        frame.verification.link = link;
        frame.verification.registration = registration.result;
      } else {
        frame.verification.rejection_reason = registration.result.message;
      }
    } else if (metric) {
      frame.verification.rejection_reason =
          "neither node has depth: the loop closure cannot be verified";
    } else {
      frame.verification.link = link;
    }
  }
  frame.times.verification_ms = stopwatch.elapsedMs();
}

// Notes section 6: the node is placed in the local map and a verified loop closure is
// checked against it (LoopClosureAcceptor).
void Rtabmap::Impl::optimizeLocalMap(FrameContext& frame) {
  const Stopwatch stopwatch;
  frame.candidate_decision =
      loop_closures.place(frame.update.node_id, frame.verification.link, *optimizer);
  const LoopClosureDecision& decision = frame.candidate_decision;
  frame.retracted_loop_closures = decision.retracted;
  frame.loop_closures = decision.added;
  applyCorrection(frame, loop_closures, decision);
  frame.times.optimization_ms = stopwatch.elapsedMs();
}

// A loop closure found by scan matching, through the one acceptor; when accepted, the node
// `candidate` is listed in `accepted` and the frame's pose corrected.
bool Rtabmap::Impl::acceptScanLoopClosure(FrameContext& frame, const Link& link,
                                          std::vector<NodeId>& accepted) {
  const LoopClosureDecision decision = loop_closures.place(link.from, link, *optimizer);
  frame.retracted_loop_closures.insert(frame.retracted_loop_closures.end(),
                                       decision.retracted.begin(), decision.retracted.end());
  if (!decision.accepted) return false;
  frame.loop_closures.insert(frame.loop_closures.end(), decision.added.begin(),
                             decision.added.end());
  accepted.push_back(link.to);
  applyCorrection(frame, loop_closures, decision);
  return true;
}

// Notes section 5, proximity by space: the new node's scan against the nearest node of each
// other pass through the place, started from their poses in the local map; a registration
// that converges is a loop closure, checked by the local map as the global ones. Then the scan
// loop closures (LocalMapOptions::scan_loop_closures): the loops beyond the proximity
// search's window in the local map (not when proximity closed one this frame), and other maps.
void Rtabmap::Impl::detectProximityLoopClosures(FrameContext& frame) {
  const Stopwatch stopwatch;
  const NodeId node = frame.update.node_id;
  const bool scan_node = !frame.update.merged && !frame.data.scan.empty() && frame.pose;
  const auto linkedNodes = [&] {
    std::set<NodeId> linked;
    for (const auto& [other, link] : memory.node(node)->links) linked.insert(other);
    return linked;
  };
  if (options.local_map.proximity_loop_closures && scan_node) {
    for (const NodeId candidate : proximityCandidates(loop_closures.placedNodes(node), node,
                                                      linkedNodes(), options.local_map)) {
      // The poses may have moved with a loop closure of this frame: read them again.
      const Transform guess =
          loop_closures.poses().at(node).inverse() * loop_closures.poses().at(candidate);
      const std::optional<Link> link =
          options.local_map.scan_loop_closures
              ? scan_loops.verifyProximity(memory, scan_matcher, node, frame.data.scan, candidate,
                                           guess.inverse())
              : scan_matcher.registerProximity(node, frame.data.scan, candidate, guess);
      if (link) acceptScanLoopClosure(frame, *link, frame.proximity_loop_closures);
    }
  }
  if (options.local_map.scan_loop_closures && scan_node) {
    for (const Link& link :
         scan_loops.search(memory, scan_matcher, node, frame.data.scan,
                           loop_closures.placedNodes(node), linkedNodes(),
                           frame.proximity_loop_closures.empty()))
      acceptScanLoopClosure(frame, link, frame.scan_loop_closures);
  }
  frame.times.proximity_ms = stopwatch.elapsedMs();
}

// Notes section 2: the places around the highest hypothesis come back from LTM, so that the
// next frames can recognise the neighbourhood the robot is returning to.
void Rtabmap::Impl::retrieveFromLongTermMemory(FrameContext& frame) {
  const Stopwatch stopwatch;
  frame.retrieved = memory.retrieve(frame.hypothesis.id).retrieved;
  frame.times.retrieval_ms = stopwatch.elapsedMs();
}

// Notes section 2: the time limit T (and the WM budget) bound the next frames' work.
void Rtabmap::Impl::transferToLongTermMemory(FrameContext& frame, double frame_time_ms) {
  const Stopwatch stopwatch;
  // The likelihood and the posterior over WM: the stages whose cost is proportional to WM
  // (TransferPolicy::kTimeBudget's cost per node). Not the memory update: its quantisation
  // costs about the same at 100 and 900 WM nodes (6-10 ms on the demo), and counted per node
  // it would make a smaller WM look dearer per node, the budget smaller, and so on to an
  // empty WM (measured: the demo's scaled-T run went down to 8 nodes).
  const double wm_scaling_ms = frame.times.likelihood_ms + frame.times.posterior_ms;
  frame.transferred = memory.transfer(memory::FrameCost{frame_time_ms, wm_scaling_ms});
  scan_matcher.forget(frame.transferred);
  scan_loops.forget(frame.transferred);
  frame.times.transfer_ms = stopwatch.elapsedMs();
}

// One storage batch per frame; the statistics time is the frame's up to this write, its
// storage time the previous frame's write (StageTimes::storage_ms).
void Rtabmap::Impl::saveFrame(FrameContext& frame, double frame_time_ms) {
  const Stopwatch stopwatch;
  const CandidateOutcome outcome = outcomeOf(frame);
  storage::FrameStatistics statistics;
  statistics.frame_index = ++frame_index;
  statistics.frame_id = frame.data.id;
  statistics.stamp = frame.data.stamp;
  statistics.node_id = frame.update.node_id;
  statistics.map_id = frame.map_id;
  statistics.hypothesis_id = frame.hypothesis.id;
  statistics.hypothesis_value = frame.hypothesis.value;
  statistics.loop_closure_id = outcome.accepted;
  statistics.rejected_loop_closure_id = outcome.rejected;
  statistics.rehearsal_merged = frame.update.merged;
  statistics.wm_size = static_cast<std::int64_t>(memory.workingMemory().size());
  statistics.stm_size = static_cast<std::int64_t>(memory.shortTermMemory().size());
  statistics.ltm_size = static_cast<std::int64_t>(memory.longTermMemorySize());
  statistics.dictionary_size = static_cast<std::int64_t>(memory.dictionary().size());
  statistics.words = static_cast<std::int64_t>(frame.features.keypoints.size());
  statistics.retrieved = static_cast<std::int64_t>(frame.retrieved.size());
  statistics.transferred = static_cast<std::int64_t>(frame.transferred.size());
  // Every stage time at once (engram/core/stage_times.hpp); the two this row cannot hold
  // as they will be are replaced: the write's, still to come, and the total, still running.
  static_cast<StageTimes&>(statistics) = frame.times;
  statistics.storage_ms = previous_storage_ms;
  statistics.total_ms = frame_time_ms;
  statistics.local_map_size =
      static_cast<std::int64_t>(loop_closures.localMapNodes(frame.update.node_id).size());
  statistics.time_limit_ms = options.memory.time_limit_ms;
  memory.commitFrame(statistics);
  frame.times.storage_ms = stopwatch.elapsedMs();
  previous_storage_ms = frame.times.storage_ms;
}

ProcessResult Rtabmap::Impl::finishFrame(FrameContext& frame, double frame_time_ms) {
  const CandidateOutcome outcome = outcomeOf(frame);
  ProcessResult result;
  result.frames_processed = ++frames_processed;
  result.map_id = frame.map_id;
  result.node_id = frame.update.node_id;
  result.loop_closure_id = outcome.accepted;
  result.rejected_loop_closure_id = outcome.rejected;
  result.rejection_reason = outcome.reason;
  result.loop_closure_registration = frame.verification.registration;
  result.hypothesis_id = frame.hypothesis.id;
  result.hypothesis_value = frame.hypothesis.value;
  result.rehearsal_merged = frame.update.merged;
  result.rehearsal_similarity = frame.update.rehearsal_similarity;
  result.bad_signature = frame.bad_signature;
  result.working_memory_size = memory.workingMemory().size();
  result.short_term_memory_size = memory.shortTermMemory().size();
  result.dictionary_size = memory.dictionary().size();
  result.long_term_memory_size = memory.longTermMemorySize();
  result.retrieved = std::move(frame.retrieved);
  result.transferred = std::move(frame.transferred);
  result.words = frame.features.keypoints.size();
  result.pose = frame.pose;
  result.map_to_odometry = frame.map_to_odometry;
  result.loop_closures = std::move(frame.loop_closures);
  result.retracted_loop_closures = std::move(frame.retracted_loop_closures);
  result.proximity_loop_closures = std::move(frame.proximity_loop_closures);
  result.scan_loop_closures = std::move(frame.scan_loop_closures);
  result.odometry_refined = frame.odometry_refined;
  result.times = frame.times;
  result.times.total_ms = frame_time_ms;
  return result;
}

// Localization mode: the stages of process() up to the verified hypothesis, on the frame's
// words looked up in the dictionary (Localizer); nothing of the map changes.
ProcessResult Rtabmap::Impl::localize(const SensorData& data) {
  const Stopwatch stopwatch;
  FrameContext frame(data);
  frame.map_id = memory.currentMapId();
  extractFeatures(frame);
  localizer.localize(frame, memory, *storage, recognition, options.memory,
                     options.features.max_features);
  return finishFrame(frame, stopwatch.elapsedMs());
}

}  // namespace engram
