// Scoring of loop-closure detections against a ground-truth matrix: true/false positives,
// precision, recall, and the best recall at 100 % precision over a threshold sweep.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "engram/export.hpp"
#include "engram/io/loop_closure_ground_truth.hpp"
#include "engram/storage/storage.hpp"

namespace engram::eval {

/// What a detector did with one query frame. Frame numbers are 0-based indices into the
/// ground truth (row / column of the matrix).
struct FrameDetection {
  std::size_t frame = 0;                        ///< The query frame.
  std::optional<std::size_t> match;             ///< The accepted loop-closure frame, if any.
  double hypothesis_value = 0.0;                ///< Value of the highest hypothesis, [0, 1].
  std::optional<std::size_t> hypothesis_frame;  ///< Frame of the highest hypothesis, even if
                                                ///< not accepted; none when there was none.
};

/// Counts and rates of one scoring.
struct LoopClosureScore {
  std::size_t frames = 0;           ///< Detections scored (query frames).
  std::size_t loop_frames = 0;      ///< Ground-truth frames with at least one loop closure.
  std::size_t true_positives = 0;   ///< Accepted with a ground-truth column.
  std::size_t false_positives = 0;  ///< Accepted with a wrong column, or on a frame without loop.
  /// TP / (TP + FP); 1 when nothing was accepted (no wrong claim was made).
  double precision = 1.0;
  /// TP / loop_frames; 1 when the ground truth has no loop closure (nothing was missed).
  double recall = 1.0;
};

/// Scores `detections` against `ground_truth` (lcd/ rule of the data README): a detection on
/// a frame whose row is not empty is a true positive when its match is one of the row's
/// columns, a false positive otherwise; a detection on a frame whose row is empty is a false
/// positive; a loop frame without detection is missed. Frames the detector never reported
/// count as missed too, so recall is always relative to every loop frame of the ground truth.
/// Throws DataError when a frame or match is outside the ground truth or a frame is reported
/// twice. O(detections + ground-truth size).
ENGRAM_EXPORT LoopClosureScore scoreDetections(const io::LoopClosureGroundTruth& ground_truth,
                                               const std::vector<FrameDetection>& detections);

/// A threshold of a sweep and the score it gives.
struct PrecisionSweep {
  double threshold = 0.0;
  LoopClosureScore score;
};

/// Re-decides every frame with threshold t: the frame accepts its `hypothesis_frame` when it
/// has one and a finite `hypothesis_value >= t` (the recorded `match` is ignored; NaN and
/// infinite values are never accepted). Sweeping t over the
/// distinct finite recorded values, returns the threshold that reaches precision 1 with the
/// highest recall, the lowest such threshold on a tie. When no threshold reaches precision 1
/// with at least one true positive, returns threshold = 1 + the highest recorded value (1 when
/// none), at which nothing is accepted: precision 1, recall 0 (1 without loop frames).
///
/// This approximates re-running the detector with loop threshold t: in the real system an
/// accepted loop closure moves weights and links, which changes the hypotheses of later
/// frames; here the recorded hypotheses are kept as they were. O(n log n) plus one scoring.
/// Throws DataError like scoreDetections.
ENGRAM_EXPORT PrecisionSweep bestRecallAtFullPrecision(
    const io::LoopClosureGroundTruth& ground_truth, const std::vector<FrameDetection>& detections);

/// The detections re-decided with `threshold` as described above (for tools and tests).
ENGRAM_EXPORT std::vector<FrameDetection> redecideDetections(
    const std::vector<FrameDetection>& detections, double threshold);

/// The detections recorded in a database's per-frame statistics, numbered as the ground truth
/// of a run over every frame of every session in order: frame = frame_index - 1, and a node
/// (loop closure, hypothesis) is the frame that created it, the first frame whose row names it.
/// A loop closure or hypothesis on a node that no row created (e.g. a node of a database the
/// statistics do not cover) has no frame: the detection's match (or hypothesis) is then left
/// out and `unmapped` (when given) counts it.
ENGRAM_EXPORT std::vector<FrameDetection> detectionsFromStatistics(
    const std::vector<storage::FrameStatistics>& statistics, std::size_t* unmapped = nullptr);

}  // namespace engram::eval
