#include "sqlite_codec.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include <opencv2/imgcodecs.hpp>

#include "engram/core/errors.hpp"

namespace engram::storage::codec {
namespace {

// The blobs are little-endian on every host; on the little-endian hosts the library targets
// (x86-64, AArch64) encoding is a plain memcpy.
#if defined(__BYTE_ORDER__) && defined(__ORDER_BIG_ENDIAN__) && \
    __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
constexpr bool kBigEndianHost = true;
#else
constexpr bool kBigEndianHost = false;
#endif

void swapGroups(unsigned char* data, std::size_t count, std::size_t width) {
  for (std::size_t i = 0; i < count; ++i) std::reverse(data + i * width, data + (i + 1) * width);
}

// Appends `count` scalars (4 or 8 bytes each) in little-endian order.
template <typename Scalar>
void append(Bytes& out, const Scalar* values, std::size_t count) {
  static_assert(std::is_arithmetic_v<Scalar>, "scalars only");
  const std::size_t offset = out.size();
  out.resize(offset + count * sizeof(Scalar));
  if (count == 0) return;
  std::memcpy(out.data() + offset, values, count * sizeof(Scalar));
  if (kBigEndianHost) swapGroups(out.data() + offset, count, sizeof(Scalar));
}

template <typename Scalar>
void append(Bytes& out, Scalar value) {
  append(out, &value, 1);
}

// Reads little-endian scalars from a blob, refusing to read past its end.
class Reader {
 public:
  Reader(std::string_view bytes, const char* what) : bytes_(bytes), what_(what) {}

  template <typename Scalar>
  void read(Scalar* values, std::size_t count) {
    const std::size_t size = count * sizeof(Scalar);
    if (size > bytes_.size() - offset_) {
      throw DataError(std::string(what_) + " blob is truncated (" + std::to_string(bytes_.size()) +
                      " bytes)");
    }
    if (size == 0) return;
    std::memcpy(values, bytes_.data() + offset_, size);
    if (kBigEndianHost) swapGroups(reinterpret_cast<unsigned char*>(values), count, sizeof(Scalar));
    offset_ += size;
  }

  template <typename Scalar>
  Scalar read() {
    Scalar value{};
    read(&value, 1);
    return value;
  }

 private:
  std::string_view bytes_;
  const char* what_;
  std::size_t offset_ = 0;
};

// The number of elements of `element_size` bytes in a blob, which must be a whole number.
std::size_t elementCount(std::string_view bytes, std::size_t element_size, const char* what) {
  if (bytes.size() % element_size != 0) {
    throw DataError(std::string(what) + " blob of " + std::to_string(bytes.size()) +
                    " bytes is not a whole number of " + std::to_string(element_size) +
                    "-byte elements");
  }
  return bytes.size() / element_size;
}

void requireSize(std::string_view bytes, std::size_t expected, const char* what) {
  if (bytes.size() != expected) {
    throw DataError(std::string(what) + " blob has " + std::to_string(bytes.size()) +
                    " bytes, expected " + std::to_string(expected));
  }
}

// A read-only view of a blob as the 1-row matrix cv::imdecode takes (it never writes it).
cv::Mat blobAsMat(std::string_view bytes) {
  return cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1,
                 const_cast<char*>(bytes.data()));  // NOLINT(cppcoreguidelines-pro-type-const-cast)
}

cv::Mat decodeWithOpenCv(std::string_view bytes, const char* what) {
  if (bytes.empty()) throw DataError(std::string(what) + " blob is empty");
  cv::Mat decoded = cv::imdecode(blobAsMat(bytes), cv::IMREAD_UNCHANGED);
  if (decoded.empty()) throw DataError(std::string(what) + " blob does not decode");
  return decoded;
}

// The coefficients row after row, as float64.
template <typename Derived>
Bytes encodeRowMajor(const Eigen::MatrixBase<Derived>& matrix) {
  Bytes out;
  out.reserve(sizeof(double) * static_cast<std::size_t>(matrix.size()));
  for (Eigen::Index row = 0; row < matrix.rows(); ++row) {
    for (Eigen::Index col = 0; col < matrix.cols(); ++col) {
      append(out, static_cast<double>(matrix(row, col)));
    }
  }
  return out;
}

}  // namespace

Bytes encodeTransform(const Transform& transform) {
  return encodeRowMajor(transform.matrix().topRows<3>());
}

Transform decodeTransform(std::string_view bytes) {
  requireSize(bytes, 12 * sizeof(double), "transform");
  Reader reader(bytes, "transform");
  Transform transform = Transform::Identity();
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 4; ++col) transform.matrix()(row, col) = reader.read<double>();
  }
  return transform;
}

Bytes encodeMatrix6(const Matrix6d& matrix) {
  return encodeRowMajor(matrix);
}

Matrix6d decodeMatrix6(std::string_view bytes) {
  requireSize(bytes, 36 * sizeof(double), "information");
  Reader reader(bytes, "information");
  Matrix6d matrix;
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 6; ++col) matrix(row, col) = reader.read<double>();
  }
  return matrix;
}

Bytes encodeWordIds(const std::vector<WordId>& ids) {
  Bytes out;
  append(out, ids.data(), ids.size());
  return out;
}

std::vector<WordId> decodeWordIds(std::string_view bytes) {
  std::vector<WordId> ids(elementCount(bytes, sizeof(WordId), "word ids"));
  Reader(bytes, "word ids").read(ids.data(), ids.size());
  return ids;
}

constexpr std::size_t kKeypointBytes = 7 * sizeof(float);  // 5 float32 + 2 int32

Bytes encodeKeypoints(const std::vector<cv::KeyPoint>& keypoints) {
  Bytes out;
  out.reserve(keypoints.size() * kKeypointBytes);
  for (const cv::KeyPoint& keypoint : keypoints) {
    const float floats[] = {keypoint.pt.x, keypoint.pt.y, keypoint.size, keypoint.angle,
                            keypoint.response};
    const std::int32_t ints[] = {keypoint.octave, keypoint.class_id};
    append(out, floats, 5);
    append(out, ints, 2);
  }
  return out;
}

std::vector<cv::KeyPoint> decodeKeypoints(std::string_view bytes) {
  std::vector<cv::KeyPoint> keypoints(elementCount(bytes, kKeypointBytes, "keypoints"));
  Reader reader(bytes, "keypoints");
  for (cv::KeyPoint& keypoint : keypoints) {
    float floats[5];
    std::int32_t ints[2];
    reader.read(floats, 5);
    reader.read(ints, 2);
    keypoint =
        cv::KeyPoint(floats[0], floats[1], floats[2], floats[3], floats[4], ints[0], ints[1]);
  }
  return keypoints;
}

namespace {

// Points of N floats each, packed.
template <int N>
Bytes encodePoints(const std::vector<Eigen::Matrix<float, N, 1>>& points) {
  Bytes out;
  out.reserve(points.size() * N * sizeof(float));
  for (const Eigen::Matrix<float, N, 1>& point : points) append(out, point.data(), N);
  return out;
}

template <int N>
std::vector<Eigen::Matrix<float, N, 1>> decodePoints(std::string_view bytes, const char* what) {
  std::vector<Eigen::Matrix<float, N, 1>> points(elementCount(bytes, N * sizeof(float), what));
  Reader reader(bytes, what);
  for (Eigen::Matrix<float, N, 1>& point : points) reader.read(point.data(), N);
  return points;
}

}  // namespace

Bytes encodePoints3(const std::vector<Eigen::Vector3f>& points) {
  return encodePoints<3>(points);
}

std::vector<Eigen::Vector3f> decodePoints3(std::string_view bytes) {
  return decodePoints<3>(bytes, "points");
}

Bytes encodePoints2(const std::vector<Eigen::Vector2f>& points) {
  return encodePoints<2>(points);
}

std::vector<Eigen::Vector2f> decodePoints2(std::string_view bytes) {
  return decodePoints<2>(bytes, "scan points");
}

Bytes encodeFloats(const std::vector<float>& values) {
  Bytes out;
  append(out, values.data(), values.size());
  return out;
}

std::vector<float> decodeFloats(std::string_view bytes) {
  std::vector<float> values(elementCount(bytes, sizeof(float), "scan ranges"));
  Reader(bytes, "scan ranges").read(values.data(), values.size());
  return values;
}

std::string descriptorTypeName(int cv_type) {
  if (cv_type == CV_8UC1) return "uint8";
  if (cv_type == CV_32FC1) return "float32";
  return {};
}

Bytes encodeDescriptors(const cv::Mat& descriptors) {
  if (descriptorTypeName(descriptors.type()).empty()) {
    throw DataError("descriptors must be CV_8UC1 or CV_32FC1");
  }
  Bytes out;
  out.reserve(descriptors.total() * descriptors.elemSize());
  for (int row = 0; row < descriptors.rows; ++row) {  // row by row: the matrix may be a view
    if (descriptors.type() == CV_8UC1) {
      append(out, descriptors.ptr<std::uint8_t>(row), static_cast<std::size_t>(descriptors.cols));
    } else {
      append(out, descriptors.ptr<float>(row), static_cast<std::size_t>(descriptors.cols));
    }
  }
  return out;
}

cv::Mat decodeDescriptors(std::string_view bytes, std::string_view type_name, int cols) {
  const int type = type_name == "uint8" ? CV_8UC1 : type_name == "float32" ? CV_32FC1 : -1;
  if (type < 0) throw DataError("unknown descriptor type \"" + std::string(type_name) + "\"");
  if (cols <= 0) throw DataError("descriptor width " + std::to_string(cols) + " is not > 0");
  const std::size_t row_bytes = static_cast<std::size_t>(cols) * CV_ELEM_SIZE(type);
  const std::size_t rows = elementCount(bytes, row_bytes, "descriptors");
  cv::Mat descriptors(static_cast<int>(rows), cols, type);
  Reader reader(bytes, "descriptors");
  for (int row = 0; row < descriptors.rows; ++row) {
    if (type == CV_8UC1) {
      reader.read(descriptors.ptr<std::uint8_t>(row), static_cast<std::size_t>(cols));
    } else {
      reader.read(descriptors.ptr<float>(row), static_cast<std::size_t>(cols));
    }
  }
  return descriptors;
}

EncodedImage encodeImage(const cv::Mat& image, const std::string& format, int jpeg_quality) {
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3) {
    throw DataError("image type " + std::to_string(image.type()) + " is not CV_8UC1 or CV_8UC3");
  }
  EncodedImage encoded;
  std::vector<int> parameters;
  if (format == ".jpg") {
    encoded.codec = "jpg";
    parameters = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  } else if (format == ".png") {
    encoded.codec = "png";  // OpenCV's default PNG setting: level 1, RLE, the fastest
  } else {
    throw DataError("unknown image format \"" + format + "\"");
  }
  if (!cv::imencode(format, image, encoded.data, parameters)) {
    throw DataError("cv::imencode(" + format + ") failed");
  }
  return encoded;
}

cv::Mat decodeImage(std::string_view bytes, std::string_view codec) {
  if (codec != "jpg" && codec != "png") {
    throw DataError("unknown image codec \"" + std::string(codec) + "\"");
  }
  cv::Mat image = decodeWithOpenCv(bytes, "image");
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3) {
    throw DataError("image blob decodes to type " + std::to_string(image.type()));
  }
  return image;
}

EncodedImage encodeDepth(const cv::Mat& depth) {
  EncodedImage encoded;
  if (depth.type() == CV_16UC1) {
    encoded.codec = "png_u16";
    if (!cv::imencode(".png", depth, encoded.data)) throw DataError("cv::imencode(.png) failed");
    return encoded;
  }
  if (depth.type() != CV_32FC1) {
    throw DataError("depth type " + std::to_string(depth.type()) + " is not CV_16UC1 or CV_32FC1");
  }
  encoded.codec = "png_f32";
  cv::Mat little_endian = depth;
  if (kBigEndianHost) {
    little_endian = depth.clone();
    for (int row = 0; row < little_endian.rows; ++row) {
      swapGroups(little_endian.ptr<unsigned char>(row), static_cast<std::size_t>(depth.cols), 4);
    }
  }
  // The same bytes seen as 8-bit BGRA pixels: PNG keeps them exactly.
  const cv::Mat as_bytes(little_endian.rows, little_endian.cols, CV_8UC4, little_endian.data,
                         little_endian.step);
  if (!cv::imencode(".png", as_bytes, encoded.data)) throw DataError("cv::imencode(.png) failed");
  return encoded;
}

cv::Mat decodeDepth(std::string_view bytes, std::string_view codec) {
  if (codec == "png_u16") {
    cv::Mat depth = decodeWithOpenCv(bytes, "depth");
    if (depth.type() != CV_16UC1) throw DataError("depth blob does not decode to CV_16UC1");
    return depth;
  }
  if (codec != "png_f32") throw DataError("unknown depth codec \"" + std::string(codec) + "\"");
  const cv::Mat as_bytes = decodeWithOpenCv(bytes, "depth");
  if (as_bytes.type() != CV_8UC4) throw DataError("depth blob does not decode to CV_8UC4");
  cv::Mat depth =
      cv::Mat(as_bytes.rows, as_bytes.cols, CV_32FC1, as_bytes.data, as_bytes.step).clone();
  if (kBigEndianHost) {
    for (int row = 0; row < depth.rows; ++row) {
      swapGroups(depth.ptr<unsigned char>(row), static_cast<std::size_t>(depth.cols), 4);
    }
  }
  return depth;
}

}  // namespace engram::storage::codec
