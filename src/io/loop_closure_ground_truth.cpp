#include "engram/io/loop_closure_ground_truth.hpp"

#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"

namespace engram::io {
namespace {

std::string sizeText(const cv::Mat& matrix) {
  return std::to_string(matrix.cols) + "x" + std::to_string(matrix.rows);
}

/// True when the three channels of a CV_8UC3 image are identical, i.e. a grey image that a
/// tool saved as colour.
bool hasEqualChannels(const cv::Mat& image) {
  cv::Mat channels[3];
  cv::split(image, channels);
  return cv::countNonZero(channels[0] != channels[1]) == 0 &&
         cv::countNonZero(channels[0] != channels[2]) == 0;
}

/// Brings a decoded ground-truth image to CV_8UC1 or throws DataError naming `path`.
cv::Mat toSingleChannel(const cv::Mat& image, const std::string& path) {
  const auto wrong_type = [&](const std::string& why) {
    return DataError(path + ": wrong image type " + cv::typeToString(image.type()) + " (" + why +
                     "); expected 8-bit single-channel");
  };
  if (image.depth() != CV_8U) throw wrong_type("not 8-bit");
  if (image.channels() == 1) return image;
  if (image.channels() != 3) throw wrong_type(std::to_string(image.channels()) + " channels");
  if (!hasEqualChannels(image)) throw wrong_type("3 channels that differ");
  cv::Mat grey;
  cv::extractChannel(image, grey, 0);
  return grey;
}

}  // namespace

LoopClosureGroundTruth::LoopClosureGroundTruth(cv::Mat matrix) : matrix_(std::move(matrix)) {
  if (matrix_.type() != CV_8UC1) {
    throw DataError("loop-closure ground truth: matrix type " + cv::typeToString(matrix_.type()) +
                    ", expected CV_8UC1");
  }
  if (matrix_.rows != matrix_.cols) {
    throw DataError("loop-closure ground truth: matrix size " + sizeText(matrix_) +
                    " is not square");
  }
}

bool LoopClosureGroundTruth::isLoopClosure(std::size_t query, std::size_t match) const {
  ENGRAM_CHECK(query < frameCount() && match < frameCount(), "frame indices ", query, ", ", match,
               " out of range for ", frameCount(), " frames");
  return matrix_.at<std::uint8_t>(static_cast<int>(query), static_cast<int>(match)) != 0;
}

bool LoopClosureGroundTruth::hasLoopClosure(std::size_t query) const {
  ENGRAM_CHECK(query < frameCount(), "frame index ", query, " out of range for ", frameCount(),
               " frames");
  return cv::countNonZero(matrix_.row(static_cast<int>(query))) > 0;
}

std::vector<std::size_t> LoopClosureGroundTruth::matchesOf(std::size_t query) const {
  ENGRAM_CHECK(query < frameCount(), "frame index ", query, " out of range for ", frameCount(),
               " frames");
  std::vector<std::size_t> matches;
  const std::uint8_t* row = matrix_.ptr<std::uint8_t>(static_cast<int>(query));
  for (int column = 0; column < matrix_.cols; ++column) {
    if (row[column] != 0) matches.push_back(static_cast<std::size_t>(column));
  }
  return matches;
}

std::size_t LoopClosureGroundTruth::framesWithLoopClosure() const {
  std::size_t count = 0;
  for (int row = 0; row < matrix_.rows; ++row) {
    if (cv::countNonZero(matrix_.row(row)) > 0) ++count;
  }
  return count;
}

LoopClosureGroundTruth readLoopClosureGroundTruth(const std::string& path) {
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& error) {
    throw IoError(path, std::string("cannot decode image: ") + error.what());
  }
  if (image.empty()) throw IoError(path, "cannot read or decode image");
  cv::Mat matrix = toSingleChannel(image, path);
  if (matrix.rows != matrix.cols) {
    throw DataError(path + ": ground-truth image size " + sizeText(matrix) + " is not square");
  }
  return LoopClosureGroundTruth(std::move(matrix));
}

void writeLoopClosureGroundTruth(const LoopClosureGroundTruth& ground_truth,
                                 const std::string& path) {
  if (ground_truth.frameCount() == 0) {
    throw DataError(path + ": cannot write an empty loop-closure ground truth");
  }
  // 0 / 255 rather than the stored non-zero values, so the file is readable by eye and by
  // tools that threshold at 128.
  const cv::Mat image = ground_truth.matrix() != 0;
  bool written = false;
  try {
    written = cv::imwrite(path, image);
  } catch (const cv::Exception& error) {
    throw IoError(path, std::string("cannot write image: ") + error.what());
  }
  if (!written) throw IoError(path, "cannot write image");
}

}  // namespace engram::io
