// The rules of Storage::write, written once (src/storage/batch_rules.hpp): the same refusals,
// with the same message after the backend's name (ENGRAM_CHECK puts the place of the check
// before it), from every backend and from a backend that is nothing but the StoredContent
// queries (what a new backend implements). The refusals storage_backend_test.cpp already
// makes of every backend are not repeated here.
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "batch_rules.hpp"
#include "engram/core/errors.hpp"
#include "engram/storage/async_storage.hpp"
#include "engram/storage/sqlite_storage.hpp"
#include "engram/storage/storage.hpp"
#include "test_data.hpp"

namespace engram::storage {
namespace {

// ---- Backends ------------------------------------------------------------------------------

struct InMemoryBackend {
  static constexpr const char* kName = "InMemory";
  static constexpr const char* kPrefix = "InMemoryStorage::write: ";
  static std::unique_ptr<Storage> open(const std::string& /*path*/) {
    return std::make_unique<InMemoryStorage>();
  }
};

struct SqliteBackend {
  static constexpr const char* kName = "Sqlite";
  static constexpr const char* kPrefix = "SqliteStorage::write: ";
  static std::unique_ptr<Storage> open(const std::string& path) {
    return std::make_unique<SqliteStorage>(path);
  }
};

struct AsyncSqliteBackend {
  static constexpr const char* kName = "AsyncSqlite";
  static constexpr const char* kPrefix = "SqliteStorage::write: ";  // the backend refuses
  static std::unique_ptr<Storage> open(const std::string& path) {
    return std::make_unique<AsyncStorage>(std::make_unique<SqliteStorage>(path));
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

NodeRecord makeRecord(NodeId id, int words) {
  NodeRecord record;
  record.id = id;
  for (int i = 0; i < words; ++i) {
    record.words.push_back(id * 10 + i);
    record.keypoints.emplace_back(1.0F + static_cast<float>(i), 2.0F, 3.0F);
  }
  return record;
}

FrameBatch::NewNode newNode(NodeRecord record, std::optional<SensorData> data = std::nullopt) {
  return {std::move(record), std::move(data)};
}

WordRecord makeWord(WordId id) {
  return {id, cv::Mat(1, 32, CV_8UC1, cv::Scalar(static_cast<double>(id % 256)))};
}

Link makeLink(NodeId from, NodeId to, LinkKind kind) {
  Link link;
  link.from = from;
  link.to = to;
  link.kind = kind;
  return link;
}

SensorData greyImage() {
  SensorData data;
  data.image = cv::Mat(8, 8, CV_8UC1, cv::Scalar(3));
  return data;
}

// Stored by every fixture: nodes 1 (3 words), 2 and 3 (2 words), 1 - 2 neighbours, 3 -> 1 a
// global loop closure, 3 - 2 merged, word 11, session 0, statistics of frame 1.
FrameBatch storedBase() {
  FrameBatch base;
  base.new_session = SessionRecord{0, 1.0};
  base.new_nodes = {newNode(makeRecord(1, 3)), newNode(makeRecord(2, 2)),
                    newNode(makeRecord(3, 2))};
  base.new_words = {makeWord(11)};
  base.new_links = {makeLink(1, 2, LinkKind::kNeighbor),
                    makeLink(3, 1, LinkKind::kGlobalLoopClosure),
                    makeLink(3, 2, LinkKind::kMerged)};
  base.statistics = FrameStatistics{};
  base.statistics->frame_index = 1;
  return base;
}

struct Refusal {
  std::string name;
  std::function<void(FrameBatch&)> spoil;  // applied to an empty batch
  std::string message;                     // after "<backend>::write: "
};

// Rules storage_backend_test.cpp does not refuse, each with the message every backend gives.
std::vector<Refusal> refusals() {
  return {
      {"link from an unknown node",
       [](FrameBatch& b) { b.new_links.push_back(makeLink(9, 1, LinkKind::kNeighbor)); },
       "link 9 -> 1 to an unknown node"},
      {"the same loop closure removed twice",
       [](FrameBatch& b) {
         b.removed_links = {{1, 3}, {3, 1}};
       },
       "removed link 3 -> 1 is not a stored loop closure"},
      {"removal of a merged link",
       [](FrameBatch& b) {
         b.removed_links = {{2, 3}};
       },
       "removed link 2 -> 3 is not a stored loop closure"},
      {"a removed loop closure linked twice again",
       [](FrameBatch& b) {
         b.removed_links = {{1, 3}};
         b.new_links = {makeLink(1, 3, LinkKind::kProximityLoopClosure),
                        makeLink(3, 1, LinkKind::kGlobalLoopClosure)};
       },
       "nodes 3 and 1 are already linked"},
      {"word with id 0", [](FrameBatch& b) { b.new_words.push_back(makeWord(0)); },
       "word 0 needs an id > 0 and one descriptor row"},
      {"word with a 1 x 0 descriptor",
       [](FrameBatch& b) {
         b.new_words.push_back({12, cv::Mat(1, 0, CV_8UC1)});
       },
       "word 12 needs an id > 0 and one descriptor row"},
      {"new node in an unknown memory location",
       [](FrameBatch& b) {
         NodeRecord record = makeRecord(4, 1);
         record.location = static_cast<MemoryLocation>(7);
         b.new_nodes.push_back(newNode(record));
       },
       "node 4: unknown memory location 7"},
      {"new node with a four-channel image",
       [](FrameBatch& b) {
         SensorData data = greyImage();
         data.image = cv::Mat(8, 8, CV_8UC4, cv::Scalar(1, 2, 3, 4));
         b.new_nodes.push_back(newNode(makeRecord(4, 1), data));
       },
       "node 4: image type CV_8UC4, violated: CV_8UC1 or CV_8UC3"},
      {"new node with an 8-bit depth image",
       [](FrameBatch& b) {
         SensorData data = greyImage();
         data.depth = cv::Mat(8, 8, CV_8UC1, cv::Scalar(9));
         b.new_nodes.push_back(newNode(makeRecord(4, 1), data));
       },
       "node 4: depth type CV_8UC1, violated: CV_16UC1 or CV_32FC1"},
      {"word update of a node new in the batch, of the wrong length",
       [](FrameBatch& b) {
         b.new_nodes.push_back(newNode(makeRecord(4, 2)));
         b.word_updates.push_back({4, {1, 2, 3}});
       },
       "3 words for node 4 which has 2"},
      {"statistics of a stored frame",
       [](FrameBatch& b) {
         b.statistics = FrameStatistics{};
         b.statistics->frame_index = 1;
       },
       "statistics of frame 1 already exist"},
  };
}

// ---- Every backend -------------------------------------------------------------------------

template <typename Backend>
class BatchRulesTest : public ::testing::Test {
 protected:
  BatchRulesTest() : storage_(Backend::open(folder_.file("map.db"))) { write(storedBase()); }

  Storage& storage() { return *storage_; }
  void write(const FrameBatch& batch) {
    storage_->write(batch);
    storage_->flush();  // a background refusal surfaces here
  }

 private:
  engram::testing::TemporaryDirectory folder_;
  std::unique_ptr<Storage> storage_;
};

using Backends = ::testing::Types<InMemoryBackend, SqliteBackend, AsyncSqliteBackend>;
TYPED_TEST_SUITE(BatchRulesTest, Backends, BackendNames);

TYPED_TEST(BatchRulesTest, RefusesWithTheSameMessageNamingTheBackend) {
  for (const Refusal& refusal : refusals()) {
    FrameBatch batch;
    refusal.spoil(batch);
    try {
      this->write(batch);
      ADD_FAILURE() << refusal.name << ": accepted";
    } catch (const LogicError& error) {
      const std::string expected = TypeParam::kPrefix + refusal.message;
      EXPECT_NE(std::string(error.what()).find(expected), std::string::npos)
          << refusal.name << ": " << error.what();
    }
    EXPECT_EQ(this->storage().nodeCount(), 3) << refusal.name;
    EXPECT_EQ(this->storage().loadLinks(3).size(), 2U) << refusal.name;
    EXPECT_EQ(this->storage().wordCount(), 1) << refusal.name;
  }
}

TYPED_TEST(BatchRulesTest, AcceptsWhatTheRulesAllow) {
  FrameBatch batch;
  batch.removed_links = {{1, 3}};  // a loop closure, given in the other orientation
  batch.new_links = {makeLink(1, 3, LinkKind::kProximityLoopClosure)};  // its pair linked again
  batch.new_nodes = {newNode(makeRecord(4, 2), greyImage())};
  batch.word_updates = {{4, {5, 5}}, {1, {7, 7, 7}}};  // a new node and a stored one
  batch.node_updates = {{4, 2, MemoryLocation::kWorking, 1}};
  this->write(batch);
  const std::vector<Link> links = this->storage().loadLinks(3);
  ASSERT_EQ(links.size(), 2U);
  EXPECT_EQ(links[0].kind, LinkKind::kProximityLoopClosure);
  EXPECT_EQ(this->storage().loadNode(1)->words, (std::vector<WordId>{7, 7, 7}));
  EXPECT_EQ(this->storage().loadNode(4)->words, (std::vector<WordId>{5, 5}));
}

// ---- A backend made of the queries alone ---------------------------------------------------

// What a new backend answers; the rules need nothing else.
struct FakeContent final : StoredContent {
  std::set<NodeId> nodes;
  std::map<NodeId, std::size_t> word_counts;
  std::set<WordId> words;
  std::set<MapId> sessions;
  std::map<std::pair<NodeId, NodeId>, LinkKind> links;
  std::set<std::int64_t> frames;

  bool hasNode(NodeId id) const override { return nodes.count(id) > 0; }
  bool hasWord(WordId id) const override { return words.count(id) > 0; }
  bool hasSession(MapId map_id) const override { return sessions.count(map_id) > 0; }
  std::optional<LinkKind> storedLinkKind(NodeId a, NodeId b) const override {
    const auto found = links.find(std::minmax(a, b));
    if (found == links.end()) return std::nullopt;
    return found->second;
  }
  std::size_t storedWordCount(NodeId id) const override { return word_counts.at(id); }
  bool hasStatistics(std::int64_t frame_index) const override {
    return frames.count(frame_index) > 0;
  }
};

// storedBase(), as the queries see it.
FakeContent fakeBase() {
  FakeContent content;
  content.nodes = {1, 2, 3};
  content.word_counts = {{1, 3}, {2, 2}, {3, 2}};
  content.words = {11};
  content.sessions = {0};
  content.links = {{{1, 2}, LinkKind::kNeighbor},
                   {{1, 3}, LinkKind::kGlobalLoopClosure},
                   {{2, 3}, LinkKind::kMerged}};
  content.frames = {1};
  return content;
}

TEST(BatchRules, ANewBackendGetsTheSameRefusalsFromItsQueries) {
  const FakeContent content = fakeBase();
  for (const Refusal& refusal : refusals()) {
    FrameBatch batch;
    refusal.spoil(batch);
    try {
      checkBatch(batch, content, "ServerStorage");
      ADD_FAILURE() << refusal.name << ": accepted";
    } catch (const LogicError& error) {
      const std::string expected = "ServerStorage::write: " + refusal.message;
      EXPECT_NE(std::string(error.what()).find(expected), std::string::npos)
          << refusal.name << ": " << error.what();
    }
  }
}

TEST(BatchRules, ContentsAreCheckedWithoutAskingTheStore) {
  FrameBatch batch;
  batch.new_words.push_back({5, cv::Mat(1, 8, CV_16UC1)});
  EXPECT_THROW(checkBatchContents(batch, "ServerStorage"), LogicError);
  FrameBatch stored_rules_only;  // a rule against the store: not a contents rule
  stored_rules_only.new_nodes.push_back(newNode(makeRecord(1, 1)));
  EXPECT_NO_THROW(checkBatchContents(stored_rules_only, "ServerStorage"));
  EXPECT_THROW(checkBatchAgainst(stored_rules_only, fakeBase(), "ServerStorage"), LogicError);
}

}  // namespace
}  // namespace engram::storage
