// Loop-closure ground truth stored as an image: pixel (row i, column j) != 0 means frame i+1
// closes a loop with frame j+1 (as lcd/rtabmap_samples/samples_GT.bmp).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "engram/export.hpp"

namespace engram::io {

/// A square boolean matrix of true loop closures between frames (0-based indices).
class ENGRAM_EXPORT LoopClosureGroundTruth {
 public:
  LoopClosureGroundTruth() = default;
  /// `matrix` is CV_8UC1, square; non-zero = loop closure. Throws DataError otherwise.
  explicit LoopClosureGroundTruth(cv::Mat matrix);

  std::size_t frameCount() const { return static_cast<std::size_t>(matrix_.rows); }
  /// True when frame `query` (0-based) closes a loop with frame `match`.
  bool isLoopClosure(std::size_t query, std::size_t match) const;
  /// True when frame `query` has at least one loop closure in the ground truth.
  bool hasLoopClosure(std::size_t query) const;
  /// Frames that close a loop with `query`, increasing.
  std::vector<std::size_t> matchesOf(std::size_t query) const;
  /// Number of frames with at least one loop closure.
  std::size_t framesWithLoopClosure() const;
  const cv::Mat& matrix() const { return matrix_; }

 private:
  cv::Mat matrix_;
};

/// Reads a ground-truth image (any format imread decodes: bmp, png, pgm). The image must be
/// 8-bit single-channel (or 3-channel with equal channels, as some tools save it) and square;
/// otherwise IoError / DataError naming the file and the problem.
ENGRAM_EXPORT LoopClosureGroundTruth readLoopClosureGroundTruth(const std::string& path);
/// Writes the matrix as an 8-bit image (0 / 255); the format follows the extension (.png, .bmp).
ENGRAM_EXPORT void writeLoopClosureGroundTruth(const LoopClosureGroundTruth& ground_truth,
                                               const std::string& path);

}  // namespace engram::io
