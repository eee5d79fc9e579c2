// engram-lcd: appearance-based loop closure detection over a folder of images or a video,
// optionally scored against a ground-truth matrix. Usage in README.md and --help.
#include <engram/core/errors.hpp>
#include <engram/core/options.hpp>
#include <engram/eval/loop_closure_evaluation.hpp>
#include <engram/io/image_sequence.hpp>
#include <engram/io/loop_closure_ground_truth.hpp>
#include <engram/options_io.hpp>
#include <engram/rtabmap.hpp>

#include "../common/realtime_allocator.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

constexpr int kExitIoError = 1;
constexpr int kExitUsageError = 2;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Arguments {
  std::string path;
  engram::io::ImageSourceOptions source;
  bool quiet = false;
  bool json = false;
  bool print_options = false;
  std::optional<std::string> ground_truth_path;
  engram::RtabmapOptions options;
};

void printUsage() {
  std::printf(
      "usage: engram-lcd [options] PATH   (PATH: folder of images, natural order, or a video)\n"
      "  --rate HZ           frame rate used for stamps (default 1)\n"
      "  -q                  no per-frame lines\n"
      "  --gt MATRIX         score against a ground-truth image (lcd/*_GT.bmp)\n"
      "  --json              print one JSON object with the results at the end\n"
      "  --config FILE.ini   read options from an INI file (see --print-options)\n"
      "  --NAME VALUE        set any option by its command-line name (after --config)\n"
      "  --print-options     print every option with its value and exit\n");
}

double parseRate(const std::string& text) {
  char* end = nullptr;
  const double rate = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') throw UsageError("--rate: '" + text + "' is not a number");
  return rate;
}

// Options are applied in order: defaults, --config, then each --NAME VALUE.
Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  std::optional<std::string> config_path;
  std::vector<std::pair<std::string, std::string>> settings;
  for (int index = 1; index < argc; ++index) {
    const std::string argument = argv[index];
    const auto value = [&]() -> std::string {
      if (index + 1 >= argc) throw UsageError("missing value after " + argument);
      return argv[++index];
    };
    if (argument == "-h" || argument == "--help") {
      printUsage();
      std::exit(0);
    } else if (argument == "-q") {
      arguments.quiet = true;
    } else if (argument == "--json") {
      arguments.json = true;
    } else if (argument == "--print-options") {
      arguments.print_options = true;
    } else if (argument == "--rate") {
      arguments.source.rate_hz = parseRate(value());
    } else if (argument == "--gt") {
      arguments.ground_truth_path = value();
    } else if (argument == "--config") {
      config_path = value();
    } else if (argument.rfind("--", 0) == 0 && engram::findOption(argument)) {
      settings.emplace_back(argument, value());
    } else if (argument.size() > 1 && argument[0] == '-') {
      throw UsageError("unknown option " + argument + " (see --help and --print-options)");
    } else if (arguments.path.empty()) {
      arguments.path = argument;
    } else {
      throw UsageError("more than one PATH: '" + arguments.path + "' and '" + argument + "'");
    }
  }
  if (config_path) arguments.options = engram::readOptionsIni(*config_path);
  for (const auto& [name, text] : settings) engram::setOption(arguments.options, name, text);
  engram::requireValid(arguments.options);
  if (arguments.path.empty() && !arguments.print_options) throw UsageError("missing PATH");
  return arguments;
}

// 0-based frame of a node: its SensorData id (1-based, from the image source) - 1.
std::optional<std::size_t> frameOfNode(const engram::Rtabmap& rtabmap, engram::NodeId id) {
  const engram::memory::Node* node =
      id == engram::kInvalidNodeId ? nullptr : rtabmap.memory().node(id);
  if (node == nullptr || node->frame_id <= 0) return std::nullopt;
  return static_cast<std::size_t>(node->frame_id - 1);
}

struct RunSummary {
  std::vector<engram::eval::FrameDetection> detections;  // 0-based frames for scoring.
  std::size_t loop_closures = 0;
  double total_ms = 0.0;
  double max_ms = 0.0;
  engram::ProcessResult last;
};

RunSummary run(const Arguments& arguments) {
  const std::unique_ptr<engram::io::ImageSource> source =
      engram::io::openImageSource(arguments.path, arguments.source);
  engram::Rtabmap rtabmap(arguments.options);
  RunSummary summary;
  while (const std::optional<engram::SensorData> data = source->next()) {
    const engram::ProcessResult result = rtabmap.process(*data);
    const std::optional<std::size_t> loop_frame = frameOfNode(rtabmap, result.loop_closure_id);
    summary.detections.push_back({summary.detections.size(), loop_frame, result.hypothesis_value,
                                  frameOfNode(rtabmap, result.hypothesis_id)});
    summary.loop_closures += loop_frame ? 1 : 0;
    summary.total_ms += result.times.total_ms;
    summary.max_ms = std::max(summary.max_ms, result.times.total_ms);
    summary.last = result;
    if (!arguments.quiet) {
      const std::string loop_text = loop_frame ? std::to_string(*loop_frame + 1) : "-";
      std::printf(
          "frame %4zu  node %4lld  words %4zu  wm %4zu  hyp %4lld %.4f  loop %4s  %6.1f ms\n",
          summary.detections.size(), static_cast<long long>(result.node_id), result.words,
          result.working_memory_size, static_cast<long long>(result.hypothesis_id),
          result.hypothesis_value, loop_text.c_str(), result.times.total_ms);
    }
  }
  return summary;
}

void printJson(const RunSummary& summary, double mean_ms,
               const std::optional<engram::eval::PrecisionSweep>& sweep,
               const std::optional<engram::eval::LoopClosureScore>& score) {
  std::printf("{\"frames\": %zu, \"loop_closures\": %zu, \"words\": %zu, \"wm\": %zu, ",
              summary.detections.size(), summary.loop_closures, summary.last.dictionary_size,
              summary.last.working_memory_size);
  if (score) {  // Scoring keys only with --gt.
    std::printf("\"loop_images\": %zu, \"tp\": %zu, \"fp\": %zu, \"precision\": %.6f, ",
                score->loop_frames, score->true_positives, score->false_positives,
                score->precision);
    std::printf("\"recall\": %.6f, \"recall_at_100_precision\": %.6f, ", score->recall,
                sweep->score.recall);
    std::printf("\"threshold_at_100_precision\": %.17g, ", sweep->threshold);
  }
  std::printf("\"mean_ms\": %.3f, \"max_ms\": %.3f}\n", mean_ms, summary.max_ms);
}

void report(const Arguments& arguments,
            const std::optional<engram::io::LoopClosureGroundTruth>& ground_truth,
            const RunSummary& summary) {
  const std::size_t frames = summary.detections.size();
  const double mean_ms = frames == 0 ? 0.0 : summary.total_ms / static_cast<double>(frames);
  std::optional<engram::eval::LoopClosureScore> score;
  std::optional<engram::eval::PrecisionSweep> sweep;
  if (ground_truth) {
    score = engram::eval::scoreDetections(*ground_truth, summary.detections);
    sweep = engram::eval::bestRecallAtFullPrecision(*ground_truth, summary.detections);
  }
  if (arguments.json) return printJson(summary, mean_ms, sweep, score);
  std::printf("%zu frames, %zu loop closures, %zu words, WM %zu, %.1f ms mean, %.1f ms max\n",
              frames, summary.loop_closures, summary.last.dictionary_size,
              summary.last.working_memory_size, mean_ms, summary.max_ms);
  if (!score) return;
  std::printf(
      "threshold %.4g: TP %zu, FP %zu of %zu loop images: precision %.2f %%, recall %.2f %%\n",
      arguments.options.loop.loop_threshold, score->true_positives, score->false_positives,
      score->loop_frames, 100.0 * score->precision, 100.0 * score->recall);
  std::printf(
      "best recall at 100 %% precision (hypotheses re-decided): %.2f %% at threshold %.6g\n",
      100.0 * sweep->score.recall, sweep->threshold);
}

int fail(const char* prefix, const std::exception& error, int exit_code) {
  std::fprintf(stderr, "engram-lcd: %s%s\n", prefix, error.what());
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  engram_examples::keepFreedMemoryForReuse();
  try {
    const Arguments arguments = parseArguments(argc, argv);
    if (arguments.print_options) {
      std::printf("%s", engram::formatOptions(arguments.options).c_str());
      return 0;
    }
    std::optional<engram::io::LoopClosureGroundTruth> ground_truth;  // Read first: fail early.
    if (arguments.ground_truth_path) {
      ground_truth = engram::io::readLoopClosureGroundTruth(*arguments.ground_truth_path);
    }
    report(arguments, ground_truth, run(arguments));
    return 0;
  } catch (const UsageError& error) {
    return fail("", error, kExitUsageError);
  } catch (const engram::InvalidOptionsError& error) {
    return fail("invalid options: ", error, kExitUsageError);
  } catch (const engram::ParseError& error) {
    return fail("", error, kExitUsageError);  // A malformed --config file.
  } catch (const engram::Error& error) {
    return fail("", error, kExitIoError);  // Files and data: IoError, DataError.
  } catch (const std::exception& error) {
    return fail("unexpected error: ", error, kExitIoError);
  }
}
