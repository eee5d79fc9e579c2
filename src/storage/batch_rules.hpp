// The rules of Storage::write (engram/storage/storage.hpp), written once for every backend.
// A backend answers a few questions about what it has stored (StoredContent) and calls the
// checks before it changes anything, so that a refused batch leaves it as it was and every
// backend refuses the same batches. Private to src/storage; the tests include it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "engram/core/ids.hpp"
#include "engram/core/link.hpp"
#include "engram/storage/storage.hpp"

namespace engram::storage {

/// What the batch rules ask a backend about its stored content (not about the batch).
class StoredContent {
 public:
  virtual ~StoredContent() = default;

  virtual bool hasNode(NodeId id) const = 0;
  virtual bool hasWord(WordId id) const = 0;
  virtual bool hasSession(MapId map_id) const = 0;
  /// The kind of the link stored between `a` and `b` in either orientation, std::nullopt when
  /// the pair has none.
  virtual std::optional<LinkKind> storedLinkKind(NodeId a, NodeId b) const = 0;
  /// The number of words (features) of the stored node `id`. Precondition: hasNode(id).
  virtual std::size_t storedWordCount(NodeId id) const = 0;
  virtual bool hasStatistics(std::int64_t frame_index) const = 0;
};

/// The rules a batch obeys on its own: well-formed new nodes (NodeRecord::validate, sensor
/// images of a type every backend keeps), words with one descriptor row of a known type, no
/// link of a node with itself, known memory locations in state updates. Throws LogicError
/// "<backend>::write: ..." naming the node, word or link. Needs no stored content, so a
/// backend may run it before it encodes the batch.
void checkBatchContents(const FrameBatch& batch, const std::string& backend);

/// The rules against the stored content: new nodes, words, sessions and statistics do not
/// exist yet (nor twice in the batch); removed links are stored loop closures; updated nodes
/// and both ends of new links exist (stored or new in the batch); a pair of nodes has at most
/// one link (a pair whose link the batch removes may be linked again); a word update has one
/// word per feature of its node. Throws LogicError "<backend>::write: ...".
void checkBatchAgainst(const FrameBatch& batch, const StoredContent& stored,
                       const std::string& backend);

/// Both checks, contents first.
void checkBatch(const FrameBatch& batch, const StoredContent& stored, const std::string& backend);

}  // namespace engram::storage
