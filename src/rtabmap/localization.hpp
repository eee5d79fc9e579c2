// Localization mode: a frame is recognised and placed in an existing map without changing it
// (no node, no word, no link, nothing written). Private to Rtabmap.
#pragma once

#include <map>
#include <optional>
#include <vector>

#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/features/feature_extractor.hpp"
#include "engram/memory/memory.hpp"
#include "engram/storage/storage.hpp"
#include "frame_context.hpp"
#include "place_recognition.hpp"

namespace engram {

/// A frame's visual words looked up in the dictionary without adding any: a descriptor whose
/// nearest word passes the NNDR test takes its id, the others are kInvalidQueryWord (a new
/// word in mapping mode, which would match no node).
struct QueryWords {
  std::vector<dictionary::WordId> words;     ///< Parallel to the frame's keypoints.
  std::map<dictionary::WordId, int> counts;  ///< The valid words' occurrences.
};

constexpr dictionary::WordId kInvalidQueryWord = -1;

QueryWords lookUpWords(const dictionary::VisualDictionary& dictionary,
                       const features::ImageFeatures& features);

/// The state of localization mode: the map's poses, the odometry's correction found by the
/// last recognised place, and the mapping's recognition state to put back afterwards.
class Localizer {
 public:
  bool active() const { return active_; }

  /// Switches the mode on with the poses of the map (the part joined to the newest node of the
  /// global optimisation) and the mapping's recognition state, which stop() gives back.
  void start(std::map<NodeId, Transform> map_poses, RecognitionState mapping);
  RecognitionState stop();
  /// The mapping's recognition state, while active.
  const RecognitionState& mappingState() const { return mapping_; }
  /// The odometry starts again: its correction is unknown until the next recognised place.
  void forgetCorrection() { correction_.reset(); }

  /// The place recognition stages on `context`'s features (extracted already) against the WM
  /// of `memory`, and the robot's pose: from the recognised place when it registers, else from
  /// the odometry's last correction.
  void localize(FrameContext& context, memory::Memory& memory, const storage::Storage& storage,
                PlaceRecognition& recognition, const memory::MemoryOptions& memory_options,
                int max_features);

 private:
  bool active_ = false;
  std::map<NodeId, Transform> map_poses_;
  std::optional<Transform> correction_;
  RecognitionState mapping_;
};

}  // namespace engram
