#include "batch_rules.hpp"

#include <algorithm>
#include <set>
#include <utility>

#include <opencv2/core.hpp>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"

namespace engram::storage {
namespace {

// The descriptor types every backend stores losslessly (SqliteStorage's codec knows no other).
bool storableDescriptorType(int type) {
  return type == CV_8UC1 || type == CV_32FC1;
}

bool knownLocation(MemoryLocation location) {
  const int value = static_cast<int>(location);
  return value >= 0 && value <= 2;
}

// Only loop closures may be retracted: neighbour links are the odometry and merged links the
// trace of rehearsal, which nothing undoes. Named positively so that a kind added later is not
// removable until someone decides it is.
bool removableKind(LinkKind kind) {
  return kind == LinkKind::kGlobalLoopClosure || kind == LinkKind::kProximityLoopClosure;
}

// The pair of nodes, smallest id first: the key of the one link between them.
std::pair<NodeId, NodeId> pairOf(NodeId a, NodeId b) {
  return std::minmax(a, b);
}

const FrameBatch::NewNode* findNewNode(const FrameBatch& batch, NodeId id) {
  for (const FrameBatch::NewNode& node : batch.new_nodes) {
    if (node.record.id == id) return &node;
  }
  return nullptr;
}

// The images of a node's sensor data in the types SensorData::validate() accepts, which are
// also the ones a database encodes: a batch that one backend could keep and another could
// not would make a map's fate depend on where it is stored.
void checkSensorImages(const FrameBatch::NewNode& node, const std::string& prefix) {
  if (!node.sensor_data) return;
  const cv::Mat& image = node.sensor_data->image;
  const cv::Mat& depth = node.sensor_data->depth;
  ENGRAM_CHECK(image.empty() || image.type() == CV_8UC1 || image.type() == CV_8UC3, prefix, "node ",
               node.record.id, ": image type ", cv::typeToString(image.type()),
               ", violated: CV_8UC1 or CV_8UC3");
  ENGRAM_CHECK(depth.empty() || depth.type() == CV_16UC1 || depth.type() == CV_32FC1, prefix,
               "node ", node.record.id, ": depth type ", cv::typeToString(depth.type()),
               ", violated: CV_16UC1 or CV_32FC1");
}

}  // namespace

void checkBatchContents(const FrameBatch& batch, const std::string& backend) {
  const std::string prefix = backend + "::write: ";
  for (const FrameBatch::NewNode& node : batch.new_nodes) {
    if (auto error = node.record.validate()) throw LogicError(prefix + *error);
    checkSensorImages(node, prefix);
  }
  for (const WordRecord& word : batch.new_words) {
    // A 1 x 0 descriptor has one row but nothing to compare: a database keeps it as width 0,
    // which it then cannot read back.
    ENGRAM_CHECK(word.id > 0 && word.descriptor.rows == 1 && word.descriptor.cols > 0, prefix,
                 "word ", word.id, " needs an id > 0 and one descriptor row");
    ENGRAM_CHECK(storableDescriptorType(word.descriptor.type()), prefix, "word ", word.id,
                 ": descriptor must be CV_8UC1 or CV_32FC1");
  }
  for (const Link& link : batch.new_links) {
    ENGRAM_CHECK(link.from != link.to, prefix, "link of node ", link.from, " with itself");
  }
  for (const NodeStateUpdate& update : batch.node_updates) {
    ENGRAM_CHECK(knownLocation(update.location), prefix, "update of node ", update.id,
                 ": unknown memory location ", static_cast<int>(update.location));
  }
}

void checkBatchAgainst(const FrameBatch& batch, const StoredContent& stored,
                       const std::string& backend) {
  const std::string prefix = backend + "::write: ";
  std::set<NodeId> batch_nodes;
  for (const FrameBatch::NewNode& node : batch.new_nodes) {
    const NodeId id = node.record.id;
    ENGRAM_CHECK(batch_nodes.insert(id).second && !stored.hasNode(id), prefix, "node ", id,
                 " already exists");
  }
  std::set<WordId> batch_words;
  for (const WordRecord& word : batch.new_words) {
    ENGRAM_CHECK(batch_words.insert(word.id).second && !stored.hasWord(word.id), prefix, "word ",
                 word.id, " already exists");
  }
  if (batch.new_session) {
    ENGRAM_CHECK(!stored.hasSession(batch.new_session->map_id), prefix, "session ",
                 batch.new_session->map_id, " already exists");
  }
  const auto known = [&](NodeId id) { return batch_nodes.count(id) > 0 || stored.hasNode(id); };
  std::set<std::pair<NodeId, NodeId>> removed;
  for (const auto& [from, to] : batch.removed_links) {
    const std::optional<LinkKind> kind = stored.storedLinkKind(from, to);
    ENGRAM_CHECK(kind && removableKind(*kind) && removed.insert(pairOf(from, to)).second, prefix,
                 "removed link ", from, " -> ", to, " is not a stored loop closure");
  }
  std::set<std::pair<NodeId, NodeId>> batch_links;
  for (const Link& link : batch.new_links) {
    ENGRAM_CHECK(known(link.from) && known(link.to), prefix, "link ", link.from, " -> ", link.to,
                 " to an unknown node");
    const auto pair = pairOf(link.from, link.to);
    const bool free = removed.count(pair) > 0 || !stored.storedLinkKind(link.from, link.to);
    ENGRAM_CHECK(free && batch_links.insert(pair).second, prefix, "nodes ", link.from, " and ",
                 link.to, " are already linked");
  }
  for (const NodeStateUpdate& update : batch.node_updates) {
    ENGRAM_CHECK(known(update.id), prefix, "update of unknown node ", update.id);
  }
  for (const NodeWordsUpdate& update : batch.word_updates) {
    ENGRAM_CHECK(known(update.id), prefix, "words of unknown node ", update.id);
    // A node new in the batch is not stored yet: its count is the batch's.
    const FrameBatch::NewNode* new_node = findNewNode(batch, update.id);
    const std::size_t expected =
        new_node != nullptr ? new_node->record.words.size() : stored.storedWordCount(update.id);
    ENGRAM_CHECK(update.words.size() == expected, prefix, update.words.size(), " words for node ",
                 update.id, " which has ", expected);
  }
  if (batch.statistics) {
    ENGRAM_CHECK(!stored.hasStatistics(batch.statistics->frame_index), prefix,
                 "statistics of frame ", batch.statistics->frame_index, " already exist");
  }
}

void checkBatch(const FrameBatch& batch, const StoredContent& stored, const std::string& backend) {
  checkBatchContents(batch, backend);
  checkBatchAgainst(batch, stored, backend);
}

}  // namespace engram::storage
