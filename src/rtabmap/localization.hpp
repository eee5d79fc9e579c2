// Localization mode: a frame is recognised and placed in an existing map without changing it
// (no node, no word, no link, nothing written). Private to Rtabmap.
#pragma once

#include <map>
#include <vector>

#include "engram/dictionary/visual_dictionary.hpp"
#include "engram/features/feature_extractor.hpp"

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

}  // namespace engram
