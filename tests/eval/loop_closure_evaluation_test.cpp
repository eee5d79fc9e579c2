#include "engram/eval/loop_closure_evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/io/loop_closure_ground_truth.hpp"
#include "test_data.hpp"

namespace engram::eval {
namespace {

/// A size x size ground truth with a loop closure at each (query, match) of `loops`.
io::LoopClosureGroundTruth makeGroundTruth(int size,
                                           const std::vector<std::pair<int, int>>& loops) {
  cv::Mat matrix = cv::Mat::zeros(size, size, CV_8UC1);
  for (const auto& [query, match] : loops) matrix.at<std::uint8_t>(query, match) = 255;
  return io::LoopClosureGroundTruth(matrix);
}

FrameDetection detection(std::size_t frame, std::optional<std::size_t> match, double value,
                         std::optional<std::size_t> hypothesis_frame) {
  return FrameDetection{frame, match, value, hypothesis_frame};
}

/// Frames 3, 4 and 5 close loops (3->0; 4->0 and 4->1; 5->2).
io::LoopClosureGroundTruth sixFrames() {
  return makeGroundTruth(6, {{3, 0}, {4, 0}, {4, 1}, {5, 2}});
}

/// A run over sixFrames() with threshold 0.25: frame 2 (no loop) accepts frame 0 (FP), frames 3
/// and 4 accept right frames (TP), frame 5's best hypothesis is wrong and below the threshold.
std::vector<FrameDetection> sixFrameRun() {
  return {detection(0, std::nullopt, 0.0, std::nullopt),
          detection(1, std::nullopt, 0.05, 0),
          detection(2, 0, 0.3, 0),
          detection(3, 0, 0.9, 0),
          detection(4, 1, 0.6, 1),
          detection(5, std::nullopt, 0.2, 1)};
}

TEST(LoopClosureScore, CountsTruePositivesFalsePositivesAndMisses) {
  const LoopClosureScore score = scoreDetections(sixFrames(), sixFrameRun());
  EXPECT_EQ(score.frames, 6U);
  EXPECT_EQ(score.loop_frames, 3U);
  EXPECT_EQ(score.true_positives, 2U);
  EXPECT_EQ(score.false_positives, 1U);
  EXPECT_DOUBLE_EQ(score.precision, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(score.recall, 2.0 / 3.0);
}

TEST(LoopClosureScore, WrongColumnOnALoopFrameIsAFalsePositive) {
  const LoopClosureScore score =
      scoreDetections(sixFrames(), {detection(5, 1, 0.5, 1), detection(4, 0, 0.5, 0)});
  EXPECT_EQ(score.true_positives, 1U);
  EXPECT_EQ(score.false_positives, 1U);
  EXPECT_DOUBLE_EQ(score.precision, 0.5);
  EXPECT_DOUBLE_EQ(score.recall, 1.0 / 3.0);
}

TEST(LoopClosureScore, NothingAcceptedHasPrecisionOneAndRecallZero) {
  const LoopClosureScore score = scoreDetections(sixFrames(), {detection(3, std::nullopt, 0.9, 0)});
  EXPECT_EQ(score.true_positives + score.false_positives, 0U);
  EXPECT_EQ(score.precision, 1.0);
  EXPECT_EQ(score.recall, 0.0);
}

TEST(LoopClosureScore, UnreportedLoopFramesCountAsMissed) {
  const LoopClosureScore score = scoreDetections(sixFrames(), {detection(3, 0, 0.9, 0)});
  EXPECT_EQ(score.frames, 1U);
  EXPECT_EQ(score.loop_frames, 3U);
  EXPECT_DOUBLE_EQ(score.recall, 1.0 / 3.0);
}

TEST(LoopClosureScore, GroundTruthWithoutLoopsHasRecallOne) {
  const io::LoopClosureGroundTruth none = makeGroundTruth(3, {});
  const LoopClosureScore clean = scoreDetections(none, {detection(2, std::nullopt, 0.1, 0)});
  EXPECT_EQ(clean.loop_frames, 0U);
  EXPECT_EQ(clean.recall, 1.0);
  EXPECT_EQ(clean.precision, 1.0);
  const LoopClosureScore wrong = scoreDetections(none, {detection(2, 0, 0.1, 0)});
  EXPECT_EQ(wrong.false_positives, 1U);
  EXPECT_EQ(wrong.precision, 0.0);
}

TEST(LoopClosureScore, InconsistentDetectionsAreDataErrors) {
  const io::LoopClosureGroundTruth ground_truth = sixFrames();
  EXPECT_THROW(scoreDetections(ground_truth, {detection(6, std::nullopt, 0.0, std::nullopt)}),
               DataError);
  EXPECT_THROW(scoreDetections(ground_truth, {detection(3, 9, 0.5, 0)}), DataError);
  EXPECT_THROW(scoreDetections(ground_truth, {detection(3, 0, 0.5, 7)}), DataError);
  EXPECT_THROW(scoreDetections(ground_truth, {detection(3, 0, 0.5, 0), detection(3, 0, 0.5, 0)}),
               DataError);
  EXPECT_THROW(bestRecallAtFullPrecision(ground_truth, {detection(8, std::nullopt, 0.5, 0)}),
               DataError);
  try {
    scoreDetections(ground_truth, {detection(3, 9, 0.5, 0)});
  } catch (const DataError& error) {
    EXPECT_NE(std::string(error.what()).find("frame 3"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("match = 9"), std::string::npos) << error.what();
  }
}

TEST(RedecideDetections, AcceptsTheHypothesisAtOrAboveTheThreshold) {
  const std::vector<FrameDetection> redecided = redecideDetections(sixFrameRun(), 0.2);
  ASSERT_EQ(redecided.size(), 6U);
  EXPECT_EQ(redecided[0].match, std::nullopt);  // no hypothesis at all
  EXPECT_EQ(redecided[1].match, std::nullopt);  // 0.05 < 0.2
  EXPECT_EQ(redecided[2].match, std::optional<std::size_t>(0));
  EXPECT_EQ(redecided[5].match, std::optional<std::size_t>(1));  // 0.2 >= 0.2
  EXPECT_EQ(redecideDetections({detection(1, 0, std::nan(""), 0)}, 0.0)[0].match, std::nullopt);
}

TEST(PrecisionSweep, FindsTheLowestThresholdAtFullPrecision) {
  const PrecisionSweep sweep = bestRecallAtFullPrecision(sixFrames(), sixFrameRun());
  EXPECT_EQ(sweep.threshold, 0.6);
  EXPECT_EQ(sweep.score.true_positives, 2U);
  EXPECT_EQ(sweep.score.false_positives, 0U);
  EXPECT_EQ(sweep.score.precision, 1.0);
  EXPECT_DOUBLE_EQ(sweep.score.recall, 2.0 / 3.0);
}

TEST(PrecisionSweep, IgnoresTheRecordedMatches) {
  std::vector<FrameDetection> run = sixFrameRun();
  for (FrameDetection& frame : run) frame.match = std::nullopt;
  const PrecisionSweep sweep = bestRecallAtFullPrecision(sixFrames(), run);
  EXPECT_EQ(sweep.threshold, 0.6);
  EXPECT_EQ(sweep.score.true_positives, 2U);
}

TEST(PrecisionSweep, ATieWithAWrongHypothesisStopsTheSweep) {
  // Frame 4 (right) and frame 2 (wrong) share the value 0.6: both are accepted together.
  std::vector<FrameDetection> run = sixFrameRun();
  run[2].hypothesis_value = 0.6;
  const PrecisionSweep sweep = bestRecallAtFullPrecision(sixFrames(), run);
  EXPECT_EQ(sweep.threshold, 0.9);
  EXPECT_EQ(sweep.score.true_positives, 1U);
  EXPECT_EQ(sweep.score.false_positives, 0U);
}

TEST(PrecisionSweep, WithoutACleanThresholdNothingIsAccepted) {
  std::vector<FrameDetection> run = sixFrameRun();
  run[2].hypothesis_value = 0.95;  // the highest hypothesis is wrong
  const PrecisionSweep sweep = bestRecallAtFullPrecision(sixFrames(), run);
  EXPECT_DOUBLE_EQ(sweep.threshold, 1.95);
  EXPECT_EQ(sweep.score.true_positives + sweep.score.false_positives, 0U);
  EXPECT_EQ(sweep.score.precision, 1.0);
  EXPECT_EQ(sweep.score.recall, 0.0);

  const PrecisionSweep empty = bestRecallAtFullPrecision(sixFrames(), {});
  EXPECT_EQ(empty.threshold, 1.0);
  EXPECT_EQ(empty.score.recall, 0.0);
}

TEST(PrecisionSweep, NonFiniteValuesAreNeverAccepted) {
  std::vector<FrameDetection> run = sixFrameRun();
  run[2].hypothesis_value = std::numeric_limits<double>::infinity();
  const PrecisionSweep sweep = bestRecallAtFullPrecision(sixFrames(), run);
  EXPECT_EQ(sweep.threshold, 0.6);
  EXPECT_EQ(sweep.score.false_positives, 0U);
}

TEST(LoopClosureEvaluationSamples, PerfectDetectorOnSamplesGroundTruthHasRecallOne) {
  ENGRAM_REQUIRE_DATA(path, "lcd/rtabmap_samples/samples_GT.bmp");
  const io::LoopClosureGroundTruth ground_truth = io::readLoopClosureGroundTruth(path.string());
  ASSERT_EQ(ground_truth.frameCount(), 84U);
  std::vector<FrameDetection> run;
  double lowest_true_value = 1.0;
  for (std::size_t frame = 0; frame < ground_truth.frameCount(); ++frame) {
    const std::vector<std::size_t> matches = ground_truth.matchesOf(frame);
    if (matches.empty()) {
      // A wrong, weak hypothesis on the previous frame, not accepted.
      run.push_back(detection(frame, std::nullopt, 0.05,
                              frame == 0 ? std::nullopt : std::optional(frame - 1)));
    } else {
      const double value = 0.5 + 0.01 * static_cast<double>(frame % 7);
      lowest_true_value = std::min(lowest_true_value, value);
      run.push_back(detection(frame, matches.back(), value, matches.back()));
    }
  }
  const LoopClosureScore score = scoreDetections(ground_truth, run);
  EXPECT_EQ(score.frames, 84U);
  EXPECT_EQ(score.loop_frames, 44U);
  EXPECT_EQ(score.true_positives, 44U);
  EXPECT_EQ(score.false_positives, 0U);
  EXPECT_EQ(score.precision, 1.0);
  EXPECT_EQ(score.recall, 1.0);

  const PrecisionSweep sweep = bestRecallAtFullPrecision(ground_truth, run);
  EXPECT_EQ(sweep.threshold, lowest_true_value);
  EXPECT_EQ(sweep.score.recall, 1.0);
  EXPECT_EQ(sweep.score.precision, 1.0);
}

TEST(DetectionsFromStatistics, NumbersFramesOverTheDatabaseAndNodesByTheirFirstFrame) {
  // Frames 1..5 over two sessions; frame 3 was merged into node 11 (rehearsal); frame 5 closes
  // a loop with node 11, made by frame 2; frame 4's hypothesis names node 99, never created.
  std::vector<storage::FrameStatistics> rows(5);
  const NodeId nodes[] = {10, 11, 11, 20, 21};
  for (std::size_t k = 0; k < rows.size(); ++k) {
    rows[k].frame_index = static_cast<std::int64_t>(k + 1);
    rows[k].node_id = nodes[k];
  }
  rows[3].hypothesis_id = 99;
  rows[3].hypothesis_value = 0.2;
  rows[4].hypothesis_id = 11;
  rows[4].hypothesis_value = 0.7;
  rows[4].loop_closure_id = 11;
  std::size_t unmapped = 0;
  const std::vector<FrameDetection> detections = detectionsFromStatistics(rows, &unmapped);
  ASSERT_EQ(detections.size(), 5u);
  EXPECT_EQ(detections[4].frame, 4u);
  EXPECT_EQ(detections[4].match, std::optional<std::size_t>(1));
  EXPECT_EQ(detections[4].hypothesis_frame, std::optional<std::size_t>(1));
  EXPECT_DOUBLE_EQ(detections[4].hypothesis_value, 0.7);
  EXPECT_FALSE(detections[3].match.has_value());
  EXPECT_FALSE(detections[3].hypothesis_frame.has_value());
  EXPECT_EQ(unmapped, 1u);

  cv::Mat matrix = cv::Mat::zeros(5, 5, CV_8UC1);
  matrix.at<std::uint8_t>(4, 1) = 255;
  const LoopClosureScore score = scoreDetections(io::LoopClosureGroundTruth(matrix), detections);
  EXPECT_EQ(score.true_positives, 1u);
  EXPECT_EQ(score.false_positives, 0u);

  rows[0].frame_index = 0;
  EXPECT_THROW(detectionsFromStatistics(rows), DataError);
}

}  // namespace
}  // namespace engram::eval
