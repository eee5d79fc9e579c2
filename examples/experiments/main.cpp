// engram-experiments: the paper's two multi-session experiments (Labbé & Michaud, IROS 2014,
// section IV) on recorded sessions, with a table like the paper's text and a JSON summary.
//
//   engram-experiments --out DIR [--time-limit-ms T] [--scaled-time-limit-ms T2|auto]
//                      [--NAME VALUE]... SESSION_DIR...
//
// Experiments, each into its own databases under DIR:
//   independent:       each session mapped alone (memory cleared between sessions), T;
//   multi_session:     the sessions one after the other into one database, memory kept, T;
//   multi_session_no_t: the same without T (the map's processing time grows with it);
//   multi_session_scaled_t: with --scaled-time-limit-ms, the same with T2, a time limit this
//                      machine reaches on this map (auto: the 90th percentile of the frame
//                      times without T),
//                      so that the memory management is at work.
// Each database gets engram-report's figures and summary in a folder beside it; the table is
// printed, DIR/summary.json holds one object per experiment, and DIR is printed last.
// False loop closures are those whose transform is more than 1 m or 0.35 rad from the
// ground truth's relative pose (the sessions must carry groundtruth.txt).
#include <engram/core/errors.hpp>
#include <engram/options_io.hpp>

#include "command_line.hpp"
#include "experiments_run.hpp"

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

namespace {


using engram_tools::UsageError;
using experiments_tool::Arguments;

Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("The paper's multi-session experiments (Labbé & Michaud, IROS 2014) on recorded "
               "sessions: a table, each database's report and DIR/summary.json.",
               "engram-experiments");
  engram_tools::configureApp(app);
  std::string out, scaled_time_limit;
  app.add_option("SESSION_DIR", arguments.sessions, "TUM RGB-D session folders with ground truth");
  app.add_option("--out", out, "databases, reports, summary.json")->type_name("DIR");
  // The experiments' own T: it takes the name of memory.time_limit_ms, which each experiment sets.
  app.add_option("--time-limit-ms", arguments.time_limit_ms,
                 "the time limit of the experiments with T (default 700)")
      ->type_name("T")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--scaled-time-limit-ms", scaled_time_limit,
                 "also the multi-session experiment with T2 (ms, or auto: the 90th percentile of "
                 "the frame times without T)")
      ->type_name("T2|auto")
      ->check(CLI::NonNegativeNumber | CLI::IsMember(std::vector<std::string>{"auto"}));
  const engram_tools::MappingOptionFlags mapping(app);
  engram_tools::parseOrExit(app, argc, argv);
  arguments.out = out;
  if (!scaled_time_limit.empty()) {
    arguments.scaled_time_limit_ms =
        scaled_time_limit == "auto" ? 0.0 : std::stod(scaled_time_limit);
  }
  arguments.print_options = mapping.printOptionsRequested();
  arguments.options = mapping.resolve();
  if (arguments.print_options) return arguments;
  if (arguments.out.empty()) throw UsageError("--out DIR is required");
  if (arguments.sessions.empty()) throw UsageError("no SESSION_DIR given");
  return arguments;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Arguments arguments = parseArguments(argc, argv);
    if (arguments.print_options) {
      std::fputs(engram::formatOptions(arguments.options).c_str(), stdout);
      return 0;
    }
    experiments_tool::runExperiments(arguments);
    return 0;
  } catch (const UsageError& error) {
    std::fprintf(stderr, "engram-experiments: %s\nrun 'engram-experiments --help' for the usage\n",
                 error.what());
    return engram_tools::kExitUsageError;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-experiments: %s\n", error.what());
    return 2;
  }
}
