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

#include "sessions.hpp"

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

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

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

void printUsage() {
  std::printf(
      "usage: engram-map --db MAP.db [options] SESSION_DIR...\n"
      "  --db FILE           the map database (created, or continued with a new session)\n"
      "  --realtime          pace the frames at their recorded stamps\n"
      "  --localization      localize in the database's map, adding nothing to it\n"
      "  --time-limit-ms T   move nodes to LTM after a frame longer than T ms (0: off)\n"
      "  --export DIR        write poses.txt, trajectory.txt, graph.g2o and the report of the\n"
      "                      global map\n"
      "  --min-translation M CARMEN logs: a keyframe every M metres of odometry (0.5)\n"
      "  --min-rotation R    ... or every R radians (0.5)\n"
      "  --scan-odometry B   CARMEN logs: register every scan against the last keyframe\n"
      "                      (true, the default) or use the wheel odometry (false)\n"
      "  -q                  no progress line\n"
      "  --config FILE.ini   read options from an INI file (see --print-options)\n"
      "  --NAME VALUE        set any option by its command-line name (after --config)\n"
      "  --print-options     print every option with its value and exit\n");
}

double parseNonNegative(const std::string& name, const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value) || value < 0.0)
    throw UsageError(name + " " + text + ": expected a number >= 0");
  return value;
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
    } else if (argument == "--realtime") {
      arguments.realtime = true;
    } else if (argument == "--localization") {
      arguments.localization = true;
    } else if (argument == "--print-options") {
      arguments.print_options = true;
    } else if (argument == "--config") {
      config_path = value();
    } else if (argument == "--export") {
      arguments.export_folder = value();
    } else if (argument == "--min-translation") {
      arguments.scan_odometry.keyframe_translation = parseNonNegative(argument, value());
    } else if (argument == "--min-rotation") {
      arguments.scan_odometry.keyframe_rotation = parseNonNegative(argument, value());
    } else if (argument == "--scan-odometry") {
      const std::string text = value();
      if (text != "true" && text != "false")
        throw UsageError("--scan-odometry " + text + ": expected true or false");
      arguments.use_scan_odometry = text == "true";
    } else if (argument == "--db") {
      settings.emplace_back("--database-path", value());
    } else if (argument.rfind("--", 0) == 0 && engram::findOption(argument)) {
      settings.emplace_back(argument, value());
    } else if (argument.size() > 1 && argument[0] == '-') {
      throw UsageError("unknown option " + argument + " (see --help and --print-options)");
    } else {
      arguments.sessions.push_back(argument);
    }
  }
  // Laser-only mapping closes loops by proximity ICP on a planar robot: those are its
  // defaults, which --config and --NAME VALUE can still change.
  if (std::any_of(arguments.sessions.begin(), arguments.sessions.end(), mapping::isCarmenLog)) {
    arguments.options.registration.planar = true;
    arguments.options.local_map.proximity_loop_closures = true;
  }
  if (config_path) arguments.options = engram::readOptionsIni(*config_path, arguments.options);
  for (const auto& [name, text] : settings) engram::setOption(arguments.options, name, text);
  engram::requireValid(arguments.options);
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

// One line, rewritten in place on a terminal.
class Progress {
 public:
  Progress(std::size_t total, bool enabled) : total_(total), enabled_(enabled && isatty(2)) {}
  /// After a frame that went through process().
  void update(std::size_t read, const engram::ProcessResult& result) {
    working_memory_ = result.working_memory_size;
    map_id_ = result.map_id;
    update(read);
  }
  /// After any frame (a laser frame that is not a keyframe too).
  void update(std::size_t read) {
    if (!enabled_) return;
    const double seconds = std::chrono::duration<double>(clock::now() - start_).count();
    const double rate = seconds > 0.0 ? static_cast<double>(read) / seconds : 0.0;
    const double eta = rate > 0.0 ? static_cast<double>(total_ - read) / rate : 0.0;
    std::fprintf(stderr, "\r%zu/%zu frames  %.1f frames/s  ETA %.0f s  WM %zu  map %d   ", read,
                 total_, rate, eta, working_memory_, map_id_);
  }
  void finish() {
    if (enabled_) std::fputc('\n', stderr);
  }

 private:
  using clock = std::chrono::steady_clock;
  std::size_t total_;
  bool enabled_;
  std::size_t working_memory_ = 0;
  engram::MapId map_id_ = 0;
  clock::time_point start_ = clock::now();
};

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
    Progress progress(total, !arguments.quiet);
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
          progress.update(read);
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
        progress.update(read, result);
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
    std::fprintf(stderr, "engram-map: %s\n", error.what());
    printUsage();
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "engram-map: %s\n", error.what());
    return 2;
  }
}
