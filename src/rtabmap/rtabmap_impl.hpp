// The components of Rtabmap and the stages of Rtabmap::process (docs/architecture.md). Each
// component owns its state; the stages (stages.cpp) pass the frame's data between them
// through a FrameContext. Private to Rtabmap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "engram/rtabmap.hpp"
#include "frame_context.hpp"
#include "localization.hpp"
#include "loop_closure_acceptor.hpp"
#include "place_recognition.hpp"
#include "scan_loop_search.hpp"
#include "scan_matcher.hpp"

namespace engram {

struct Rtabmap::Impl {
  Impl(const RtabmapOptions& opts, std::unique_ptr<storage::Storage> ltm);

  // The stages of process(), in order.
  void extractFeatures(FrameContext& frame) const;
  void updateMemory(FrameContext& frame);
  void refineOdometry(FrameContext& frame);
  void computeLikelihood(FrameContext& frame) const;
  void updatePosterior(FrameContext& frame);
  void selectLoopHypothesis(FrameContext& frame);
  void verifyLoopClosure(FrameContext& frame) const;
  void optimizeLocalMap(FrameContext& frame);
  void detectProximityLoopClosures(FrameContext& frame);
  bool acceptScanLoopClosure(FrameContext& frame, const Link& link,
                             std::vector<NodeId>& accepted);
  void retrieveFromLongTermMemory(FrameContext& frame);
  void transferToLongTermMemory(FrameContext& frame, double frame_time_ms);
  void saveFrame(FrameContext& frame, double frame_time_ms);
  /// The frame's ProcessResult, built from its context.
  ProcessResult finishFrame(FrameContext& frame, double frame_time_ms);

  /// Localization mode's path through the stages (nothing of the map changes).
  ProcessResult localize(const SensorData& data);

  RtabmapOptions options;
  std::unique_ptr<storage::Storage> storage;  // declared before memory: outlives it
  features::FeatureExtractor extractor;
  memory::Memory memory;
  std::unique_ptr<graph::Optimizer> optimizer;  // the local map's and the global map's
  PlaceRecognition recognition;
  LoopClosureAcceptor loop_closures;
  ScanMatcher scan_matcher;
  ScanLoopSearch scan_loops;
  Localizer localizer;
  std::size_t frames_processed = 0;
  std::int64_t frame_index = 0;  // over the whole database, for the statistics
  // The last frame's write, stored with the next frame's statistics (StageTimes::storage_ms).
  double previous_storage_ms = 0.0;
  bool closed = false;
};

}  // namespace engram
