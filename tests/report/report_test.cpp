// A report drawn from a small database made here: a simulated two-session run processed by
// Rtabmap with odometry, depth and laser; every figure and file is written and the summary
// agrees with the database.
#include "engram/report/report.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/io/tum_rgbd.hpp"
#include "engram/rtabmap.hpp"
#include "engram/sim/world.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "test_data.hpp"

namespace engram::report {
namespace {

// Two short sessions along the built-in ring corridor at 160x120, written and mapped into
// `database`; returns the number of frames processed.
std::size_t makeDatabase(const std::filesystem::path& folder, const std::string& database) {
  sim::WorldOptions world;
  world.sessions = 2;
  world.max_frames = 25;
  world.camera = sim::cameraOfSize(sim::defaultCamera(), cv::Size(160, 120));
  sim::writeWorld(sim::defaultFloorPlan(), world, (folder / "world").string());
  RtabmapOptions options;
  options.storage.database_path = database;
  options.memory.time_limit_ms = 5000.0;  // recorded with each frame; never reached here
  Rtabmap rtabmap(options);
  for (const char* session : {"session_1", "session_2"}) {
    const io::TumRgbdDataset dataset((folder / "world" / session).string());
    for (std::size_t k = 0; k < dataset.size(); ++k) rtabmap.process(dataset.frame(k));
  }
  rtabmap.close();
  return rtabmap.framesProcessed();
}

std::string contents(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

TEST(WriteReport, WritesEveryFigureAndASummaryThatAgreesWithTheDatabase) {
  testing::TemporaryDirectory folder;
  const std::string database = folder.file("map.db");
  const std::size_t frames = makeDatabase(folder.path(), database);
  ASSERT_EQ(frames, 50u);

  storage::SqliteStorageOptions read_only;
  read_only.read_only = true;
  const storage::SqliteStorage storage(database, read_only);
  ReportOptions options;  // T from the database
  const std::filesystem::path out = folder.path() / "report";
  const ReportSummary summary = writeReport(storage, out.string(), options);

  for (const char* figure : {"time", "memory", "graph", "graph_raw", "y_over_time"}) {
    const cv::Mat png = cv::imread((out / (std::string(figure) + ".png")).string());
    EXPECT_FALSE(png.empty()) << figure;
    EXPECT_NE(contents(out / (std::string(figure) + ".svg")).find("</svg>"), std::string::npos)
        << figure;
  }
  const cv::Mat grid = cv::imread((out / "occupancy.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(grid.empty());
  EXPECT_GT(cv::countNonZero(grid < 50), 100) << "walls seen by the laser";
  EXPECT_GT(cv::countNonZero(grid > 215), 1000) << "free corridor (unknown is 205)";
  EXPECT_TRUE(std::filesystem::exists(out / "occupancy.pgm"));
  EXPECT_NE(contents(out / "occupancy.yaml").find("resolution: 0.05"), std::string::npos);
  EXPECT_GT(std::filesystem::file_size(out / "cloud.ply"), 1000u);
  for (const std::string& file : summary.files)
    EXPECT_TRUE(std::filesystem::exists(out / file)) << file;

  EXPECT_EQ(summary.sessions, 2u);
  EXPECT_EQ(summary.time.frames, 50u);
  EXPECT_EQ(summary.nodes, static_cast<std::size_t>(storage.nodeCount()));
  ASSERT_EQ(summary.per_session.size(), 2u);
  EXPECT_EQ(summary.per_session[0].nodes + summary.per_session[1].nodes, summary.nodes);
  EXPECT_EQ(summary.time_limit_ms, 5000.0) << "as the database recorded it";
  for (const SessionSummary& session : summary.per_session) {
    // Every node stays in RAM; without loop closure, a session's local map is its own chain.
    EXPECT_EQ(session.wm_nodes, session.nodes);
    if (summary.loop_closures_inter == 0) {
      EXPECT_EQ(session.local_map_nodes, session.nodes) << "session " << session.map_id;
    }
  }
  EXPECT_GE(summary.time.max_ms, summary.time.p95_ms);
  EXPECT_GE(summary.time.p95_ms, summary.time.p50_ms);
  ASSERT_TRUE(summary.ate_rmse_m) << "the simulator's ground truth is stored with the nodes";
  EXPECT_GE(summary.ate_pairs, 3u);
  EXPECT_LT(*summary.ate_rmse_m, 2.0) << "25 m of drifting odometry, rigidly aligned";

  const std::string json = contents(out / "summary.json");
  EXPECT_EQ(json, toJson(summary));
  for (const char* key :
       {"\"nodes\": ", "\"sessions\": 2", "\"connected_sessions\": ", "\"loop_closures_intra\": ",
        "\"loop_closures_inter\": ", "\"rejected_hypotheses\": ", "\"p95_ms\": ",
        "\"time_limit_ms\": 5000", "\"ate_rmse_m\": ", "\"per_session\": ["}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_NE(contents(out / "summary.md").find("| sessions | 2 |"), std::string::npos);

  // Every stage of process() is reported: its mean over the stored frames.
  const std::vector<storage::FrameStatistics> rows = storage.statistics();
  for (const Stage& stage : kStages) {
    double sum = 0.0;
    for (const storage::FrameStatistics& row : rows) sum += row.*stage.time;
    EXPECT_NEAR(summary.time.stage_mean.*stage.time, sum / static_cast<double>(rows.size()), 1e-9)
        << stage.name;
    EXPECT_NE(json.find("\"" + std::string(stage.name) + "\": "), std::string::npos) << stage.name;
    EXPECT_NE(contents(out / "summary.md").find("| " + std::string(stage.name) + " | "),
              std::string::npos)
        << stage.name;
  }
  EXPECT_GT(summary.time.stage_mean.features_ms, 0.0) << "the simulated frames have images";
}

// A database written directly with known links: session 1 (nodes 1-20, 1 m apart along y = 0,
// nodes 1-10 in LTM) with a loop closure 15 -> 20; session 2 (21-25) joined to nothing;
// session 3 (26-45, along y = 1) with loop closures to session 1 at 31 and 36 and a proximity
// loop closure 40 -> 45. Odometry is exact in each session's own frame.
void writeKnownMap(storage::Storage& storage) {
  const auto truthOf = [](NodeId id) {
    if (id <= 20) return makePlanarTransform(static_cast<double>(id - 1), 0.0, 0.0);
    if (id <= 25) return makePlanarTransform(static_cast<double>(id - 21), 10.0, 0.0);
    return makePlanarTransform(static_cast<double>(id - 26), 1.0, 0.0);
  };
  const auto link = [&](NodeId from, NodeId to, LinkKind kind) {
    Link link;
    link.from = from;
    link.to = to;
    link.kind = kind;
    link.transform = truthOf(from).inverse() * truthOf(to);
    return link;
  };
  const NodeId first_of[] = {1, 21, 26};
  for (NodeId id = 1; id <= 45; ++id) {
    const MapId map_id = id <= 20 ? 0 : id <= 25 ? 1 : 2;
    storage::FrameBatch batch;
    if (id == first_of[map_id]) batch.new_session = storage::SessionRecord{map_id, 0.0};
    storage::FrameBatch::NewNode node;
    node.record.id = id;
    node.record.map_id = map_id;
    node.record.stamp = static_cast<double>(id);
    node.record.frame_id = id;
    node.record.odometry_pose = truthOf(first_of[map_id]).inverse() * truthOf(id);
    node.record.location =
        id <= 10 ? storage::MemoryLocation::kLongTerm : storage::MemoryLocation::kWorking;
    SensorData sensors;
    sensors.id = id;
    sensors.stamp = node.record.stamp;
    sensors.ground_truth = truthOf(id);
    sensors.scan.ranges.assign(90, 2.0F);
    sensors.scan.angle_min = static_cast<float>(-M_PI / 2);
    sensors.scan.angle_increment = static_cast<float>(M_PI / 90);
    sensors.scan.range_min = 0.1F;
    sensors.scan.range_max = 10.0F;
    node.sensor_data = sensors;
    batch.new_nodes.push_back(node);
    if (id != first_of[map_id]) batch.new_links.push_back(link(id - 1, id, LinkKind::kNeighbor));
    storage::FrameStatistics row;
    row.frame_index = id;
    row.frame_id = id;
    row.node_id = id;
    row.map_id = map_id;
    row.total_ms = static_cast<double>(id);
    row.time_limit_ms = 40.0;
    row.local_map_size = 100 + id;
    if (id == 20) batch.new_links.push_back(link(15, 20, LinkKind::kGlobalLoopClosure));
    if (id == 31 || id == 36)
      batch.new_links.push_back(link(id, id - 25, LinkKind::kGlobalLoopClosure));
    if (id == 45) batch.new_links.push_back(link(40, 45, LinkKind::kProximityLoopClosure));
    if (id == 40) row.rejected_loop_closure_id = 3;
    batch.statistics = row;
    storage.write(batch);
  }
}

// Pixels whose channel `dominant` (0 blue, 1 green, 2 red) exceeds both others by `margin`.
int pixelsOf(const cv::Mat& image, int dominant, int margin) {
  int count = 0;
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      const cv::Vec3b p = image.at<cv::Vec3b>(v, u);
      const int a = p[(dominant + 1) % 3], b = p[(dominant + 2) % 3];
      count += p[dominant] > a + margin && p[dominant] > b + margin ? 1 : 0;
    }
  }
  return count;
}

TEST(WriteReport, CountsAndDrawsTheLinksOfAKnownMap) {
  testing::TemporaryDirectory folder;
  storage::InMemoryStorage storage;
  writeKnownMap(storage);
  const ReportSummary summary = writeReport(storage, folder.file("report"));
  EXPECT_EQ(summary.nodes, 45u);
  EXPECT_EQ(summary.sessions, 3u);
  EXPECT_EQ(summary.connected_sessions, 2u);
  EXPECT_EQ(summary.unjoined_sessions, std::vector<MapId>{1});
  EXPECT_EQ(summary.loop_closures_intra, 2u);
  EXPECT_EQ(summary.loop_closures_inter, 2u);
  EXPECT_EQ(summary.proximity_loop_closures, 1u);
  EXPECT_EQ(summary.rejected_hypotheses, 1u);
  EXPECT_EQ(summary.time_limit_ms, 40.0);
  EXPECT_EQ(summary.time.max_ms, 45.0);
  EXPECT_EQ(summary.time.p50_ms, 23.0);  // nearest rank of 1..45
  ASSERT_EQ(summary.per_session.size(), 3u);
  const std::size_t nodes[] = {20, 5, 20}, wm[] = {10, 5, 20}, local[] = {120, 125, 145},
                    intra[] = {1, 0, 1}, inter[] = {0, 0, 2};
  for (std::size_t s = 0; s < 3; ++s) {
    EXPECT_EQ(summary.per_session[s].nodes, nodes[s]) << s;
    EXPECT_EQ(summary.per_session[s].wm_nodes, wm[s]) << s;
    EXPECT_EQ(summary.per_session[s].local_map_nodes, local[s]) << "its last frame's, " << s;
    EXPECT_EQ(summary.per_session[s].loop_closures_intra, intra[s]) << s;
    EXPECT_EQ(summary.per_session[s].loop_closures_inter, inter[s]) << s;
  }
  ASSERT_TRUE(summary.ate_rmse_m);
  EXPECT_EQ(summary.ate_pairs, 40u) << "the global map: sessions 1 and 3";
  EXPECT_LT(*summary.ate_rmse_m, 1e-6) << "exact links";

  // The paper's colours: neighbour links blue, loop closures red within a session, green
  // between sessions.
  const cv::Mat graph = cv::imread(folder.file("report/graph.png"));
  EXPECT_GT(pixelsOf(graph, 0, 60), 100) << "blue neighbour links";
  EXPECT_GT(pixelsOf(graph, 2, 100), 100) << "red intra-session";
  EXPECT_GT(pixelsOf(graph, 1, 60), 100) << "green inter-session";
  // The unjoined session is in the odometry figure only (the legend lists drawn series).
  const std::string global = contents(folder.path() / "report" / "graph.svg");
  EXPECT_NE(global.find(">session 3<"), std::string::npos);
  EXPECT_EQ(global.find(">session 2<"), std::string::npos);
  EXPECT_NE(contents(folder.path() / "report" / "graph_raw.svg").find(">session 2<"),
            std::string::npos);
  // The global map's grid covers sessions 1 and 3 (x 0..19, y 0..1, plus 2 m beams), not the
  // unjoined session 2 at y = 10.
  const cv::Mat grid = cv::imread(folder.file("report/occupancy.png"), cv::IMREAD_GRAYSCALE);
  EXPECT_LT(grid.rows * 0.05, 8.0) << "y from -2.5 to 3.5 m, not to 12.5 m";
  EXPECT_NE(contents(folder.path() / "report" / "summary.json").find("\"unjoined_sessions\": [1]"),
            std::string::npos);
}

TEST(WriteReport, RefusesBadOptionsAndAnUnwritableFolder) {
  testing::TemporaryDirectory folder;
  const storage::SqliteStorage storage(folder.file("empty.db"));
  ReportOptions options;
  options.time_limit_ms = -1.0;
  EXPECT_THROW(writeReport(storage, folder.file("report"), options), InvalidOptionsError);
  std::ofstream(folder.file("file")) << "not a folder";
  EXPECT_THROW(writeReport(storage, folder.file("file/report")), IoError);
  // An empty map still gives a report.
  const ReportSummary empty = writeReport(storage, folder.file("report"));
  EXPECT_EQ(empty.nodes, 0u);
  EXPECT_TRUE(std::filesystem::exists(folder.path() / "report" / "summary.json"));
}

}  // namespace
}  // namespace engram::report
