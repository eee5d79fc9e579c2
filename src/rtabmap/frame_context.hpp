// What the stages of Rtabmap::process hand each other for one frame (docs/architecture.md):
// each stage reads the outputs of earlier ones and writes its own, and the frame's
// ProcessResult is built from it once, at the end. Private to Rtabmap.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/link.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/features/feature_extractor.hpp"
#include "engram/loop/bayes_filter.hpp"
#include "engram/memory/memory.hpp"
#include "engram/registration/registration_result.hpp"
#include "engram/rtabmap.hpp"
#include "loop_closure_acceptor.hpp"

namespace engram {

/// verifyLoopClosure's output: the candidate as a verified link, or why it is not one.
struct Verification {
  std::optional<Link> link;
  /// The registration, when it succeeded (absent in appearance-only mode).
  std::optional<registration::RegistrationResult> registration;
  std::string rejection_reason;
};

struct FrameContext {
  explicit FrameContext(const SensorData& frame) : data(frame) {}
  FrameContext(SensorData&&) = delete;  // the context refers to the frame: not a temporary

  const SensorData& data;
  StageTimes times;

  // extractFeatures
  features::ImageFeatures features;
  // updateMemory (kInvalidNodeId node in localization mode, which makes none)
  memory::UpdateResult update;
  MapId map_id = 0;
  bool bad_signature = false;
  // refineOdometry
  bool odometry_refined = false;
  // computeLikelihood, updatePosterior: `detected` when the posterior was updated
  std::map<NodeId, double> likelihood;
  bool detected = false;
  // selectLoopHypothesis: the hypothesis (when detected) and the loop-closure candidate
  loop::Hypothesis hypothesis;
  NodeId candidate = kInvalidNodeId;
  // verifyLoopClosure
  Verification verification;
  // optimizeLocalMap: the local map's decision on the verified candidate
  LoopClosureDecision candidate_decision;
  // optimizeLocalMap, detectProximityLoopClosures: every link added and removed, the
  // proximity loop closures' nodes, and the robot's corrected pose
  std::vector<Link> loop_closures;
  std::vector<Link> retracted_loop_closures;
  std::vector<NodeId> proximity_loop_closures;
  std::vector<NodeId> scan_loop_closures;
  std::optional<Transform> pose;
  Transform map_to_odometry = Transform::Identity();
  // retrieveFromLongTermMemory, transferToLongTermMemory
  std::vector<NodeId> retrieved;
  std::vector<NodeId> transferred;
};

}  // namespace engram
