// The report summary as JSON and Markdown.
#include <cmath>
#include <cstdio>
#include <sstream>

#include "engram/report/report.hpp"

namespace engram::report {
namespace {

std::string number(double value) {
  if (!std::isfinite(value)) return "null";
  char text[40];
  std::snprintf(text, sizeof text, "%.9g", value);
  return text;
}

std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string toJson(const ReportSummary& s) {
  std::ostringstream out;
  out << "{\n  \"nodes\": " << s.nodes << ",\n  \"links\": " << s.links
      << ",\n  \"sessions\": " << s.sessions
      << ",\n  \"connected_sessions\": " << s.connected_sessions << ",\n  \"unjoined_sessions\": [";
  for (std::size_t k = 0; k < s.unjoined_sessions.size(); ++k)
    out << (k == 0 ? "" : ", ") << s.unjoined_sessions[k];
  out << "],\n  \"loop_closures_intra\": " << s.loop_closures_intra
      << ",\n  \"loop_closures_inter\": " << s.loop_closures_inter
      << ",\n  \"proximity_loop_closures\": " << s.proximity_loop_closures
      << ",\n  \"loop_closures_checked\": " << s.loop_closures_checked
      << ",\n  \"false_loop_closures\": " << s.false_loop_closures
      << ",\n  \"rejected_hypotheses\": " << s.rejected_hypotheses
      << ",\n  \"frames\": " << s.time.frames
      << ",\n  \"time_limit_ms\": " << number(s.time_limit_ms)
      << ",\n  \"mean_ms\": " << number(s.time.mean_ms)
      << ",\n  \"p50_ms\": " << number(s.time.p50_ms)
      << ",\n  \"p95_ms\": " << number(s.time.p95_ms)
      << ",\n  \"p99_ms\": " << number(s.time.p99_ms)
      << ",\n  \"max_ms\": " << number(s.time.max_ms) << ",\n  \"stage_mean_ms\": {";
  for (std::size_t k = 0; k < kStages.size(); ++k) {
    out << (k == 0 ? "" : ", ") << quoted(kStages[k].name) << ": "
        << number(s.time.stage_mean.*kStages[k].time);
  }
  out << "}"
      << ",\n  \"chi2_initial\": " << number(s.chi2_initial)
      << ",\n  \"chi2_final\": " << number(s.chi2_final)
      << ",\n  \"ate_rmse_m\": " << (s.ate_rmse_m ? number(*s.ate_rmse_m) : "null")
      << ",\n  \"ate_pairs\": " << s.ate_pairs << ",\n  \"per_session\": [";
  for (std::size_t k = 0; k < s.per_session.size(); ++k) {
    const SessionSummary& session = s.per_session[k];
    out << (k == 0 ? "\n" : ",\n") << "    {\"map_id\": " << session.map_id
        << ", \"nodes\": " << session.nodes << ", \"wm_nodes\": " << session.wm_nodes
        << ", \"local_map_nodes\": " << session.local_map_nodes
        << ", \"loop_closures_intra\": " << session.loop_closures_intra
        << ", \"loop_closures_inter\": " << session.loop_closures_inter << "}";
  }
  out << (s.per_session.empty() ? "]" : "\n  ]") << ",\n  \"files\": [";
  for (std::size_t k = 0; k < s.files.size(); ++k)
    out << (k == 0 ? "" : ", ") << quoted(s.files[k]);
  out << "]\n}\n";
  return out.str();
}

std::string toMarkdown(const ReportSummary& s) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(1);
  out << "# Map report\n\n"
      << "| | |\n|---|--:|\n"
      << "| nodes | " << s.nodes << " |\n"
      << "| links | " << s.links << " |\n"
      << "| sessions | " << s.sessions << " |\n"
      << "| sessions joined to the newest node's map (the global map) | " << s.connected_sessions
      << " |\n";
  if (!s.unjoined_sessions.empty()) {
    out << "| sessions not joined (in graph_raw only) |";
    for (const MapId map_id : s.unjoined_sessions) out << ' ' << map_id + 1;
    out << " |\n";
  }
  out << "| loop closures within a session | " << s.loop_closures_intra << " |\n"
      << "| loop closures between sessions | " << s.loop_closures_inter << " |\n"
      << "| of which by proximity | " << s.proximity_loop_closures << " |\n"
      << "| of which false (transform > 1 m or 0.35 rad from the ground truth) | "
      << s.false_loop_closures << " of " << s.loop_closures_checked << " checked |\n"
      << "| hypotheses rejected by verification | " << s.rejected_hypotheses << " |\n"
      << "| frames | " << s.time.frames << " |\n";
  if (s.time_limit_ms > 0.0) out << "| time limit T | " << s.time_limit_ms << " ms |\n";
  out << "| processing time mean / p50 / p95 / p99 / max | " << s.time.mean_ms << " / "
      << s.time.p50_ms << " / " << s.time.p95_ms << " / " << s.time.p99_ms << " / " << s.time.max_ms
      << " ms |\n";
  out.precision(3);
  out << "| chi² before / after the global optimisation | " << s.chi2_initial << " / "
      << s.chi2_final << " |\n";
  if (s.ate_rmse_m) {
    out << "| ATE RMSE of the global map | " << *s.ate_rmse_m << " m (" << s.ate_pairs
        << " nodes) |\n";
  } else {
    out << "| ATE RMSE of the global map | no ground truth |\n";
  }
  // Every stage of process() (engram/core/stage_times.hpp), in the order they run.
  out.precision(2);
  out << "\n## Mean time per stage\n\n| stage | ms |\n|---|--:|\n";
  for (const Stage& stage : kStages)
    out << "| " << stage.name << " | " << s.time.stage_mean.*stage.time << " |\n";
  out << "\n## Sessions\n\n"
      << "| session | nodes | in WM/STM at the end | local map at its last frame | loop "
         "closures within | loop closures to earlier sessions |\n"
      << "|--:|--:|--:|--:|--:|--:|\n";
  for (const SessionSummary& session : s.per_session) {
    out << "| " << session.map_id + 1 << " | " << session.nodes << " | " << session.wm_nodes
        << " | " << session.local_map_nodes << " | " << session.loop_closures_intra << " | "
        << session.loop_closures_inter << " |\n";
  }
  out << "\n## Files\n\n";
  for (const std::string& file : s.files) out << "- [" << file << "](" << file << ")\n";
  return out.str();
}

}  // namespace engram::report
