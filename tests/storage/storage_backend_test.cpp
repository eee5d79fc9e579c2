// The Storage contract (engram/storage/storage.hpp), one typed suite run against every
// backend: InMemoryStorage (the reference semantics), SqliteStorage (lossless ".png" images,
// so pixels compare exactly) and AsyncStorage over SqliteStorage.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/stage_times.hpp"
#include "engram/storage/async_storage.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "engram/storage/storage.hpp"
#include "test_data.hpp"

namespace engram::storage {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInfinity = std::numeric_limits<float>::infinity();

// ---- Backends ------------------------------------------------------------------------------

SqliteStorageOptions losslessOptions() {
  SqliteStorageOptions options;
  options.image_format = ".png";
  return options;
}

struct InMemoryBackend {
  static constexpr const char* kName = "InMemory";
  static std::unique_ptr<Storage> open(const std::string& /*path*/) {
    return std::make_unique<InMemoryStorage>();
  }
};

struct SqliteBackend {
  static constexpr const char* kName = "Sqlite";
  static std::unique_ptr<Storage> open(const std::string& path) {
    return std::make_unique<SqliteStorage>(path, losslessOptions());
  }
};

struct AsyncSqliteBackend {
  static constexpr const char* kName = "AsyncSqlite";
  static std::unique_ptr<Storage> open(const std::string& path) {
    return std::make_unique<AsyncStorage>(std::make_unique<SqliteStorage>(path, losslessOptions()));
  }
};

struct BackendNames {
  template <typename Backend>
  // NOLINTNEXTLINE(readability-identifier-naming): the name gtest calls
  static std::string GetName(int /*index*/) {
    return Backend::kName;
  }
};

// ---- Sample data ---------------------------------------------------------------------------

cv::Mat randomMat(int rows, int cols, int type, double low, double high, std::uint64_t seed) {
  cv::Mat mat(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(mat, cv::RNG::UNIFORM, low, high);
  return mat;
}

// A node with `count` features: words, keypoints with every field set, 3D points (one NaN,
// as for a keypoint without depth) and descriptors of `descriptor_type`.
NodeRecord makeRecord(NodeId id, int count, int descriptor_type = CV_8UC1,
                      bool with_points = true) {
  NodeRecord record;
  record.id = id;
  record.map_id = static_cast<MapId>(id % 3);
  record.weight = static_cast<int>(id) * 2;
  record.stamp = 1000.25 + static_cast<double>(id);
  record.frame_id = 500 + id;
  record.label = "place " + std::to_string(id);
  const double position = static_cast<double>(id);
  record.odometry_pose = makeTransform(0.1 * position, -0.2, 0.05, 0.01, -0.02, 0.3 * position);
  record.bad = id % 2 == 0;
  record.location = MemoryLocation::kShortTerm;
  for (int i = 0; i < count; ++i) {
    const float value = static_cast<float>(i);
    record.words.push_back(id * 100 + i);
    record.keypoints.emplace_back(10.5F + value, 20.25F + 2.0F * value, 7.0F + value, 33.5F * value,
                                  0.01F * value, i % 4, i == 0 ? -1 : i);
    if (with_points) {
      record.points.emplace_back(i == 1 ? kNaN : 0.5F * value, -0.25F * value, 1.0F + value);
    }
  }
  if (count > 0) {
    record.descriptors = descriptor_type == CV_8UC1
                             ? randomMat(count, 32, CV_8UC1, 0, 256, 17 + id)
                             : randomMat(count, 128, CV_32FC1, -1.0, 1.0, 29 + id);
  }
  return record;
}

// Sensor data in one of three shapes: colour + 16-bit depth + range scan; grey + float
// depth (with NaN and infinity) + point scan; grey only. Odometry is set to check that it is
// not kept (the node's odometry pose is).
SensorData makeSensorData(std::int64_t id, int shape) {
  SensorData data;
  data.id = id;
  data.stamp = 12.5 + static_cast<double>(id);
  data.odometry = Odometry{makePlanarTransform(1.0, 2.0, 0.5), Matrix6d::Identity()};
  CameraModel camera;
  camera.fx = 520.5;
  camera.fy = 519.25;
  camera.cx = 31.5;
  camera.cy = 23.75;
  camera.image_size = cv::Size(64, 48);
  camera.T_robot_camera = makeTransform(0.1, 0.0, 0.3, -1.5707963, 0.0, -1.5707963);
  if (shape == 0) {
    data.image = randomMat(48, 64, CV_8UC3, 0, 256, 100 + id);
    data.depth = randomMat(48, 64, CV_16UC1, 0, 6000, 200 + id);
    data.camera = camera;
    data.scan.ranges = {1.5F, 2.25F, kInfinity, 0.01F, kNaN, 7.75F};
    data.scan.angle_min = -1.25F;
    data.scan.angle_increment = 0.5F;
    data.scan.range_min = 0.1F;
    data.scan.range_max = 8.0F;
    data.scan.T_robot_laser = makeTransform(0.2, 0.0, 0.15, 0.0, 0.0, 0.1);
    data.ground_truth = makeTransform(3.0, -4.0, 0.0, 0.0, 0.0, 1.2);
  } else if (shape == 1) {
    data.image = randomMat(48, 64, CV_8UC1, 0, 256, 300 + id);
    data.depth = randomMat(48, 64, CV_32FC1, 0.3, 4.0, 400 + id);
    data.depth.at<float>(0, 0) = kNaN;
    data.depth.at<float>(5, 7) = kInfinity;
    data.depth.at<float>(47, 63) = 0.0F;
    data.camera = camera;
    data.scan.points = {{1.0F, 2.0F}, {-0.5F, 3.25F}, {0.0F, -1.0F}};
    data.scan.T_robot_laser = makeTransform(-0.1, 0.05, 0.2, 0.0, 0.0, 3.0);
  } else {
    data.image = randomMat(30, 40, CV_8UC1, 0, 256, 500 + id);
  }
  return data;
}

Link makeLink(NodeId from, NodeId to, LinkKind kind) {
  Link link;
  link.from = from;
  link.to = to;
  link.kind = kind;
  const double scale = static_cast<double>(from);
  link.transform = makeTransform(0.5 * scale, 0.1 * static_cast<double>(to), -0.2, 0.05, -0.1, 0.4);
  Matrix6d square = Matrix6d::Zero();
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 6; ++col) square(row, col) = 0.1 * (row + 1) + 0.01 * col * scale;
  }
  link.information = square.transpose() * square + Matrix6d::Identity() * 100.0;
  return link;
}

WordRecord makeWord(WordId id, int type = CV_8UC1) {
  return {id, type == CV_8UC1 ? randomMat(1, 32, CV_8UC1, 0, 256, 900 + id)
                              : randomMat(1, 64, CV_32FC1, -2.0, 2.0, 900 + id)};
}

FrameBatch::NewNode newNode(NodeRecord record, std::optional<SensorData> data = std::nullopt) {
  return {std::move(record), std::move(data)};
}

FrameStatistics makeStatistics(std::int64_t frame_index) {
  FrameStatistics s;
  s.frame_index = frame_index;
  s.frame_id = 70 + frame_index;
  const double frame = static_cast<double>(frame_index);
  s.stamp = 0.5 * frame;
  s.node_id = frame_index + 1;
  s.map_id = 2;
  s.hypothesis_id = frame_index - 1;
  s.hypothesis_value = 0.125 * frame;
  s.loop_closure_id = frame_index % 2 == 0 ? frame_index - 1 : kInvalidNodeId;
  s.rehearsal_merged = frame_index % 2 == 1;
  s.wm_size = 10 * frame_index;
  s.stm_size = 10;
  s.ltm_size = 3 * frame_index;
  s.dictionary_size = 400 * frame_index;
  s.words = 397;
  s.retrieved = 2;
  s.transferred = 1;
  s.features_ms = 11.5;
  s.memory_ms = 2.25;
  s.likelihood_ms = 1.125;
  s.posterior_ms = 0.5;
  s.hypothesis_ms = 0.0625;
  s.rejected_loop_closure_id = frame_index > 1 ? frame_index - 1 : 0;
  s.verification_ms = 0.3125;
  s.retrieval_ms = 0.75;
  s.transfer_ms = 0.875;
  s.total_ms = 17.0 + frame;
  return s;
}

// ---- Comparisons ---------------------------------------------------------------------------

// Same type, size and bytes (so NaN compares equal to NaN); two empty matrices are the same.
void expectSameMat(const cv::Mat& expected, const cv::Mat& actual, const std::string& what) {
  if (expected.empty() || actual.empty()) {
    EXPECT_EQ(expected.empty(), actual.empty()) << what;
    return;
  }
  ASSERT_EQ(expected.type(), actual.type()) << what;
  ASSERT_EQ(expected.size(), actual.size()) << what;
  const std::size_t row_bytes = expected.cols * expected.elemSize();
  for (int row = 0; row < expected.rows; ++row) {
    ASSERT_EQ(std::memcmp(expected.ptr(row), actual.ptr(row), row_bytes), 0)
        << what << " row " << row;
  }
}

template <typename Vector>
bool sameBits(const std::vector<Vector>& a, const std::vector<Vector>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(Vector)) == 0);
}

void expectSameTransform(const Transform& expected, const Transform& actual,
                         const std::string& what) {
  EXPECT_TRUE(expected.matrix() == actual.matrix()) << what << "\n"
                                                    << expected.matrix() << "\n!=\n"
                                                    << actual.matrix();
}

void expectSameNode(const NodeRecord& expected, const NodeRecord& actual) {
  const std::string what = "node " + std::to_string(expected.id);
  EXPECT_EQ(expected.id, actual.id) << what;
  EXPECT_EQ(expected.map_id, actual.map_id) << what;
  EXPECT_EQ(expected.weight, actual.weight) << what;
  EXPECT_EQ(expected.stamp, actual.stamp) << what;
  EXPECT_EQ(expected.frame_id, actual.frame_id) << what;
  EXPECT_EQ(expected.label, actual.label) << what;
  ASSERT_EQ(expected.odometry_pose.has_value(), actual.odometry_pose.has_value()) << what;
  if (expected.odometry_pose) {
    expectSameTransform(*expected.odometry_pose, *actual.odometry_pose, what);
  }
  EXPECT_EQ(expected.bad, actual.bad) << what;
  EXPECT_EQ(expected.location, actual.location) << what;
  EXPECT_EQ(expected.wm_order, actual.wm_order) << what;
  EXPECT_EQ(expected.words, actual.words) << what;
  ASSERT_EQ(expected.keypoints.size(), actual.keypoints.size()) << what;
  for (std::size_t i = 0; i < expected.keypoints.size(); ++i) {
    const cv::KeyPoint& a = expected.keypoints[i];
    const cv::KeyPoint& b = actual.keypoints[i];
    EXPECT_TRUE(a.pt == b.pt && a.size == b.size && a.angle == b.angle &&
                a.response == b.response && a.octave == b.octave && a.class_id == b.class_id)
        << what << " keypoint " << i;
  }
  EXPECT_TRUE(sameBits(expected.points, actual.points)) << what << " points";
  expectSameMat(expected.descriptors, actual.descriptors, what + " descriptors");
}

// `expected` as given to write(): what comes back is the same without the odometry.
void expectSameSensorData(const SensorData& expected, const SensorData& actual) {
  const std::string what = "sensor data of frame " + std::to_string(expected.id);
  EXPECT_EQ(expected.id, actual.id) << what;
  EXPECT_EQ(expected.stamp, actual.stamp) << what;
  expectSameMat(expected.image, actual.image, what + " image");
  expectSameMat(expected.depth, actual.depth, what + " depth");
  ASSERT_EQ(expected.camera.has_value(), actual.camera.has_value()) << what;
  if (expected.camera) {
    EXPECT_EQ(expected.camera->fx, actual.camera->fx) << what;
    EXPECT_EQ(expected.camera->fy, actual.camera->fy) << what;
    EXPECT_EQ(expected.camera->cx, actual.camera->cx) << what;
    EXPECT_EQ(expected.camera->cy, actual.camera->cy) << what;
    EXPECT_EQ(expected.camera->image_size, actual.camera->image_size) << what;
    expectSameTransform(expected.camera->T_robot_camera, actual.camera->T_robot_camera, what);
  }
  EXPECT_TRUE(sameBits(expected.scan.points, actual.scan.points)) << what << " scan points";
  EXPECT_TRUE(sameBits(expected.scan.ranges, actual.scan.ranges)) << what << " scan ranges";
  EXPECT_EQ(expected.scan.angle_min, actual.scan.angle_min) << what;
  EXPECT_EQ(expected.scan.angle_increment, actual.scan.angle_increment) << what;
  EXPECT_EQ(expected.scan.range_min, actual.scan.range_min) << what;
  EXPECT_EQ(expected.scan.range_max, actual.scan.range_max) << what;
  expectSameTransform(expected.scan.T_robot_laser, actual.scan.T_robot_laser, what);
  ASSERT_EQ(expected.ground_truth.has_value(), actual.ground_truth.has_value()) << what;
  if (expected.ground_truth) {
    expectSameTransform(*expected.ground_truth, *actual.ground_truth, what);
  }
  EXPECT_FALSE(actual.odometry.has_value()) << what;
}

void expectSameLink(const Link& expected, const Link& actual) {
  const std::string what =
      "link " + std::to_string(expected.from) + " -> " + std::to_string(expected.to);
  EXPECT_EQ(expected.from, actual.from) << what;
  EXPECT_EQ(expected.to, actual.to) << what;
  EXPECT_EQ(expected.kind, actual.kind) << what;
  expectSameTransform(expected.transform, actual.transform, what);
  EXPECT_TRUE(expected.information == actual.information) << what;
}

void expectSameStatistics(const FrameStatistics& a, const FrameStatistics& b) {
  const std::string what = "frame " + std::to_string(a.frame_index);
  EXPECT_EQ(a.frame_index, b.frame_index) << what;
  EXPECT_EQ(a.frame_id, b.frame_id) << what;
  EXPECT_EQ(a.stamp, b.stamp) << what;
  EXPECT_EQ(a.node_id, b.node_id) << what;
  EXPECT_EQ(a.map_id, b.map_id) << what;
  EXPECT_EQ(a.hypothesis_id, b.hypothesis_id) << what;
  EXPECT_EQ(a.hypothesis_value, b.hypothesis_value) << what;
  EXPECT_EQ(a.loop_closure_id, b.loop_closure_id) << what;
  EXPECT_EQ(a.rehearsal_merged, b.rehearsal_merged) << what;
  EXPECT_EQ(a.wm_size, b.wm_size) << what;
  EXPECT_EQ(a.stm_size, b.stm_size) << what;
  EXPECT_EQ(a.ltm_size, b.ltm_size) << what;
  EXPECT_EQ(a.dictionary_size, b.dictionary_size) << what;
  EXPECT_EQ(a.words, b.words) << what;
  EXPECT_EQ(a.retrieved, b.retrieved) << what;
  EXPECT_EQ(a.transferred, b.transferred) << what;
  EXPECT_EQ(a.features_ms, b.features_ms) << what;
  EXPECT_EQ(a.memory_ms, b.memory_ms) << what;
  EXPECT_EQ(a.likelihood_ms, b.likelihood_ms) << what;
  EXPECT_EQ(a.posterior_ms, b.posterior_ms) << what;
  EXPECT_EQ(a.hypothesis_ms, b.hypothesis_ms) << what;
  EXPECT_EQ(a.rejected_loop_closure_id, b.rejected_loop_closure_id) << what;
  EXPECT_EQ(a.verification_ms, b.verification_ms) << what;
  EXPECT_EQ(a.retrieval_ms, b.retrieval_ms) << what;
  EXPECT_EQ(a.transfer_ms, b.transfer_ms) << what;
  EXPECT_EQ(a.total_ms, b.total_ms) << what;
}

// Everything the storage answers about nodes 1..`max_id` and words 1..`max_word`, as text:
// two equal dumps mean nothing observable changed.
std::string dump(const Storage& storage, NodeId max_id, WordId max_word) {
  std::ostringstream out;
  out << "nodes " << storage.nodeCount() << " max " << storage.maxNodeId() << " words "
      << storage.wordCount() << " max " << storage.maxWordId() << "\n";
  for (MemoryLocation location :
       {MemoryLocation::kLongTerm, MemoryLocation::kWorking, MemoryLocation::kShortTerm}) {
    out << "in " << static_cast<int>(location) << ":";
    for (NodeId id : storage.nodesIn(location)) out << " " << id;
    out << "\n";
  }
  for (NodeId id = 1; id <= max_id; ++id) {
    if (const std::optional<NodeRecord> node = storage.loadNode(id)) {
      out << "node " << id << " weight " << node->weight << " at "
          << static_cast<int>(node->location) << "/" << node->wm_order << " words";
      for (WordId word : node->words) out << " " << word;
      out << " sensor " << storage.loadSensorData(id).has_value() << "\n";
    }
    for (const Link& link : storage.loadLinks(id))
      out << "link " << link.from << "->" << link.to << "\n";
  }
  std::vector<WordId> word_ids;
  for (WordId id = 1; id <= max_word; ++id) word_ids.push_back(id);
  for (const WordRecord& word : storage.loadWords(word_ids)) out << "word " << word.id << "\n";
  for (const SessionRecord& session : storage.sessions())
    out << "session " << session.map_id << "\n";
  for (const FrameStatistics& row : storage.statistics())
    out << "frame " << row.frame_index << "\n";
  if (const std::optional<ResumeState> state = storage.resumeState()) {
    out << "resume " << state->last_loop_closure_id << " " << state->posterior.size() << "\n";
  }
  return out.str();
}

// ---- The suite -----------------------------------------------------------------------------

template <typename Backend>
class StorageBackendTest : public ::testing::Test {
 protected:
  StorageBackendTest() : storage_(Backend::open(folder_.file("map.db"))) {}

  Storage& storage() { return *storage_; }
  // Applies `batch` and waits for it, so that a background failure surfaces here too.
  void write(const FrameBatch& batch) {
    storage_->write(batch);
    storage_->flush();
  }

 private:
  engram::testing::TemporaryDirectory folder_;
  std::unique_ptr<Storage> storage_;
};

using Backends = ::testing::Types<InMemoryBackend, SqliteBackend, AsyncSqliteBackend>;
TYPED_TEST_SUITE(StorageBackendTest, Backends, BackendNames);

TYPED_TEST(StorageBackendTest, StartsEmpty) {
  Storage& storage = this->storage();
  EXPECT_EQ(storage.nodeCount(), 0);
  EXPECT_EQ(storage.wordCount(), 0);
  EXPECT_EQ(storage.maxNodeId(), kInvalidNodeId);
  EXPECT_EQ(storage.maxWordId(), 0);
  EXPECT_FALSE(storage.loadNode(1).has_value());
  EXPECT_FALSE(storage.loadSensorData(1).has_value());
  EXPECT_TRUE(storage.loadLinks(1).empty());
  EXPECT_TRUE(storage.loadWords({1, 2}).empty());
  EXPECT_TRUE(storage.nodesIn(MemoryLocation::kWorking).empty());
  EXPECT_TRUE(storage.sessions().empty());
  EXPECT_TRUE(storage.statistics().empty());
  EXPECT_FALSE(storage.resumeState().has_value());
  EXPECT_FALSE(storage.readOnly());
  EXPECT_FALSE(storage.describe().empty());
  this->write(FrameBatch{});  // an empty batch is accepted and changes nothing
  EXPECT_EQ(storage.nodeCount(), 0);
}

TYPED_TEST(StorageBackendTest, NodesRoundTripWithFeaturesAndSensorData) {
  FrameBatch batch;
  batch.new_nodes.push_back(newNode(makeRecord(1, 6), makeSensorData(41, 0)));
  batch.new_nodes.push_back(newNode(makeRecord(2, 4, CV_32FC1), makeSensorData(42, 1)));
  batch.new_nodes.push_back(newNode(makeRecord(3, 3, CV_8UC1, false), makeSensorData(43, 2)));
  NodeRecord bare = makeRecord(4, 0);  // no features, no odometry, no sensor data
  bare.odometry_pose.reset();
  bare.label.clear();
  batch.new_nodes.push_back(newNode(bare));
  NodeRecord words_only = makeRecord(5, 3);  // words and keypoints, no descriptors or points
  words_only.descriptors = cv::Mat();
  words_only.points.clear();
  batch.new_nodes.push_back(newNode(words_only));
  this->write(batch);

  Storage& storage = this->storage();
  EXPECT_EQ(storage.nodeCount(), 5);
  EXPECT_EQ(storage.maxNodeId(), 5);
  for (const FrameBatch::NewNode& node : batch.new_nodes) {
    const std::optional<NodeRecord> loaded = storage.loadNode(node.record.id);
    ASSERT_TRUE(loaded.has_value()) << node.record.id;
    expectSameNode(node.record, *loaded);
    const std::optional<SensorData> data = storage.loadSensorData(node.record.id);
    ASSERT_EQ(data.has_value(), node.sensor_data.has_value()) << node.record.id;
    if (data) expectSameSensorData(*node.sensor_data, *data);
  }
  EXPECT_FALSE(storage.loadNode(6).has_value());
}

TYPED_TEST(StorageBackendTest, LinksAreOrientedFromTheAskedNode) {
  FrameBatch batch;
  for (NodeId id = 1; id <= 4; ++id) batch.new_nodes.push_back(newNode(makeRecord(id, 1)));
  const Link neighbor = makeLink(1, 2, LinkKind::kNeighbor);
  const Link loop = makeLink(4, 1, LinkKind::kGlobalLoopClosure);
  const Link proximity = makeLink(3, 2, LinkKind::kProximityLoopClosure);
  batch.new_links = {neighbor, loop, proximity};
  this->write(batch);
  FrameBatch later;  // a link between stored nodes, in a later batch
  const Link merged = makeLink(3, 1, LinkKind::kMerged);
  later.new_links = {merged};
  this->write(later);

  Storage& storage = this->storage();
  const std::vector<Link> of_1 = storage.loadLinks(1);
  ASSERT_EQ(of_1.size(), 3U);  // ordered by the other node: 2, 3, 4
  expectSameLink(neighbor, of_1[0]);
  expectSameLink(merged.inverse(), of_1[1]);
  expectSameLink(loop.inverse(), of_1[2]);
  const std::vector<Link> of_2 = storage.loadLinks(2);
  ASSERT_EQ(of_2.size(), 2U);
  expectSameLink(neighbor.inverse(), of_2[0]);
  expectSameLink(proximity.inverse(), of_2[1]);
  const std::vector<Link> of_4 = storage.loadLinks(4);
  ASSERT_EQ(of_4.size(), 1U);
  expectSameLink(loop, of_4[0]);
  EXPECT_TRUE(storage.loadLinks(9).empty());
}

TYPED_TEST(StorageBackendTest, ARemovedLoopClosureIsGoneAndItsPairCanBeLinkedAgain) {
  FrameBatch batch;
  for (NodeId id = 1; id <= 3; ++id) batch.new_nodes.push_back(newNode(makeRecord(id, 1)));
  batch.new_links = {makeLink(1, 2, LinkKind::kNeighbor),
                     makeLink(3, 1, LinkKind::kGlobalLoopClosure)};
  this->write(batch);
  FrameBatch retract;  // given in either orientation
  retract.removed_links = {{1, 3}};
  this->write(retract);
  Storage& storage = this->storage();
  ASSERT_EQ(storage.loadLinks(1).size(), 1U) << "the neighbour link stays";
  EXPECT_TRUE(storage.loadLinks(3).empty());
  FrameBatch relink;  // the pair of a removed link can be linked again
  const Link again = makeLink(3, 1, LinkKind::kProximityLoopClosure);
  relink.new_links = {again};
  this->write(relink);
  FrameBatch both;  // and one batch may remove a link and store a new one between the pair
  both.removed_links = {{3, 1}};
  const Link third = makeLink(1, 3, LinkKind::kGlobalLoopClosure);
  both.new_links = {third};
  this->write(both);
  ASSERT_EQ(storage.loadLinks(3).size(), 1U);
  expectSameLink(third.inverse(), storage.loadLinks(3)[0]);
}

TYPED_TEST(StorageBackendTest, WordsLoadInTheAskedOrder) {
  FrameBatch batch;
  batch.new_words = {makeWord(7), makeWord(3, CV_32FC1), makeWord(12)};
  this->write(batch);
  Storage& storage = this->storage();
  EXPECT_EQ(storage.wordCount(), 3);
  EXPECT_EQ(storage.maxWordId(), 12);
  const std::vector<WordRecord> words = storage.loadWords({12, 5, 3, 7, 12});
  ASSERT_EQ(words.size(), 4U);  // 5 is unknown; a repeated id comes twice
  const std::vector<WordId> expected_ids = {12, 3, 7, 12};
  for (std::size_t i = 0; i < words.size(); ++i) {
    EXPECT_EQ(words[i].id, expected_ids[i]);
    const WordRecord* written = nullptr;
    for (const WordRecord& word : batch.new_words) {
      if (word.id == words[i].id) written = &word;
    }
    ASSERT_NE(written, nullptr);
    expectSameMat(written->descriptor, words[i].descriptor, "word " + std::to_string(words[i].id));
  }
}

TYPED_TEST(StorageBackendTest, NodeStateUpdatesAndNodesInOrder) {
  FrameBatch batch;
  for (NodeId id = 1; id <= 6; ++id) batch.new_nodes.push_back(newNode(makeRecord(id, 2)));
  // Node 6 is updated in the batch that creates it.
  batch.node_updates.push_back({6, 9, MemoryLocation::kWorking, 5});
  this->write(batch);
  FrameBatch updates;
  updates.node_updates = {{3, 4, MemoryLocation::kWorking, 7},
                          {1, 1, MemoryLocation::kWorking, 9},
                          {5, 0, MemoryLocation::kWorking, 7},  // ties broken by id
                          {2, 3, MemoryLocation::kLongTerm, 2},
                          {4, 8, MemoryLocation::kLongTerm, 1}};
  this->write(updates);

  Storage& storage = this->storage();
  EXPECT_EQ(storage.nodesIn(MemoryLocation::kWorking), (std::vector<NodeId>{6, 3, 5, 1}));
  EXPECT_EQ(storage.nodesIn(MemoryLocation::kLongTerm), (std::vector<NodeId>{2, 4}));
  EXPECT_TRUE(storage.nodesIn(MemoryLocation::kShortTerm).empty());
  const std::optional<NodeRecord> node = storage.loadNode(3);
  ASSERT_TRUE(node.has_value());
  EXPECT_EQ(node->weight, 4);
  EXPECT_EQ(node->location, MemoryLocation::kWorking);
  EXPECT_EQ(node->wm_order, 7);
  EXPECT_EQ(storage.loadNode(6)->weight, 9);
  EXPECT_EQ(storage.loadNode(4)->wm_order, 1);  // the time of entry in WM stays after it left
}

TYPED_TEST(StorageBackendTest, WordUpdatesRewriteTheNodeWords) {
  FrameBatch batch;
  const NodeRecord record = makeRecord(1, 4);
  batch.new_nodes.push_back(newNode(record));
  batch.new_nodes.push_back(newNode(makeRecord(2, 2)));
  batch.word_updates.push_back({2, {7, 7}});  // a node new in the same batch
  this->write(batch);
  FrameBatch update;
  update.word_updates.push_back({1, {100, 100, 55, 103}});
  this->write(update);

  Storage& storage = this->storage();
  NodeRecord expected = record;
  expected.words = {100, 100, 55, 103};
  expectSameNode(expected, *storage.loadNode(1));
  EXPECT_EQ(storage.loadNode(2)->words, (std::vector<WordId>{7, 7}));
}

TYPED_TEST(StorageBackendTest, MaxIdsFollowTheLargestIdsEverWritten) {
  FrameBatch first;
  first.new_nodes.push_back(newNode(makeRecord(8, 1)));
  first.new_words = {makeWord(40)};
  this->write(first);
  FrameBatch second;  // smaller ids later
  second.new_nodes.push_back(newNode(makeRecord(3, 1)));
  second.new_words = {makeWord(2)};
  this->write(second);
  Storage& storage = this->storage();
  EXPECT_EQ(storage.maxNodeId(), 8);
  EXPECT_EQ(storage.maxWordId(), 40);
  EXPECT_EQ(storage.nodeCount(), 2);
  EXPECT_EQ(storage.wordCount(), 2);
}

TYPED_TEST(StorageBackendTest, SessionsComeInMapIdOrder) {
  FrameBatch first;
  first.new_session = SessionRecord{1, 1700000000.25};
  this->write(first);
  FrameBatch second;
  second.new_session = SessionRecord{0, 1600000000.5};
  this->write(second);
  const std::vector<SessionRecord> sessions = this->storage().sessions();
  ASSERT_EQ(sessions.size(), 2U);
  EXPECT_EQ(sessions[0].map_id, 0);
  EXPECT_EQ(sessions[0].started_at, 1600000000.5);
  EXPECT_EQ(sessions[1].map_id, 1);
  EXPECT_EQ(sessions[1].started_at, 1700000000.25);
}

TYPED_TEST(StorageBackendTest, StatisticsComeInFrameOrder) {
  for (std::int64_t frame : {2, 1, 3}) {
    FrameBatch batch;
    batch.statistics = makeStatistics(frame);
    this->write(batch);
  }
  const std::vector<FrameStatistics> rows = this->storage().statistics();
  ASSERT_EQ(rows.size(), 3U);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    expectSameStatistics(makeStatistics(static_cast<std::int64_t>(i) + 1), rows[i]);
  }
}

// Every stage of process() (engram/core/stage_times.hpp), each with its own value, comes back
// in its own field, and the total too.
TYPED_TEST(StorageBackendTest, EveryStageTimeRoundTrips) {
  FrameStatistics written = makeStatistics(1);
  double value = 0.5;
  for (const Stage& stage : kStages) {
    written.*stage.time = value;
    value *= 2.0;  // distinct, exact in binary
  }
  written.total_ms = value;
  FrameBatch batch;
  batch.statistics = written;
  this->write(batch);
  const std::vector<FrameStatistics> rows = this->storage().statistics();
  ASSERT_EQ(rows.size(), 1U);
  for (const Stage& stage : kStages)
    EXPECT_EQ(rows[0].*stage.time, written.*stage.time) << stage.name;
  EXPECT_EQ(rows[0].total_ms, value);
  expectSameStatistics(written, rows[0]);
}

TYPED_TEST(StorageBackendTest, ResumeStateIsReplaced) {
  FrameBatch first;
  first.resume_state = ResumeState{{{-1, 0.25}, {3, 0.5}, {7, 0.25}}, 3, 0.125};
  this->write(first);
  FrameBatch second;
  second.resume_state = ResumeState{{{-1, 0.75}, {9, 0.25}}, kInvalidNodeId, 0.0625};
  this->write(second);
  const std::optional<ResumeState> state = this->storage().resumeState();
  ASSERT_TRUE(state.has_value());
  EXPECT_EQ(state->posterior, second.resume_state->posterior);
  EXPECT_EQ(state->last_loop_closure_id, kInvalidNodeId);
  EXPECT_EQ(state->previous_hypothesis_value, 0.0625);
  FrameBatch empty_posterior;
  empty_posterior.resume_state = ResumeState{};
  this->write(empty_posterior);
  ASSERT_TRUE(this->storage().resumeState().has_value());
  EXPECT_TRUE(this->storage().resumeState()->posterior.empty());
}

TYPED_TEST(StorageBackendTest, RefusedBatchesLeaveTheStoreUnchanged) {
  // Stored: nodes 1 and 2 linked, words 11 and 12, session 0, statistics of frame 1.
  FrameBatch base;
  base.new_session = SessionRecord{0, 5.0};
  base.new_nodes = {newNode(makeRecord(1, 3), makeSensorData(1, 0)), newNode(makeRecord(2, 2))};
  base.new_words = {makeWord(11), makeWord(12)};
  base.new_links = {makeLink(1, 2, LinkKind::kNeighbor)};
  base.statistics = makeStatistics(1);
  this->write(base);
  Storage& storage = this->storage();
  const std::string before = dump(storage, 10, 20);

  // Each refused batch also carries valid changes, which must not be applied either.
  const auto valid = [] {
    FrameBatch batch;
    batch.new_session = SessionRecord{1, 6.0};
    batch.new_nodes = {newNode(makeRecord(3, 2), makeSensorData(3, 1))};
    batch.new_words = {makeWord(13)};
    batch.new_links = {makeLink(2, 3, LinkKind::kNeighbor)};
    batch.node_updates = {{1, 7, MemoryLocation::kWorking, 1}};
    batch.word_updates = {{2, {13, 13}}};
    batch.statistics = makeStatistics(2);
    batch.resume_state = ResumeState{{{-1, 1.0}}, 0, 0.0};
    return batch;
  };
  const std::vector<std::pair<std::string, std::function<void(FrameBatch&)>>> refusals = {
      {"stored node again",
       [](FrameBatch& b) { b.new_nodes.push_back(newNode(makeRecord(1, 1))); }},
      {"node twice in the batch",
       [](FrameBatch& b) { b.new_nodes.push_back(newNode(makeRecord(3, 1))); }},
      {"node with id 0", [](FrameBatch& b) { b.new_nodes.push_back(newNode(makeRecord(0, 1))); }},
      {"node with fewer keypoints than words",
       [](FrameBatch& b) { b.new_nodes[0].record.keypoints.pop_back(); }},
      {"stored word again", [](FrameBatch& b) { b.new_words.push_back(makeWord(11)); }},
      {"word twice in the batch", [](FrameBatch& b) { b.new_words.push_back(makeWord(13)); }},
      {"word with two descriptor rows",
       [](FrameBatch& b) {
         b.new_words.push_back({14, randomMat(2, 32, CV_8UC1, 0, 256, 1)});
       }},
      {"word with a 16-bit descriptor",
       [](FrameBatch& b) {
         b.new_words.push_back({14, randomMat(1, 32, CV_16UC1, 0, 256, 1)});
       }},
      {"stored session again",
       [](FrameBatch& b) {
         b.new_session = SessionRecord{0, 9.0};
       }},
      {"link to an unknown node",
       [](FrameBatch& b) { b.new_links.push_back(makeLink(3, 9, LinkKind::kNeighbor)); }},
      {"stored link again, reversed",
       [](FrameBatch& b) { b.new_links.push_back(makeLink(2, 1, LinkKind::kGlobalLoopClosure)); }},
      {"link twice in the batch",
       [](FrameBatch& b) { b.new_links.push_back(makeLink(3, 2, LinkKind::kMerged)); }},
      {"link of a node with itself",
       [](FrameBatch& b) { b.new_links.push_back(makeLink(3, 3, LinkKind::kNeighbor)); }},
      {"state update of an unknown node",
       [](FrameBatch& b) {
         b.node_updates.push_back({9, 1, MemoryLocation::kWorking, 2});
       }},
      {"state update to an unknown location",
       [](FrameBatch& b) {
         b.node_updates.push_back({2, 1, static_cast<MemoryLocation>(5), 2});
       }},
      {"word update of an unknown node",
       [](FrameBatch& b) {
         b.word_updates.push_back({9, {1}});
       }},
      {"word update of the wrong length",
       [](FrameBatch& b) {
         b.word_updates.push_back({1, {1}});
       }},
      {"statistics of a stored frame", [](FrameBatch& b) { b.statistics = makeStatistics(1); }},
      {"removal of a neighbour link", [](FrameBatch& b) { b.removed_links.emplace_back(2, 1); }},
      {"removal of a link not stored", [](FrameBatch& b) { b.removed_links.emplace_back(1, 3); }},
  };
  for (const auto& [name, spoil] : refusals) {
    FrameBatch batch = valid();
    spoil(batch);
    EXPECT_THROW(this->write(batch), LogicError) << name;
    EXPECT_EQ(dump(storage, 10, 20), before) << name;
  }
  this->write(valid());  // the storage still works after the refusals
  EXPECT_EQ(storage.nodeCount(), 3);
  EXPECT_EQ(storage.loadNode(2)->words, (std::vector<WordId>{13, 13}));
  EXPECT_EQ(storage.loadLinks(3).size(), 1U);
}

}  // namespace
}  // namespace engram::storage
