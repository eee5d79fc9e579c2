// engram-eval: trajectory and loop-closure evaluation, the numbers users judge a SLAM run by.
//
//   engram-eval ate GT EST [--max-difference S] [--offset S] [--no-align] [--scale]
//                          [--gt-times F] [--est-times F] [--json]
//   engram-eval rpe GT EST [--delta D] [--unit frames|s|m] [--max-difference S] [--offset S]
//                          [--gt-times F] [--est-times F] [--json]
//   engram-eval kitti GT EST [--json]
//   engram-eval relations REL EST [--max-difference S] [--scans RAW_LOG] [--clock auto|logger|ipc]
//                                 [--long-range] [--json]
//   engram-eval loops MAP.db CORRECTED_LOG [--scans RAW_LOG] [--json]
//   engram-eval lcd GT_MATRIX MAP.db [--json]
//
// Trajectories are TUM ("stamp tx ty tz qx qy qz qw") or KITTI (12 numbers per line, stamps
// the line index unless a times file is given), told apart by their first line; a CARMEN log
// (.clf, .log, optionally .gz/.bz2) stands for the laser poses of its laser lines, stamped with
// the logger's clock (as the corrected logs of the Freiburg benchmark are). REL is a
// relations file ("t1 t2 x y z roll pitch yaw") or a CARMEN log, whose consecutive laser poses
// then give the relations (e.g. the corrected logs of the Freiburg benchmark); with --scans
// RAW_LOG its scans are found in the raw log by their readings, and EST holds one pose per
// laser line of RAW_LOG, in its order (a clock that repeats cannot tell them apart); a relations
// file's stamps are then found on the raw log's clock they match (--clock). Fewer than 95 % of
// the relations evaluated is refused. MAP.db is
// scored frame by frame in the order it processed them, on the first as many frames of GT_MATRIX.
// Exit status: 0 on success, 2 on bad input.
#include "command_line.hpp"
#include "commands.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <string>
#include <vector>

namespace {

using eval_tool::Arguments;

[[noreturn]] void usage(const std::string& problem) {
  std::fprintf(stderr, "engram-eval: %s\nrun 'engram-eval --help' for the usage\n",
               problem.c_str());
  std::exit(engram_tools::kExitUsageError);
}

// Each command takes only the options it reads: any other is refused (CLI11 names it) rather
// than silently ignored.
Arguments parse(int argc, char** argv) {
  const std::string commands = "ate, rpe, kitti, relations, loops or lcd";
  CLI::App app("Trajectory and loop-closure evaluation. Trajectories are TUM or KITTI files (told "
               "apart by their first line) or CARMEN logs (their laser poses).",
               "engram-eval");
  engram_tools::configureApp(app);
  Arguments arguments;
  // NaN until given: only some commands have the option.
  double max_difference = std::numeric_limits<double>::quiet_NaN();
  bool no_align = false;
  std::string gt_times, est_times, scans, unit = "frames";
  const auto files = [&](CLI::App* command, const std::string& first, const std::string& second) {
    command->add_option(first, arguments.inputs[0])->required();
    command->add_option(second, arguments.inputs[1])->required();
    command->add_flag("--json", arguments.json, "print one JSON object");
  };
  const auto association = [&](CLI::App* command) {
    command->add_option("--max-difference", max_difference,
                        "largest stamp difference of an associated pair (s)")
        ->type_name("S");
  };
  const auto offset_and_times = [&](CLI::App* command) {
    command->add_option("--offset", arguments.offset, "added to the estimate's stamps (s)")
        ->type_name("S");
    command->add_option("--gt-times", gt_times, "stamps of a KITTI ground truth")->type_name("F");
    command->add_option("--est-times", est_times, "stamps of a KITTI estimate")->type_name("F");
  };
  CLI::App* ate = app.add_subcommand("ate", "absolute trajectory error");
  files(ate, "GT", "EST");
  association(ate);
  offset_and_times(ate);
  ate->add_flag("--no-align", no_align, "compare without aligning the estimate");
  ate->add_flag("--scale", arguments.scale, "align with a scale too");
  CLI::App* rpe = app.add_subcommand("rpe", "relative pose error");
  files(rpe, "GT", "EST");
  rpe->add_option("--delta", arguments.delta, "distance of the pairs (default 1)")->type_name("D");
  rpe->add_option("--unit", unit, "unit of --delta")
      ->type_name("frames|s|m")
      ->check(CLI::IsMember(std::vector<std::string>{"frames", "s", "m"}));
  association(rpe);
  offset_and_times(rpe);
  CLI::App* kitti = app.add_subcommand("kitti", "KITTI odometry error (segments of 100 to 800 m)");
  files(kitti, "GT", "EST");
  CLI::App* relations = app.add_subcommand(
      "relations", "error on the relations of a relations file or a CARMEN log (Kuemmerle 2009)");
  files(relations, "REL", "EST");
  association(relations);
  relations->add_option("--scans", scans,
                        "find REL's scans in this raw log by their readings; EST holds one pose "
                        "per laser line of it")
      ->type_name("RAW_LOG");
  std::string clock = "auto";
  relations->add_option("--clock", clock,
                        "the clock of a relations file's stamps in the raw log (auto: the one "
                        "they match; the benchmark's relations files use ipc)")
      ->type_name("auto|logger|ipc")
      ->check(CLI::IsMember(std::vector<std::string>{"auto", "logger", "ipc"}));
  relations->add_flag("--long-range", arguments.long_range,
                      "relations between revisits of REL (a corrected log): poses within 2 m and "
                      "30 deg, at least 30 s apart");
  CLI::App* loops = app.add_subcommand(
      "loops", "loop closures of a map database of a CARMEN log against its corrected log");
  files(loops, "MAP.db", "CORRECTED_LOG");
  loops->add_option("--scans", scans,
                    "the raw log the map was made from (default: the corrected log itself)")
      ->type_name("RAW_LOG");
  CLI::App* lcd = app.add_subcommand("lcd", "loop closures of a map database against a "
                                            "ground-truth matrix, frame by frame");
  files(lcd, "GT_MATRIX", "MAP.db");
  engram_tools::rejectUnknownSubcommand(app, argc, argv, "command");
  engram_tools::parseOrExit(app, argc, argv);
  const std::vector<CLI::App*> chosen = app.get_subcommands();
  if (chosen.empty()) usage("missing command (" + commands + ")");
  arguments.command = chosen.front()->get_name();
  arguments.align = !no_align;
  if (!std::isnan(max_difference)) arguments.max_difference = max_difference;
  if (!gt_times.empty()) arguments.gt_times = gt_times;
  if (!est_times.empty()) arguments.est_times = est_times;
  if (!scans.empty()) arguments.scans = scans;
  arguments.clock = clock == "ipc"      ? engram::eval::LogClock::kIpc
                    : clock == "logger" ? engram::eval::LogClock::kLogger
                                        : engram::eval::LogClock::kAuto;
  arguments.unit = unit == "s"   ? engram::eval::DeltaUnit::kSeconds
                   : unit == "m" ? engram::eval::DeltaUnit::kMetres
                                 : engram::eval::DeltaUnit::kFrames;
  return arguments;
}

}  // namespace

int main(int argc, char** argv) {
  const Arguments arguments = parse(argc, argv);
  try {
    if (arguments.command == "ate") {
      eval_tool::ate(arguments);
    } else if (arguments.command == "rpe") {
      eval_tool::rpe(arguments);
    } else if (arguments.command == "kitti") {
      eval_tool::kitti(arguments);
    } else if (arguments.command == "relations") {
      eval_tool::relations(arguments);
    } else if (arguments.command == "loops") {
      eval_tool::loops(arguments);
    } else if (arguments.command == "lcd") {
      eval_tool::lcd(arguments);
    } else {
      usage("unknown command '" + arguments.command + "' (ate, rpe, kitti, relations, loops or lcd)");
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-eval: %s\n", error.what());
    return engram_tools::kExitUsageError;
  }
  return 0;
}
