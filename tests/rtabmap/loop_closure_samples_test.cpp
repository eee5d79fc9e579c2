// End to end: engram::Rtabmap with default options on the real RTAB-Map samples
// (lcd/rtabmap_samples: 84 images of a corridor, ground truth samples_GT.bmp), scored like
// engram-lcd does; determinism of two runs; recovery after a rejected frame.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/eval/loop_closure_evaluation.hpp"
#include "engram/io/image_sequence.hpp"
#include "engram/io/loop_closure_ground_truth.hpp"
#include "engram/rtabmap.hpp"
#include "test_data.hpp"

namespace engram {
namespace {

constexpr std::size_t kSampleFrames = 84;
constexpr std::size_t kLoopFrames = 44;
// The floor: RTAB-Map 0.23 with its defaults closes 42 of the 44 loop images at 100 %
// precision on this set (data README).
constexpr std::size_t kMinimumTruePositives = 42;

std::vector<SensorData> readFrames(const std::filesystem::path& folder) {
  const std::unique_ptr<io::ImageSource> source = io::openImageFolder(folder.string());
  std::vector<SensorData> frames;
  while (std::optional<SensorData> data = source->next()) frames.push_back(std::move(*data));
  return frames;
}

// 0-based frame of a node, as engram-lcd maps it: its SensorData id (1-based) - 1.
std::optional<std::size_t> frameOfNode(const Rtabmap& rtabmap, NodeId id) {
  const memory::Node* node = id == kInvalidNodeId ? nullptr : rtabmap.memory().node(id);
  if (node == nullptr || node->frame_id <= 0) return std::nullopt;
  return static_cast<std::size_t>(node->frame_id - 1);
}

// One processed frame: the result and the posterior right after it.
struct FrameRecord {
  ProcessResult result;
  std::map<NodeId, double> posterior;
  eval::FrameDetection detection;
};

std::vector<FrameRecord> runAll(const std::vector<SensorData>& frames,
                                const RtabmapOptions& options = {}) {
  Rtabmap rtabmap(options);
  std::vector<FrameRecord> records;
  records.reserve(frames.size());
  for (const SensorData& data : frames) {
    FrameRecord record;
    record.result = rtabmap.process(data);
    record.posterior = rtabmap.posterior();
    // Exactly engram-lcd's detection: frame = position in the sequence (0-based).
    record.detection = {records.size(), frameOfNode(rtabmap, record.result.loop_closure_id),
                        record.result.hypothesis_value,
                        frameOfNode(rtabmap, record.result.hypothesis_id)};
    records.push_back(std::move(record));
  }
  return records;
}

std::uint64_t bitsOf(double value) {
  std::uint64_t bits = 0;
  static_assert(sizeof bits == sizeof value);
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

// Every field of ProcessResult but the times; doubles compared bit for bit.
void expectSameResult(const ProcessResult& a, const ProcessResult& b, std::size_t frame) {
  SCOPED_TRACE("frame " + std::to_string(frame + 1));
  EXPECT_EQ(a.frames_processed, b.frames_processed);
  EXPECT_EQ(a.node_id, b.node_id);
  EXPECT_EQ(a.loop_closure_id, b.loop_closure_id);
  EXPECT_EQ(a.hypothesis_id, b.hypothesis_id);
  EXPECT_EQ(bitsOf(a.hypothesis_value), bitsOf(b.hypothesis_value))
      << a.hypothesis_value << " vs " << b.hypothesis_value;
  EXPECT_EQ(a.rehearsal_merged, b.rehearsal_merged);
  EXPECT_EQ(bitsOf(a.rehearsal_similarity), bitsOf(b.rehearsal_similarity));
  EXPECT_EQ(a.bad_signature, b.bad_signature);
  EXPECT_EQ(a.working_memory_size, b.working_memory_size);
  EXPECT_EQ(a.short_term_memory_size, b.short_term_memory_size);
  EXPECT_EQ(a.dictionary_size, b.dictionary_size);
  EXPECT_EQ(a.words, b.words);
}

void expectSamePosterior(const std::map<NodeId, double>& a, const std::map<NodeId, double>& b,
                         std::size_t frame) {
  SCOPED_TRACE("posterior after frame " + std::to_string(frame + 1));
  ASSERT_EQ(a.size(), b.size());
  for (auto it_a = a.begin(), it_b = b.begin(); it_a != a.end(); ++it_a, ++it_b) {
    EXPECT_EQ(it_a->first, it_b->first);
    EXPECT_EQ(bitsOf(it_a->second), bitsOf(it_b->second))
        << "node " << it_a->first << ": " << it_a->second << " vs " << it_b->second;
  }
}

TEST(LoopClosureSamples, DefaultOptionsCloseTheLoopsWithFullPrecision) {
  ENGRAM_REQUIRE_DATA(folder, "lcd/rtabmap_samples/samples");
  ENGRAM_REQUIRE_DATA(ground_truth_path, "lcd/rtabmap_samples/samples_GT.bmp");
  const io::LoopClosureGroundTruth ground_truth =
      io::readLoopClosureGroundTruth(ground_truth_path.string());
  const std::vector<SensorData> frames = readFrames(folder);
  ASSERT_EQ(frames.size(), kSampleFrames);
  ASSERT_EQ(ground_truth.frameCount(), kSampleFrames);
  ASSERT_EQ(ground_truth.framesWithLoopClosure(), kLoopFrames);

  const std::vector<FrameRecord> records = runAll(frames, RtabmapOptions{});
  std::vector<eval::FrameDetection> detections;
  double total_ms = 0.0;
  for (const FrameRecord& record : records) {
    detections.push_back(record.detection);
    total_ms += record.result.times.total_ms;
  }
  const eval::LoopClosureScore score = eval::scoreDetections(ground_truth, detections);
  const eval::PrecisionSweep sweep = eval::bestRecallAtFullPrecision(ground_truth, detections);
  const double mean_ms = total_ms / static_cast<double>(records.size());

  std::cout << "[ samples  ] default options: TP " << score.true_positives << ", FP "
            << score.false_positives << " of " << score.loop_frames << " loop images: precision "
            << 100.0 * score.precision << " %, recall " << 100.0 * score.recall
            << " %; best recall at 100 % precision (re-decided) " << 100.0 * sweep.score.recall
            << " % at threshold " << sweep.threshold << "; " << mean_ms
            << " ms per frame (this build)" << std::endl;
  RecordProperty("true_positives", static_cast<int>(score.true_positives));
  RecordProperty("false_positives", static_cast<int>(score.false_positives));
  RecordProperty("recall_percent", std::to_string(100.0 * score.recall));
  RecordProperty("mean_ms", std::to_string(mean_ms));

  std::string false_positives;
  for (const eval::FrameDetection& detection : detections) {
    if (detection.match && !ground_truth.isLoopClosure(detection.frame, *detection.match)) {
      false_positives +=
          " " + std::to_string(detection.frame + 1) + "->" + std::to_string(*detection.match + 1);
    }
  }
  EXPECT_EQ(score.false_positives, 0U) << "false positives (1-based frames):" << false_positives;
  EXPECT_EQ(score.precision, 1.0);
  EXPECT_GE(score.true_positives, kMinimumTruePositives)
      << "recall " << 100.0 * score.recall << " % (RTAB-Map 0.23: 42 of 44)";
}

TEST(LoopClosureSamples, SameInputSameOptionsSameOutput) {
  ENGRAM_REQUIRE_DATA(folder, "lcd/rtabmap_samples/samples");
  const std::vector<SensorData> frames = readFrames(folder);
  ASSERT_EQ(frames.size(), kSampleFrames);

  const std::vector<FrameRecord> first = runAll(frames);
  const std::vector<FrameRecord> second = runAll(frames);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t frame = 0; frame < first.size(); ++frame) {
    expectSameResult(first[frame].result, second[frame].result, frame);
    expectSamePosterior(first[frame].posterior, second[frame].posterior, frame);
  }
}

TEST(LoopClosureSamples, RejectedFrameLeavesTheMapAsItWas) {
  ENGRAM_REQUIRE_DATA(folder, "lcd/rtabmap_samples/samples");
  std::vector<SensorData> frames = readFrames(folder);
  ASSERT_GE(frames.size(), 12U);
  frames.resize(12);

  // A real image with a depth image of the wrong size (and a camera, so that only the size is
  // wrong): SensorData::validate() fails and process() must throw before changing anything.
  SensorData invalid = frames[6];
  const cv::Size size = invalid.image.size();
  invalid.depth = cv::Mat(size.height / 2, size.width / 2, CV_16UC1, cv::Scalar(1000));
  CameraModel camera;
  camera.fx = camera.fy = 500.0;
  camera.cx = 0.5 * (size.width - 1);
  camera.cy = 0.5 * (size.height - 1);
  camera.image_size = size;
  invalid.camera = camera;
  ASSERT_TRUE(invalid.validate().has_value()) << "the frame must be inconsistent";

  const std::vector<FrameRecord> reference = runAll(frames);

  Rtabmap rtabmap;
  for (std::size_t frame = 0; frame < frames.size(); ++frame) {
    if (frame == 6) {
      EXPECT_THROW(rtabmap.process(invalid), DataError);
      EXPECT_EQ(rtabmap.framesProcessed(), 6U) << "the rejected frame must not be counted";
    }
    const ProcessResult result = rtabmap.process(frames[frame]);
    EXPECT_EQ(rtabmap.framesProcessed(), frame + 1);
    // The same as a run that never saw the rejected frame.
    expectSameResult(result, reference[frame].result, frame);
    expectSamePosterior(rtabmap.posterior(), reference[frame].posterior, frame);
  }
}

}  // namespace
}  // namespace engram
