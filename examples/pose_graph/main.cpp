// engram-optimize: optimises a pose graph from a g2o or TORO file, or the whole graph stored
// in an Engram database, and prints the chi² before and after (g2o convention).
//
//   engram-optimize [--strategy toro|gn|toro+gn] [--iterations N] [--root ID] [--robust]
//                   [--json] IN.g2o|IN.graph|MAP.db [-o OUT.g2o|OUT.graph]
//
// --iterations caps TORO's passes and Levenberg-Marquardt's iterations alike (defaults: 100
// TORO passes alone, 10 before the refinement in toro+gn, at most 1000 LM iterations).
// The root (the fixed node) is the newest node by default, as in Engram's online SLAM; nodes not
// connected to it keep their poses. A database is read only; its graph starts from poses
// chained along the tree's links (each session has its own odometry frame). Exit status: 0 on
// success, 2 on bad input.
#include <engram/core/errors.hpp>
#include <engram/core/pose_graph.hpp>
#include <engram/graph/components.hpp>
#include <engram/graph/global_graph.hpp>
#include <engram/graph/optimizer.hpp>
#include <engram/io/pose_graph_io.hpp>
#include <engram/storage/sqlite_storage.hpp>
#include <engram/storage/stored_graph.hpp>

#include "../common/realtime_allocator.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <optional>
#include <string>

namespace {

struct Arguments {
  std::string input;
  std::string output;
  engram::graph::OptimizerStrategy strategy =
      engram::graph::OptimizerStrategy::kToroThenGaussNewton;
  std::optional<int> iterations;
  std::optional<long long> root;
  bool robust = false;
  bool json = false;
};

[[noreturn]] void usage(const std::string& problem) {
  std::fprintf(stderr,
               "engram-optimize: %s\n"
               "usage: engram-optimize [--strategy toro|gn|toro+gn] [--iterations N] [--root ID] "
               "[--robust] [--json]\n"
               "                       IN.g2o|IN.graph|MAP.db [-o OUT.g2o|OUT.graph]\n",
               problem.c_str());
  std::exit(2);
}

long long parseInteger(const std::string& flag, const char* text) {
  char* end = nullptr;
  const long long value = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0') usage(flag + " expects an integer, got '" + text + "'");
  return value;
}

Arguments parse(int argc, char** argv) {
  Arguments arguments;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    const auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage(flag + " expects a value");
      return argv[++i];
    };
    if (flag == "--strategy") {
      const std::string name = value();
      const auto strategy = engram::graph::optimizerStrategyFromString(name);
      if (!strategy) usage("unknown strategy '" + name + "' (toro, gn or toro+gn)");
      arguments.strategy = *strategy;
    } else if (flag == "--iterations") {
      const long long n = parseInteger(flag, value());
      if (n < 1 || n > 1000000) usage("--iterations must be in [1, 1000000]");
      arguments.iterations = static_cast<int>(n);
    } else if (flag == "--root") {
      arguments.root = parseInteger(flag, value());
    } else if (flag == "--robust") {
      arguments.robust = true;
    } else if (flag == "--json") {
      arguments.json = true;
    } else if (flag == "-o") {
      arguments.output = value();
    } else if (!flag.empty() && flag[0] == '-') {
      usage("unknown option " + flag);
    } else if (arguments.input.empty()) {
      arguments.input = flag;
    } else {
      usage("one input file only (got '" + arguments.input + "' and '" + flag + "')");
    }
  }
  if (arguments.input.empty()) usage("no input file");
  return arguments;
}

// The text as a JSON string body: quotes, backslashes and control characters escaped.
std::string jsonEscaped(const std::string& text) {
  std::string escaped;
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      escaped += '\\';
      escaped += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char code[8];
      std::snprintf(code, sizeof code, "\\u%04x", static_cast<unsigned>(c));
      escaped += code;
    } else {
      escaped += c;
    }
  }
  return escaped;
}

// A number for JSON: null when not finite (JSON has no NaN or infinity).
std::string jsonNumber(double value) {
  if (!std::isfinite(value)) return "null";
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  return text;
}

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Arguments arguments = parse(argc, argv);
  engram_examples::keepFreedMemoryForReuse();
  try {
    engram::graph::OptimizerOptions options;
    options.strategy = arguments.strategy;
    if (arguments.iterations) {
      options.toro.iterations = *arguments.iterations;
      options.toro_iterations_before_refinement = *arguments.iterations;
      options.gauss_newton.max_iterations = *arguments.iterations;
    }
    if (arguments.robust)
      options.gauss_newton.kernel = engram::graph::GaussNewtonOptions::Kernel::kCauchy;

    engram::PoseGraph graph;
    engram::graph::OptimizationResult result;
    double ms = 0.0;  // the optimisation alone, reading excluded
    const auto timed = [&ms](const auto& run) {
      const auto start = std::chrono::steady_clock::now();
      engram::graph::OptimizationResult value = run();
      ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
               .count();
      return value;
    };
    const engram::graph::OptimizerStrategy strategy = arguments.strategy;
    if (endsWith(arguments.input, ".db")) {
      if (arguments.root)
        usage("--root applies to graph files; a database is rooted at its newest node");
      engram::storage::SqliteStorageOptions storage_options;
      storage_options.read_only = true;
      const engram::storage::SqliteStorage storage(arguments.input, storage_options);
      graph = engram::storage::loadStoredGraph(storage);
      result = timed([&] { return engram::graph::optimizeGlobalGraph(graph, options); });
    } else {
      graph = engram::io::readPoseGraph(arguments.input);
      const long long root = arguments.root.value_or(engram::graph::newestNode(graph));
      if (!graph.poses.count(root))
        usage("the root " + std::to_string(root) + " is not a node of " + arguments.input);
      result = timed(
          [&] { return engram::graph::PoseGraphOptimizer(options).optimize(graph, root, {}); });
    }

    if (!arguments.output.empty()) {
      engram::PoseGraph optimised = graph;
      optimised.poses = result.poses;
      engram::io::writePoseGraph(optimised, arguments.output);
    }
    const std::string strategy_name(engram::graph::toString(strategy));
    if (arguments.json) {
      std::printf(
          "{\"input\": \"%s\", \"strategy\": \"%s\", \"poses\": %zu, \"edges\": %zu, "
          "\"chi2_initial\": %s, \"chi2_final\": %s, \"iterations\": %d, \"ms\": %.3f, "
          "\"converged\": %s}\n",
          jsonEscaped(arguments.input).c_str(), strategy_name.c_str(), graph.poses.size(),
          graph.links.size(), jsonNumber(result.chi2_initial).c_str(),
          jsonNumber(result.chi2_final).c_str(), result.iterations, ms,
          result.converged ? "true" : "false");
    } else {
      std::printf("%s: %zu poses, %zu edges\n", arguments.input.c_str(), graph.poses.size(),
                  graph.links.size());
      std::printf("strategy %s: chi2 %.6f -> %.6f in %d iterations, %.1f ms\n",
                  strategy_name.c_str(), result.chi2_initial, result.chi2_final, result.iterations,
                  ms);
      std::printf("%s\n", result.message.c_str());
      if (!arguments.output.empty()) std::printf("wrote %s\n", arguments.output.c_str());
    }
    return 0;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-optimize: %s\n", error.what());
    return 2;
  }
}
