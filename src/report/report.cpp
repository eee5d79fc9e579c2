#include "engram/report/report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "engram/eval/trajectory_evaluation.hpp"
#include "engram/graph/components.hpp"
#include "engram/graph/global_graph.hpp"
#include "engram/io/occupancy_grid_io.hpp"
#include "engram/io/point_cloud_io.hpp"
#include "engram/storage/storage.hpp"
#include "engram/storage/stored_graph.hpp"
#include "report_data.hpp"
#include "report_figures.hpp"

namespace engram::report {

LinkClass ReportData::classify(const Link& link) const {
  if (link.kind == LinkKind::kNeighbor) return LinkClass::kNeighbor;
  if (!isLoopClosure(link)) return LinkClass::kOther;
  const auto from = nodes.find(link.from), to = nodes.find(link.to);
  if (from == nodes.end() || to == nodes.end()) return LinkClass::kOther;
  return from->second.map_id == to->second.map_id ? LinkClass::kIntraSession
                                                  : LinkClass::kInterSession;
}

std::optional<std::string> ReportOptions::validate() const {
  if (!(time_limit_ms >= 0.0) || !std::isfinite(time_limit_ms))
    return optionViolation("ReportOptions::time_limit_ms", time_limit_ms, ">= 0, finite");
  if (auto violation = optimizer.validate()) return violation;
  if (auto violation = grid.validate()) return violation;
  if (auto violation = cloud.validate()) return violation;
  return std::nullopt;
}

namespace {

// Frames are loaded this many at a time for the point cloud, to bound the images in RAM.
constexpr std::size_t kCloudBatch = 32;

double percentile(std::vector<double> values, double fraction) {  // nearest rank
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(fraction * values.size()));
  return values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
}

TimeSummary summarizeTimes(const std::vector<storage::FrameStatistics>& statistics) {
  TimeSummary time;
  std::vector<double> values;
  for (const auto& row : statistics) values.push_back(row.total_ms);
  time.frames = values.size();
  if (values.empty()) return time;
  double sum = 0.0;
  for (const double v : values) sum += v;
  time.mean_ms = sum / static_cast<double>(values.size());
  time.p50_ms = percentile(values, 0.50);
  time.p95_ms = percentile(values, 0.95);
  time.p99_ms = percentile(values, 0.99);
  time.max_ms = *std::max_element(values.begin(), values.end());
  for (const Stage& stage : kStages) {
    double stage_sum = 0.0;
    for (const auto& row : statistics) stage_sum += row.*stage.time;
    time.stage_mean.*stage.time = stage_sum / static_cast<double>(values.size());
  }
  time.stage_mean.total_ms = time.mean_ms;
  return time;
}

// Nodes, their sessions and sensors, the graph and its global optimisation; laser scans are
// collected on the way (small), images are not kept.
ReportData gather(const storage::Storage& storage, const ReportOptions& options,
                  std::map<NodeId, LaserScan>& scans) {
  ReportData data;
  data.graph = storage::loadStoredGraph(storage);
  data.optimized = graph::optimizeGlobalGraph(data.graph, options.optimizer);
  data.statistics = storage.statistics();
  std::set<MapId> sessions;
  for (const auto& [id, pose] : data.graph.poses) {
    const std::optional<storage::NodeRecord> record = storage.loadNode(id);
    if (!record) continue;
    NodeInfo info;
    info.map_id = record->map_id;
    info.stamp = record->stamp;
    info.location = record->location;
    if (const std::optional<SensorData> sensors = storage.loadSensorData(id)) {
      info.ground_truth = sensors->ground_truth;
      info.has_scan = !sensors->scan.empty();
      info.has_depth = !sensors->depth.empty() && sensors->camera.has_value();
      if (info.has_scan) scans.emplace(id, sensors->scan);
    }
    sessions.insert(info.map_id);
    data.nodes.emplace(id, info);
  }
  data.sessions.assign(sessions.begin(), sessions.end());
  if (!data.graph.poses.empty())
    data.joined = graph::connectedComponent(data.graph, graph::newestNode(data.graph));
  return data;
}

// A loop closure is false when its transform is farther from the ground truth's relative pose
// than the simulator's loop-closure criteria (1 m, 0.35 rad: the loop_closures.png of engram-sim).
bool isFalseLoopClosure(const Link& link, const Transform& from_truth, const Transform& to_truth) {
  const Transform error = (from_truth.inverse() * to_truth).inverse() * link.transform;
  const double angle = Eigen::AngleAxisd(error.rotation()).angle();
  return error.translation().norm() > 1.0 || angle > 0.35;
}

void summarizeGraph(const ReportData& data, ReportSummary& summary) {
  summary.nodes = data.nodes.size();
  summary.links = data.graph.links.size();
  summary.sessions = data.sessions.size();
  summary.chi2_initial = data.optimized.chi2_initial;
  summary.chi2_final = data.optimized.chi2_final;
  std::map<MapId, SessionSummary> sessions;
  for (const MapId map_id : data.sessions) sessions[map_id].map_id = map_id;
  for (const auto& [id, info] : data.nodes) {
    SessionSummary& session = sessions[info.map_id];
    ++session.nodes;
    if (info.location != storage::MemoryLocation::kLongTerm) ++session.wm_nodes;
  }
  // The local map as the session's last frame saw it (frame statistics, schema version 4).
  for (const storage::FrameStatistics& row : data.statistics)
    sessions[row.map_id].local_map_nodes = static_cast<std::size_t>(row.local_map_size);
  for (const Link& link : data.graph.links) {
    const LinkClass kind = data.classify(link);
    if (kind != LinkClass::kIntraSession && kind != LinkClass::kInterSession) continue;
    // A link counts for the session of its newer node.
    const MapId map_id = data.nodes.at(std::max(link.from, link.to)).map_id;
    if (kind == LinkClass::kIntraSession) {
      ++summary.loop_closures_intra;
      ++sessions[map_id].loop_closures_intra;
    } else {
      ++summary.loop_closures_inter;
      ++sessions[map_id].loop_closures_inter;
    }
    if (link.kind == LinkKind::kProximityLoopClosure) ++summary.proximity_loop_closures;
    const std::optional<Transform>& from_truth = data.nodes.at(link.from).ground_truth;
    const std::optional<Transform>& to_truth = data.nodes.at(link.to).ground_truth;
    if (from_truth && to_truth) {
      ++summary.loop_closures_checked;
      if (isFalseLoopClosure(link, *from_truth, *to_truth)) ++summary.false_loop_closures;
    }
  }
  for (auto& [map_id, session] : sessions) summary.per_session.push_back(session);
  std::set<MapId> connected;
  for (const NodeId id : data.joined) connected.insert(data.nodes.at(id).map_id);
  summary.connected_sessions = connected.size();
  for (const MapId map_id : data.sessions) {
    if (!connected.count(map_id)) summary.unjoined_sessions.push_back(map_id);
  }
  for (const auto& row : data.statistics) {
    if (row.rejected_loop_closure_id != kInvalidNodeId) ++summary.rejected_hypotheses;
  }
}

// ATE of the optimised nodes joined to the newest one against their stored ground truth.
void measureAte(const ReportData& data, ReportSummary& summary) {
  io::Trajectory truth, estimate;
  for (const NodeId id : data.joined) {
    const NodeInfo& info = data.nodes.at(id);
    if (!info.ground_truth) continue;
    const auto stamp = static_cast<double>(truth.size());  // pairs by construction
    truth.push_back({stamp, *info.ground_truth});
    estimate.push_back({stamp, data.optimized.poses.at(id)});
  }
  if (truth.size() < 3) return;
  try {
    const eval::AteResult ate = eval::absoluteTrajectoryError(truth, estimate);
    summary.ate_rmse_m = ate.translation.rmse;
    summary.ate_pairs = ate.pairs.size();
  } catch (const DataError&) {
    // Collinear ground truth (a straight drive) has no unique alignment: no ATE.
  }
}

// The map_server reading of the grid: free white, occupied black, unknown and uncertain grey.
cv::Mat gridImage(const io::OccupancyGrid& grid) {
  const io::OccupancyGridFileOptions thresholds;
  cv::Mat image(grid.cells.size(), CV_8UC1);
  for (int row = 0; row < grid.cells.rows; ++row) {
    for (int column = 0; column < grid.cells.cols; ++column) {
      const auto cell = grid.cells.at<std::int8_t>(row, column);
      std::uint8_t value = 205;
      if (cell >= 0 && cell / 100.0 > thresholds.occupied_thresh) value = 0;
      if (cell >= 0 && cell / 100.0 < thresholds.free_thresh) value = 254;
      // Row 0 is the lowest y; the image's first row is the highest.
      image.at<std::uint8_t>(grid.cells.rows - 1 - row, column) = value;
    }
  }
  return image;
}

void writeOccupancy(const ReportData& data, const std::map<NodeId, LaserScan>& scans,
                    const ReportOptions& options, const std::filesystem::path& folder,
                    ReportSummary& summary) {
  std::vector<maps::PlacedScan> placed;
  // Only the global map: sessions not joined to it have poses in frames of their own.
  for (const auto& [id, scan] : scans) {
    if (data.joined.count(id)) placed.push_back({data.optimized.poses.at(id), &scan});
  }
  if (placed.empty()) return;
  const io::OccupancyGrid grid = maps::buildOccupancyGrid(placed, options.grid);
  io::writeOccupancyGrid(grid, (folder / "occupancy").string());
  const std::string png = (folder / "occupancy.png").string();
  if (!cv::imwrite(png, gridImage(grid))) throw IoError(png, "cannot write the image");
  for (const char* name : {"occupancy.png", "occupancy.pgm", "occupancy.yaml"})
    summary.files.push_back(name);
}

void writeCloud(const storage::Storage& storage, const ReportData& data,
                const ReportOptions& options, const std::filesystem::path& folder,
                ReportSummary& summary) {
  std::vector<NodeId> ids;
  for (const auto& [id, info] : data.nodes) {
    if (info.has_depth && data.joined.count(id)) ids.push_back(id);
  }
  if (ids.empty() || !options.write_cloud) return;
  io::PointCloud cloud;
  for (std::size_t begin = 0; begin < ids.size(); begin += kCloudBatch) {
    std::vector<SensorData> frames;
    for (std::size_t k = begin; k < std::min(ids.size(), begin + kCloudBatch); ++k)
      frames.push_back(*storage.loadSensorData(ids[k]));
    std::vector<maps::PlacedFrame> placed;
    for (std::size_t k = 0; k < frames.size(); ++k)
      placed.push_back({data.optimized.poses.at(ids[begin + k]), &frames[k]});
    const io::PointCloud part = maps::buildPointCloud(placed, options.cloud);
    cloud.points.insert(cloud.points.end(), part.points.begin(), part.points.end());
    cloud.colors.insert(cloud.colors.end(), part.colors.begin(), part.colors.end());
  }
  // One point per voxel over the whole map, not per batch (a voxel seen by several batches gets
  // the mean of their centroids: still inside the voxel, and memory stays bounded).
  if (options.cloud.voxel_size > 0.0) cloud = maps::voxelFilter(cloud, options.cloud.voxel_size);
  io::writePly(cloud, (folder / "cloud.ply").string());
  summary.files.push_back("cloud.ply");
}

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw IoError(path.string(), "cannot write");
}

}  // namespace

ReportSummary writeReport(const storage::Storage& storage, const std::string& folder_name,
                          const ReportOptions& options) {
  requireValid(options);
  const std::filesystem::path folder(folder_name);
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw IoError(folder_name, "cannot create the folder: " + error.message());

  std::map<NodeId, LaserScan> scans;
  const ReportData data = gather(storage, options, scans);
  ReportSummary summary;
  // T as the options give it, else as the database recorded it for the last frame.
  summary.time_limit_ms = options.time_limit_ms;
  if (summary.time_limit_ms == 0.0 && !data.statistics.empty())
    summary.time_limit_ms = data.statistics.back().time_limit_ms;
  summary.time = summarizeTimes(data.statistics);
  summarizeGraph(data, summary);
  measureAte(data, summary);

  writeTimeFigure(data, options.time_limit_ms, folder.string(), summary.files);
  writeMemoryFigure(data, folder.string(), summary.files);
  writeGraphFigure(data, true, folder.string(), summary.files);
  writeGraphFigure(data, false, folder.string(), summary.files);
  writeYOverTimeFigure(data, folder.string(), summary.files);
  writeOccupancy(data, scans, options, folder, summary);
  writeCloud(storage, data, options, folder, summary);
  summary.files.push_back("summary.md");
  summary.files.push_back("summary.json");
  writeText(folder / "summary.md", toMarkdown(summary));
  writeText(folder / "summary.json", toJson(summary));
  return summary;
}

}  // namespace engram::report
