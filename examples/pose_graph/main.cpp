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

#include "command_line.hpp"
#include "realtime_allocator.hpp"
#include "tool_output.hpp"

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
  std::fprintf(stderr, "engram-optimize: %s\nrun 'engram-optimize --help' for the usage\n",
               problem.c_str());
  std::exit(engram_tools::kExitUsageError);
}

Arguments parse(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("Optimises a pose graph (g2o or TORO file, or the graph of an Engram database) and "
               "prints the chi2 before and after.",
               "engram-optimize");
  engram_tools::configureApp(app);
  std::string strategy;
  int iterations = 0;
  long long root = 0;
  app.add_option("INPUT", arguments.input, "IN.g2o, IN.graph or MAP.db (read only)")->required();
  app.add_option("-o", arguments.output, "write the optimised graph")
      ->type_name("OUT.g2o|OUT.graph");
  app.add_option("--strategy", strategy, "toro, gn or toro+gn (default)")
      ->type_name("toro|gn|toro+gn");
  app.add_option("--iterations", iterations,
                 "caps TORO's passes and Levenberg-Marquardt's iterations alike")
      ->type_name("N")
      ->check(CLI::Range(1, 1000000));
  app.add_option("--root", root, "the fixed node of a graph file (default: the newest)")
      ->type_name("ID");
  app.add_flag("--robust", arguments.robust, "Cauchy kernel on the edges");
  app.add_flag("--json", arguments.json, "print one JSON object");
  engram_tools::parseOrExit(app, argc, argv);
  if (app.count("--strategy") > 0) {
    const auto parsed = engram::graph::optimizerStrategyFromString(strategy);
    if (!parsed) usage("--strategy: unknown strategy '" + strategy + "' (toro, gn or toro+gn)");
    arguments.strategy = *parsed;
  }
  if (app.count("--iterations") > 0) arguments.iterations = iterations;
  if (app.count("--root") > 0) arguments.root = root;
  return arguments;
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
    if (arguments.json) {  // chi2 with 9 significant digits, the time with 3 decimals
      engram_tools::Json json;
      json["input"] = arguments.input;
      json["strategy"] = strategy_name;
      json["poses"] = graph.poses.size();
      json["edges"] = graph.links.size();
      json["chi2_initial"] = engram_tools::roundedToSignificantDigits(result.chi2_initial, 9);
      json["chi2_final"] = engram_tools::roundedToSignificantDigits(result.chi2_final, 9);
      json["iterations"] = result.iterations;
      json["ms"] = engram_tools::roundedToDecimals(ms, 3);
      json["converged"] = result.converged;
      std::printf("%s\n", engram_tools::formatJsonLine(json).c_str());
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
