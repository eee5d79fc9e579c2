// Local image features: keypoints, descriptors and their 3D positions from depth.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "engram/core/sensor_data.hpp"
#include "engram/export.hpp"

namespace engram::features {

/// Detector and descriptor pairs (SURF, the paper's, is not in Debian's OpenCV; SIFT is the
/// float-descriptor equivalent, ORB and GFTT+ORB the binary ones).
enum class FeatureType {
  kOrb,      ///< ORB detector (FAST on a pyramid) + ORB descriptor (binary, 32 bytes).
  kGfttOrb,  ///< Good-features-to-track corners + ORB descriptor (binary, 32 bytes).
  kSift,     ///< SIFT detector + descriptor (float, 128 values).
};

/// "orb", "gftt_orb", "sift".
ENGRAM_EXPORT std::string_view toString(FeatureType type);
ENGRAM_EXPORT std::optional<FeatureType> featureTypeFromString(std::string_view name);

struct ENGRAM_EXPORT FeatureOptions {
  /// Detector/descriptor (default kGfttOrb, as the reference implementation's default).
  FeatureType type = FeatureType::kGfttOrb;
  /// Keypoints kept per image, strongest response first (> 0; default 400, notes section 3).
  int max_features = 400;
  /// Images are resized by this factor before detection, (0, 1] (default 1: full size).
  /// Keypoints are reported in full-size image coordinates.
  double image_scale = 1.0;
  /// GFTT: minimal accepted corner quality relative to the best corner, (0, 1) (default 0.001).
  double gftt_quality_level = 0.001;
  /// GFTT: minimal distance between corners, pixels (>= 0; default 7).
  double gftt_min_distance = 7.0;
  /// ORB: pyramid levels (>= 1; default 8) and scale factor between them (> 1; default 1.2).
  int orb_levels = 8;
  double orb_scale_factor = 1.2;
  /// ORB: FAST threshold for the kOrb detector (> 0; default 20).
  int orb_fast_threshold = 20;
  /// SIFT: contrast threshold (> 0; default 0.04, Lowe's).
  double sift_contrast_threshold = 0.04;
  /// Depth outside [min_depth, max_depth] metres gives no 3D point (max_depth 0 = no limit;
  /// defaults 0 and 0).
  double min_depth = 0.0;
  double max_depth = 0.0;

  std::optional<std::string> validate() const;
};

/// The features of one image. `keypoints[i]` has descriptor row i; `points` is empty when the
/// frame has no depth, otherwise one robot-frame point per keypoint, NaN when its depth is
/// invalid.
struct ImageFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  ///< CV_8UC1 rows (binary) or CV_32FC1 rows (float).
  std::vector<Eigen::Vector3f> points;
};

/// Detects, describes and back-projects features. Deterministic: the same image and options
/// give the same features. Thread-compatible (const methods may run concurrently).
class ENGRAM_EXPORT FeatureExtractor {
 public:
  /// Throws InvalidOptionsError when `options.validate()` fails.
  explicit FeatureExtractor(const FeatureOptions& options = {});
  ~FeatureExtractor();
  FeatureExtractor(const FeatureExtractor&) = delete;
  FeatureExtractor& operator=(const FeatureExtractor&) = delete;

  /// Features of `data.image` (converted to grey), with 3D points when `data` has depth and a
  /// camera model (depth looked up at the keypoint's rounded pixel, back-projected, then
  /// mapped into the robot frame with camera.T_robot_camera). An empty image gives no features.
  ImageFeatures extract(const SensorData& data) const;

  /// True for binary (CV_8U, Hamming) descriptors, false for float (CV_32F, L2).
  bool binaryDescriptors() const;
  const FeatureOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace engram::features
