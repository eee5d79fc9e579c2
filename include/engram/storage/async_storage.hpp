// AsyncStorage: writes of another storage moved to a background thread (notes section 7).
#pragma once

#include <memory>

#include "engram/export.hpp"
#include "engram/storage/storage.hpp"

namespace engram::storage {

/// Decorates a storage: write() deep-copies the batch (images, depth and descriptors too, so
/// the caller may reuse its buffers at once), queues it and returns; one background thread
/// applies the batches in order. Every load first waits for the queue to drain (flush()), so
/// reads always see every write issued before them; loads and background writes never run
/// on the backend at the same time, so it need not be thread-safe.
///
/// Failures: the exception of a write that fails in the background (its own type, e.g.
/// LogicError for a refused batch, IoError from SQLite) is rethrown once, by the next call
/// (write, flush or load). The batches queued behind the failed one are dropped, and so is
/// the batch of a write() that rethrows; later writes are applied again. A write() on a
/// read-only backend throws LogicError at once.
///
/// The destructor drains the queue and joins the thread; it never throws (a failure nobody
/// was told of is logged at LogLevel::kError). Calls must come from one thread at a time.
class ENGRAM_EXPORT AsyncStorage final : public Storage {
 public:
  /// Precondition: `backend` is not null (checked).
  explicit AsyncStorage(std::unique_ptr<Storage> backend);
  ~AsyncStorage() override;
  AsyncStorage(const AsyncStorage&) = delete;
  AsyncStorage& operator=(const AsyncStorage&) = delete;

  void write(const FrameBatch& batch) override;
  void flush() override;
  std::optional<NodeRecord> loadNode(NodeId id) const override;
  std::optional<SensorData> loadSensorData(NodeId id) const override;
  std::vector<Link> loadLinks(NodeId id) const override;
  std::vector<WordRecord> loadWords(const std::vector<WordId>& ids) const override;
  std::vector<NodeId> nodesIn(MemoryLocation location) const override;
  std::int64_t nodeCount() const override;
  std::int64_t wordCount() const override;
  NodeId maxNodeId() const override;
  WordId maxWordId() const override;
  std::vector<SessionRecord> sessions() const override;
  std::vector<FrameStatistics> statistics() const override;
  std::optional<ResumeState> resumeState() const override;
  bool readOnly() const override;
  std::string describe() const override;

  /// The wrapped storage. Call flush() first to see every write, and do not write() while
  /// using it: the background thread may be writing to it.
  const Storage& backend() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::storage
