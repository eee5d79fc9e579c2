// Feature extraction: OpenCV detectors and descriptors behind a capped, deterministic pipeline
// (grey -> optional downscale -> detect -> keep the strongest -> describe -> full-size coordinates
// -> optional 3D points from depth).
#include "engram/features/feature_extractor.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <tuple>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"

namespace engram::features {
namespace {

// ORB's patch size: the image area its BRIEF pattern is drawn from, pixels.
constexpr int kOrbPatchSize = 31;
// kOrb: ORB only detects where its descriptor fits on every pyramid level.
constexpr int kOrbEdgeThreshold = 31;
// GFTT corners are described by ORB on the full-resolution level only, so half a patch plus one
// pixel of margin is enough; corners closer to the border cannot be described.
constexpr int kGfttDescribedBorder = kOrbPatchSize / 2 + 1;
constexpr int kGfttBlockSize = 3;
// SIFT: Lowe's layers per octave, edge threshold and initial blur.
constexpr int kSiftOctaveLayers = 3;
constexpr double kSiftEdgeThreshold = 10.0;
constexpr double kSiftSigma = 1.6;

std::string frameText(const SensorData& data) {
  std::ostringstream text;
  text << "frame " << data.id << " (stamp " << data.stamp << ")";
  return text.str();
}

// A total order (response first, then position and shape) so that ties between equally strong
// keypoints are broken the same way whatever order the detector produced them in (an
// implementation detail of OpenCV; SIFT, for one, gathers them from per-thread buffers).
bool strongerFirst(const cv::KeyPoint& a, const cv::KeyPoint& b) {
  if (a.response != b.response) return a.response > b.response;
  return std::tie(a.pt.y, a.pt.x, a.size, a.angle, a.octave, a.class_id) <
         std::tie(b.pt.y, b.pt.x, b.size, b.angle, b.octave, b.class_id);
}

// Keeps the `max_features` strongest keypoints, strongest first. retainBest keeps every keypoint
// tied with the weakest retained one, hence the deterministic truncation after it.
void keepStrongest(std::vector<cv::KeyPoint>& keypoints, int max_features) {
  cv::KeyPointsFilter::retainBest(keypoints, max_features);
  std::stable_sort(keypoints.begin(), keypoints.end(), strongerFirst);
  if (keypoints.size() > static_cast<std::size_t>(max_features)) {
    keypoints.resize(static_cast<std::size_t>(max_features));
  }
}

// Restores strongest-first order after compute(), which may reorder keypoints (ORB groups them
// by pyramid level), moving descriptor rows along.
void sortStrongestFirst(std::vector<cv::KeyPoint>& keypoints, cv::Mat& descriptors) {
  std::vector<int> order(keypoints.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&keypoints](int a, int b) {
    return strongerFirst(keypoints[a], keypoints[b]);
  });
  std::vector<cv::KeyPoint> sorted_keypoints;
  sorted_keypoints.reserve(keypoints.size());
  cv::Mat sorted_descriptors(descriptors.rows, descriptors.cols, descriptors.type());
  for (std::size_t row = 0; row < order.size(); ++row) {
    sorted_keypoints.push_back(keypoints[order[row]]);
    descriptors.row(order[row]).copyTo(sorted_descriptors.row(static_cast<int>(row)));
  }
  keypoints = std::move(sorted_keypoints);
  descriptors = sorted_descriptors;
}

cv::Mat greyImage(const SensorData& data) {
  if (data.image.type() == CV_8UC1) return data.image;
  if (data.image.type() != CV_8UC3) {
    throw DataError(frameText(data) + ": image type " + cv::typeToString(data.image.type()) +
                    ", violated: CV_8UC1 or CV_8UC3");
  }
  cv::Mat grey;
  cv::cvtColor(data.image, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// The image detection runs on: grey, downscaled by `scale` (at least 1x1 so resize accepts it).
cv::Mat detectionImage(const SensorData& data, double scale) {
  cv::Mat grey = greyImage(data);
  if (scale >= 1.0) return grey;
  const cv::Size scaled_size(std::max(1, cvRound(grey.cols * scale)),
                             std::max(1, cvRound(grey.rows * scale)));
  cv::Mat scaled;
  cv::resize(grey, scaled, scaled_size, 0.0, 0.0, cv::INTER_AREA);
  return scaled;
}

// Maps keypoints of the detection image into the full-size image. Pixel centres are matched
// (INTER_AREA averages whole source pixels), and the actual size ratio is used because the
// scaled size was rounded.
void toFullSize(std::vector<cv::KeyPoint>& keypoints, const cv::Size& detection_size,
                const cv::Size& full_size) {
  if (detection_size == full_size) return;
  const float ratio_x =
      static_cast<float>(full_size.width) / static_cast<float>(detection_size.width);
  const float ratio_y =
      static_cast<float>(full_size.height) / static_cast<float>(detection_size.height);
  for (cv::KeyPoint& keypoint : keypoints) {
    keypoint.pt.x = (keypoint.pt.x + 0.5F) * ratio_x - 0.5F;
    keypoint.pt.y = (keypoint.pt.y + 0.5F) * ratio_y - 0.5F;
    keypoint.size *= 0.5F * (ratio_x + ratio_y);
  }
}

bool depthAccepted(float depth, const FeatureOptions& options) {
  if (!(depth > 0.0F) || depth < options.min_depth) return false;
  return options.max_depth <= 0.0 || depth <= options.max_depth;
}

// One robot-frame point per keypoint; NaN where the depth is missing or filtered out, so that
// points stay index-aligned with keypoints and descriptor rows.
std::vector<Eigen::Vector3f> robotPoints(const std::vector<cv::KeyPoint>& keypoints,
                                         const SensorData& data, const FeatureOptions& options) {
  const CameraModel& camera = *data.camera;
  const Eigen::Vector3f invalid =
      Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  std::vector<Eigen::Vector3f> points;
  points.reserve(keypoints.size());
  for (const cv::KeyPoint& keypoint : keypoints) {
    const float depth = data.depthAt(cvRound(keypoint.pt.x), cvRound(keypoint.pt.y));
    if (!depthAccepted(depth, options)) {
      points.push_back(invalid);
      continue;
    }
    // The sub-pixel position is back-projected so the point reprojects onto its keypoint.
    const Eigen::Vector3d point_camera = camera.backProject(keypoint.pt.x, keypoint.pt.y, depth);
    points.push_back((camera.T_robot_camera * point_camera).cast<float>());
  }
  return points;
}

}  // namespace

std::string_view toString(FeatureType type) {
  switch (type) {
    case FeatureType::kOrb: return "orb";
    case FeatureType::kGfttOrb: return "gftt_orb";
    case FeatureType::kSift: return "sift";
  }
  return "unknown";
}

std::optional<FeatureType> featureTypeFromString(std::string_view name) {
  for (FeatureType type : {FeatureType::kOrb, FeatureType::kGfttOrb, FeatureType::kSift}) {
    if (toString(type) == name) return type;
  }
  return std::nullopt;
}

std::optional<std::string> FeatureOptions::validate() const {
  // Written as !(condition) so that NaN values are rejected too.
  if (toString(type) == "unknown") {
    return optionViolation("FeatureOptions::type", static_cast<int>(type), "orb, gftt_orb or sift");
  }
  if (!(max_features > 0)) {
    return optionViolation("FeatureOptions::max_features", max_features, "> 0");
  }
  if (!(image_scale > 0.0 && image_scale <= 1.0)) {
    return optionViolation("FeatureOptions::image_scale", image_scale, "in (0, 1]");
  }
  if (!(gftt_quality_level > 0.0 && gftt_quality_level < 1.0)) {
    return optionViolation("FeatureOptions::gftt_quality_level", gftt_quality_level, "in (0, 1)");
  }
  if (!(gftt_min_distance >= 0.0 && std::isfinite(gftt_min_distance))) {
    return optionViolation("FeatureOptions::gftt_min_distance", gftt_min_distance, ">= 0, finite");
  }
  if (!(orb_levels >= 1)) return optionViolation("FeatureOptions::orb_levels", orb_levels, ">= 1");
  if (!(orb_scale_factor > 1.0 && std::isfinite(orb_scale_factor))) {
    return optionViolation("FeatureOptions::orb_scale_factor", orb_scale_factor, "> 1, finite");
  }
  if (!(orb_fast_threshold > 0)) {
    return optionViolation("FeatureOptions::orb_fast_threshold", orb_fast_threshold, "> 0");
  }
  if (!(sift_contrast_threshold > 0.0 && std::isfinite(sift_contrast_threshold))) {
    return optionViolation("FeatureOptions::sift_contrast_threshold", sift_contrast_threshold,
                           "> 0, finite");
  }
  if (!(min_depth >= 0.0 && std::isfinite(min_depth))) {
    return optionViolation("FeatureOptions::min_depth", min_depth, ">= 0, finite");
  }
  if (!(max_depth == 0.0 || (max_depth > min_depth && std::isfinite(max_depth)))) {
    return optionViolation("FeatureOptions::max_depth", max_depth,
                           "0 (no limit) or > min_depth, finite");
  }
  return std::nullopt;
}

struct FeatureExtractor::Impl {
  FeatureOptions options;
  cv::Ptr<cv::Feature2D> detector;
  cv::Ptr<cv::Feature2D> describer;  ///< The detector itself, except for GFTT+ORB.
  int describer_border = 0;          ///< Keypoints closer to the border cannot be described.
  int minimum_side = 1;              ///< Smaller detection images cannot hold a keypoint.
};

namespace {
void createDetectors(const FeatureOptions& options, cv::Ptr<cv::Feature2D>& detector,
                     cv::Ptr<cv::Feature2D>& describer, int& describer_border, int& minimum_side) {
  const auto scale_factor = static_cast<float>(options.orb_scale_factor);
  switch (options.type) {
    case FeatureType::kOrb:
      detector =
          cv::ORB::create(options.max_features, scale_factor, options.orb_levels, kOrbEdgeThreshold,
                          0, 2, cv::ORB::HARRIS_SCORE, kOrbPatchSize, options.orb_fast_threshold);
      describer = detector;
      // ORB detects only where it can describe: no keypoint is dropped by compute(). It keeps
      // none within edgeThreshold of the border, and its pyramid fails on 1-pixel images.
      describer_border = 0;
      minimum_side = 2 * kOrbEdgeThreshold + 1;
      return;
    case FeatureType::kGfttOrb:
      detector = cv::GFTTDetector::create(options.max_features, options.gftt_quality_level,
                                          options.gftt_min_distance, kGfttBlockSize, false);
      // ORB drops provided keypoints within edgeThreshold of the border; the descriptor of a
      // level-0 keypoint only needs half a patch, so that is the threshold given.
      describer = cv::ORB::create(options.max_features, scale_factor, options.orb_levels,
                                  kGfttDescribedBorder, 0, 2, cv::ORB::HARRIS_SCORE, kOrbPatchSize,
                                  options.orb_fast_threshold);
      describer_border = kGfttDescribedBorder;
      minimum_side = 2 * kGfttDescribedBorder + 1;
      return;
    case FeatureType::kSift:
      detector = cv::SIFT::create(options.max_features, kSiftOctaveLayers,
                                  options.sift_contrast_threshold, kSiftEdgeThreshold, kSiftSigma);
      describer = detector;
      describer_border = 0;
      minimum_side = 1;
      return;
  }
}
}  // namespace

FeatureExtractor::FeatureExtractor(const FeatureOptions& options)
    : impl_(std::make_unique<Impl>()) {
  requireValid(options);
  impl_->options = options;
  createDetectors(options, impl_->detector, impl_->describer, impl_->describer_border,
                  impl_->minimum_side);
}

FeatureExtractor::~FeatureExtractor() = default;

ImageFeatures FeatureExtractor::extract(const SensorData& data) const {
  const FeatureOptions& options = impl_->options;
  ImageFeatures features;
  // Typed even when empty, so callers can rely on the descriptor type and width.
  features.descriptors =
      cv::Mat(0, impl_->describer->descriptorSize(), impl_->describer->descriptorType());
  if (data.image.empty()) return features;
  if (!data.depth.empty() && data.depth.size() != data.image.size()) {
    throw DataError(frameText(data) +
                    ": depth size differs from image size, violated: registered depth");
  }

  const cv::Mat image = detectionImage(data, options.image_scale);
  if (std::min(image.cols, image.rows) < impl_->minimum_side) return features;
  std::vector<cv::KeyPoint> keypoints;
  impl_->detector->detect(image, keypoints);
  if (impl_->describer_border > 0) {
    // Removed before the cap so that the cap counts describable keypoints only.
    cv::KeyPointsFilter::runByImageBorder(keypoints, image.size(), impl_->describer_border);
  }
  if (options.type == FeatureType::kGfttOrb) {
    // GFTT reports its block size; ORB needs its patch size and a pyramid level to describe.
    for (cv::KeyPoint& keypoint : keypoints) {
      keypoint.size = static_cast<float>(kOrbPatchSize);
      keypoint.octave = 0;
    }
  }
  keepStrongest(keypoints, options.max_features);
  if (keypoints.empty()) return features;

  cv::Mat descriptors;
  // compute() may drop keypoints (none expected after the border filter) or reorder them: the
  // vector it returns is the one its descriptor rows follow.
  impl_->describer->compute(image, keypoints, descriptors);
  ENGRAM_CHECK(static_cast<std::size_t>(descriptors.rows) == keypoints.size(), "descriptor rows ",
               descriptors.rows, " != keypoints ", keypoints.size());
  if (keypoints.empty()) return features;
  sortStrongestFirst(keypoints, descriptors);
  features.descriptors = descriptors;
  toFullSize(keypoints, image.size(), data.image.size());
  if (!data.depth.empty() && data.camera) features.points = robotPoints(keypoints, data, options);
  features.keypoints = std::move(keypoints);
  return features;
}

bool FeatureExtractor::binaryDescriptors() const {
  return impl_->options.type != FeatureType::kSift;
}

const FeatureOptions& FeatureExtractor::options() const {
  return impl_->options;
}

}  // namespace engram::features
