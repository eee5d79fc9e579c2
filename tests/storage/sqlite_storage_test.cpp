// Tests of SqliteStorage beyond the shared contract (storage_backend_test.cpp): the file
// itself. Persistence, identification, migration, refusal of foreign, newer and corrupted
// files without touching them, read-only use next to a writer, rollback of a failed batch,
// the blob encodings, and a size/time report on real RGB-D frames.
#include "engram/storage/sqlite_storage.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/features/feature_extractor.hpp"
#include "engram/storage/async_storage.hpp"
#include "sqlite_codec.hpp"
#include "sqlite_schema.hpp"
#include "test_data.hpp"

namespace engram::storage {
namespace {

namespace fs = std::filesystem;

std::string readBytes(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
}

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string scalar(const std::string& path, const std::string& sql) {
  const auto rows = sqlite::queryRows(path, sql);
  return rows.empty() || rows[0].empty() ? std::string() : rows[0][0];
}

std::string hex(const codec::Bytes& bytes) {
  static const char* digits = "0123456789ABCDEF";
  std::string text = "X'";
  for (unsigned char byte : bytes) {
    text += digits[byte >> 4];
    text += digits[byte & 0xF];
  }
  return text + "'";
}

cv::Mat randomMat(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat mat(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(mat, cv::RNG::UNIFORM, 0, type == CV_16UC1 ? 5000 : 256);
  return mat;
}

// A frame of a small map: node `id` with features and sensor data, its words, the neighbour
// link from the previous node, and the frame's statistics.
FrameBatch frame(NodeId id, int image_rows = 48) {
  FrameBatch batch;
  if (id == 1) batch.new_session = SessionRecord{0, 100.0};
  NodeRecord record;
  record.id = id;
  record.weight = 1;
  record.stamp = static_cast<double>(id);
  record.frame_id = id;
  record.label = "frame";
  const double position = static_cast<double>(id);
  record.odometry_pose = makePlanarTransform(0.5 * position, 0.0, 0.1 * position);
  for (int i = 0; i < 8; ++i) {
    const float value = static_cast<float>(i);
    record.words.push_back(id * 10 + i);
    record.keypoints.emplace_back(1.0F + value, 2.0F * value, 5.0F, 10.0F * value, 0.5F, i % 3, -1);
    record.points.emplace_back(0.1F * value, 0.2F, 1.5F);
    batch.new_words.push_back({id * 10 + i, randomMat(1, 32, CV_8UC1, 7 * id + i)});
  }
  record.descriptors = randomMat(8, 32, CV_8UC1, 11 * id);
  SensorData data;
  data.id = id;
  data.stamp = static_cast<double>(id);
  data.image = randomMat(image_rows, 64, CV_8UC3, 13 * id);
  data.depth = randomMat(image_rows, 64, CV_16UC1, 17 * id);
  data.camera =
      CameraModel{500.0, 500.0, 32.0, 24.0, cv::Size(64, image_rows), Transform::Identity()};
  batch.new_nodes.push_back({record, data});
  if (id > 1) {
    Link link;
    link.from = id - 1;
    link.to = id;
    link.transform = makePlanarTransform(0.5, 0.0, 0.1);
    batch.new_links.push_back(link);
  }
  FrameStatistics statistics;
  statistics.frame_index = id;
  statistics.node_id = id;
  statistics.wm_size = id > 3 ? id - 3 : 0;
  statistics.loop_closure_id = id % 4 == 0 ? 1 : kInvalidNodeId;
  statistics.total_ms = 10.0 + static_cast<double>(id);
  batch.statistics = statistics;
  return batch;
}

void writeFrames(const std::string& path, NodeId count, const SqliteStorageOptions& options = {}) {
  SqliteStorage storage(path, options);
  for (NodeId id = storage.maxNodeId() + 1; id <= count; ++id) storage.write(frame(id));
}

std::vector<std::string> folderListing(const std::string& path) {
  std::vector<std::string> names;
  for (const fs::directory_entry& entry : fs::directory_iterator(fs::path(path).parent_path())) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Expects opening `path` to throw an IoError that names it and says `phrase`, read-write and
// read-only, the file's bytes to stay as they were and no file (-wal, -shm) to appear beside.
void expectRefused(const std::string& path, const std::string& phrase) {
  const std::string before = readBytes(path);
  const std::vector<std::string> listing = folderListing(path);
  for (bool read_only : {false, true}) {
    SqliteStorageOptions options;
    options.read_only = read_only;
    try {
      SqliteStorage storage(path, options);
      ADD_FAILURE() << path << " opened (read_only " << read_only << "), expected: " << phrase;
    } catch (const IoError& error) {
      const std::string message = error.what();
      EXPECT_EQ(error.path(), path);
      EXPECT_NE(message.find(path), std::string::npos) << message;
      EXPECT_NE(message.find(phrase), std::string::npos) << message;
    }
    EXPECT_TRUE(readBytes(path) == before) << path << " changed (read_only " << read_only << ")";
    EXPECT_EQ(folderListing(path), listing) << "read_only " << read_only;
  }
}

TEST(SqliteStorage, CreatesANewDatabaseWithTheCurrentSchema) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  {
    SqliteStorage storage(path);
    EXPECT_EQ(storage.schemaVersion(), SqliteStorage::currentSchemaVersion());
    EXPECT_EQ(storage.path(), path);
    EXPECT_EQ(storage.describe(), path);
    EXPECT_FALSE(storage.readOnly());
    EXPECT_EQ(scalar(path, "PRAGMA journal_mode"), "wal");
  }
  EXPECT_EQ(SqliteStorage::currentSchemaVersion(), 5);
  EXPECT_EQ(scalar(path, "PRAGMA application_id"), std::to_string(sqlite::kApplicationId));
  EXPECT_EQ(scalar(path, "PRAGMA user_version"), "5");
  std::vector<std::string> objects;
  for (const auto& row : sqlite::queryRows(path, "SELECT name FROM sqlite_master ORDER BY name")) {
    objects.push_back(row[0]);
  }
  for (const char* expected :
       {"features", "frame_statistics", "links", "links_from", "links_pair", "links_to", "nodes",
        "nodes_location", "resume_posterior", "resume_state", "sensor_data", "sessions", "words"}) {
    EXPECT_NE(std::find(objects.begin(), objects.end(), expected), objects.end()) << expected;
  }
}

TEST(SqliteStorage, StatisticsTableHasOneColumnPerField) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  { SqliteStorage storage(path); }
  std::vector<std::string> columns;
  for (const auto& row : sqlite::queryRows(path, "PRAGMA table_info(frame_statistics)")) {
    columns.push_back(row[1]);
  }
  // clang-format off
  const std::vector<std::string> expected = {
      "frame_index", "frame_id", "stamp", "node_id", "map_id", "hypothesis_id",
      "hypothesis_value", "loop_closure_id", "rehearsal_merged", "wm_size", "stm_size", "ltm_size",
      "dictionary_size", "words", "retrieved", "transferred", "features_ms", "memory_ms",
      "likelihood_ms", "posterior_ms", "hypothesis_ms", "retrieval_ms", "transfer_ms", "total_ms",
      "rejected_loop_closure_id", "verification_ms", "local_map_size", "time_limit_ms",
      "odometry_refinement_ms", "optimization_ms", "proximity_ms", "storage_ms"};
  // clang-format on
  EXPECT_EQ(columns, expected);
  // Every stage of process() (engram/core/stage_times.hpp) has its column.
  for (const Stage& stage : kStages) {
    EXPECT_NE(std::find(columns.begin(), columns.end(), stage.name), columns.end()) << stage.name;
  }
}

TEST(SqliteStorage, AdoptsAnEmptyFileAndRefusesAMissingFolder) {
  const engram::testing::TemporaryDirectory folder;
  const std::string empty = folder.file("empty.db");
  writeBytes(empty, "");
  {
    SqliteStorage storage(empty);
    storage.write(frame(1));
  }
  EXPECT_EQ(SqliteStorage(empty).nodeCount(), 1);
  const std::string nowhere = folder.file("missing/map.db");
  EXPECT_THROW(SqliteStorage storage(nowhere), IoError);
  EXPECT_FALSE(fs::exists(folder.file("missing")));
  EXPECT_THROW(SqliteStorage storage(folder.path().string()), IoError);  // a folder
}

TEST(SqliteStorage, RefusesInvalidOptions) {
  const engram::testing::TemporaryDirectory folder;
  SqliteStorageOptions options;
  options.image_format = ".bmp";
  EXPECT_THROW(SqliteStorage(folder.file("a.db"), options), InvalidOptionsError);
  options = {};
  options.jpeg_quality = 0;
  EXPECT_THROW(SqliteStorage(folder.file("b.db"), options), InvalidOptionsError);
  EXPECT_FALSE(fs::exists(folder.file("a.db")));
  EXPECT_TRUE(SqliteStorageOptions{}.validate() == std::nullopt);
}

TEST(SqliteStorage, PersistsAcrossReopen) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  writeFrames(path, 5);  // default options: JPEG images
  {
    FrameBatch last;
    last.resume_state = ResumeState{{{-1, 0.5}, {2, 0.5}}, 2, 0.25};
    last.node_updates = {{1, 3, MemoryLocation::kWorking, 1}};
    SqliteStorage(path).write(last);
  }
  EXPECT_FALSE(fs::exists(path + "-wal"));  // checkpointed and removed on close

  SqliteStorage storage(path);
  EXPECT_EQ(storage.nodeCount(), 5);
  EXPECT_EQ(storage.wordCount(), 40);
  EXPECT_EQ(storage.maxNodeId(), 5);
  EXPECT_EQ(storage.maxWordId(), 57);
  EXPECT_EQ(storage.nodesIn(MemoryLocation::kWorking), std::vector<NodeId>{1});
  EXPECT_EQ(storage.statistics().size(), 5U);
  EXPECT_EQ(storage.sessions().size(), 1U);
  ASSERT_TRUE(storage.resumeState().has_value());
  EXPECT_EQ(storage.resumeState()->last_loop_closure_id, 2);
  const FrameBatch expected = frame(3);
  const NodeRecord& record = expected.new_nodes[0].record;
  const std::optional<NodeRecord> node = storage.loadNode(3);
  ASSERT_TRUE(node.has_value());
  EXPECT_EQ(node->words, record.words);
  EXPECT_EQ(cv::norm(node->descriptors, record.descriptors, cv::NORM_INF), 0.0);
  EXPECT_TRUE(node->odometry_pose->matrix() == record.odometry_pose->matrix());
  const std::optional<SensorData> data = storage.loadSensorData(3);
  ASSERT_TRUE(data.has_value());
  const SensorData& written = *expected.new_nodes[0].sensor_data;
  ASSERT_EQ(data->image.type(), CV_8UC3);
  ASSERT_EQ(data->image.size(), written.image.size());
  // JPEG is lossy; random pixels are its worst case, so only a loose bound.
  EXPECT_LT(cv::norm(data->image, written.image, cv::NORM_L1) / written.image.total() / 3, 60.0);
  EXPECT_EQ(cv::norm(data->depth, written.depth, cv::NORM_INF), 0.0);  // depth is lossless
  ASSERT_EQ(storage.loadLinks(3).size(), 2U);
  storage.write(frame(6));  // the counts cached on open continue
  EXPECT_EQ(storage.nodeCount(), 6);
  EXPECT_EQ(storage.wordCount(), 48);
}

TEST(SqliteStorage, MigratesAVersion1DatabaseKeepingItsData) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("v1.db");
  sqlite::createDatabaseAtVersion(path, 1);
  EXPECT_EQ(scalar(path, "PRAGMA user_version"), "1");
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM sqlite_master WHERE name = 'frame_statistics'"),
            "0");
  // What a version-1 library wrote: two nodes with features, a word, a link, sensor data.
  const Transform pose = makeTransform(1.0, 2.0, 3.0, 0.1, 0.2, 0.3);
  const std::vector<cv::KeyPoint> keypoints = {cv::KeyPoint(3.5F, 4.5F, 7.0F, 90.0F, 0.25F, 1, 2)};
  const cv::Mat word = randomMat(1, 32, CV_8UC1, 5);
  const std::string transform = hex(codec::encodeTransform(pose));
  const std::string identity = hex(codec::encodeTransform(Transform::Identity()));
  std::string sql = "INSERT INTO sessions VALUES (0, 12.5);";
  sql += "INSERT INTO nodes VALUES (1, 0, 4, 1.5, 10, 'first', " + transform + ", 0, 1, 3);";
  sql += "INSERT INTO nodes VALUES (2, 0, 0, 2.5, 11, '', NULL, 1, 0, 0);";
  sql += "INSERT INTO features VALUES (1, 1, " + hex(codec::encodeWordIds({42})) + ", " +
         hex(codec::encodeKeypoints(keypoints)) + ", NULL, 'uint8', 32, " +
         hex(codec::encodeDescriptors(word)) + ");";
  sql += "INSERT INTO features VALUES (2, 0, X'', X'', NULL, NULL, 0, NULL);";
  sql += "INSERT INTO words VALUES (42, 'uint8', 32, " + hex(codec::encodeDescriptors(word)) + ");";
  sql += "INSERT INTO links VALUES (2, 1, 'global_loop_closure', " + transform + ", " +
         hex(codec::encodeMatrix6(Matrix6d::Identity() * 7.0)) + ");";
  sql +=
      "INSERT INTO sensor_data (node_id, frame_id, stamp, scan_angle_min, "
      "scan_angle_increment, scan_range_min, scan_range_max, scan_T_robot_laser, ground_truth) "
      "VALUES (1, 10, 1.5, 0, 0, 0, 0, " +
      identity + ", " + transform + ");";
  sqlite::executeSql(path, sql);
  const std::string version_1_bytes = readBytes(path);
  {
    SqliteStorageOptions read_only;
    read_only.read_only = true;  // read-only cannot migrate: refused, file untouched
    EXPECT_THROW(SqliteStorage(path, read_only), IoError);
    EXPECT_TRUE(readBytes(path) == version_1_bytes);
  }

  SqliteStorage storage(path);
  EXPECT_EQ(storage.schemaVersion(), 5);
  EXPECT_EQ(storage.nodeCount(), 2);
  EXPECT_EQ(storage.wordCount(), 1);
  const std::optional<NodeRecord> node = storage.loadNode(1);
  ASSERT_TRUE(node.has_value());
  EXPECT_EQ(node->label, "first");
  EXPECT_EQ(node->weight, 4);
  EXPECT_EQ(node->wm_order, 3);
  EXPECT_TRUE(node->odometry_pose->matrix() == pose.matrix());
  EXPECT_EQ(node->words, std::vector<WordId>{42});
  ASSERT_EQ(node->keypoints.size(), 1U);
  EXPECT_EQ(node->keypoints[0].class_id, 2);
  EXPECT_EQ(cv::norm(node->descriptors, word, cv::NORM_INF), 0.0);
  EXPECT_TRUE(storage.loadNode(2)->bad);
  ASSERT_EQ(storage.loadWords({42}).size(), 1U);
  const std::vector<Link> links = storage.loadLinks(2);
  ASSERT_EQ(links.size(), 1U);
  EXPECT_EQ(links[0].kind, LinkKind::kGlobalLoopClosure);
  EXPECT_TRUE(links[0].information == Matrix6d::Identity() * 7.0);
  EXPECT_TRUE(storage.loadSensorData(1)->ground_truth->matrix() == pose.matrix());
  EXPECT_EQ(storage.nodesIn(MemoryLocation::kWorking), std::vector<NodeId>{1});
  EXPECT_EQ(storage.sessions().size(), 1U);
  EXPECT_TRUE(storage.statistics().empty());
  FrameBatch batch;  // what versions 2 to 5 add works
  batch.statistics = FrameStatistics{};
  batch.statistics->frame_index = 1;
  batch.statistics->rejected_loop_closure_id = 2;
  batch.statistics->verification_ms = 1.25;
  batch.statistics->local_map_size = 2;
  batch.statistics->time_limit_ms = 700.0;
  batch.resume_state = ResumeState{};
  storage.write(batch);
  ASSERT_EQ(storage.statistics().size(), 1U);
  EXPECT_EQ(storage.statistics()[0].rejected_loop_closure_id, 2);
  EXPECT_EQ(storage.statistics()[0].verification_ms, 1.25);
  EXPECT_EQ(storage.statistics()[0].local_map_size, 2);
  EXPECT_EQ(storage.statistics()[0].time_limit_ms, 700.0);
  EXPECT_EQ(scalar(path, "PRAGMA user_version"), "5");
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM sqlite_master WHERE name = 'nodes_location'"), "1");
  EXPECT_THROW(sqlite::createDatabaseAtVersion(folder.file("v0.db"), 0), LogicError);
  EXPECT_THROW(sqlite::createDatabaseAtVersion(path, 1), LogicError);  // not a new file
}

TEST(SqliteStorage, MigratesAVersion2DatabaseKeepingItsStatistics) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("v2.db");
  sqlite::createDatabaseAtVersion(path, 2);
  // A frame statistics row as a version-2 library wrote it (24 columns).
  sqlite::executeSql(
      path,
      "INSERT INTO frame_statistics VALUES (1, 7, 0.5, 1, 0, 3, 0.25, 3, 0, 5, 1, 0, 400, "
      "390, 0, 0, 10.0, 2.0, 1.0, 0.5, 0.25, 0.0, 0.0, 14.0)");
  SqliteStorage storage(path);
  EXPECT_EQ(storage.schemaVersion(), 5);
  const std::vector<FrameStatistics> rows = storage.statistics();
  ASSERT_EQ(rows.size(), 1U);
  EXPECT_EQ(rows[0].frame_id, 7);
  EXPECT_EQ(rows[0].loop_closure_id, 3);
  EXPECT_EQ(rows[0].total_ms, 14.0);
  EXPECT_EQ(rows[0].rejected_loop_closure_id, kInvalidNodeId);  // unknown before version 3
  EXPECT_EQ(rows[0].verification_ms, 0.0);
  EXPECT_EQ(rows[0].local_map_size, 0);  // unknown before version 4
  EXPECT_EQ(rows[0].time_limit_ms, 0.0);
}

TEST(SqliteStorage, MigratesAVersion3DatabaseKeepingItsStatistics) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("v3.db");
  sqlite::createDatabaseAtVersion(path, 3);
  // A frame statistics row as a version-3 library wrote it (26 columns).
  sqlite::executeSql(
      path,
      "INSERT INTO frame_statistics VALUES (1, 7, 0.5, 1, 0, 3, 0.25, 3, 0, 5, 1, 0, 400, "
      "390, 0, 0, 10.0, 2.0, 1.0, 0.5, 0.25, 0.0, 0.0, 14.0, 2, 1.5)");
  SqliteStorage storage(path);
  EXPECT_EQ(storage.schemaVersion(), 5);
  const std::vector<FrameStatistics> rows = storage.statistics();
  ASSERT_EQ(rows.size(), 1U);
  EXPECT_EQ(rows[0].rejected_loop_closure_id, 2);
  EXPECT_EQ(rows[0].verification_ms, 1.5);
  EXPECT_EQ(rows[0].total_ms, 14.0);
  EXPECT_EQ(rows[0].local_map_size, 0);
  EXPECT_EQ(rows[0].time_limit_ms, 0.0);
}

TEST(SqliteStorage, MigratesAVersion4DatabaseKeepingItsStatistics) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("v4.db");
  sqlite::createDatabaseAtVersion(path, 4);
  // A frame statistics row as a version-4 library wrote it (28 columns).
  sqlite::executeSql(
      path,
      "INSERT INTO frame_statistics VALUES (1, 7, 0.5, 1, 0, 3, 0.25, 3, 0, 5, 1, 0, 400, "
      "390, 0, 0, 10.0, 2.0, 1.0, 0.5, 0.25, 0.125, 0.0625, 14.0, 2, 1.5, 6, 700.0)");
  const std::string version_4_bytes = readBytes(path);
  {
    SqliteStorageOptions read_only;
    read_only.read_only = true;  // read-only cannot migrate: refused, file untouched
    EXPECT_THROW(SqliteStorage(path, read_only), IoError);
    EXPECT_TRUE(readBytes(path) == version_4_bytes);
  }
  {
    SqliteStorage storage(path);
    EXPECT_EQ(storage.schemaVersion(), 5);
    const std::vector<FrameStatistics> rows = storage.statistics();
    ASSERT_EQ(rows.size(), 1U);
    EXPECT_EQ(rows[0].frame_id, 7);
    EXPECT_EQ(rows[0].features_ms, 10.0);
    EXPECT_EQ(rows[0].retrieval_ms, 0.125);
    EXPECT_EQ(rows[0].transfer_ms, 0.0625);
    EXPECT_EQ(rows[0].total_ms, 14.0);
    EXPECT_EQ(rows[0].verification_ms, 1.5);
    EXPECT_EQ(rows[0].local_map_size, 6);
    EXPECT_EQ(rows[0].time_limit_ms, 700.0);
    EXPECT_EQ(rows[0].odometry_refinement_ms, 0.0);  // unknown before version 5
    EXPECT_EQ(rows[0].optimization_ms, 0.0);
    EXPECT_EQ(rows[0].proximity_ms, 0.0);
    EXPECT_EQ(rows[0].storage_ms, 0.0);
    FrameBatch batch;  // a row of the new version beside the migrated one
    batch.statistics = FrameStatistics{};
    batch.statistics->frame_index = 2;
    batch.statistics->proximity_ms = 3.25;
    batch.statistics->storage_ms = 0.5;
    storage.write(batch);
  }
  SqliteStorageOptions read_only;  // migrated: now it opens read-only
  read_only.read_only = true;
  const SqliteStorage storage(path, read_only);
  const std::vector<FrameStatistics> rows = storage.statistics();
  ASSERT_EQ(rows.size(), 2U);
  EXPECT_EQ(rows[0].total_ms, 14.0);
  EXPECT_EQ(rows[1].proximity_ms, 3.25);
  EXPECT_EQ(rows[1].storage_ms, 0.5);
}

TEST(SqliteStorage, RefusesFilesThatAreNotEngramDatabases) {
  const engram::testing::TemporaryDirectory folder;
  const std::string text = folder.file("notes.db");
  writeBytes(text, "These are notes, not a database.\nSecond line.\n");
  expectRefused(text, "not an SQLite database");

  const std::string random = folder.file("random.db");
  std::mt19937 rng(4242);
  std::string noise(8192, '\0');
  for (char& byte : noise) byte = static_cast<char>(rng() & 0xFF);
  writeBytes(random, noise);
  expectRefused(random, "not an SQLite database");

  const std::string short_file = folder.file("short.db");
  writeBytes(short_file, "SQLite");
  expectRefused(short_file, "not an SQLite database");

  const std::string foreign = folder.file("contacts.db");
  sqlite::executeSql(foreign,
                     "CREATE TABLE contacts (name TEXT, phone TEXT);"
                     "INSERT INTO contacts VALUES ('Ada', '555-0100');");
  expectRefused(foreign, "not an Engram database (application_id 0");

  const std::string other_application = folder.file("other.db");
  sqlite::executeSql(other_application, "PRAGMA application_id = 1234; CREATE TABLE t (x);");
  expectRefused(other_application, "not an Engram database (application_id 1234");
}

TEST(SqliteStorage, RefusesANewerSchemaVersion) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("future.db");
  writeFrames(path, 2);
  sqlite::executeSql(path, "PRAGMA user_version = 99");
  expectRefused(path, "schema version 99 is newer than this library's " +
                          std::to_string(SqliteStorage::currentSchemaVersion()));
}

TEST(SqliteStorage, RefusesACorruptedDatabase) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("damaged.db");
  SqliteStorageOptions options;
  options.image_format = ".png";  // random pixels: large blobs, many pages
  writeFrames(path, 30, options);
  std::string bytes = readBytes(path);
  constexpr std::size_t kPage = 4096;
  ASSERT_EQ(scalar(path, "PRAGMA page_size"), std::to_string(kPage));
  const std::size_t pages = bytes.size() / kPage;
  ASSERT_GT(pages, 20U);
  std::mt19937 rng(99);
  for (std::size_t page = pages / 2; page < pages / 2 + 3; ++page) {
    for (std::size_t i = 0; i < kPage; ++i) {
      bytes[page * kPage + i] = static_cast<char>(rng() & 0xFF);
    }
  }
  writeBytes(path, bytes);
  expectRefused(path, "database is corrupted");

  const std::string truncated = folder.file("truncated.db");  // e.g. a copy cut short
  writeFrames(truncated, 30, options);
  writeBytes(truncated, readBytes(truncated).substr(0, pages / 2 * kPage));
  expectRefused(truncated, "database is corrupted");
}

TEST(SqliteStorage, ReportsACorruptedBlobWhenLoading) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  writeFrames(path, 2);
  sqlite::executeSql(path, "UPDATE features SET keypoints = X'010203' WHERE node_id = 2");
  const SqliteStorage storage(path);  // structurally sound: opens
  EXPECT_TRUE(storage.loadNode(1).has_value());
  try {
    storage.loadNode(2);
    ADD_FAILURE() << "the truncated keypoints blob was accepted";
  } catch (const IoError& error) {
    EXPECT_NE(std::string(error.what()).find("corrupted: node 2"), std::string::npos)
        << error.what();
  }
}

TEST(SqliteStorage, ReadOnlyOpensExistingDatabasesOnly) {
  const engram::testing::TemporaryDirectory folder;
  SqliteStorageOptions read_only;
  read_only.read_only = true;
  const std::string missing = folder.file("missing.db");
  EXPECT_THROW(SqliteStorage(missing, read_only), IoError);
  EXPECT_FALSE(fs::exists(missing));
  const std::string empty = folder.file("empty.db");
  writeBytes(empty, "");
  EXPECT_THROW(SqliteStorage(empty, read_only), IoError);

  const std::string path = folder.file("map.db");
  writeFrames(path, 3);
  const std::string before = readBytes(path);
  {
    SqliteStorage storage(path, read_only);
    EXPECT_TRUE(storage.readOnly());
    EXPECT_EQ(storage.nodeCount(), 3);
    EXPECT_EQ(storage.wordCount(), 24);
    EXPECT_TRUE(storage.loadSensorData(2).has_value());
    EXPECT_EQ(storage.loadLinks(2).size(), 2U);
    try {
      storage.write(frame(4));
      ADD_FAILURE() << "write() accepted by a read-only storage";
    } catch (const LogicError& error) {
      EXPECT_NE(std::string(error.what()).find(path), std::string::npos) << error.what();
    }
    EXPECT_THROW(AsyncStorage(std::make_unique<SqliteStorage>(path, read_only)).write(frame(4)),
                 LogicError);
  }
  EXPECT_TRUE(readBytes(path) == before);
}

TEST(SqliteStorage, ReadOnlySeesAWriterThatHasTheDatabaseOpen) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  SqliteStorageOptions read_only;
  read_only.read_only = true;
  auto writer = std::make_unique<SqliteStorage>(path);
  writer->write(frame(1));
  SqliteStorage reader(path, read_only);
  EXPECT_EQ(reader.nodeCount(), 1);
  writer->write(frame(2));  // committed into the WAL, not yet into the main file
  EXPECT_EQ(reader.nodeCount(), 2);
  EXPECT_TRUE(reader.loadNode(2).has_value());
  EXPECT_EQ(reader.statistics().size(), 2U);
  writer.reset();
  EXPECT_EQ(reader.loadLinks(2).size(), 1U);
  EXPECT_EQ(reader.maxNodeId(), 2);
}

TEST(SqliteStorage, AFailureInTheMiddleOfABatchRollsItBack) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  SqliteStorage storage(path);
  storage.write(frame(1));
  // Fault injection from another connection: inserting a link to node 99 fails, after the
  // batch's session, words and nodes were inserted.
  sqlite::executeSql(path,
                     "CREATE TRIGGER injected BEFORE INSERT ON links WHEN NEW.to_id = 99 "
                     "BEGIN SELECT RAISE(ABORT, 'injected failure'); END;");
  FrameBatch batch = frame(99);
  batch.new_session = SessionRecord{1, 200.0};
  batch.new_links[0].from = 1;
  batch.node_updates = {{1, 5, MemoryLocation::kWorking, 1}};
  try {
    storage.write(batch);
    ADD_FAILURE() << "the injected failure did not surface";
  } catch (const IoError& error) {
    EXPECT_EQ(error.path(), path);
    EXPECT_NE(std::string(error.what()).find("injected failure"), std::string::npos)
        << error.what();
  }
  const auto expect_as_before = [](const SqliteStorage& view) {
    EXPECT_EQ(view.nodeCount(), 1);
    EXPECT_EQ(view.wordCount(), 8);
    EXPECT_EQ(view.maxNodeId(), 1);
    EXPECT_FALSE(view.loadNode(99).has_value());
    EXPECT_FALSE(view.loadSensorData(99).has_value());
    EXPECT_TRUE(view.loadWords({990, 991}).empty());
    EXPECT_EQ(view.sessions().size(), 1U);
    EXPECT_EQ(view.statistics().size(), 1U);
    EXPECT_EQ(view.loadNode(1)->weight, 1);
  };
  expect_as_before(storage);
  expect_as_before(SqliteStorage(path));  // nothing of it reached the file either
  storage.write(frame(2));                // the connection is usable after the rollback
  EXPECT_EQ(storage.nodeCount(), 2);
}

TEST(SqliteStorage, RefusesImagesItCannotEncodeBeforeWritingAnything) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  SqliteStorage storage(path);
  FrameBatch rgba = frame(1);
  rgba.new_nodes[0].sensor_data->image = cv::Mat(4, 4, CV_8UC4, cv::Scalar(1, 2, 3, 4));
  FrameBatch byte_depth = frame(1);
  byte_depth.new_nodes[0].sensor_data->depth = cv::Mat(48, 64, CV_8UC1, cv::Scalar(9));
  for (const FrameBatch* batch : {&rgba, &byte_depth}) {
    try {
      storage.write(*batch);
      ADD_FAILURE() << "an image SqliteStorage cannot encode was accepted";
    } catch (const LogicError& error) {
      EXPECT_NE(std::string(error.what()).find("node 1"), std::string::npos) << error.what();
    }
    EXPECT_EQ(storage.nodeCount(), 0);
    EXPECT_EQ(storage.wordCount(), 0);
    EXPECT_TRUE(storage.sessions().empty());
  }
}

TEST(SqliteStorage, ReportQueriesOfTheSchemaDocumentRun) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("map.db");
  writeFrames(path, 8);
  // The examples of docs/database_schema.md ("Reports").
  EXPECT_EQ(sqlite::queryRows(path,
                              "SELECT frame_index, total_ms FROM frame_statistics "
                              "ORDER BY frame_index")
                .size(),
            8U);
  const auto wm = sqlite::queryRows(path,
                                    "SELECT frame_index, wm_size, stm_size, ltm_size "
                                    "FROM frame_statistics ORDER BY frame_index");
  ASSERT_EQ(wm.size(), 8U);
  EXPECT_EQ(wm[7][1], "5");
  const auto loops =
      sqlite::queryRows(path,
                        "SELECT frame_index, node_id, loop_closure_id FROM frame_statistics "
                        "WHERE loop_closure_id <> 0 ORDER BY frame_index");
  EXPECT_EQ(loops.size(), 2U);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM links WHERE kind = 'neighbor'"), "7");
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM nodes WHERE location = 2"), "8");
  const auto sizes =
      sqlite::queryRows(path, "SELECT sum(length(image)), sum(length(depth)) FROM sensor_data");
  ASSERT_EQ(sizes.size(), 1U);
  EXPECT_GT(std::stoll(sizes[0][0]), 0);
}

TEST(SqliteCodec, BlobsAreLittleEndianAndPacked) {
  const codec::Bytes transform =
      codec::encodeTransform(makeTransform(2.0, 0.0, 0.0, 0.0, 0.0, 0.0));
  ASSERT_EQ(transform.size(), 96U);
  // Row 0 of [R | t]: 1, 0, 0, 2; float64 1.0 is 00 00 00 00 00 00 F0 3F little-endian.
  EXPECT_EQ(transform[7], 0x3F);
  EXPECT_EQ(transform[6], 0xF0);
  EXPECT_EQ(transform[3 * 8 + 7], 0x40);  // 2.0 = 40 00 .. in big-endian order
  const codec::Bytes ids = codec::encodeWordIds({1, 258});
  EXPECT_EQ(ids, (codec::Bytes{1, 0, 0, 0, 0, 0, 0, 0, 2, 1, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(codec::encodeKeypoints({cv::KeyPoint(), cv::KeyPoint()}).size(), 56U);
  EXPECT_EQ(codec::encodePoints3({Eigen::Vector3f::Zero()}).size(), 12U);
  EXPECT_THROW(codec::decodeWordIds(std::string_view("abc", 3)), DataError);
  EXPECT_THROW(codec::decodeTransform(std::string_view("abcd", 4)), DataError);
  EXPECT_THROW(codec::decodeImage(std::string_view("notanimage", 10), "png"), DataError);
  EXPECT_THROW(codec::encodeDepth(cv::Mat(2, 2, CV_8UC1)), DataError);
}

// ---- Size and time of realistic frames (reported, not asserted) ----------------------------

struct BenchmarkFrame {
  SensorData data;
  features::ImageFeatures features;
};

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? 0.0 : values[values.size() / 2];
}

// Writes `count` frames like the ones of a real run (the 640x480 BGR image, its 16-bit depth,
// 400 ORB features with 3D points, 200 new words, a neighbour link, a node update and the
// statistics) and prints the database size per node and the time per write().
void reportBenchmark(const std::vector<BenchmarkFrame>& frames, int count,
                     const std::string& format, bool async) {
  const engram::testing::TemporaryDirectory folder;
  const std::string path = folder.file("bench.db");
  SqliteStorageOptions options;
  options.image_format = format;
  std::unique_ptr<Storage> storage = std::make_unique<SqliteStorage>(path, options);
  if (async) storage = std::make_unique<AsyncStorage>(std::move(storage));
  std::vector<double> times_ms;
  WordId next_word = 1;
  for (int i = 1; i <= count; ++i) {
    const BenchmarkFrame& source = frames[static_cast<std::size_t>(i - 1) % frames.size()];
    FrameBatch batch;
    NodeRecord record;
    record.id = i;
    record.odometry_pose = makePlanarTransform(0.1 * i, 0.0, 0.0);
    record.keypoints = source.features.keypoints;
    record.points = source.features.points;
    record.descriptors = source.features.descriptors;
    const int features = source.features.descriptors.rows;
    for (int k = 0; k < features; ++k) {
      if (k % 2 == 0 || next_word <= features) {  // about half the words are new
        batch.new_words.push_back({next_word, source.features.descriptors.row(k)});
        record.words.push_back(next_word++);
      } else {
        record.words.push_back(1 + (static_cast<WordId>(k) * 7919) % (next_word - 1));
      }
    }
    SensorData data = source.data;
    data.id = i;
    batch.new_nodes.push_back({record, data});
    if (i > 1) {
      Link link;
      link.from = i - 1;
      link.to = i;
      batch.new_links.push_back(link);
      batch.node_updates.push_back({i - 1, 1, MemoryLocation::kWorking, i - 1});
    }
    FrameStatistics statistics;
    statistics.frame_index = i;
    statistics.node_id = i;
    batch.statistics = statistics;
    const auto start = std::chrono::steady_clock::now();
    storage->write(batch);
    times_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
  }
  const auto flush_start = std::chrono::steady_clock::now();
  storage->flush();
  const double flush_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - flush_start)
          .count();
  EXPECT_EQ(storage->nodeCount(), count);
  storage.reset();
  const double kib_per_node = static_cast<double>(fs::file_size(path)) / 1024.0 / count;
  double total = 0.0;
  for (double time : times_ms) total += time;
  // Where the bytes are: image, depth, per-node features, words (KiB per node).
  const std::vector<std::string> parts = sqlite::queryRows(
      path,
      "SELECT (SELECT sum(length(image)) FROM sensor_data), (SELECT sum(length(depth)) FROM "
      "sensor_data), (SELECT sum(length(word_ids) + length(keypoints) + ifnull(length(points), 0) "
      "+ ifnull(length(descriptors), 0)) FROM features), (SELECT sum(length(descriptor)) FROM "
      "words)")[0];
  std::cout << "[storage benchmark] " << (async ? "AsyncStorage(SqliteStorage)" : "SqliteStorage")
            << " images " << format << ": " << count << " frames, " << kib_per_node
            << " KiB/node (image " << std::stod(parts[0]) / 1024.0 / count << ", depth "
            << std::stod(parts[1]) / 1024.0 / count << ", features "
            << std::stod(parts[2]) / 1024.0 / count << ", words "
            << std::stod(parts[3]) / 1024.0 / count << "), write() mean " << total / count
            << " ms, median " << median(times_ms) << " ms"
            << (async ? ", final flush " + std::to_string(flush_ms) + " ms" : "") << "\n";
  ::testing::Test::RecordProperty((format + (async ? "_async" : "") + "_kib_per_node").c_str(),
                                  std::to_string(kib_per_node));
  ::testing::Test::RecordProperty((format + (async ? "_async" : "") + "_ms_per_write").c_str(),
                                  std::to_string(total / count));
}

TEST(SqliteStorageBenchmark, RealRgbdFramesSizeAndWriteTime) {
  ENGRAM_REQUIRE_DATA(folder, "rgbd/slambook_ch5");
  const char* requested = std::getenv("ENGRAM_STORAGE_BENCHMARK_FRAMES");
  const int count = requested != nullptr ? std::max(1, std::atoi(requested)) : 30;
  features::FeatureOptions feature_options;
  feature_options.type = features::FeatureType::kOrb;
  const features::FeatureExtractor extractor(feature_options);
  std::vector<BenchmarkFrame> frames;
  for (int i = 1; i <= 5; ++i) {
    BenchmarkFrame frame;
    frame.data.image = cv::imread((folder / "color" / (std::to_string(i) + ".png")).string());
    frame.data.depth = cv::imread((folder / "depth" / (std::to_string(i) + ".pgm")).string(),
                                  cv::IMREAD_UNCHANGED);
    ASSERT_EQ(frame.data.image.type(), CV_8UC3);
    ASSERT_EQ(frame.data.depth.type(), CV_16UC1);
    frame.data.camera =
        CameraModel{518.0, 519.0, 325.5, 253.5, frame.data.image.size(), Transform::Identity()};
    frame.features = extractor.extract(frame.data);
    ASSERT_GT(frame.features.descriptors.rows, 300);
    frames.push_back(std::move(frame));
  }
  reportBenchmark(frames, count, ".jpg", false);
  reportBenchmark(frames, count, ".png", false);
  reportBenchmark(frames, count, ".jpg", true);
}

}  // namespace
}  // namespace engram::storage
