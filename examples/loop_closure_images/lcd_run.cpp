#include "lcd_run.hpp"

#include <engram/core/errors.hpp>

#include <unistd.h>

#include "tool_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <system_error>

namespace lcd_tool {
namespace {

using engram_tools::Json;

// 0-based frame of a node: its SensorData id (1-based, from the image source) - 1.
std::optional<std::size_t> frameOfNode(const engram::Rtabmap& rtabmap, engram::NodeId id) {
  const engram::memory::Node* node =
      id == engram::kInvalidNodeId ? nullptr : rtabmap.memory().node(id);
  if (node == nullptr || node->frame_id <= 0) return std::nullopt;
  return static_cast<std::size_t>(node->frame_id - 1);
}


// Per-frame lines of --csv: what the memory curves and the time limit are judged on.
class CsvWriter {
 public:
  explicit CsvWriter(const std::optional<std::string>& path) {
    if (!path) return;
    file_ = std::fopen(path->c_str(), "w");
    if (file_ == nullptr) throw engram::IoError(*path, "cannot open the CSV file for writing");
    std::fprintf(file_,
                 "frame,pass,node,map_id,words,wm_size,stm_size,ltm_size,dictionary_size,"
                 "hypothesis_node,hypothesis_value,loop_closure_node,retrieved,transferred,");
    // Every stage of process(), from the one list of stages.
    for (const engram::Stage& stage : engram::kStages) std::fprintf(file_, "%s,", stage.name);
    std::fprintf(file_, "total_ms\n");
  }
  ~CsvWriter() {
    if (file_ != nullptr) std::fclose(file_);
  }
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  void write(std::size_t frame, int pass, const engram::ProcessResult& result) {
    if (file_ == nullptr) return;
    const engram::StageTimes& t = result.times;
    std::fprintf(file_, "%zu,%d,%lld,%d,%zu,%zu,%zu,%zu,%zu,%lld,%.6f,%lld,%zu,%zu,", frame, pass,
                 static_cast<long long>(result.node_id), result.map_id, result.words,
                 result.working_memory_size, result.short_term_memory_size,
                 result.long_term_memory_size, result.dictionary_size,
                 static_cast<long long>(result.hypothesis_id), result.hypothesis_value,
                 static_cast<long long>(result.loop_closure_id), result.retrieved.size(),
                 result.transferred.size());
    for (const engram::Stage& stage : engram::kStages) std::fprintf(file_, "%.3f,", t.*stage.time);
    std::fprintf(file_, "%.3f\n", t.total_ms);
  }

 private:
  std::FILE* file_ = nullptr;
};

// Without --db the map lives in a temporary database, removed at exit: an in-memory LTM would
// keep every raw image in RAM, which a long --repeat run cannot afford.
class TemporaryDatabase {
 public:
  explicit TemporaryDatabase(engram::RtabmapOptions& options) {
    if (!options.storage.database_path.empty()) return;
    path_ = (std::filesystem::temp_directory_path() /
             ("engram-lcd-" + std::to_string(static_cast<long long>(::getpid())) + ".db"))
                .string();
    removeFiles();
    options.storage.database_path = path_;
  }
  ~TemporaryDatabase() { removeFiles(); }
  TemporaryDatabase(const TemporaryDatabase&) = delete;
  TemporaryDatabase& operator=(const TemporaryDatabase&) = delete;

 private:
  void removeFiles() const {
    if (path_.empty()) return;
    std::error_code ignored;
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path_ + suffix, ignored);
  }
  std::string path_;
};

// The ground truth of the sequence repeated `passes` times: frame i of a pass closes a loop with
// frame i of every earlier pass (the same image) and with the ground-truth loops of i in this
// pass and the earlier ones (only the past can be recognised).
engram::io::LoopClosureGroundTruth repeatGroundTruth(const engram::io::LoopClosureGroundTruth& once,
                                                     int passes) {
  if (passes == 1) return once;
  const int n = once.matrix().rows;
  cv::Mat matrix = cv::Mat::zeros(n * passes, n * passes, CV_8UC1);
  for (int a = 0; a < passes; ++a) {
    for (int b = 0; b <= a; ++b) {
      cv::Mat block = matrix(cv::Rect(b * n, a * n, n, n));
      once.matrix().copyTo(block);
      if (a != b) block.diag().setTo(255);
    }
  }
  return engram::io::LoopClosureGroundTruth(matrix);
}

// Nearest-rank percentile of the frame times.
double percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0.0;
  const auto rank = static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(values.size())));
  const std::size_t index = std::min(values.size() - 1, rank == 0 ? 0 : rank - 1);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(index), values.end());
  return values[index];
}

struct TimeSummary {
  double mean_ms = 0.0;
  double p50_ms = 0.0;
  double p95_ms = 0.0;
  double max_ms = 0.0;
};

TimeSummary summarizeTimes(const std::vector<double>& times) {
  TimeSummary summary;
  if (times.empty()) return summary;
  for (double time : times) summary.mean_ms += time;
  summary.mean_ms /= static_cast<double>(times.size());
  summary.p50_ms = percentile(times, 0.50);
  summary.p95_ms = percentile(times, 0.95);
  summary.max_ms = *std::max_element(times.begin(), times.end());
  return summary;
}

// Numbers rounded as the tool has always printed them: 6 decimals for the scores, 3 for the
// times.
void printJson(const RunSummary& summary, const TimeSummary& times,
               const std::optional<engram::eval::PrecisionSweep>& sweep,
               const std::optional<engram::eval::LoopClosureScore>& score) {
  using engram_tools::roundedToDecimals;
  Json json;
  json["frames"] = summary.detections.size();
  json["loop_closures"] = summary.loop_closures;
  json["words"] = summary.last.dictionary_size;
  json["map_id"] = summary.last.map_id;
  json["sessions"] = summary.sessions;
  json["wm_size"] = summary.last.working_memory_size;
  json["ltm_size"] = summary.last.long_term_memory_size;
  if (score) {  // Scoring keys only with --gt.
    json["loop_images"] = score->loop_frames;
    json["tp"] = score->true_positives;
    json["fp"] = score->false_positives;
    json["precision"] = roundedToDecimals(score->precision, 6);
    json["recall"] = roundedToDecimals(score->recall, 6);
    json["recall_at_100_precision"] = roundedToDecimals(sweep->score.recall, 6);
    json["threshold_at_100_precision"] = sweep->threshold;
  }
  json["mean_ms"] = roundedToDecimals(times.mean_ms, 3);
  json["p50_ms"] = roundedToDecimals(times.p50_ms, 3);
  json["p95_ms"] = roundedToDecimals(times.p95_ms, 3);
  json["max_ms"] = roundedToDecimals(times.max_ms, 3);
  std::printf("%s\n", engram_tools::formatJsonLine(json).c_str());
}

}  // namespace

// The sequence `repeat` times: frame ids run on across passes (pass p, image i -> p * n + i + 1).
RunSummary run(const Arguments& arguments) {
  engram::RtabmapOptions options = arguments.options;
  const TemporaryDatabase temporary(options);
  engram::Rtabmap rtabmap(options);
  CsvWriter csv(arguments.csv_path);
  RunSummary summary;
  for (int pass = 0; pass < arguments.repeat; ++pass) {
    const std::unique_ptr<engram::io::ImageSource> source =
        engram::io::openImageSource(arguments.path, arguments.source);
    const auto first_frame = static_cast<std::int64_t>(summary.detections.size());
    while (std::optional<engram::SensorData> data = source->next()) {
      const std::int64_t image = data->id;
      data->id = first_frame + image;
      data->stamp += static_cast<double>(first_frame) / arguments.source.rate_hz;
      const engram::ProcessResult result = rtabmap.process(*data);
      const std::optional<std::size_t> loop_frame = frameOfNode(rtabmap, result.loop_closure_id);
      summary.detections.push_back({summary.detections.size(), loop_frame, result.hypothesis_value,
                                    frameOfNode(rtabmap, result.hypothesis_id)});
      summary.loop_closures += loop_frame ? 1 : 0;
      summary.times_ms.push_back(result.times.total_ms);
      summary.last = result;
      csv.write(summary.detections.size(), pass + 1, result);
      if (!arguments.quiet) {  // progress: stderr, so that --json's stdout stays parseable
        const std::string loop_text = loop_frame ? std::to_string(*loop_frame + 1) : "-";
        std::fprintf(stderr, 
            "frame %4zu  node %4lld  words %4zu  wm %4zu  ltm %4zu  hyp %4lld %.4f  loop %4s  %6.1f ms\n",
            summary.detections.size(), static_cast<long long>(result.node_id), result.words,
            result.working_memory_size, result.long_term_memory_size,
            static_cast<long long>(result.hypothesis_id), result.hypothesis_value,
            loop_text.c_str(), result.times.total_ms);
      }
    }
  }
  rtabmap.close();
  summary.sessions = rtabmap.storage().sessions().size();
  return summary;
}

void report(const Arguments& arguments,
            const std::optional<engram::io::LoopClosureGroundTruth>& ground_truth,
            const RunSummary& summary) {
  const std::size_t frames = summary.detections.size();
  const TimeSummary times = summarizeTimes(summary.times_ms);
  std::optional<engram::eval::LoopClosureScore> score;
  std::optional<engram::eval::PrecisionSweep> sweep;
  if (ground_truth) {
    const engram::io::LoopClosureGroundTruth repeated = repeatGroundTruth(*ground_truth, arguments.repeat);
    score = engram::eval::scoreDetections(repeated, summary.detections);
    sweep = engram::eval::bestRecallAtFullPrecision(repeated, summary.detections);
  }
  if (arguments.json) return printJson(summary, times, sweep, score);
  std::printf("%zu frames, %zu loop closures, %zu words, WM %zu, LTM %zu, map %d of %zu sessions\n",
              frames, summary.loop_closures, summary.last.dictionary_size,
              summary.last.working_memory_size, summary.last.long_term_memory_size,
              summary.last.map_id, summary.sessions);
  std::printf("time per frame: %.1f ms mean, %.1f ms p50, %.1f ms p95, %.1f ms max\n", times.mean_ms,
              times.p50_ms, times.p95_ms, times.max_ms);
  if (!score) return;
  std::printf(
      "threshold %.4g: TP %zu, FP %zu of %zu loop images: precision %.2f %%, recall %.2f %%\n",
      arguments.options.loop.loop_threshold, score->true_positives, score->false_positives,
      score->loop_frames, 100.0 * score->precision, 100.0 * score->recall);
  std::printf(
      "best recall at 100 %% precision (hypotheses re-decided): %.2f %% at threshold %.6g\n",
      100.0 * sweep->score.recall, sweep->threshold);
}


}  // namespace lcd_tool
