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
#include <engram/core/options.hpp>
#include <engram/graph/components.hpp>
#include <engram/io/pose_graph_io.hpp>
#include <engram/io/trajectory_io.hpp>
#include <engram/io/tum_rgbd.hpp>
#include <engram/options_io.hpp>
#include <engram/report/report.hpp>
#include <engram/rtabmap.hpp>

#include "command_line.hpp"
#include "sessions.hpp"
#include "tool_output.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace {

using engram_tools::UsageError;

struct Arguments {
  std::vector<std::string> sessions;
  std::optional<std::string> export_folder;
  // CARMEN logs: keyframes and scan odometry (LaserFrontEnd).
  engram::registration::ScanOdometryOptions scan_odometry;
  bool use_scan_odometry = true;
  bool realtime = false;
  bool localization = false;
  bool quiet = false;
  bool print_options = false;
  engram::RtabmapOptions options;
};

// Options are applied in order: defaults, --config, then each --NAME VALUE.
Arguments parseArguments(int argc, char** argv) {
  Arguments arguments;
  CLI::App app("Online multi-session mapping of recorded sessions (TUM RGB-D folders or CARMEN "
               "logs) into one database.",
               "engram-map");
  engram_tools::configureApp(app);
  std::string export_folder, scan_odometry = "true";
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
  app.add_option("--scan-odometry", scan_odometry,
                 "CARMEN logs: register every scan against the last keyframe (true, the default) "
                 "or use the wheel odometry (false)")
      ->type_name("true|false")
      ->check(CLI::IsMember({"true", "false"}));
  app.add_flag("-q", arguments.quiet, "no progress line");
  const engram_tools::MappingOptionFlags mapping(
      app, {{"--db", "--database-path",
             "the map database (created, or continued with a new session)"}});
  engram_tools::parseOrExit(app, argc, argv);
  if (!export_folder.empty()) arguments.export_folder = export_folder;
  arguments.use_scan_odometry = scan_odometry == "true";
  arguments.print_options = mapping.printOptionsRequested();
  // Laser-only mapping closes loops by proximity ICP on a planar robot: those are its
  // defaults, which --config and --NAME VALUE can still change.
  engram::RtabmapOptions base;
  if (std::any_of(arguments.sessions.begin(), arguments.sessions.end(), mapping::isCarmenLog)) {
    base.registration.planar = true;
    base.local_map.proximity_loop_closures = true;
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

// Where an input frame is: its node (the one it made, was merged into, or, when the motion
// filter skipped it, the last processed frame's) and the odometry of both, so that the frame
// is placed as pose(node) * odometry(node)^-1 * odometry(frame).
struct FramePlacement {
  double stamp = 0.0;
  engram::NodeId node = engram::kInvalidNodeId;
  engram::Transform node_odometry = engram::Transform::Identity();
  engram::Transform odometry = engram::Transform::Identity();
  /// The laser's mounting, when the frame has a scan.
  std::optional<engram::Transform> T_robot_laser;
};

// The optimised global map: poses of the nodes joined to the newest one, every input frame
// placed by its node, the whole graph, and the report (figures, occupancy grid, point cloud,
// summary).
void exportMap(engram::Rtabmap& rtabmap, const std::vector<FramePlacement>& frames,
               const std::string& folder) {
  std::filesystem::create_directories(folder);
  engram::PoseGraph graph;
  const engram::graph::OptimizationResult optimized = rtabmap.optimizeGlobalMap(&graph);
  engram::PoseGraph optimized_graph = graph;
  optimized_graph.poses = optimized.poses;
  engram::io::writePoseGraph(optimized_graph,
                             (std::filesystem::path(folder) / "graph.g2o").string());
  engram::io::Trajectory poses;
  if (!graph.poses.empty()) {
    for (const engram::NodeId id :
         engram::graph::connectedComponent(graph, engram::graph::newestNode(graph))) {
      const std::optional<engram::storage::NodeRecord> node = rtabmap.storage().loadNode(id);
      if (node) poses.push_back({node->stamp, optimized.poses.at(id)});
    }
  }
  std::sort(poses.begin(), poses.end(),
            [](const auto& a, const auto& b) { return a.stamp < b.stamp; });
  engram::io::writeTumTrajectory(poses, (std::filesystem::path(folder) / "poses.txt").string());
  std::set<engram::NodeId> joined;
  if (!graph.poses.empty()) {
    for (const engram::NodeId id :
         engram::graph::connectedComponent(graph, engram::graph::newestNode(graph)))
      joined.insert(id);
  }
  engram::io::Trajectory trajectory, laser_trajectory;
  std::size_t left_out = 0;
  for (const FramePlacement& frame : frames) {
    if (!joined.count(frame.node)) {
      ++left_out;
      continue;
    }
    const engram::Transform pose =
        optimized.poses.at(frame.node) * frame.node_odometry.inverse() * frame.odometry;
    trajectory.push_back({frame.stamp, pose});
    if (frame.T_robot_laser) laser_trajectory.push_back({frame.stamp, pose * *frame.T_robot_laser});
  }
  if (left_out > 0) {
    std::fprintf(stderr,
                 "engram-map: trajectory.txt leaves out %zu frames of sessions not joined to the "
                 "newest one (they are in another map frame)\n",
                 left_out);
  }
  engram::io::writeTumTrajectory(trajectory,
                                 (std::filesystem::path(folder) / "trajectory.txt").string());
  if (!laser_trajectory.empty()) {
    // The laser's poses: what the Freiburg benchmark's corrected logs give.
    engram::io::writeTumTrajectory(
        laser_trajectory, (std::filesystem::path(folder) / "laser_trajectory.txt").string());
  }
  engram::report::ReportOptions options;
  options.optimizer = rtabmap.options().graph;
  engram::report::writeReport(rtabmap.storage(), folder, options);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Arguments arguments = parseArguments(argc, argv);
    if (arguments.print_options) {
      std::fputs(engram::formatOptions(arguments.options).c_str(), stdout);
      return 0;
    }
    std::vector<mapping::Session> sessions;
    std::size_t total = 0;
    for (const std::string& path : arguments.sessions) {
      sessions.emplace_back(path);
      total += sessions.back().size();
    }
    // The search and ICP of the map's scan matching, with the keyframes of the command line.
    engram::registration::ScanOdometryOptions scan_odometry = arguments.scan_odometry;
    scan_odometry.search = arguments.options.registration.correlative;
    scan_odometry.icp = arguments.options.registration.icp;
    mapping::LaserFrontEnd laser(arguments.use_scan_odometry, scan_odometry);
    engram::Rtabmap rtabmap(arguments.options);
    rtabmap.setLocalization(arguments.localization);
    engram_tools::ProgressLine progress(total, !arguments.quiet);
    std::string progress_detail = "WM 0  map 0";
    std::size_t read = 0, done = 0, loop_closures = 0, proximity = 0, rejected = 0, refined = 0;
    double process_ms = 0.0;
    std::vector<FramePlacement> placements;
    double max_ms = 0.0;
    const auto start = std::chrono::steady_clock::now();
    for (const mapping::Session& session : sessions) {
      // No-op before the first frame of a map; in localization, forgets the odometry's
      // correction (each session's odometry starts again).
      rtabmap.startNewSession();
      laser.reset();
      const auto session_start = std::chrono::steady_clock::now();
      const double first_stamp = session.size() > 0 ? session.frame(0).stamp : 0.0;
      bool placed = false;  // a frame of this session made a node
      for (std::size_t k = 0; k < session.size(); ++k) {
        engram::SensorData frame = session.frame(k);
        ++read;
        if (arguments.realtime && k > 0) {
          const double due = frame.stamp - first_stamp;
          std::this_thread::sleep_until(session_start + std::chrono::duration<double>(due));
        }
        if (session.laserOnly() && !laser.track(frame)) {
          progress.update(read, progress_detail);
          if (placed && frame.odometry) {
            FramePlacement skipped = placements.back();
            skipped.stamp = frame.stamp;
            skipped.odometry = frame.odometry->T_odom_robot;
            skipped.T_robot_laser.reset();
            if (!frame.scan.empty()) skipped.T_robot_laser = frame.scan.T_robot_laser;
            placements.push_back(skipped);
          }
          continue;
        }
        const engram::ProcessResult result = rtabmap.process(frame);
        ++done;
        process_ms += result.times.total_ms;
        if (const engram::memory::Node* node = rtabmap.memory().node(result.node_id);
            node != nullptr && node->odometry_pose && frame.odometry) {
          FramePlacement placement{frame.stamp, result.node_id, *node->odometry_pose,
                                   frame.odometry->T_odom_robot, std::nullopt};
          if (!frame.scan.empty()) placement.T_robot_laser = frame.scan.T_robot_laser;
          placements.push_back(placement);
          placed = true;
        }
        loop_closures += result.loop_closure_id != engram::kInvalidNodeId;
        proximity += result.proximity_loop_closures.size();
        refined += result.odometry_refined;
        rejected += result.rejected_loop_closure_id != engram::kInvalidNodeId;
        max_ms = std::max(max_ms, result.times.total_ms);
        progress_detail = "WM " + std::to_string(result.working_memory_size) + "  map " +
                          std::to_string(result.map_id);
        progress.update(read, progress_detail);
      }
    }
    progress.finish();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf(
        "%zu frames in %zu sessions, %zu processed, %.1f s (%.1f frames/s); process() %.1f ms "
        "per frame, max %.0f ms; %zu %s, %zu candidates rejected",
        read, sessions.size(), done, seconds, static_cast<double>(read) / seconds,
        done > 0 ? process_ms / static_cast<double>(done) : 0.0, max_ms, loop_closures,
        arguments.localization ? "frames localized" : "loop closures accepted", rejected);
    if (laser.tracked() > 0 && arguments.use_scan_odometry)
      std::printf(", scan odometry registered %zu of %zu scans", laser.registered(),
                  laser.tracked());
    if (!arguments.localization && arguments.options.local_map.proximity_loop_closures)
      std::printf(", %zu proximity loop closures", proximity);
    if (!arguments.localization && arguments.options.local_map.icp_odometry_refinement)
      std::printf(", %zu odometry links refined by ICP", refined);
    std::printf("\n");
    if (arguments.export_folder) exportMap(rtabmap, placements, *arguments.export_folder);
    rtabmap.close();
    std::printf("%s\n", arguments.options.storage.database_path.c_str());
    if (arguments.export_folder) std::printf("%s\n", arguments.export_folder->c_str());
    return 0;
  } catch (const UsageError& error) {
    std::fprintf(stderr, "engram-map: %s\nrun 'engram-map --help' for the usage\n", error.what());
    return engram_tools::kExitUsageError;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-map: %s\n", error.what());
    return 2;
  }
}
