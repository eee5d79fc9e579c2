// A report drawn from a small database made here: a simulated two-session run processed by
// Rtabmap with odometry, depth and laser; every figure and file is written and the summary
// agrees with the database.
#include "engram/report/report.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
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
  ReportOptions options;
  options.time_limit_ms = 700.0;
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
  EXPECT_EQ(summary.time_limit_ms, 700.0);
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
        "\"time_limit_ms\": 700", "\"ate_rmse_m\": ", "\"per_session\": ["}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
  EXPECT_NE(contents(out / "summary.md").find("| sessions | 2 |"), std::string::npos);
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
