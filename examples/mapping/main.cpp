// engram-map: online multi-session mapping of recorded sessions through Rtabmap::process, as a
// robot would run it, into one database; optionally exports the global map.
//
//   engram-map --db MAP.db [--realtime] [--localization] [--time-limit-ms T] [--config FILE.ini]
//              [--NAME VALUE]...
//              [--export DIR] [-q] [--print-options] SESSION_DIR...
//
// Each SESSION is a TUM RGB-D folder with odometry (as engram-sim writes them: rgb/,
// depth/, rgb.txt, depth.txt, odometry.txt, optional laser.txt and groundtruth.txt,
// calibration.txt) or a CARMEN log (laser-only mapping: its laser lines with odometry, one
// frame every --min-translation / --min-rotation of odometry); each starts a new session of
// the map, and a database that already holds a map is continued. --localization localizes the
// frames in the database's map instead, adding nothing to it (Rtabmap::setLocalization), and prints
// how many were localized. --realtime paces the frames at their recorded stamps (as fast as
// possible by default). --export DIR writes the optimised global map: poses.txt (TUM, the nodes
// joined to the newest one), graph.g2o (every node and link, optimised), and the report of
// engram-report (figures, occupancy grid PGM/YAML/PNG, cloud.ply, summary). On a terminal a
// progress line shows frames/s, the ETA and the WM size. Exit status: 0, 2 on bad input.
#include <engram/core/errors.hpp>
#include <engram/options_io.hpp>

#include "command_line.hpp"
#include "map_run.hpp"
#include "sessions.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <cstdio>
#include <exception>
#include <string>

namespace {

using mapping::Arguments;

using engram_tools::UsageError;

// Options are applied in order: defaults, --config, then each --NAME VALUE.
Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("Online multi-session mapping of recorded sessions (TUM RGB-D folders or CARMEN "
               "logs) into one database.",
               "engram-map");
  engram_tools::configureApp(app);
  std::string export_folder, laser_odometry = "fused";
  app.add_option("SESSION_DIR", arguments.sessions,
                 "TUM RGB-D session folders with odometry, or CARMEN logs");
  app.add_flag("--realtime", arguments.realtime, "pace the frames at their recorded stamps");
  app.add_flag("--localization", arguments.localization,
               "localize in the database's map, adding nothing to it");
  app.add_option("--export", export_folder,
                 "write poses.txt, trajectory.txt, graph.g2o and the report of the global map")
      ->type_name("DIR");
  app.add_option("--min-translation", arguments.scan_odometry.keyframe_translation,
                 "CARMEN logs: a keyframe every M metres of odometry (0.5)")
      ->type_name("M")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--min-rotation", arguments.scan_odometry.keyframe_rotation,
                 "... or every R radians (0.5)")
      ->type_name("R")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--odometry", laser_odometry,
                 "CARMEN logs: every scan registered against the submap of the last keyframes, "
                 "fused with the wheels (fused, the default) or from the scans alone (scans), "
                 "or the wheel odometry as it is (wheels)")
      ->type_name("fused|scans|wheels")
      ->check(CLI::IsMember({"fused", "scans", "wheels"}));
  std::string split_at;
  app.add_option("--split-at", split_at,
                 "CARMEN logs: cut each log into sessions at these seconds from its start, each "
                 "with its odometry reset (the multi-session experiment on one log)")
      ->type_name("T1,T2,...");
  app.add_flag("-q", arguments.quiet, "no progress line");
  const engram_tools::MappingOptionFlags mapping(
      app, {{"--db", "--database-path",
             "the map database (created, or continued with a new session)"}});
  engram_tools::parseOrExit(app, argc, argv);
  if (!export_folder.empty()) arguments.export_folder = export_folder;
  arguments.laser_odometry = laser_odometry == "scans"    ? mapping::LaserOdometry::kScans
                            : laser_odometry == "wheels" ? mapping::LaserOdometry::kWheels
                                                         : mapping::LaserOdometry::kFused;
  std::istringstream cuts(split_at);
  for (std::string cut; std::getline(cuts, cut, ',');) {
    char* end = nullptr;
    const double seconds = std::strtod(cut.c_str(), &end);
    if (cut.empty() || end != cut.c_str() + cut.size() || !(seconds > 0.0) ||
        !std::isfinite(seconds))
      throw UsageError("--split-at: '" + cut + "' is not a positive number of seconds");
    arguments.split_at.push_back(seconds);
  }
  arguments.print_options = mapping.printOptionsRequested();
  // Laser-only mapping closes loops by proximity ICP on a planar robot: those are its
  // defaults, which --config and --NAME VALUE can still change.
  engram::RtabmapOptions base;
  if (std::any_of(arguments.sessions.begin(), arguments.sessions.end(), mapping::isCarmenLog)) {
    base.registration.planar = true;
    base.local_map.proximity_loop_closures = true;
    base.local_map.scan_loop_closures = true;
  }
  arguments.options = mapping.resolve(base);
  if (arguments.print_options) return arguments;
  if (arguments.options.storage.database_path.empty()) throw UsageError("--db MAP.db is required");
  if (arguments.localization &&
      std::any_of(arguments.sessions.begin(), arguments.sessions.end(), mapping::isCarmenLog)) {
    throw UsageError(
        "--localization recognises places by their images: a CARMEN log (laser only) cannot be "
        "localized");
  }
  if (arguments.sessions.empty()) throw UsageError("no SESSION_DIR");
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
    mapping::run(arguments);
    return 0;
  } catch (const UsageError& error) {
    std::fprintf(stderr, "engram-map: %s\nrun 'engram-map --help' for the usage\n", error.what());
    return engram_tools::kExitUsageError;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-map: %s\n", error.what());
    return 2;
  }
}
