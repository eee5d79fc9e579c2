// engram-lcd's run: the sequence through Rtabmap::process (with --repeat, --csv, the per-frame
// lines) and the report of the result (text, or JSON with --json; scores with --gt).
#pragma once

#include <engram/eval/loop_closure_evaluation.hpp>
#include <engram/io/image_sequence.hpp>
#include <engram/io/loop_closure_ground_truth.hpp>
#include <engram/rtabmap.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace lcd_tool {

/// The command line, as parsed in main.cpp.
struct Arguments {
  std::string path;
  engram::io::ImageSourceOptions source;
  bool quiet = false;
  bool json = false;
  bool print_options = false;
  std::optional<std::string> ground_truth_path;
  std::optional<std::string> csv_path;
  int repeat = 1;
  engram::RtabmapOptions options;
};

struct RunSummary {
  std::vector<engram::eval::FrameDetection> detections;  // 0-based frames for scoring.
  std::vector<double> times_ms;                          // process() per frame
  std::size_t loop_closures = 0;
  std::size_t sessions = 0;
  engram::ProcessResult last;
};

/// Processes the sequence `arguments.repeat` times into one map.
RunSummary run(const Arguments& arguments);

/// Prints the totals, the times and, with a ground truth, the score (text or JSON).
void report(const Arguments& arguments,
            const std::optional<engram::io::LoopClosureGroundTruth>& ground_truth,
            const RunSummary& summary);

}  // namespace lcd_tool
