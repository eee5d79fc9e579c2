#include "engram/eval/loop_closure_evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "engram/core/errors.hpp"

namespace engram::eval {
namespace {

// Throws DataError unless every frame and match lies in the ground truth and no frame repeats.
void checkDetections(const io::LoopClosureGroundTruth& ground_truth,
                     const std::vector<FrameDetection>& detections) {
  const std::size_t frame_count = ground_truth.frameCount();
  const auto outside = [frame_count](const char* field, std::size_t frame, std::size_t value) {
    return DataError("detection of frame " + std::to_string(frame) + ": " + field + " = " +
                     std::to_string(value) + ", violated: < " + std::to_string(frame_count) +
                     " (frames of the ground truth)");
  };
  std::vector<bool> seen(frame_count, false);
  for (const FrameDetection& detection : detections) {
    if (detection.frame >= frame_count) throw outside("frame", detection.frame, detection.frame);
    if (detection.match && *detection.match >= frame_count) {
      throw outside("match", detection.frame, *detection.match);
    }
    if (detection.hypothesis_frame && *detection.hypothesis_frame >= frame_count) {
      throw outside("hypothesis_frame", detection.frame, *detection.hypothesis_frame);
    }
    if (seen[detection.frame]) {
      throw DataError("detection of frame " + std::to_string(detection.frame) +
                      ": reported twice, violated: one detection per frame");
    }
    seen[detection.frame] = true;
  }
}

// True when accepting `match` for `frame` is a true positive.
bool isTruePositive(const io::LoopClosureGroundTruth& ground_truth, std::size_t frame,
                    std::size_t match) {
  return ground_truth.hasLoopClosure(frame) && ground_truth.isLoopClosure(frame, match);
}

// A recorded hypothesis that a threshold could accept, with its verdict when accepted.
struct Candidate {
  double value = 0.0;
  bool true_positive = false;
};

// The lowest recorded value at which everything accepted is a true positive, and the number of
// true positives there; std::nullopt when the first accepted candidate is already wrong.
std::optional<std::pair<double, std::size_t>> lowestCleanThreshold(
    std::vector<Candidate> candidates) {
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.value > b.value; });
  std::optional<std::pair<double, std::size_t>> best;
  std::size_t true_positives = 0;
  std::size_t index = 0;
  while (index < candidates.size()) {
    // All candidates of one value are accepted together.
    const double value = candidates[index].value;
    bool group_is_clean = true;
    std::size_t group_true_positives = 0;
    for (; index < candidates.size() && candidates[index].value == value; ++index) {
      group_is_clean = group_is_clean && candidates[index].true_positive;
      ++group_true_positives;
    }
    if (!group_is_clean) break;
    true_positives += group_true_positives;
    best = std::make_pair(value, true_positives);
  }
  return best;
}

}  // namespace

LoopClosureScore scoreDetections(const io::LoopClosureGroundTruth& ground_truth,
                                 const std::vector<FrameDetection>& detections) {
  checkDetections(ground_truth, detections);
  LoopClosureScore score;
  score.frames = detections.size();
  score.loop_frames = ground_truth.framesWithLoopClosure();
  for (const FrameDetection& detection : detections) {
    if (!detection.match) continue;
    if (isTruePositive(ground_truth, detection.frame, *detection.match)) {
      ++score.true_positives;
    } else {
      ++score.false_positives;
    }
  }
  const std::size_t accepted = score.true_positives + score.false_positives;
  score.precision = accepted == 0
                        ? 1.0
                        : static_cast<double>(score.true_positives) / static_cast<double>(accepted);
  score.recall = score.loop_frames == 0 ? 1.0
                                        : static_cast<double>(score.true_positives) /
                                              static_cast<double>(score.loop_frames);
  return score;
}

std::vector<FrameDetection> redecideDetections(const std::vector<FrameDetection>& detections,
                                               double threshold) {
  std::vector<FrameDetection> redecided = detections;
  for (FrameDetection& detection : redecided) {
    const bool accepted = detection.hypothesis_frame && std::isfinite(detection.hypothesis_value) &&
                          detection.hypothesis_value >= threshold;
    detection.match = accepted ? detection.hypothesis_frame : std::nullopt;
  }
  return redecided;
}

PrecisionSweep bestRecallAtFullPrecision(const io::LoopClosureGroundTruth& ground_truth,
                                         const std::vector<FrameDetection>& detections) {
  checkDetections(ground_truth, detections);
  std::vector<Candidate> candidates;
  std::optional<double> highest_value;
  for (const FrameDetection& detection : detections) {
    if (!detection.hypothesis_frame || !std::isfinite(detection.hypothesis_value)) continue;
    candidates.push_back({detection.hypothesis_value, isTruePositive(ground_truth, detection.frame,
                                                                     *detection.hypothesis_frame)});
    highest_value =
        std::max(highest_value.value_or(detection.hypothesis_value), detection.hypothesis_value);
  }
  PrecisionSweep sweep;
  const std::optional<std::pair<double, std::size_t>> clean =
      lowestCleanThreshold(std::move(candidates));
  sweep.threshold = clean ? clean->first : 1.0 + highest_value.value_or(0.0);
  sweep.score = scoreDetections(ground_truth, redecideDetections(detections, sweep.threshold));
  return sweep;
}

std::vector<FrameDetection> detectionsFromStatistics(
    const std::vector<storage::FrameStatistics>& statistics, std::size_t* unmapped) {
  std::map<NodeId, std::size_t> creator;  // node -> 0-based frame that made it
  for (const storage::FrameStatistics& row : statistics) {
    if (row.frame_index < 1) {
      throw DataError("frame statistics: frame_index " + std::to_string(row.frame_index) +
                      " (node " + std::to_string(row.node_id) + "), violated: >= 1");
    }
    if (row.node_id != kInvalidNodeId)
      creator.emplace(row.node_id, static_cast<std::size_t>(row.frame_index - 1));
  }
  std::size_t missing = 0;
  const auto frameOf = [&](NodeId id) -> std::optional<std::size_t> {
    if (id == kInvalidNodeId) return std::nullopt;
    const auto it = creator.find(id);
    if (it == creator.end()) {
      ++missing;
      return std::nullopt;
    }
    return it->second;
  };
  std::vector<FrameDetection> detections;
  detections.reserve(statistics.size());
  for (const storage::FrameStatistics& row : statistics) {
    FrameDetection detection;
    detection.frame = static_cast<std::size_t>(row.frame_index - 1);
    detection.match = frameOf(row.loop_closure_id);
    detection.hypothesis_frame = frameOf(row.hypothesis_id);
    detection.hypothesis_value = row.hypothesis_value;
    detections.push_back(detection);
  }
  if (unmapped != nullptr) *unmapped = missing;
  return detections;
}

}  // namespace engram::eval
