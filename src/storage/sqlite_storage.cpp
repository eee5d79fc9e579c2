#include "engram/storage/sqlite_storage.hpp"

#include <algorithm>
#include <utility>

#include <opencv2/core.hpp>

#include "batch_rules.hpp"
#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "sqlite_codec.hpp"
#include "sqlite_database.hpp"
#include "sqlite_schema.hpp"
#include "sqlite_statistics.hpp"

namespace engram::storage {

std::optional<std::string> SqliteStorageOptions::validate() const {
  if (image_format != ".jpg" && image_format != ".png") {
    return optionViolation("SqliteStorageOptions::image_format", "\"" + image_format + "\"",
                           "\".jpg\" or \".png\"");
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return optionViolation("SqliteStorageOptions::jpeg_quality", jpeg_quality, "in [1, 100]");
  }
  return std::nullopt;
}

namespace {

using codec::Bytes;
using sqlite::Connection;
using sqlite::Statement;
using sqlite::StatementReset;

void bindBytes(Statement& statement, int index, const Bytes& bytes) {
  statement.bindBlob(index, bytes.data(), bytes.size());
}

void bindOptionalBytes(Statement& statement, int index, const std::optional<Bytes>& bytes) {
  if (bytes) {
    bindBytes(statement, index, *bytes);
  } else {
    statement.bindNull(index);
  }
}

// The blobs of a new node, encoded before the transaction so that the write lock is held
// only while rows are inserted.
struct EncodedNode {
  std::optional<Bytes> odometry_pose;
  Bytes word_ids;
  Bytes keypoints;
  std::optional<Bytes> points;
  std::string descriptor_type;  // empty: no descriptors
  Bytes descriptors;
  // Sensor data, when the node has it.
  std::optional<codec::EncodedImage> image;
  std::optional<codec::EncodedImage> depth;
  std::optional<Bytes> camera_pose;
  std::optional<Bytes> scan_points;
  std::optional<Bytes> scan_ranges;
  Bytes laser_pose;
  std::optional<Bytes> ground_truth;
};

std::optional<Bytes> encodeIfAny(const std::optional<Transform>& transform) {
  if (!transform) return std::nullopt;
  return codec::encodeTransform(*transform);
}

EncodedNode encodeNode(const FrameBatch::NewNode& node, const SqliteStorageOptions& options) {
  const NodeRecord& record = node.record;
  EncodedNode encoded;
  encoded.odometry_pose = encodeIfAny(record.odometry_pose);
  encoded.word_ids = codec::encodeWordIds(record.words);
  encoded.keypoints = codec::encodeKeypoints(record.keypoints);
  if (!record.points.empty()) encoded.points = codec::encodePoints3(record.points);
  if (!record.descriptors.empty()) {
    encoded.descriptor_type = codec::descriptorTypeName(record.descriptors.type());
    encoded.descriptors = codec::encodeDescriptors(record.descriptors);
  }
  if (!node.sensor_data) return encoded;
  const SensorData& data = *node.sensor_data;
  if (!data.image.empty()) {
    encoded.image = codec::encodeImage(data.image, options.image_format, options.jpeg_quality);
  }
  if (!data.depth.empty()) encoded.depth = codec::encodeDepth(data.depth);
  if (data.camera) encoded.camera_pose = codec::encodeTransform(data.camera->T_robot_camera);
  if (!data.scan.points.empty()) encoded.scan_points = codec::encodePoints2(data.scan.points);
  if (!data.scan.ranges.empty()) encoded.scan_ranges = codec::encodeFloats(data.scan.ranges);
  encoded.laser_pose = codec::encodeTransform(data.scan.T_robot_laser);
  encoded.ground_truth = encodeIfAny(data.ground_truth);
  return encoded;
}

}  // namespace

struct SqliteStorage::Impl final : StoredContent {
  std::string path;
  SqliteStorageOptions options;
  std::unique_ptr<Connection> db;
  // Counted once on open and kept up to date by write(): count(*) reads a whole table, and
  // the words table grows by hundreds of rows per frame. Only a writer may cache, as it is
  // the only one changing the counts; a read-only storage counts each time.
  std::int64_t node_count = 0;
  std::int64_t word_count = 0;

  Statement& statement(const std::string& sql) const { return db->cached(sql); }

  bool exists(const std::string& sql, std::int64_t key) const;
  std::int64_t count(const char* table) const;
  // StoredContent, for the batch rules (batch_rules.hpp), read inside the write transaction.
  bool hasNode(NodeId id) const override;
  bool hasWord(WordId id) const override;
  bool hasSession(MapId map_id) const override;
  std::optional<LinkKind> storedLinkKind(NodeId a, NodeId b) const override;
  std::size_t storedWordCount(NodeId id) const override;
  bool hasStatistics(std::int64_t frame_index) const override;
  void insert(const FrameBatch& batch, const std::vector<EncodedNode>& encoded);
  void insertNode(const FrameBatch::NewNode& node, const EncodedNode& encoded);
  void insertSensorData(const FrameBatch::NewNode& node, const EncodedNode& encoded);
  void insertStatistics(const FrameStatistics& statistics);
  void replaceResumeState(const ResumeState& state);
  [[noreturn]] void corrupted(const std::string& what, const std::exception& error) const {
    throw IoError(path, "database is corrupted: " + what + ": " + error.what());
  }
};

bool SqliteStorage::Impl::exists(const std::string& sql, std::int64_t key) const {
  Statement& query = statement(sql);
  const StatementReset reset(query);
  query.bindInteger(1, key);
  return query.step();
}

std::int64_t SqliteStorage::Impl::count(const char* table) const {
  Statement& query = statement(std::string("SELECT count(*) FROM ") + table);
  const StatementReset reset(query);
  return query.step() ? query.integer(0) : 0;
}

bool SqliteStorage::Impl::hasNode(NodeId id) const {
  return exists("SELECT 1 FROM nodes WHERE id = ?1", id);
}

bool SqliteStorage::Impl::hasWord(WordId id) const {
  return exists("SELECT 1 FROM words WHERE id = ?1", id);
}

bool SqliteStorage::Impl::hasSession(MapId map_id) const {
  return exists("SELECT 1 FROM sessions WHERE map_id = ?1", map_id);
}

// The expressions of the unique index links_pair, so that the lookup uses it.
std::optional<LinkKind> SqliteStorage::Impl::storedLinkKind(NodeId a, NodeId b) const {
  Statement& query = statement(
      "SELECT kind FROM links WHERE min(from_id, to_id) = ?1 AND max(from_id, to_id) = ?2");
  const StatementReset reset(query);
  const auto [low, high] = std::minmax(a, b);
  query.bindInteger(1, low);
  query.bindInteger(2, high);
  if (!query.step()) return std::nullopt;
  const std::string kind = query.text(0);
  const std::optional<LinkKind> parsed = linkKindFromString(kind);
  if (!parsed) {
    throw IoError(path, "database is corrupted: link " + std::to_string(low) + " - " +
                            std::to_string(high) + " of unknown kind \"" + kind + "\"");
  }
  return parsed;
}

// A node stored without a features row has no words (loadNode reads it so).
std::size_t SqliteStorage::Impl::storedWordCount(NodeId id) const {
  Statement& query = statement("SELECT feature_count FROM features WHERE node_id = ?1");
  const StatementReset reset(query);
  query.bindInteger(1, id);
  if (!query.step()) return 0;
  return static_cast<std::size_t>(query.integer(0));
}

bool SqliteStorage::Impl::hasStatistics(std::int64_t frame_index) const {
  return exists("SELECT 1 FROM frame_statistics WHERE frame_index = ?1", frame_index);
}

void SqliteStorage::Impl::insertNode(const FrameBatch::NewNode& node, const EncodedNode& encoded) {
  const NodeRecord& record = node.record;
  {
    Statement& insert = statement(
        "INSERT INTO nodes (id, map_id, weight, stamp, frame_id, label, odometry_pose, bad, "
        "location, wm_order) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)");
    const StatementReset reset(insert);
    insert.bindInteger(1, record.id);
    insert.bindInteger(2, record.map_id);
    insert.bindInteger(3, record.weight);
    insert.bindReal(4, record.stamp);
    insert.bindInteger(5, record.frame_id);
    insert.bindText(6, record.label);
    bindOptionalBytes(insert, 7, encoded.odometry_pose);
    insert.bindInteger(8, record.bad ? 1 : 0);
    insert.bindInteger(9, static_cast<int>(record.location));
    insert.bindInteger(10, record.wm_order);
    insert.run();
  }
  Statement& insert = statement(
      "INSERT INTO features (node_id, feature_count, word_ids, keypoints, points, "
      "descriptor_type, descriptor_cols, descriptors) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
  const StatementReset reset(insert);
  insert.bindInteger(1, record.id);
  insert.bindInteger(2, static_cast<std::int64_t>(record.words.size()));
  bindBytes(insert, 3, encoded.word_ids);
  bindBytes(insert, 4, encoded.keypoints);
  bindOptionalBytes(insert, 5, encoded.points);
  if (encoded.descriptor_type.empty()) {
    insert.bindNull(6);
    insert.bindInteger(7, 0);
    insert.bindNull(8);
  } else {
    insert.bindText(6, encoded.descriptor_type);
    insert.bindInteger(7, record.descriptors.cols);
    bindBytes(insert, 8, encoded.descriptors);
  }
  insert.run();
}

void SqliteStorage::Impl::insertSensorData(const FrameBatch::NewNode& node,
                                           const EncodedNode& encoded) {
  const SensorData& data = *node.sensor_data;
  Statement& insert = statement(
      "INSERT INTO sensor_data (node_id, frame_id, stamp, image_codec, image, depth_codec, depth, "
      "camera_fx, camera_fy, camera_cx, camera_cy, camera_width, camera_height, "
      "camera_T_robot_camera, scan_points, scan_ranges, scan_angle_min, scan_angle_increment, "
      "scan_range_min, scan_range_max, scan_T_robot_laser, ground_truth) VALUES (?1, ?2, ?3, ?4, "
      "?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22)");
  const StatementReset reset(insert);
  insert.bindInteger(1, node.record.id);
  insert.bindInteger(2, data.id);
  insert.bindReal(3, data.stamp);
  const auto bind_image = [&](int index, const std::optional<codec::EncodedImage>& image) {
    if (!image) return;  // both columns stay NULL
    insert.bindText(index, image->codec);
    bindBytes(insert, index + 1, image->data);
  };
  bind_image(4, encoded.image);
  bind_image(6, encoded.depth);
  if (data.camera) {
    insert.bindReal(8, data.camera->fx);
    insert.bindReal(9, data.camera->fy);
    insert.bindReal(10, data.camera->cx);
    insert.bindReal(11, data.camera->cy);
    insert.bindInteger(12, data.camera->image_size.width);
    insert.bindInteger(13, data.camera->image_size.height);
  }
  bindOptionalBytes(insert, 14, encoded.camera_pose);
  bindOptionalBytes(insert, 15, encoded.scan_points);
  bindOptionalBytes(insert, 16, encoded.scan_ranges);
  insert.bindReal(17, data.scan.angle_min);
  insert.bindReal(18, data.scan.angle_increment);
  insert.bindReal(19, data.scan.range_min);
  insert.bindReal(20, data.scan.range_max);
  bindBytes(insert, 21, encoded.laser_pose);
  bindOptionalBytes(insert, 22, encoded.ground_truth);
  insert.run();
}

void SqliteStorage::Impl::insertStatistics(const FrameStatistics& statistics) {
  Statement& insert = statement(sqlite::insertStatisticsSql());
  const StatementReset reset(insert);
  sqlite::bindStatistics(insert, statistics);
  insert.run();
}

void SqliteStorage::Impl::replaceResumeState(const ResumeState& state) {
  db->execute("DELETE FROM resume_posterior; DELETE FROM resume_state");
  {
    Statement& insert = statement(
        "INSERT INTO resume_state (id, last_loop_closure_id, previous_hypothesis_value) "
        "VALUES (1, ?1, ?2)");
    const StatementReset reset(insert);
    insert.bindInteger(1, state.last_loop_closure_id);
    insert.bindReal(2, state.previous_hypothesis_value);
    insert.run();
  }
  Statement& insert =
      statement("INSERT INTO resume_posterior (node_id, probability) VALUES (?1, ?2)");
  for (const auto& [id, probability] : state.posterior) {
    const StatementReset reset(insert);
    insert.bindInteger(1, id);
    insert.bindReal(2, probability);
    insert.run();
  }
}

void SqliteStorage::Impl::insert(const FrameBatch& batch, const std::vector<EncodedNode>& encoded) {
  if (batch.new_session) {
    Statement& insert = statement("INSERT INTO sessions (map_id, started_at) VALUES (?1, ?2)");
    const StatementReset reset(insert);
    insert.bindInteger(1, batch.new_session->map_id);
    insert.bindReal(2, batch.new_session->started_at);
    insert.run();
  }
  Statement& insert_word = statement(
      "INSERT INTO words (id, descriptor_type, descriptor_cols, descriptor) "
      "VALUES (?1, ?2, ?3, ?4)");
  for (const WordRecord& word : batch.new_words) {
    // Bound without a copy: both must outlive the statement's run.
    const Bytes descriptor = codec::encodeDescriptors(word.descriptor);
    const std::string type_name = codec::descriptorTypeName(word.descriptor.type());
    const StatementReset reset(insert_word);
    insert_word.bindInteger(1, word.id);
    insert_word.bindText(2, type_name);
    insert_word.bindInteger(3, word.descriptor.cols);
    bindBytes(insert_word, 4, descriptor);
    insert_word.run();
  }
  for (std::size_t i = 0; i < batch.new_nodes.size(); ++i) {
    insertNode(batch.new_nodes[i], encoded[i]);
    if (batch.new_nodes[i].sensor_data) insertSensorData(batch.new_nodes[i], encoded[i]);
  }
  Statement& remove_link = statement(
      "DELETE FROM links WHERE (from_id = ?1 AND to_id = ?2) OR (from_id = ?2 AND to_id = ?1)");
  for (const auto& [from, to] : batch.removed_links) {
    const StatementReset reset(remove_link);
    remove_link.bindInteger(1, from);
    remove_link.bindInteger(2, to);
    remove_link.run();
  }
  Statement& insert_link = statement(
      "INSERT INTO links (from_id, to_id, kind, transform, information) "
      "VALUES (?1, ?2, ?3, ?4, ?5)");
  for (const Link& link : batch.new_links) {
    const Bytes transform = codec::encodeTransform(link.transform);
    const Bytes information = codec::encodeMatrix6(link.information);
    const StatementReset reset(insert_link);
    insert_link.bindInteger(1, link.from);
    insert_link.bindInteger(2, link.to);
    insert_link.bindText(3, toString(link.kind));
    bindBytes(insert_link, 4, transform);
    bindBytes(insert_link, 5, information);
    insert_link.run();
  }
  Statement& update_node =
      statement("UPDATE nodes SET weight = ?2, location = ?3, wm_order = ?4 WHERE id = ?1");
  for (const NodeStateUpdate& update : batch.node_updates) {
    const StatementReset reset(update_node);
    update_node.bindInteger(1, update.id);
    update_node.bindInteger(2, update.weight);
    update_node.bindInteger(3, static_cast<int>(update.location));
    update_node.bindInteger(4, update.wm_order);
    update_node.run();
  }
  Statement& update_words = statement("UPDATE features SET word_ids = ?2 WHERE node_id = ?1");
  for (const NodeWordsUpdate& update : batch.word_updates) {
    const Bytes word_ids = codec::encodeWordIds(update.words);
    const StatementReset reset(update_words);
    update_words.bindInteger(1, update.id);
    bindBytes(update_words, 2, word_ids);
    update_words.run();
  }
  if (batch.statistics) insertStatistics(*batch.statistics);
  if (batch.resume_state) replaceResumeState(*batch.resume_state);
}

SqliteStorage::SqliteStorage(const std::string& path, const SqliteStorageOptions& options)
    : impl_(std::make_unique<Impl>()) {
  requireValid(options);
  impl_->path = path;
  impl_->options = options;
  impl_->db = sqlite::openDatabase(path, options.read_only, options.verify_on_open);
  if (!options.read_only) {
    impl_->node_count = impl_->count("nodes");
    impl_->word_count = impl_->count("words");
  }
}

SqliteStorage::~SqliteStorage() = default;

int SqliteStorage::currentSchemaVersion() {
  return sqlite::currentSchemaVersion();
}

int SqliteStorage::schemaVersion() const {
  return static_cast<int>(impl_->db->queryInteger("PRAGMA user_version"));
}

const std::string& SqliteStorage::path() const {
  return impl_->path;
}

void SqliteStorage::write(const FrameBatch& batch) {
  Impl& impl = *impl_;
  ENGRAM_CHECK(!impl.options.read_only, "SqliteStorage::write: ", impl.path, " is open read-only");
  if (batch.empty()) return;
  // The rules the batch obeys on its own first: a refused node is named by the rule it
  // breaks rather than by the codec that could not encode it.
  checkBatchContents(batch, "SqliteStorage");
  std::vector<EncodedNode> encoded;
  encoded.reserve(batch.new_nodes.size());
  // A matrix this backend cannot encode is a broken rule of the batch, refused as a whole.
  const auto refuse = [](const FrameBatch::NewNode& node, const char* what) {
    return LogicError("SqliteStorage::write: node " + std::to_string(node.record.id) + ": " + what);
  };
  for (const FrameBatch::NewNode& node : batch.new_nodes) {
    try {
      encoded.push_back(encodeNode(node, impl.options));
    } catch (const DataError& error) {
      throw refuse(node, error.what());
    } catch (const cv::Exception& error) {
      throw refuse(node, error.what());
    }
  }
  sqlite::Transaction transaction(*impl.db);
  checkBatchAgainst(batch, impl, "SqliteStorage");
  impl.insert(batch, encoded);
  transaction.commit();
  impl.node_count += static_cast<std::int64_t>(batch.new_nodes.size());
  impl.word_count += static_cast<std::int64_t>(batch.new_words.size());
}

std::optional<NodeRecord> SqliteStorage::loadNode(NodeId id) const {
  Statement& query = impl_->statement(
      "SELECT n.map_id, n.weight, n.stamp, n.frame_id, n.label, n.odometry_pose, n.bad, "
      "n.location, n.wm_order, f.word_ids, f.keypoints, f.points, f.descriptor_type, "
      "f.descriptor_cols, f.descriptors FROM nodes AS n LEFT JOIN features AS f "
      "ON f.node_id = n.id WHERE n.id = ?1");
  const StatementReset reset(query);
  query.bindInteger(1, id);
  if (!query.step()) return std::nullopt;
  NodeRecord record;
  record.id = id;
  record.map_id = static_cast<MapId>(query.integer(0));
  record.weight = static_cast<int>(query.integer(1));
  record.stamp = query.real(2);
  record.frame_id = query.integer(3);
  record.label = query.text(4);
  record.bad = query.integer(6) != 0;
  record.location = static_cast<MemoryLocation>(query.integer(7));
  record.wm_order = query.integer(8);
  try {
    if (!query.isNull(5)) record.odometry_pose = codec::decodeTransform(query.blob(5));
    record.words = codec::decodeWordIds(query.blob(9));
    record.keypoints = codec::decodeKeypoints(query.blob(10));
    record.points = codec::decodePoints3(query.blob(11));
    if (!query.isNull(12)) {
      record.descriptors = codec::decodeDescriptors(query.blob(14), query.text(12),
                                                    static_cast<int>(query.integer(13)));
    }
  } catch (const DataError& error) {
    impl_->corrupted("node " + std::to_string(id), error);
  }
  if (auto error = record.validate()) {
    throw IoError(impl_->path, "database is corrupted: " + *error);
  }
  return record;
}

std::optional<SensorData> SqliteStorage::loadSensorData(NodeId id) const {
  Statement& query = impl_->statement(
      "SELECT frame_id, stamp, image_codec, image, depth_codec, depth, camera_fx, camera_fy, "
      "camera_cx, camera_cy, camera_width, camera_height, camera_T_robot_camera, scan_points, "
      "scan_ranges, scan_angle_min, scan_angle_increment, scan_range_min, scan_range_max, "
      "scan_T_robot_laser, ground_truth FROM sensor_data WHERE node_id = ?1");
  const StatementReset reset(query);
  query.bindInteger(1, id);
  if (!query.step()) return std::nullopt;
  SensorData data;
  data.id = query.integer(0);
  data.stamp = query.real(1);
  try {
    if (!query.isNull(2)) data.image = codec::decodeImage(query.blob(3), query.text(2));
    if (!query.isNull(4)) data.depth = codec::decodeDepth(query.blob(5), query.text(4));
    if (!query.isNull(6)) {
      CameraModel camera;
      camera.fx = query.real(6);
      camera.fy = query.real(7);
      camera.cx = query.real(8);
      camera.cy = query.real(9);
      camera.image_size =
          cv::Size(static_cast<int>(query.integer(10)), static_cast<int>(query.integer(11)));
      camera.T_robot_camera = codec::decodeTransform(query.blob(12));
      data.camera = camera;
    }
    data.scan.points = codec::decodePoints2(query.blob(13));
    data.scan.ranges = codec::decodeFloats(query.blob(14));
    data.scan.angle_min = static_cast<float>(query.real(15));
    data.scan.angle_increment = static_cast<float>(query.real(16));
    data.scan.range_min = static_cast<float>(query.real(17));
    data.scan.range_max = static_cast<float>(query.real(18));
    data.scan.T_robot_laser = codec::decodeTransform(query.blob(19));
    if (!query.isNull(20)) data.ground_truth = codec::decodeTransform(query.blob(20));
  } catch (const DataError& error) {
    impl_->corrupted("sensor data of node " + std::to_string(id), error);
  }
  return data;
}

std::vector<Link> SqliteStorage::loadLinks(NodeId id) const {
  Statement& query = impl_->statement(
      "SELECT from_id, to_id, kind, transform, information FROM links WHERE from_id = ?1 "
      "UNION ALL SELECT from_id, to_id, kind, transform, information FROM links WHERE to_id = ?1");
  const StatementReset reset(query);
  query.bindInteger(1, id);
  std::vector<Link> links;
  while (query.step()) {
    Link link;
    link.from = query.integer(0);
    link.to = query.integer(1);
    const std::string kind = query.text(2);
    const std::optional<LinkKind> parsed = linkKindFromString(kind);
    if (!parsed) {
      throw IoError(impl_->path, "database is corrupted: link " + std::to_string(link.from) +
                                     " -> " + std::to_string(link.to) + " of unknown kind \"" +
                                     kind + "\"");
    }
    link.kind = *parsed;
    try {
      link.transform = codec::decodeTransform(query.blob(3));
      link.information = codec::decodeMatrix6(query.blob(4));
    } catch (const DataError& error) {
      impl_->corrupted("link " + std::to_string(link.from) + " -> " + std::to_string(link.to),
                       error);
    }
    // Stored as written; seen from the other end it is the inverse constraint.
    links.push_back(link.from == id ? link : link.inverse());
  }
  std::sort(links.begin(), links.end(), [](const Link& a, const Link& b) { return a.to < b.to; });
  return links;
}

std::vector<WordRecord> SqliteStorage::loadWords(const std::vector<WordId>& ids) const {
  Statement& query = impl_->statement(
      "SELECT descriptor_type, descriptor_cols, descriptor FROM words WHERE id = ?1");
  std::vector<WordRecord> words;
  words.reserve(ids.size());
  for (WordId id : ids) {
    const StatementReset reset(query);
    query.bindInteger(1, id);
    if (!query.step()) continue;
    try {
      words.push_back({id, codec::decodeDescriptors(query.blob(2), query.text(0),
                                                    static_cast<int>(query.integer(1)))});
    } catch (const DataError& error) {
      impl_->corrupted("word " + std::to_string(id), error);
    }
    if (words.back().descriptor.rows != 1) {
      throw IoError(impl_->path, "database is corrupted: word " + std::to_string(id) + " has " +
                                     std::to_string(words.back().descriptor.rows) +
                                     " descriptor rows");
    }
  }
  return words;
}

std::vector<NodeId> SqliteStorage::nodesIn(MemoryLocation location) const {
  Statement& query =
      impl_->statement(location == MemoryLocation::kWorking
                           ? "SELECT id FROM nodes WHERE location = ?1 ORDER BY wm_order, id"
                           : "SELECT id FROM nodes WHERE location = ?1 ORDER BY id");
  const StatementReset reset(query);
  query.bindInteger(1, static_cast<int>(location));
  std::vector<NodeId> ids;
  while (query.step()) ids.push_back(query.integer(0));
  return ids;
}

std::int64_t SqliteStorage::nodeCount() const {
  return impl_->options.read_only ? impl_->count("nodes") : impl_->node_count;
}

std::int64_t SqliteStorage::wordCount() const {
  return impl_->options.read_only ? impl_->count("words") : impl_->word_count;
}

NodeId SqliteStorage::maxNodeId() const {
  Statement& query = impl_->statement("SELECT max(id) FROM nodes");
  const StatementReset reset(query);
  return query.step() ? query.integer(0) : kInvalidNodeId;  // max() of no row is NULL: 0
}

WordId SqliteStorage::maxWordId() const {
  Statement& query = impl_->statement("SELECT max(id) FROM words");
  const StatementReset reset(query);
  return query.step() ? query.integer(0) : 0;
}

std::vector<SessionRecord> SqliteStorage::sessions() const {
  Statement& query = impl_->statement("SELECT map_id, started_at FROM sessions ORDER BY map_id");
  const StatementReset reset(query);
  std::vector<SessionRecord> sessions;
  while (query.step()) sessions.push_back({static_cast<MapId>(query.integer(0)), query.real(1)});
  return sessions;
}

std::vector<FrameStatistics> SqliteStorage::statistics() const {
  Statement& query = impl_->statement(sqlite::selectStatisticsSql());
  const StatementReset reset(query);
  std::vector<FrameStatistics> rows;
  while (query.step()) rows.push_back(sqlite::readStatistics(query));
  return rows;
}

std::optional<ResumeState> SqliteStorage::resumeState() const {
  // One statement, so one snapshot even while another connection replaces the state.
  Statement& query = impl_->statement(
      "SELECT s.last_loop_closure_id, s.previous_hypothesis_value, p.node_id, p.probability "
      "FROM resume_state AS s LEFT JOIN resume_posterior AS p WHERE s.id = 1");
  const StatementReset reset(query);
  if (!query.step()) return std::nullopt;
  ResumeState state;
  state.last_loop_closure_id = query.integer(0);
  state.previous_hypothesis_value = query.real(1);
  do {
    if (!query.isNull(2)) state.posterior[query.integer(2)] = query.real(3);
  } while (query.step());
  return state;
}

bool SqliteStorage::readOnly() const {
  return impl_->options.read_only;
}

std::string SqliteStorage::describe() const {
  return impl_->path;
}

}  // namespace engram::storage
