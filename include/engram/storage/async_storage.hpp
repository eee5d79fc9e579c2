// AsyncStorage: writes of another storage moved to a background thread (notes section 7).
#pragma once

#include <memory>

#include "engram/export.hpp"
#include "engram/storage/storage.hpp"

namespace engram::storage {

/// Decorates a storage: write() queues the batch and returns; one background thread applies
/// the batches in order. Every load first waits for the queue to drain (flush()), so reads
/// always see every write issued before them. A write that fails in the background is
/// rethrown by the next call (write, flush or load); batches after it are not applied.
/// The destructor drains the queue. Calls must come from one thread at a time.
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

  /// The wrapped storage. Call flush() first to see every write.
  const Storage& backend() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::storage
