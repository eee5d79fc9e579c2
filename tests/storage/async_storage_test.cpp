// Tests of AsyncStorage (engram/storage/async_storage.hpp) over a fake backend that records
// what it applies and can be held, slowed down or made to fail: order, visibility of writes
// to loads, deep copies, failure propagation, and the draining destructor.
#include "engram/storage/async_storage.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "engram/core/errors.hpp"
#include "engram/core/log.hpp"

namespace engram::storage {
namespace {

// What the fake backend did, shared with the test so that it outlives the AsyncStorage.
struct Journal {
  std::mutex mutex;
  std::condition_variable changed;
  std::vector<NodeId> applied;         // guarded by mutex: the first new node of each applied batch
  int attempts = 0;                    // guarded by mutex: write() calls, failed ones included
  bool gate_open = true;               // guarded by mutex: write() waits while false
  std::set<NodeId> fail_on;            // guarded by mutex: batches (by first new node) that throw
  std::chrono::milliseconds delay{0};  // set before the storage is made
  std::atomic<int> writing{0};
  std::atomic<bool> load_during_write{false};

  void setGate(bool open) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      gate_open = open;
    }
    changed.notify_all();
  }
  void failOn(std::set<NodeId> ids) {
    const std::lock_guard<std::mutex> lock(mutex);
    fail_on = std::move(ids);
  }
  int attemptsSoFar() {
    const std::lock_guard<std::mutex> lock(mutex);
    return attempts;
  }
  std::vector<NodeId> appliedSoFar() {
    const std::lock_guard<std::mutex> lock(mutex);
    return applied;
  }
  // Waits (bounded) until `count` write() calls have finished.
  bool waitForAttempts(int count) {
    std::unique_lock<std::mutex> lock(mutex);
    return changed.wait_for(lock, std::chrono::seconds(10), [&] { return attempts >= count; });
  }
};

// An InMemoryStorage that records its writes in a Journal, and checks that no load runs
// while a write does (AsyncStorage serialises them).
class RecordingStorage final : public Storage {
 public:
  explicit RecordingStorage(std::shared_ptr<Journal> journal, bool read_only = false)
      : journal_(std::move(journal)), read_only_(read_only) {}

  void write(const FrameBatch& batch) override {
    ++journal_->writing;
    const NodeId id = batch.new_nodes.empty() ? kInvalidNodeId : batch.new_nodes[0].record.id;
    bool fail = false;
    {
      std::unique_lock<std::mutex> lock(journal_->mutex);
      journal_->changed.wait(lock, [&] { return journal_->gate_open; });
      fail = journal_->fail_on.count(id) > 0;
    }
    std::this_thread::sleep_for(journal_->delay);
    if (!fail) inner_.write(batch);
    {
      const std::lock_guard<std::mutex> lock(journal_->mutex);
      ++journal_->attempts;
      if (!fail) journal_->applied.push_back(id);
    }
    --journal_->writing;
    journal_->changed.notify_all();
    if (fail) throw IoError("fake.db", "disk full at node " + std::to_string(id));
  }

  std::optional<NodeRecord> loadNode(NodeId id) const override { return guard().loadNode(id); }
  std::optional<SensorData> loadSensorData(NodeId id) const override {
    return guard().loadSensorData(id);
  }
  std::vector<Link> loadLinks(NodeId id) const override { return guard().loadLinks(id); }
  std::vector<WordRecord> loadWords(const std::vector<WordId>& ids) const override {
    return guard().loadWords(ids);
  }
  std::vector<NodeId> nodesIn(MemoryLocation location) const override {
    return guard().nodesIn(location);
  }
  std::int64_t nodeCount() const override { return guard().nodeCount(); }
  std::int64_t wordCount() const override { return guard().wordCount(); }
  NodeId maxNodeId() const override { return guard().maxNodeId(); }
  WordId maxWordId() const override { return guard().maxWordId(); }
  std::vector<SessionRecord> sessions() const override { return guard().sessions(); }
  std::vector<FrameStatistics> statistics() const override { return guard().statistics(); }
  std::optional<ResumeState> resumeState() const override { return guard().resumeState(); }
  bool readOnly() const override { return read_only_; }
  std::string describe() const override { return "fake.db"; }

 private:
  const InMemoryStorage& guard() const {
    if (journal_->writing.load() != 0) journal_->load_during_write = true;
    return inner_;
  }

  std::shared_ptr<Journal> journal_;
  bool read_only_;
  InMemoryStorage inner_;
};

FrameBatch nodeBatch(NodeId id) {
  FrameBatch batch;
  NodeRecord record;
  record.id = id;
  record.words = {id * 10};
  record.keypoints = {cv::KeyPoint(1.0F, 2.0F, 3.0F)};
  record.descriptors = cv::Mat(1, 32, CV_8UC1, cv::Scalar(static_cast<double>(id % 256)));
  SensorData data;
  data.id = id;
  data.image = cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 20, 30));
  data.depth = cv::Mat(8, 8, CV_16UC1, cv::Scalar(1234));
  batch.new_nodes.push_back({record, data});
  batch.new_words.push_back({id * 10, cv::Mat(1, 32, CV_8UC1, cv::Scalar(7))});
  if (id > 1) {
    Link link;
    link.from = id - 1;
    link.to = id;
    batch.new_links.push_back(link);
  }
  return batch;
}

std::vector<NodeId> range(NodeId first, NodeId last) {
  std::vector<NodeId> ids;
  for (NodeId id = first; id <= last; ++id) ids.push_back(id);
  return ids;
}

struct AsyncFixture {
  std::shared_ptr<Journal> journal = std::make_shared<Journal>();
  std::unique_ptr<AsyncStorage> storage;

  explicit AsyncFixture(std::chrono::milliseconds delay = std::chrono::milliseconds(0)) {
    journal->delay = delay;
    storage = std::make_unique<AsyncStorage>(std::make_unique<RecordingStorage>(journal));
  }
};

TEST(AsyncStorage, AppliesBatchesInTheOrderWritten) {
  AsyncFixture fixture(std::chrono::milliseconds(1));
  for (NodeId id = 1; id <= 40; ++id) fixture.storage->write(nodeBatch(id));
  fixture.storage->flush();
  EXPECT_EQ(fixture.journal->appliedSoFar(), range(1, 40));
  EXPECT_EQ(fixture.storage->nodeCount(), 40);
  EXPECT_EQ(fixture.storage->loadLinks(20).size(), 2U);
}

TEST(AsyncStorage, WriteReturnsBeforeTheBatchIsApplied) {
  AsyncFixture fixture;
  fixture.journal->setGate(false);
  fixture.storage->write(nodeBatch(1));  // does not wait for the held backend
  fixture.storage->write(nodeBatch(2));
  EXPECT_TRUE(fixture.journal->appliedSoFar().empty());
  fixture.journal->setGate(true);
  fixture.storage->flush();
  EXPECT_EQ(fixture.journal->appliedSoFar(), range(1, 2));
}

TEST(AsyncStorage, EveryLoadSeesEveryEarlierWrite) {
  AsyncFixture fixture(std::chrono::milliseconds(5));  // slow enough to be caught mid-write
  Storage& storage = *fixture.storage;
  NodeId id = 0;
  const auto write_next = [&] { storage.write(nodeBatch(++id)); };
  write_next();
  EXPECT_TRUE(storage.loadNode(id).has_value());
  write_next();
  EXPECT_TRUE(storage.loadSensorData(id).has_value());
  write_next();
  EXPECT_EQ(storage.loadLinks(id).size(), 1U);
  write_next();
  EXPECT_EQ(storage.loadWords({id * 10}).size(), 1U);
  write_next();
  EXPECT_EQ(storage.nodesIn(MemoryLocation::kShortTerm).size(), 5U);
  write_next();
  EXPECT_EQ(storage.nodeCount(), 6);
  write_next();
  EXPECT_EQ(storage.wordCount(), 7);
  write_next();
  EXPECT_EQ(storage.maxNodeId(), 8);
  write_next();
  EXPECT_EQ(storage.maxWordId(), 90);
  FrameBatch session;
  session.new_session = SessionRecord{3, 1.0};
  storage.write(session);
  EXPECT_EQ(storage.sessions().size(), 1U);
  FrameBatch statistics;
  statistics.statistics = FrameStatistics{};
  storage.write(statistics);
  EXPECT_EQ(storage.statistics().size(), 1U);
  FrameBatch resume;
  resume.resume_state = ResumeState{};
  storage.write(resume);
  EXPECT_TRUE(storage.resumeState().has_value());
  EXPECT_FALSE(fixture.journal->load_during_write.load());
}

TEST(AsyncStorage, QueuedBatchesDoNotShareBuffersWithTheCaller) {
  AsyncFixture fixture;
  fixture.journal->setGate(false);
  FrameBatch batch = nodeBatch(1);
  const cv::Mat image = batch.new_nodes[0].sensor_data->image.clone();
  fixture.storage->write(batch);
  // The caller reuses its buffers for the next frame while the batch is still queued.
  batch.new_nodes[0].sensor_data->image.setTo(cv::Scalar(0, 0, 0));
  batch.new_nodes[0].sensor_data->depth.setTo(cv::Scalar(0));
  batch.new_nodes[0].record.descriptors.setTo(cv::Scalar(0));
  batch.new_words[0].descriptor.setTo(cv::Scalar(0));
  fixture.journal->setGate(true);
  const std::optional<SensorData> data = fixture.storage->loadSensorData(1);
  ASSERT_TRUE(data.has_value());
  EXPECT_EQ(cv::norm(data->image, image, cv::NORM_INF), 0.0);
  EXPECT_EQ(data->depth.at<std::uint16_t>(3, 3), 1234);
  EXPECT_EQ(fixture.storage->loadNode(1)->descriptors.at<std::uint8_t>(0, 0), 1);
  EXPECT_EQ(fixture.storage->loadWords({10})[0].descriptor.at<std::uint8_t>(0, 0), 7);
}

TEST(AsyncStorage, AFailureIsRethrownOnceAndTheBatchesQueuedBehindItAreDropped) {
  AsyncFixture fixture;
  fixture.journal->failOn({3});
  fixture.journal->setGate(false);  // queue all six before the worker starts on them
  for (NodeId id = 1; id <= 6; ++id) fixture.storage->write(nodeBatch(id));
  fixture.journal->setGate(true);
  try {
    fixture.storage->flush();
    ADD_FAILURE() << "the background failure was not rethrown";
  } catch (const IoError& error) {  // the backend's exception, type and message kept
    EXPECT_EQ(error.path(), "fake.db");
    EXPECT_NE(std::string(error.what()).find("disk full at node 3"), std::string::npos);
  }
  EXPECT_EQ(fixture.journal->appliedSoFar(), range(1, 2));
  EXPECT_EQ(fixture.journal->attemptsSoFar(), 3);  // 4, 5 and 6 never reached the backend
  EXPECT_NO_THROW(fixture.storage->flush());       // reported once
  EXPECT_EQ(fixture.storage->nodeCount(), 2);
  fixture.journal->failOn({});
  fixture.storage->write(nodeBatch(3));  // writing goes on after the report
  fixture.storage->flush();
  EXPECT_EQ(fixture.journal->appliedSoFar(), range(1, 3));
}

TEST(AsyncStorage, AFailureIsRethrownByTheNextWriteWhichIsNotApplied) {
  AsyncFixture fixture;
  fixture.journal->failOn({1});
  fixture.journal->setGate(false);
  fixture.storage->write(nodeBatch(1));
  fixture.storage->write(nodeBatch(2));  // queued behind the failing batch
  fixture.journal->setGate(true);
  ASSERT_TRUE(fixture.journal->waitForAttempts(1));
  // The worker records the failure just after the backend returns: a write() issued before
  // that is queued and dropped with the rest, the first one after it rethrows.
  bool rethrown = false;
  for (int attempt = 0; attempt < 1000 && !rethrown; ++attempt) {
    try {
      fixture.storage->write(nodeBatch(3));
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    } catch (const IoError& error) {
      rethrown = true;
      EXPECT_NE(std::string(error.what()).find("disk full at node 1"), std::string::npos);
    }
  }
  EXPECT_TRUE(rethrown);
  EXPECT_NO_THROW(fixture.storage->flush());
  EXPECT_TRUE(fixture.journal->appliedSoFar().empty());
  EXPECT_EQ(fixture.journal->attemptsSoFar(), 1);  // batch 2 and every early 3 were dropped
}

TEST(AsyncStorage, AFailureIsRethrownByTheNextLoad) {
  AsyncFixture fixture(std::chrono::milliseconds(5));
  fixture.journal->failOn({1});
  fixture.storage->write(nodeBatch(1));
  EXPECT_THROW(fixture.storage->loadNode(1), IoError);
  EXPECT_FALSE(fixture.storage->loadNode(1).has_value());
}

TEST(AsyncStorage, TheDestructorDrainsTheQueue) {
  std::shared_ptr<Journal> journal;
  {
    AsyncFixture fixture(std::chrono::milliseconds(2));
    journal = fixture.journal;
    for (NodeId id = 1; id <= 30; ++id) fixture.storage->write(nodeBatch(id));
  }
  EXPECT_EQ(journal->appliedSoFar(), range(1, 30));
}

TEST(AsyncStorage, TheDestructorLogsAnUnreportedFailureInsteadOfThrowing) {
  std::vector<std::string> messages;
  std::mutex messages_mutex;  // the worker does not log, but a sink must be thread-safe
  const LogSink previous = setLogSink([&](LogLevel level, std::string_view message) {
    const std::lock_guard<std::mutex> lock(messages_mutex);
    if (level == LogLevel::kError) messages.emplace_back(message);
  });
  std::shared_ptr<Journal> journal;
  {
    AsyncFixture fixture;
    journal = fixture.journal;
    journal->failOn({2});
    journal->setGate(false);  // all three queued before batch 2 can fail
    for (NodeId id = 1; id <= 3; ++id) fixture.storage->write(nodeBatch(id));
    journal->setGate(true);
  }
  setLogSink(previous);
  EXPECT_EQ(journal->appliedSoFar(), range(1, 1));
  ASSERT_EQ(messages.size(), 1U);
  EXPECT_NE(messages[0].find("fake.db"), std::string::npos) << messages[0];
  EXPECT_NE(messages[0].find("disk full at node 2"), std::string::npos) << messages[0];
}

TEST(AsyncStorage, ReadOnlyBackendsRefuseWritesAtOnce) {
  auto journal = std::make_shared<Journal>();
  AsyncStorage storage(std::make_unique<RecordingStorage>(journal, true));
  EXPECT_TRUE(storage.readOnly());
  EXPECT_EQ(storage.describe(), "fake.db");
  EXPECT_EQ(storage.backend().describe(), "fake.db");
  EXPECT_THROW(storage.write(nodeBatch(1)), LogicError);
  EXPECT_EQ(journal->attemptsSoFar(), 0);
}

TEST(AsyncStorage, RefusesANullBackend) {
  EXPECT_THROW(AsyncStorage(std::unique_ptr<Storage>()), LogicError);
}

TEST(AsyncStorage, InterleavedWritesAndLoadsStaySerialised) {
  AsyncFixture fixture;
  for (NodeId id = 1; id <= 300; ++id) {
    fixture.storage->write(nodeBatch(id));
    if (id % 7 == 0) {
      EXPECT_EQ(fixture.storage->maxNodeId(), id);
    }
    if (id % 11 == 0) fixture.storage->flush();
  }
  fixture.storage->flush();
  EXPECT_EQ(fixture.journal->appliedSoFar(), range(1, 300));
  EXPECT_FALSE(fixture.journal->load_during_write.load());
}

}  // namespace
}  // namespace engram::storage
