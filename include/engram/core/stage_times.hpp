// The stages of Rtabmap::process() and their wall times: one list that the result
// (ProcessResult::times), the stored frame statistics (storage::FrameStatistics), the
// database columns and the report all follow, so that a stage added here is timed, stored and
// reported everywhere. Here in core because storage must not depend on the facade.
#pragma once

#include <array>
#include <cstddef>

namespace engram {

/// Wall time of each stage of process(), milliseconds, in the order the stages run.
struct StageTimes {
  double features_ms = 0.0;             ///< Keypoints, descriptors, 3D points.
  double memory_ms = 0.0;               ///< Quantisation, new node, rehearsal, STM -> WM.
  double odometry_refinement_ms = 0.0;  ///< ICP of the neighbour link (icp_odometry_refinement).
  double likelihood_ms = 0.0;           ///< Raw and adjusted likelihood over WM.
  double posterior_ms = 0.0;            ///< Bayes filter update.
  double hypothesis_ms = 0.0;           ///< Hypothesis selection (Bayes filter thresholds).
  double verification_ms = 0.0;  ///< Geometric verification of the hypothesis (registration).
  double optimization_ms = 0.0;  ///< The local map placed and, on a loop closure, optimised.
  double proximity_ms = 0.0;     ///< Proximity loop closures (ICP, graph check).
  double retrieval_ms = 0.0;     ///< Nodes brought back from LTM around the hypothesis.
  double transfer_ms = 0.0;      ///< Nodes moved from WM to LTM.
  /// The frame's batch written to (or queued for) the LTM. The frame's statistics row is part
  /// of that batch and cannot hold the time of its own write: a stored row carries the write
  /// of the frame before it (0 in the first frame a process writes).
  double storage_ms = 0.0;
  double total_ms = 0.0;  ///< The whole call (not a stage: the stages and what lies between).
};

/// One stage: its name (also the frame_statistics column and the report's key) and its field.
struct Stage {
  const char* name;
  double StageTimes::*time;
};

/// Every stage, in the order of StageTimes (total_ms is not a stage).
inline constexpr std::array<Stage, 12> kStages = {{
    {"features_ms", &StageTimes::features_ms},
    {"memory_ms", &StageTimes::memory_ms},
    {"odometry_refinement_ms", &StageTimes::odometry_refinement_ms},
    {"likelihood_ms", &StageTimes::likelihood_ms},
    {"posterior_ms", &StageTimes::posterior_ms},
    {"hypothesis_ms", &StageTimes::hypothesis_ms},
    {"verification_ms", &StageTimes::verification_ms},
    {"optimization_ms", &StageTimes::optimization_ms},
    {"proximity_ms", &StageTimes::proximity_ms},
    {"retrieval_ms", &StageTimes::retrieval_ms},
    {"transfer_ms", &StageTimes::transfer_ms},
    {"storage_ms", &StageTimes::storage_ms},
}};

// A field added to StageTimes without its entry in kStages would be timed but neither stored
// nor reported: the struct holds exactly the listed stages and total_ms.
static_assert(sizeof(StageTimes) == (kStages.size() + 1) * sizeof(double),
              "every StageTimes field but total_ms has its entry in kStages");

}  // namespace engram
