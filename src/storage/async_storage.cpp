#include "engram/storage/async_storage.hpp"

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/log.hpp"

namespace engram::storage {
namespace {

// A copy that shares no pixel or descriptor buffer with the caller's batch: OpenCV reuses an
// output matrix's buffer when size and type match, so a caller's next frame could otherwise
// overwrite data the worker has not written yet.
FrameBatch deepCopy(const FrameBatch& batch) {
  FrameBatch copy = batch;
  for (WordRecord& word : copy.new_words) word.descriptor = word.descriptor.clone();
  for (FrameBatch::NewNode& node : copy.new_nodes) {
    node.record.descriptors = node.record.descriptors.clone();
    if (node.sensor_data) {
      node.sensor_data->image = node.sensor_data->image.clone();
      node.sensor_data->depth = node.sensor_data->depth.clone();
    }
  }
  return copy;
}

}  // namespace

// Thread-safety: `queue`, `busy`, `stopping` and `failure` are guarded by `mutex`; the
// backend is used under `backend_mutex` only (by the worker in write, by the caller's thread
// in loads), so the backend itself need not be thread-safe.
struct AsyncStorage::Impl {
  std::unique_ptr<Storage> backend;
  bool read_only = false;   // constant after construction
  std::string description;  // constant after construction

  std::mutex backend_mutex;
  std::mutex mutex;
  std::condition_variable work_available;  // the worker waits: queue not empty or stopping
  std::condition_variable idle;            // flush() waits: queue empty and not busy
  std::deque<FrameBatch> queue;            // guarded by mutex
  bool busy = false;                       // guarded by mutex: the worker is writing a batch
  bool stopping = false;                   // guarded by mutex
  std::exception_ptr failure;              // guarded by mutex: first unreported failure
  std::thread worker;

  void run();
  void flush();
  void rethrowFailure(std::unique_lock<std::mutex>& lock);

  // A load: drains the queue (rethrowing a failure), then reads under the backend lock.
  template <typename Read>
  auto load(const Read& read) {
    flush();
    const std::lock_guard<std::mutex> backend_lock(backend_mutex);
    return read(static_cast<const Storage&>(*backend));
  }
};

void AsyncStorage::Impl::run() {
  std::unique_lock<std::mutex> lock(mutex);
  for (;;) {
    work_available.wait(lock, [&] { return !queue.empty() || stopping; });
    if (queue.empty()) return;  // stopping, and everything written
    FrameBatch batch = std::move(queue.front());
    queue.pop_front();
    busy = true;
    lock.unlock();
    std::exception_ptr error;
    try {
      const std::lock_guard<std::mutex> backend_lock(backend_mutex);
      backend->write(batch);
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    busy = false;
    if (error) {
      // The batches queued behind a failed one were issued before the caller could know of
      // the failure: they are dropped, so that none is applied on top of a missing one.
      if (!failure) failure = error;
      queue.clear();
    }
    if (queue.empty()) idle.notify_all();
  }
}

void AsyncStorage::Impl::rethrowFailure(std::unique_lock<std::mutex>& lock) {
  if (!failure) return;
  std::exception_ptr error = std::exchange(failure, nullptr);
  lock.unlock();
  std::rethrow_exception(error);
}

void AsyncStorage::Impl::flush() {
  std::unique_lock<std::mutex> lock(mutex);
  idle.wait(lock, [&] { return queue.empty() && !busy; });
  rethrowFailure(lock);
}

AsyncStorage::AsyncStorage(std::unique_ptr<Storage> backend) : impl_(std::make_unique<Impl>()) {
  ENGRAM_CHECK(backend != nullptr, "AsyncStorage: the backend is null");
  impl_->read_only = backend->readOnly();
  impl_->description = backend->describe();
  impl_->backend = std::move(backend);
  impl_->worker = std::thread([impl = impl_.get()] { impl->run(); });
}

AsyncStorage::~AsyncStorage() {
  {
    const std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->work_available.notify_one();
  impl_->worker.join();
  // No caller is left to rethrow to; the destructor must not throw.
  if (impl_->failure) {
    try {
      std::rethrow_exception(impl_->failure);
    } catch (const std::exception& error) {
      log(LogLevel::kError,
          impl_->description + ": a background write failed and was not reported: " + error.what());
    } catch (...) {
      log(LogLevel::kError,
          impl_->description + ": a background write failed and was not reported");
    }
  }
}

void AsyncStorage::write(const FrameBatch& batch) {
  // Refused at once rather than in the background: nothing could ever be written.
  ENGRAM_CHECK(!impl_->read_only, "AsyncStorage::write: ", impl_->description, " is read-only");
  FrameBatch copy = deepCopy(batch);  // outside the lock: the worker keeps writing meanwhile
  {
    std::unique_lock<std::mutex> lock(impl_->mutex);
    impl_->rethrowFailure(lock);  // this batch comes after the failure: not applied
    impl_->queue.push_back(std::move(copy));
  }
  impl_->work_available.notify_one();
}

void AsyncStorage::flush() {
  impl_->flush();
}

std::optional<NodeRecord> AsyncStorage::loadNode(NodeId id) const {
  return impl_->load([&](const Storage& backend) { return backend.loadNode(id); });
}

std::optional<SensorData> AsyncStorage::loadSensorData(NodeId id) const {
  return impl_->load([&](const Storage& backend) { return backend.loadSensorData(id); });
}

std::vector<Link> AsyncStorage::loadLinks(NodeId id) const {
  return impl_->load([&](const Storage& backend) { return backend.loadLinks(id); });
}

std::vector<WordRecord> AsyncStorage::loadWords(const std::vector<WordId>& ids) const {
  return impl_->load([&](const Storage& backend) { return backend.loadWords(ids); });
}

std::vector<NodeId> AsyncStorage::nodesIn(MemoryLocation location) const {
  return impl_->load([&](const Storage& backend) { return backend.nodesIn(location); });
}

std::int64_t AsyncStorage::nodeCount() const {
  return impl_->load([](const Storage& backend) { return backend.nodeCount(); });
}

std::int64_t AsyncStorage::wordCount() const {
  return impl_->load([](const Storage& backend) { return backend.wordCount(); });
}

NodeId AsyncStorage::maxNodeId() const {
  return impl_->load([](const Storage& backend) { return backend.maxNodeId(); });
}

WordId AsyncStorage::maxWordId() const {
  return impl_->load([](const Storage& backend) { return backend.maxWordId(); });
}

std::vector<SessionRecord> AsyncStorage::sessions() const {
  return impl_->load([](const Storage& backend) { return backend.sessions(); });
}

std::vector<FrameStatistics> AsyncStorage::statistics() const {
  return impl_->load([](const Storage& backend) { return backend.statistics(); });
}

std::optional<ResumeState> AsyncStorage::resumeState() const {
  return impl_->load([](const Storage& backend) { return backend.resumeState(); });
}

bool AsyncStorage::readOnly() const {
  return impl_->read_only;
}

std::string AsyncStorage::describe() const {
  return impl_->description;
}

const Storage& AsyncStorage::backend() const {
  return *impl_->backend;
}

}  // namespace engram::storage
