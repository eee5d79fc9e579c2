#include "map_run.hpp"

#include <engram/core/errors.hpp>
#include <engram/graph/components.hpp>
#include <engram/io/pose_graph_io.hpp>
#include <engram/io/trajectory_io.hpp>
#include <engram/io/tum_rgbd.hpp>
#include <engram/report/report.hpp>
#include <engram/rtabmap.hpp>

#include "sessions.hpp"
#include "tool_output.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace mapping {
namespace {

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

void run(const Arguments& arguments) {
  std::vector<mapping::Session> sessions;
  std::size_t total = 0;
  for (const std::string& path : arguments.sessions) {
    for (mapping::Session& session : mapping::Session::open(path, arguments.split_at)) {
      total += session.size();
      sessions.push_back(std::move(session));
    }
  }
  // The search and ICP of the map's scan matching, with the keyframes of the command line.
  engram::registration::ScanOdometryOptions scan_odometry = arguments.scan_odometry;
  scan_odometry.search = arguments.options.registration.correlative;
  scan_odometry.icp = arguments.options.registration.icp;
  mapping::LaserFrontEnd laser(arguments.laser_odometry, scan_odometry);
  engram::Rtabmap rtabmap(arguments.options);
  rtabmap.setLocalization(arguments.localization);
  engram_tools::ProgressLine progress(total, !arguments.quiet);
  std::string progress_detail = "WM 0  map 0";
  std::size_t read = 0, done = 0, loop_closures = 0, proximity = 0, scan_loops = 0, rejected = 0,
              refined = 0;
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
      scan_loops += result.scan_loop_closures.size();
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
  if (laser.tracked() > 0 && arguments.laser_odometry != LaserOdometry::kWheels)
    std::printf(", scan odometry registered %zu of %zu scans", laser.registered(),
                laser.tracked());
  if (!arguments.localization && arguments.options.local_map.proximity_loop_closures)
    std::printf(", %zu proximity loop closures", proximity);
  if (!arguments.localization && arguments.options.local_map.scan_loop_closures)
    std::printf(", %zu scan loop closures", scan_loops);
  if (!arguments.localization && arguments.options.local_map.icp_odometry_refinement)
    std::printf(", %zu odometry links refined by ICP", refined);
  std::printf("\n");
  if (arguments.export_folder) exportMap(rtabmap, placements, *arguments.export_folder);
  rtabmap.close();
  std::printf("%s\n", arguments.options.storage.database_path.c_str());
  if (arguments.export_folder) std::printf("%s\n", arguments.export_folder->c_str());
}

}  // namespace mapping
