// engram::Rtabmap, the library's facade: feed it SensorData frame by frame with process().
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include "engram/core/ids.hpp"
#include "engram/core/sensor_data.hpp"
#include "engram/export.hpp"

namespace engram {

/// Options of the whole system. It composes one options struct per module (memory,
/// dictionary, loop, registration, graph, storage) as the modules land; each module receives
/// only its own struct.
struct ENGRAM_EXPORT RtabmapOptions {
  /// Empty when every sub-struct is valid, else the first violation found.
  std::optional<std::string> validate() const;
};

/// What process() did with one frame.
struct ProcessResult {
  /// Number of frames accepted so far, this one included.
  std::size_t frames_processed = 0;
  /// Id of the accepted loop-closure node, kInvalidNodeId when none.
  NodeId loop_closure_id = kInvalidNodeId;
  /// Wall time of process() for this frame, milliseconds.
  double total_ms = 0.0;
};

/// Online multi-session graph SLAM with appearance-based loop closure detection and STM/WM/LTM
/// memory management (Labbé & Michaud, IROS 2014). Not thread-safe: call process() from one
/// thread at a time.
class ENGRAM_EXPORT Rtabmap {
 public:
  /// Throws InvalidOptionsError when `options.validate()` fails.
  explicit Rtabmap(const RtabmapOptions& options = {});
  ~Rtabmap();
  Rtabmap(const Rtabmap&) = delete;
  Rtabmap& operator=(const Rtabmap&) = delete;
  Rtabmap(Rtabmap&&) noexcept;
  Rtabmap& operator=(Rtabmap&&) noexcept;

  /// Processes one frame. Throws DataError, naming the frame and the field, when
  /// `data.validate()` fails or the frame has no image; nothing of the map changes then.
  ProcessResult process(const SensorData& data);

  /// Frames accepted by process() since construction.
  std::size_t framesProcessed() const;
  const RtabmapOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram
