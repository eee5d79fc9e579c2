#include "report_figures.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "plot.hpp"

namespace engram::report {
namespace {

// The colours of the paper's figures: neighbour links blue, loop closures red within a
// session and green between sessions (BGR).
const cv::Scalar kNeighbourBlue(200, 120, 40);
const cv::Scalar kIntraRed(40, 40, 220);
const cv::Scalar kInterGreen(60, 170, 40);

void writeBoth(const Figure& figure, const std::string& folder, const std::string& name,
               std::vector<std::string>& files) {
  for (const char* extension : {".png", ".svg"}) {
    writeFigure(figure, (std::filesystem::path(folder) / (name + extension)).string());
    files.push_back(name + extension);
  }
}

std::string sessionLabel(MapId map_id) {
  return "session " + std::to_string(map_id + 1);
}

std::size_t sessionIndex(const ReportData& data, MapId map_id) {
  return static_cast<std::size_t>(
      std::lower_bound(data.sessions.begin(), data.sessions.end(), map_id) - data.sessions.begin());
}

}  // namespace

void writeTimeFigure(const ReportData& data, double time_limit_ms, const std::string& folder,
                     std::vector<std::string>& files) {
  Figure figure;
  figure.title = "Processing time per frame";
  figure.x_label = "frame";
  figure.y_label = "time (ms)";
  figure.y_from_zero = true;
  Series times = makeSeries("process()", SeriesStyle::kLine, kNeighbourBlue, 1.0);
  for (const storage::FrameStatistics& row : data.statistics)
    times.points.emplace_back(static_cast<double>(row.frame_index), row.total_ms);
  figure.series.push_back(std::move(times));
  char label[64];
  if (time_limit_ms > 0.0) {
    std::snprintf(label, sizeof label, "T = %g ms", time_limit_ms);
    figure.reference_lines.push_back({time_limit_ms, label, kIntraRed, true});
  } else {
    // T as recorded with each frame (it may change between sessions).
    Series limit = makeSeries("time limit T", SeriesStyle::kLine, kIntraRed, 2.0);
    for (const storage::FrameStatistics& row : data.statistics) {
      if (row.time_limit_ms > 0.0)
        limit.points.emplace_back(static_cast<double>(row.frame_index), row.time_limit_ms);
    }
    if (!limit.points.empty()) figure.series.push_back(std::move(limit));
  }
  writeBoth(figure, folder, "time", files);
}

void writeMemoryFigure(const ReportData& data, const std::string& folder,
                       std::vector<std::string>& files) {
  Figure figure;
  figure.title = "Memory size per frame";
  figure.x_label = "frame";
  figure.y_label = "nodes";
  figure.y_from_zero = true;
  Series wm = makeSeries("working memory", SeriesStyle::kLine, kNeighbourBlue, 1.5);
  Series ltm = makeSeries("long-term memory", SeriesStyle::kLine, cv::Scalar(120, 120, 120), 1.5);
  for (const storage::FrameStatistics& row : data.statistics) {
    wm.points.emplace_back(static_cast<double>(row.frame_index), static_cast<double>(row.wm_size));
    ltm.points.emplace_back(static_cast<double>(row.frame_index),
                            static_cast<double>(row.ltm_size));
  }
  figure.series.push_back(std::move(wm));
  figure.series.push_back(std::move(ltm));
  writeBoth(figure, folder, "memory", files);
}

void writeGraphFigure(const ReportData& data, bool optimized, const std::string& folder,
                      std::vector<std::string>& files) {
  // The optimised figure shows the global map only: unjoined sessions are in frames of their own.
  std::map<NodeId, Transform> poses;
  for (const auto& [id, pose] : optimized ? data.optimized.poses : data.graph.poses) {
    if (!optimized || data.joined.count(id)) poses.emplace(id, pose);
  }
  const auto at = [&](NodeId id) {
    const Eigen::Vector3d p = poses.at(id).translation();
    return cv::Point2d(p.x(), p.y());
  };
  Figure figure;
  figure.title = optimized ? "Global map, optimised (the sessions joined to the newest node)"
                           : "Graph on the odometry (each session in its own frame)";
  figure.x_label = "x (m)";
  figure.y_label = "y (m)";
  figure.equal_aspect = true;
  figure.size = cv::Size(1100, 900);
  Series neighbours = makeSeries("neighbour links", SeriesStyle::kSegments, kNeighbourBlue, 1.0);
  Series intra = makeSeries("loop closures, same session", SeriesStyle::kSegments, kIntraRed, 1.5);
  Series inter =
      makeSeries("loop closures, between sessions", SeriesStyle::kSegments, kInterGreen, 1.5);
  for (const Link& link : data.graph.links) {
    if (!poses.count(link.from) || !poses.count(link.to)) continue;
    Series* series = nullptr;
    switch (data.classify(link)) {
      case LinkClass::kNeighbor: series = &neighbours; break;
      case LinkClass::kIntraSession: series = &intra; break;
      case LinkClass::kInterSession: series = &inter; break;
      case LinkClass::kOther: break;
    }
    if (series == nullptr) continue;
    series->points.push_back(at(link.from));
    series->points.push_back(at(link.to));
  }
  std::vector<Series> nodes;
  for (std::size_t s = 0; s < data.sessions.size(); ++s) {
    nodes.push_back(makeSeries(sessionLabel(data.sessions[s]), SeriesStyle::kMarkers,
                               categoryColour(s), 2.5, categoryMarker(s)));
  }
  for (const auto& [id, info] : data.nodes) {
    if (poses.count(id)) nodes[sessionIndex(data, info.map_id)].points.push_back(at(id));
  }
  figure.series.push_back(std::move(neighbours));
  for (Series& series : nodes) figure.series.push_back(std::move(series));
  figure.series.push_back(std::move(intra));
  figure.series.push_back(std::move(inter));
  writeBoth(figure, folder, optimized ? "graph" : "graph_raw", files);
}

void writeYOverTimeFigure(const ReportData& data, const std::string& folder,
                          std::vector<std::string>& files) {
  if (data.nodes.empty()) return;
  double first_stamp = data.nodes.begin()->second.stamp;
  for (const auto& [id, info] : data.nodes) first_stamp = std::min(first_stamp, info.stamp);
  const auto at = [&](NodeId id) {
    return cv::Point2d(data.nodes.at(id).stamp - first_stamp,
                       data.optimized.poses.at(id).translation().y());
  };
  Figure figure;
  figure.title = "y of every node of the global map over time, with its loop closures";
  figure.x_label = "time (s)";
  figure.y_label = "y (m)";
  std::vector<Series> nodes;
  for (std::size_t s = 0; s < data.sessions.size(); ++s) {
    nodes.push_back(makeSeries(sessionLabel(data.sessions[s]), SeriesStyle::kMarkers,
                               categoryColour(s), 2.0, categoryMarker(s)));
  }
  for (const auto& [id, info] : data.nodes) {
    if (data.optimized.poses.count(id))
      nodes[sessionIndex(data, info.map_id)].points.push_back(at(id));
  }
  Series intra = makeSeries("loop closures, same session", SeriesStyle::kSegments, kIntraRed, 1.0);
  Series inter =
      makeSeries("loop closures, between sessions", SeriesStyle::kSegments, kInterGreen, 1.0);
  for (const Link& link : data.graph.links) {
    const LinkClass kind = data.classify(link);
    if (kind != LinkClass::kIntraSession && kind != LinkClass::kInterSession) continue;
    if (!data.joined.count(link.from) || !data.joined.count(link.to)) continue;
    Series& series = kind == LinkClass::kIntraSession ? intra : inter;
    series.points.push_back(at(link.from));
    series.points.push_back(at(link.to));
  }
  for (Series& series : nodes) figure.series.push_back(std::move(series));
  figure.series.push_back(std::move(intra));
  figure.series.push_back(std::move(inter));
  writeBoth(figure, folder, "y_over_time", files);
}

}  // namespace engram::report
