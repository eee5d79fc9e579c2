#include "localization.hpp"

namespace engram {

QueryWords lookUpWords(const dictionary::VisualDictionary& dictionary,
                       const features::ImageFeatures& features) {
  QueryWords query;
  query.words.reserve(static_cast<std::size_t>(features.descriptors.rows));
  const double ratio = dictionary.options().nndr_ratio;
  for (int row = 0; row < features.descriptors.rows; ++row) {
    dictionary::WordId word = kInvalidQueryWord;
    if (dictionary.size() >= 2) {
      const auto nearest = dictionary.nearest(features.descriptors.row(row), 2);
      if (nearest.size() == 2 && nearest[0].second <= ratio * nearest[1].second)
        word = nearest[0].first;
    }
    query.words.push_back(word);
    if (word != kInvalidQueryWord) ++query.counts[word];
  }
  return query;
}

}  // namespace engram
