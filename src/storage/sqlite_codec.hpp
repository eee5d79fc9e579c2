// Byte encodings of the SqliteStorage blobs (docs/database_schema.md, "Encodings"): numbers
// are little-endian whatever the host, arrays are packed without headers (their length
// follows from the blob size), images go through cv::imencode. Private to src/storage.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "engram/core/transform.hpp"
#include "engram/storage/storage.hpp"

namespace engram::storage::codec {

/// An encoded blob.
using Bytes = std::vector<unsigned char>;

// Decoders take the stored bytes as a string_view and throw DataError naming what does not
// fit (a size that is not a whole number of elements, an image that does not decode).

/// 12 float64: the rows of the 3x4 matrix [R | t], row-major (96 bytes).
Bytes encodeTransform(const Transform& transform);
Transform decodeTransform(std::string_view bytes);

/// 36 float64, row-major (288 bytes).
Bytes encodeMatrix6(const Matrix6d& matrix);
Matrix6d decodeMatrix6(std::string_view bytes);

/// int64 per word id.
Bytes encodeWordIds(const std::vector<WordId>& ids);
std::vector<WordId> decodeWordIds(std::string_view bytes);

/// 28 bytes per keypoint: float32 x, y, size, angle, response, then int32 octave, class_id.
Bytes encodeKeypoints(const std::vector<cv::KeyPoint>& keypoints);
std::vector<cv::KeyPoint> decodeKeypoints(std::string_view bytes);

/// float32 x, y, z per point (NaN kept as it is).
Bytes encodePoints3(const std::vector<Eigen::Vector3f>& points);
std::vector<Eigen::Vector3f> decodePoints3(std::string_view bytes);

/// float32 x, y per point.
Bytes encodePoints2(const std::vector<Eigen::Vector2f>& points);
std::vector<Eigen::Vector2f> decodePoints2(std::string_view bytes);

/// float32 per value.
Bytes encodeFloats(const std::vector<float>& values);
std::vector<float> decodeFloats(std::string_view bytes);

/// "uint8" for CV_8UC1, "float32" for CV_32FC1; empty for any other type.
std::string descriptorTypeName(int cv_type);
/// Descriptor rows packed row after row (uint8, or float32 little-endian).
/// Precondition: CV_8UC1 or CV_32FC1 (checked).
Bytes encodeDescriptors(const cv::Mat& descriptors);
/// Rows of `cols` elements of `type_name` ("uint8" or "float32").
cv::Mat decodeDescriptors(std::string_view bytes, std::string_view type_name, int cols);

/// An image encoded by cv::imencode, with the name of its codec as stored in the database.
struct EncodedImage {
  std::string codec;
  Bytes data;
};

/// Colour (CV_8UC3, BGR) or grey (CV_8UC1) image: codec "jpg" (format ".jpg", lossy, with
/// `jpeg_quality`) or "png" (format ".png", lossless). Throws DataError for another type.
EncodedImage encodeImage(const cv::Mat& image, const std::string& format, int jpeg_quality);
cv::Mat decodeImage(std::string_view bytes, std::string_view codec);

/// Depth, always lossless: CV_16UC1 millimetres as a 16-bit grey PNG (codec "png_u16");
/// CV_32FC1 metres as a 4-channel 8-bit PNG whose channels are the 4 little-endian bytes of
/// each float (codec "png_f32", NaN and infinities kept bit for bit). DataError otherwise.
EncodedImage encodeDepth(const cv::Mat& depth);
cv::Mat decodeDepth(std::string_view bytes, std::string_view codec);

}  // namespace engram::storage::codec
