// Reports drawn from a database alone: the paper's figures (processing time against the time
// limit, the graph from above, y over time), map products (occupancy grid, point cloud) and a
// summary in Markdown and JSON.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/export.hpp"
#include "engram/graph/optimizer.hpp"
#include "engram/maps/occupancy_grid_builder.hpp"
#include "engram/maps/point_cloud_builder.hpp"

namespace engram::storage {
class Storage;
}

namespace engram::report {

struct ENGRAM_EXPORT ReportOptions {
  /// The time limit T drawn on the processing-time figure, ms (>= 0; 0: T as the database
  /// recorded it for each frame, drawn when not 0).
  double time_limit_ms = 0.0;
  /// The global optimisation that places the nodes (the paper's global map).
  graph::OptimizerOptions optimizer;
  /// Laser scans at the optimised poses (5 cm cells by default).
  maps::OccupancyGridOptions grid;
  /// Depth at the optimised poses, written as cloud.ply when any node has depth.
  maps::PointCloudOptions cloud;
  bool write_cloud = true;

  std::optional<std::string> validate() const;
};

struct SessionSummary {
  MapId map_id = 0;
  std::size_t nodes = 0;     ///< Stored nodes of the session.
  std::size_t wm_nodes = 0;  ///< In the working memory (or STM) at the end.
  /// The local map of the session's last frame: the nodes in RAM (WM and STM) joined to its
  /// node (FrameStatistics::local_map_size; 0 for databases before schema version 4).
  std::size_t local_map_nodes = 0;
  std::size_t loop_closures_intra = 0;  ///< Loop-closure links within the session.
  std::size_t loop_closures_inter = 0;  ///< Loop-closure links to another session.
};

struct TimeSummary {
  std::size_t frames = 0;
  double mean_ms = 0.0, p50_ms = 0.0, p95_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;
  /// Mean over the frames of each stage of kStages (engram/core/stage_times.hpp), and of
  /// total_ms; 0 for a stage a database older than schema version 5 did not store.
  StageTimes stage_mean;
};

struct ReportSummary {
  std::size_t nodes = 0;
  std::size_t links = 0;
  std::size_t sessions = 0;
  /// Sessions with a node in the graph component of the newest node (joined by loop closures):
  /// the global map. The others are drawn in graph_raw only.
  std::size_t connected_sessions = 0;
  std::vector<MapId> unjoined_sessions;
  std::vector<SessionSummary> per_session;
  std::size_t loop_closures_intra = 0;
  std::size_t loop_closures_inter = 0;
  std::size_t proximity_loop_closures = 0;  ///< Of those, found by proximity scan matching.
  /// Loop closures whose two nodes have ground truth, and of those the false ones: the
  /// transform is more than 1 m or 0.35 rad from the ground truth's relative pose (the
  /// simulator's loop-closure criteria).
  std::size_t loop_closures_checked = 0;
  std::size_t false_loop_closures = 0;
  /// Frames whose loop-closure hypothesis failed geometric verification.
  std::size_t rejected_hypotheses = 0;
  TimeSummary time;
  double time_limit_ms = 0.0;
  double chi2_initial = 0.0, chi2_final = 0.0;  ///< Of the global optimisation.
  /// Absolute trajectory error of the optimised nodes of the newest node's component against
  /// the ground truth stored with them (rigid alignment), when there is any.
  std::optional<double> ate_rmse_m;
  std::size_t ate_pairs = 0;
  std::vector<std::string> files;  ///< Written, relative to the report folder.
};

/// Writes the report of `storage` into `folder` (created; its files are overwritten):
/// - time.png/.svg: processing time per frame against the frame index, T as a line;
/// - memory.png/.svg: WM (and LTM) size per frame;
/// - graph.png/.svg: the global map (the nodes joined to the newest one, optimised) from
///   above, neighbour links blue, intra-session loop closures red, inter-session green, nodes
///   coloured and marked per session; graph_raw.png/.svg: every node on its odometry pose
///   (each session in its own frame);
/// - y_over_time.png/.svg: the y of every optimised node against its stamp, loop closures as
///   lines between the two nodes (the paper's loop-closure figure);
/// - occupancy.png and occupancy.pgm/.yaml (map_server) of the global map's laser scans;
/// - cloud.ply of the global map's depth (when options.write_cloud);
/// - summary.md and summary.json (with the mean time of every stage of kStages).
/// Throws InvalidOptionsError, IoError naming a file that cannot be written.
ENGRAM_EXPORT ReportSummary writeReport(const storage::Storage& storage, const std::string& folder,
                                        const ReportOptions& options = {});

/// The summary as one JSON object (what summary.json holds).
ENGRAM_EXPORT std::string toJson(const ReportSummary& summary);
/// The summary as Markdown (what summary.md holds).
ENGRAM_EXPORT std::string toMarkdown(const ReportSummary& summary);

}  // namespace engram::report
