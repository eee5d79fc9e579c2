#include "experiments_run.hpp"

#include <engram/core/errors.hpp>
#include <engram/io/tum_rgbd.hpp>
#include <engram/report/report.hpp>

#include "tool_output.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace experiments_tool {
namespace {

namespace fs = std::filesystem;

using engram_tools::Json;

// One experiment's figures, over its databases (one per session when mapped independently).
struct ExperimentSummary {
  std::string name;
  double time_limit_ms = 0.0;
  std::size_t sessions = 0, connected_sessions = 0, nodes = 0, wm_nodes = 0;
  std::size_t loop_closures_intra = 0, loop_closures_inter = 0, false_loop_closures = 0;
  std::vector<engram::report::SessionSummary> per_session;
  std::vector<double> frame_ms;
  double ate_square_sum = 0.0;
  std::size_t ate_pairs = 0;
  double seconds = 0.0;

  std::optional<double> ateRmse() const {
    if (ate_pairs == 0) return std::nullopt;
    return std::sqrt(ate_square_sum / static_cast<double>(ate_pairs));
  }
  double percentileMs(double fraction) const {
    if (frame_ms.empty()) return 0.0;
    std::vector<double> sorted = frame_ms;
    std::sort(sorted.begin(), sorted.end());
    const auto index =
        static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(sorted.size())) - 1.0);
    return sorted[std::min(index, sorted.size() - 1)];
  }
};

// Maps `sessions` into `database` (created afresh), then writes its report beside it and adds
// its figures to `summary`.
void mapInto(const fs::path& database, const std::vector<std::string>& sessions,
             engram::RtabmapOptions options, ExperimentSummary& summary) {
  fs::remove(database);
  options.storage.database_path = database.string();
  options.memory.time_limit_ms = summary.time_limit_ms;
  engram::Rtabmap rtabmap(options);
  engram_tools::ProgressLine progress(0, true);
  for (const std::string& folder : sessions) {
    const engram::io::TumRgbdDataset session(folder);
    rtabmap.startNewSession();  // no-op before the first frame of a map
    for (std::size_t k = 0; k < session.size(); ++k) {
      const engram::ProcessResult result = rtabmap.process(session.frame(k));
      progress.update(rtabmap.framesProcessed(), database.filename().string() + "  WM " +
                                                     std::to_string(result.working_memory_size));
    }
  }
  progress.finish();
  rtabmap.close();
  engram::report::ReportOptions report_options;
  report_options.optimizer = options.graph;
  report_options.write_cloud = false;  // the figures and the grid are the experiment's
  fs::path folder = database;
  folder.replace_extension("");
  const engram::report::ReportSummary report =
      engram::report::writeReport(rtabmap.storage(), folder.string(), report_options);
  summary.sessions += report.sessions;
  summary.connected_sessions = std::max(summary.connected_sessions, report.connected_sessions);
  summary.nodes += report.nodes;
  summary.loop_closures_intra += report.loop_closures_intra;
  summary.loop_closures_inter += report.loop_closures_inter;
  summary.false_loop_closures += report.false_loop_closures;
  for (const engram::report::SessionSummary& session : report.per_session) {
    summary.wm_nodes += session.wm_nodes;
    summary.per_session.push_back(session);
  }
  for (const engram::storage::FrameStatistics& row : rtabmap.storage().statistics())
    summary.frame_ms.push_back(row.total_ms);
  if (report.ate_rmse_m) {
    summary.ate_square_sum +=
        *report.ate_rmse_m * *report.ate_rmse_m * static_cast<double>(report.ate_pairs);
    summary.ate_pairs += report.ate_pairs;
  }
}

ExperimentSummary runExperiment(const std::string& name, double time_limit_ms, bool independent,
                                const Arguments& arguments) {
  std::fprintf(stderr, "engram-experiments: %s (T = %.0f ms)...\n", name.c_str(), time_limit_ms);
  ExperimentSummary summary;
  summary.name = name;
  summary.time_limit_ms = time_limit_ms;
  const auto start = std::chrono::steady_clock::now();
  const fs::path folder = arguments.out / name;
  fs::create_directories(folder);
  if (independent) {
    for (std::size_t k = 0; k < arguments.sessions.size(); ++k) {
      mapInto(folder / ("session_" + std::to_string(k + 1) + ".db"), {arguments.sessions[k]},
              arguments.options, summary);
    }
  } else {
    mapInto(folder / "map.db", arguments.sessions, arguments.options, summary);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

// summary.json: one experiment a line, numbers with the 10 significant digits the file has
// always had.
std::string json(const std::vector<ExperimentSummary>& experiments) {
  const auto number = [](double value) {
    return engram_tools::roundedToSignificantDigits(value, 10);
  };
  Json summary = Json::object();
  for (const ExperimentSummary& s : experiments) {
    Json experiment;
    experiment["sessions"] = s.sessions;
    experiment["connected_sessions"] = s.connected_sessions;
    experiment["nodes"] = s.nodes;
    experiment["wm_nodes"] = s.wm_nodes;
    experiment["loop_closures_intra"] = s.loop_closures_intra;
    experiment["loop_closures_inter"] = s.loop_closures_inter;
    experiment["false_loop_closures"] = s.false_loop_closures;
    experiment["ate_rmse_m"] = s.ateRmse() ? Json(number(*s.ateRmse())) : Json(nullptr);
    experiment["max_ms"] = number(s.percentileMs(1.0));
    experiment["p95_ms"] = number(s.percentileMs(0.95));
    experiment["time_limit_ms"] = number(s.time_limit_ms);
    experiment["frames"] = s.frame_ms.size();
    experiment["seconds"] = number(s.seconds);
    Json per_session = Json::array();
    for (const engram::report::SessionSummary& session : s.per_session) {
      Json entry;
      entry["nodes"] = session.nodes;
      entry["wm_nodes"] = session.wm_nodes;
      entry["local_map_nodes"] = session.local_map_nodes;
      entry["loop_closures_intra"] = session.loop_closures_intra;
      entry["loop_closures_inter"] = session.loop_closures_inter;
      per_session.push_back(entry);
    }
    experiment["per_session"] = per_session;
    summary[s.name] = experiment;
  }
  return engram_tools::formatJsonMembersPerLine(summary);
}

void printTable(const std::vector<ExperimentSummary>& experiments) {
  std::printf("\n%-24s %6s %7s %6s %6s %6s %6s %6s %8s %8s %8s %7s\n", "experiment", "T ms",
              "joined", "nodes", "WM", "intra", "inter", "false", "p95 ms", "max ms", "ATE m",
              "time s");
  for (const ExperimentSummary& s : experiments) {
    char ate[32] = "-";
    if (s.ateRmse()) std::snprintf(ate, sizeof ate, "%.3f", *s.ateRmse());
    std::printf("%-24s %6.0f %3zu/%-3zu %6zu %6zu %6zu %6zu %6zu %8.1f %8.1f %8s %7.0f\n",
                s.name.c_str(), s.time_limit_ms, s.connected_sessions, s.sessions, s.nodes,
                s.wm_nodes, s.loop_closures_intra, s.loop_closures_inter, s.false_loop_closures,
                s.percentileMs(0.95), s.percentileMs(1.0), ate, s.seconds);
  }
  std::printf("\nper session (nodes / WM at the end / last local map / intra / inter):\n");
  for (const ExperimentSummary& s : experiments) {
    std::printf("%-24s", s.name.c_str());
    for (const engram::report::SessionSummary& session : s.per_session) {
      std::printf("  %zu/%zu/%zu/%zu/%zu", session.nodes, session.wm_nodes, session.local_map_nodes,
                  session.loop_closures_intra, session.loop_closures_inter);
    }
    std::printf("\n");
  }
  std::printf(
      "(R = 1000 ms: the sessions' frame period; 'joined': sessions in the newest "
      "node's graph)\n\n");
}

}  // namespace

void runExperiments(const Arguments& arguments) {
  fs::create_directories(arguments.out);
  std::vector<ExperimentSummary> experiments;
  experiments.push_back(runExperiment("independent", arguments.time_limit_ms, true, arguments));
  experiments.push_back(
      runExperiment("multi_session", arguments.time_limit_ms, false, arguments));
  experiments.push_back(runExperiment("multi_session_no_t", 0.0, false, arguments));
  if (arguments.scaled_time_limit_ms) {
    // auto: a tenth of the frames of the map without T take longer than T2, so the memory
    // management acts all through the run.
    const double scaled = *arguments.scaled_time_limit_ms > 0.0
                              ? *arguments.scaled_time_limit_ms
                              : std::round(experiments.back().percentileMs(0.9));
    experiments.push_back(runExperiment("multi_session_scaled_t", scaled, false, arguments));
  }
  printTable(experiments);
  const fs::path summary = arguments.out / "summary.json";
  std::ofstream file(summary);
  file << json(experiments);
  if (!file) throw engram::IoError(summary.string(), "cannot write the summary");
  std::printf("%s\n", summary.string().c_str());
}

}  // namespace experiments_tool
