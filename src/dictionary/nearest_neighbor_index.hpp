// NearestNeighborIndex: the incremental search structure behind the visual dictionary
// (algorithm notes section 3). Private to the dictionary module; FLANN stays in the .cpp.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "engram/dictionary/visual_dictionary.hpp"

namespace engram::dictionary {

/// The element type and length of the descriptors an index holds: binary (CV_8UC1, `length`
/// bytes) or float (CV_32FC1, `length` values).
struct DescriptorFormat {
  bool binary = true;
  int length = 0;

  /// CV_8UC1 or CV_32FC1.
  int cvType() const;
  /// E.g. "CV_8UC1 with 32 columns", for error messages.
  std::string describe() const;
  bool operator==(const DescriptorFormat& other) const {
    return binary == other.binary && length == other.length;
  }
  bool operator!=(const DescriptorFormat& other) const { return !(*this == other); }
};

/// "CV_8UC1", "CV_32FC3", ... for any OpenCV matrix type, for error messages.
std::string cvTypeName(int type);

/// A word found by a search and its distance to the query.
using Neighbor = std::pair<WordId, double>;

/// Hamming distance of two binary rows, squared L2 distance of two float rows: the distance
/// the NNDR rule is applied to. Precondition: both rows have one format (checked).
double descriptorDistance(const cv::Mat& first_row, const cv::Mat& second_row);

/// Sorts nearest first, equal distances by increasing id, so that results do not depend on
/// the order in which a search structure happens to visit points.
void sortNeighbors(std::vector<Neighbor>& neighbors);

class NearestNeighborIndex;
/// Checks (ENGRAM_CHECK) that `ids` are > 0, distinct and not yet in `index`.
void checkNewIds(const std::vector<WordId>& ids, const NearestNeighborIndex& index);

/// Nearest-neighbour search over word descriptors, updated incrementally. Every row given to
/// add()/knn() must be one row of the index's format (checked). Results are sorted nearest
/// first, ties by increasing word id.
class NearestNeighborIndex {
 public:
  /// The index for `options.strategy`. Throws DataError when the strategy cannot handle the
  /// format (kLsh with float descriptors, or LSH keys longer than the descriptor).
  /// Precondition: `options.validate()` succeeds and format.length > 0 (checked).
  static std::unique_ptr<NearestNeighborIndex> create(const DictionaryOptions& options,
                                                      const DescriptorFormat& format);

  explicit NearestNeighborIndex(const DescriptorFormat& format) : format_(format) {}
  virtual ~NearestNeighborIndex() = default;
  NearestNeighborIndex(const NearestNeighborIndex&) = delete;
  NearestNeighborIndex& operator=(const NearestNeighborIndex&) = delete;

  /// Adds one word per row of `rows`. Precondition: the ids are > 0, distinct and not in the
  /// index (checked). The rebuild rule is applied once after the whole batch.
  virtual void addAll(const std::vector<WordId>& ids, const cv::Mat& rows) = 0;
  void add(WordId id, const cv::Mat& row) { addAll(std::vector<WordId>{id}, row); }

  /// Removes a word; false when it is not in the index.
  virtual bool remove(WordId id) = 0;

  /// The min(k, size()) nearest words of `row` (exact for brute force and for a kd-tree with
  /// exhaustive checks, approximate otherwise). Precondition: k >= 0 (checked).
  virtual std::vector<Neighbor> knn(const cv::Mat& row, int k) const = 0;

  virtual std::size_t size() const = 0;
  virtual bool contains(WordId id) const = 0;

  /// kd-forest and FLANN LSH: the number of times a fresh index was built over the current
  /// points, the first (lazy) build included. A rebuild happens when the points it holds
  /// (removed ones included, kept until a build) reach rebuild_factor times
  /// the count at the last build. Brute force never builds anything: always 0.
  virtual std::size_t rebuildCount() const = 0;

  const DescriptorFormat& format() const { return format_; }

 protected:
  /// Checks (ENGRAM_CHECK) that `rows` has this index's type and length.
  void checkRows(const cv::Mat& rows) const;

 private:
  DescriptorFormat format_;
};

}  // namespace engram::dictionary
