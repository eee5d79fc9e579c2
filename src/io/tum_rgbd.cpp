// TUM RGB-D dataset folders and the calibration file that gives them a camera model.
#include "engram/io/tum_rgbd.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <locale>
#include <map>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engram/core/check.hpp"
#include "engram/core/errors.hpp"
#include "engram/core/options.hpp"
#include "engram/io/trajectory_io.hpp"
#include "internal/line_reader.hpp"
#include "text_fields.hpp"

namespace engram::io {
namespace {

constexpr const char* kRgbList = "rgb.txt";
constexpr const char* kDepthList = "depth.txt";
constexpr const char* kGroundTruthFile = "groundtruth.txt";
// A depth PNG in these units per metre already holds millimetres, SensorData's CV_16UC1 unit.
constexpr double kMillimetresPerMetre = 1000.0;

// One line of rgb.txt or depth.txt: a stamp and an image file relative to the folder.
struct ImageListEntry {
  double stamp = 0.0;
  std::string file;
};

struct StampedScan {
  double stamp = 0.0;
  LaserScan scan;
};

std::vector<ImageListEntry> readImageList(const std::string& path) {
  LineReader reader(path);
  std::vector<ImageListEntry> entries;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, path, reader.lineNumber());
    fields.requireCount(2, "image list entry (stamp file)");
    entries.push_back({fields.finiteDouble(0, "image list stamp"), std::string(fields[1])});
  }
  return entries;
}

// Doubles beyond the float range would make the narrowing conversion undefined.
float toFloat(const TextFields& fields, std::size_t index, double value, std::string_view what) {
  if (std::isfinite(value) &&
      std::abs(value) > static_cast<double>(std::numeric_limits<float>::max())) {
    fields.fail(std::string(what) + ": field " + std::to_string(index + 1) +
                " is out of float range");
  }
  return static_cast<float>(value);
}

StampedScan parseLaserScan(const TextFields& fields) {
  constexpr std::string_view kWhat = "laser scan";
  constexpr std::size_t kHeaderFields = 6;  // stamp angle_min angle_increment range_min range_max n
  fields.requireAtLeast(kHeaderFields, kWhat);
  const std::int64_t beam_count = fields.integer(5, kWhat);
  if (beam_count < 0 || static_cast<std::uint64_t>(beam_count) != fields.size() - kHeaderFields) {
    fields.fail("laser scan: beam count " + std::to_string(beam_count) + " but " +
                std::to_string(fields.size() - kHeaderFields) + " ranges on the line");
  }
  StampedScan stamped;
  stamped.stamp = fields.finiteDouble(0, kWhat);
  LaserScan& scan = stamped.scan;
  scan.angle_min = toFloat(fields, 1, fields.finiteDouble(1, kWhat), kWhat);
  scan.angle_increment = toFloat(fields, 2, fields.finiteDouble(2, kWhat), kWhat);
  scan.range_min = toFloat(fields, 3, fields.finiteDouble(3, kWhat), kWhat);
  scan.range_max = toFloat(fields, 4, fields.finiteDouble(4, kWhat), kWhat);
  scan.ranges.reserve(fields.size() - kHeaderFields);
  for (std::size_t i = kHeaderFields; i < fields.size(); ++i) {
    // inf / nan are allowed: they are the usual spelling of "no return".
    scan.ranges.push_back(toFloat(fields, i, fields.anyDouble(i, kWhat), kWhat));
  }
  if (std::optional<std::string> error = scan.validate()) fields.fail("laser scan: " + *error);
  return stamped;
}

std::vector<StampedScan> readLaserFile(const std::string& path) {
  LineReader reader(path);
  std::vector<StampedScan> scans;
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    scans.push_back(parseLaserScan(TextFields(line, path, reader.lineNumber())));
  }
  return scans;
}

// "x y z qx qy qz qw" starting at field `first`; a zero quaternion is a data error here, not
// the LogicError that makeTransformFromQuaternion raises for it.
Transform parseTransform(const TextFields& fields, std::size_t first, std::string_view what) {
  std::array<double, 7> values{};
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = fields.finiteDouble(first + i, what);
  const double norm = Eigen::Quaterniond(values[6], values[3], values[4], values[5]).norm();
  if (!std::isfinite(norm) || !(norm > 0.0)) {
    fields.fail(std::string(what) + ": quaternion (qx qy qz qw) has norm " + std::to_string(norm) +
                ", expected finite and > 0");
  }
  return makeTransformFromQuaternion(values[0], values[1], values[2], values[3], values[4],
                                     values[5], values[6]);
}

double positiveValue(const TextFields& fields, const std::string& key) {
  fields.requireCount(2, key);
  const double value = fields.finiteDouble(1, key);
  if (!(value > 0.0)) fields.fail(key + ": value " + std::string(fields[1]) + " must be > 0");
  return value;
}

int imageDimension(const TextFields& fields, const std::string& key) {
  fields.requireCount(2, key);
  const std::int64_t value = fields.integer(1, key);
  if (value <= 0 || value > std::numeric_limits<int>::max()) {
    fields.fail(key + ": value " + std::string(fields[1]) + " must be a positive pixel count");
  }
  return static_cast<int>(value);
}

// Applies one "key value" line; throws ParseError for an unknown key or a bad value.
void applyCalibrationKey(const std::string& key, const TextFields& fields,
                         CameraCalibration& calibration) {
  CameraModel& camera = calibration.camera;
  if (key == "fx") {
    camera.fx = positiveValue(fields, key);
  } else if (key == "fy") {
    camera.fy = positiveValue(fields, key);
  } else if (key == "cx" || key == "cy") {
    fields.requireCount(2, key);
    (key == "cx" ? camera.cx : camera.cy) = fields.finiteDouble(1, key);
  } else if (key == "width") {
    camera.image_size.width = imageDimension(fields, key);
  } else if (key == "height") {
    camera.image_size.height = imageDimension(fields, key);
  } else if (key == "depth_scale") {
    calibration.depth_scale = positiveValue(fields, key);
  } else if (key == "T_robot_camera") {
    fields.requireCount(8, key);
    camera.T_robot_camera = parseTransform(fields, 1, key);
  } else {
    fields.fail("unknown key '" + key +
                "' (known: fx fy cx cy width height depth_scale T_robot_camera)");
  }
}

std::string inFolder(const std::string& folder, const std::string& file) {
  return (std::filesystem::path(folder) / file).string();
}

bool fileExists(const std::string& path) {
  std::error_code error;
  return std::filesystem::exists(path, error);
}

// Frames are the rgb images with a depth image close enough in time; without depth.txt,
// every rgb image is a frame.
std::vector<TumRgbdDataset::Entry> framesFromImages(
    const std::vector<ImageListEntry>& rgb, const std::optional<std::vector<ImageListEntry>>& depth,
    const AssociationOptions& association) {
  std::vector<TumRgbdDataset::Entry> frames;
  const auto addFrame = [&](const ImageListEntry& image) {
    TumRgbdDataset::Entry entry;
    entry.stamp = image.stamp;
    entry.rgb_file = image.file;
    frames.push_back(entry);
  };
  if (!depth) {
    for (const ImageListEntry& image : rgb) addFrame(image);
    return frames;
  }
  std::vector<double> rgb_stamps, depth_stamps;
  for (const ImageListEntry& image : rgb) rgb_stamps.push_back(image.stamp);
  for (const ImageListEntry& image : *depth) depth_stamps.push_back(image.stamp);
  for (const auto& [rgb_index, depth_index] :
       associateByStamp(rgb_stamps, depth_stamps, association)) {
    addFrame(rgb[rgb_index]);
    frames.back().depth_file = (*depth)[depth_index].file;
  }
  return frames;
}

// Gives frame i the value whose stamp is associated with the frame's stamp.
template <typename Value, typename Assign>
void attachByStamp(std::vector<TumRgbdDataset::Entry>& frames, const std::vector<double>& stamps,
                   const std::vector<Value>& values, const AssociationOptions& association,
                   Assign assign) {
  std::vector<double> frame_stamps;
  for (const TumRgbdDataset::Entry& entry : frames) frame_stamps.push_back(entry.stamp);
  for (const auto& [frame_index, value_index] :
       associateByStamp(frame_stamps, stamps, association)) {
    assign(frames[frame_index], values[value_index]);
  }
}

cv::Mat loadColorImage(const std::string& path, const cv::Size& expected_size) {
  // Checked first: imread only logs a warning and returns an empty image for a missing file.
  if (!fileExists(path)) throw IoError(path, "colour image not found");
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) throw IoError(path, "cannot read the colour image (missing or not an image)");
  if (image.size() != expected_size) {
    throw DataError(path + ": image size " + std::to_string(image.cols) + "x" +
                    std::to_string(image.rows) + " != calibration size " +
                    std::to_string(expected_size.width) + "x" +
                    std::to_string(expected_size.height));
  }
  return image;
}

cv::Mat loadDepthImage(const std::string& path, const cv::Size& expected_size, double depth_scale) {
  if (!fileExists(path)) throw IoError(path, "depth image not found");
  cv::Mat depth = cv::imread(path, cv::IMREAD_ANYDEPTH);
  if (depth.empty()) throw IoError(path, "cannot read the depth image (missing or not an image)");
  if (depth.type() != CV_16UC1) {
    throw IoError(path, "depth image is " + cv::typeToString(depth.type()) +
                            ", expected 16-bit single channel (CV_16UC1)");
  }
  if (depth.size() != expected_size) {
    throw DataError(path + ": depth size " + std::to_string(depth.cols) + "x" +
                    std::to_string(depth.rows) + " != image size " +
                    std::to_string(expected_size.width) + "x" +
                    std::to_string(expected_size.height));
  }
  if (depth_scale == kMillimetresPerMetre) return depth;
  cv::Mat metres;
  depth.convertTo(metres, CV_32FC1, 1.0 / depth_scale);  // 0 (no depth) stays 0
  return metres;
}

}  // namespace

CameraCalibration readCameraCalibration(const std::string& path) {
  LineReader reader(path);
  CameraCalibration calibration;
  calibration.camera.T_robot_camera = defaultRobotToOpticalTransform();
  std::map<std::string, std::size_t> key_lines;  // key -> line where it was given
  std::string line;
  while (reader.next(line)) {
    if (isBlankOrComment(line)) continue;
    const TextFields fields(line, path, reader.lineNumber());
    const std::string key(fields[0]);
    const auto [previous, inserted] = key_lines.emplace(key, reader.lineNumber());
    if (!inserted) {
      fields.fail("duplicate key '" + key + "' (first given at line " +
                  std::to_string(previous->second) + ")");
    }
    applyCalibrationKey(key, fields, calibration);
  }
  for (const char* required : {"fx", "fy", "cx", "cy", "width", "height"}) {
    if (key_lines.count(required) == 0) {
      throw ParseError(path, 0, std::string("missing required key '") + required + "'");
    }
  }
  if (std::optional<std::string> error = calibration.camera.validate())
    throw ParseError(path, 0, *error);
  return calibration;
}

void writeCameraCalibration(const CameraCalibration& calibration, const std::string& path) {
  const CameraModel& camera = calibration.camera;
  if (std::optional<std::string> error = camera.validate()) {
    throw DataError("writing " + path + ": " + *error);
  }
  if (!(calibration.depth_scale > 0.0) || !std::isfinite(calibration.depth_scale)) {
    throw DataError("writing " + path + ": depth_scale = " +
                    std::to_string(calibration.depth_scale) + ", violated: > 0, finite");
  }
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) throw IoError(path, "cannot open for writing");
  out.imbue(std::locale::classic());
  out << std::setprecision(std::numeric_limits<double>::max_digits10);
  const Eigen::Quaterniond rotation(camera.T_robot_camera.linear());
  const Eigen::Vector3d& t = camera.T_robot_camera.translation();
  out << "# camera calibration: key value\n"
      << "fx " << camera.fx << "\nfy " << camera.fy << "\ncx " << camera.cx << "\ncy " << camera.cy
      << "\nwidth " << camera.image_size.width << "\nheight " << camera.image_size.height
      << "\ndepth_scale " << calibration.depth_scale << "\nT_robot_camera " << t.x() << ' ' << t.y()
      << ' ' << t.z() << ' ' << rotation.x() << ' ' << rotation.y() << ' ' << rotation.z() << ' '
      << rotation.w() << '\n';
  out.close();
  if (!out) throw IoError(path, "write failed (disk full or file system error?)");
}

Transform defaultRobotToOpticalTransform() {
  // Columns are the optical axes in robot coordinates: x_optical = -y_robot,
  // y_optical = -z_robot, z_optical = x_robot.
  Transform transform = Transform::Identity();
  transform.linear() << 0.0, 0.0, 1.0,  //
      -1.0, 0.0, 0.0,                   //
      0.0, -1.0, 0.0;
  return transform;
}

std::optional<std::string> TumRgbdOptions::validate() const {
  if (!(max_difference > 0.0) || !std::isfinite(max_difference)) {
    return optionViolation("TumRgbdOptions::max_difference", max_difference, "> 0, finite");
  }
  if (odometry_file.empty())
    return optionViolation("TumRgbdOptions::odometry_file", "''", "non-empty");
  if (laser_file.empty()) return optionViolation("TumRgbdOptions::laser_file", "''", "non-empty");
  if (calibration_file.empty()) {
    return optionViolation("TumRgbdOptions::calibration_file", "''", "non-empty");
  }
  return std::nullopt;
}

TumRgbdDataset::TumRgbdDataset(const std::string& folder, const TumRgbdOptions& options)
    : folder_(folder) {
  requireValid(options);
  AssociationOptions association;
  association.max_difference = options.max_difference;
  calibration_ = readCameraCalibration(inFolder(folder_, options.calibration_file));

  const std::string depth_path = inFolder(folder_, kDepthList);
  std::optional<std::vector<ImageListEntry>> depth;
  if (fileExists(depth_path)) depth = readImageList(depth_path);
  frames_ = framesFromImages(readImageList(inFolder(folder_, kRgbList)), depth, association);

  const std::string ground_truth_path = inFolder(folder_, kGroundTruthFile);
  if (fileExists(ground_truth_path)) {
    // TUM ground truth is the pose of the colour camera's optical frame; SensorData wants
    // T_world_robot, so the camera mount is removed: T_world_robot = T_world_camera *
    // T_camera_robot.
    const Transform camera_to_robot = calibration_.camera.T_robot_camera.inverse();
    const Trajectory ground_truth = readTumTrajectory(ground_truth_path);
    attachByStamp(frames_, stampsOf(ground_truth), ground_truth, association,
                  [&](Entry& entry, const StampedPose& pose) {
                    entry.ground_truth = pose.pose * camera_to_robot;
                  });
  }
  const std::string odometry_path = inFolder(folder_, options.odometry_file);
  if (fileExists(odometry_path)) {
    const Trajectory odometry = readTumTrajectory(odometry_path);
    attachByStamp(frames_, stampsOf(odometry), odometry, association,
                  [](Entry& entry, const StampedPose& pose) { entry.odometry = pose.pose; });
  }
  const std::string laser_path = inFolder(folder_, options.laser_file);
  if (fileExists(laser_path)) {
    const std::vector<StampedScan> scans = readLaserFile(laser_path);
    std::vector<double> scan_stamps;
    for (const StampedScan& scan : scans) scan_stamps.push_back(scan.stamp);
    attachByStamp(frames_, scan_stamps, scans, association,
                  [](Entry& entry, const StampedScan& scan) { entry.scan = scan.scan; });
  }
}

SensorData TumRgbdDataset::frame(std::size_t index) const {
  ENGRAM_CHECK(index < frames_.size(), "frame index ", index, " >= size() = ", frames_.size());
  const Entry& entry = frames_[index];
  SensorData data;
  data.id = static_cast<std::int64_t>(index) + 1;
  data.stamp = entry.stamp;
  data.camera = calibration_.camera;
  data.image = loadColorImage(inFolder(folder_, entry.rgb_file), calibration_.camera.image_size);
  if (entry.depth_file) {
    data.depth = loadDepthImage(inFolder(folder_, *entry.depth_file), data.image.size(),
                                calibration_.depth_scale);
  }
  data.ground_truth = entry.ground_truth;
  if (entry.odometry) {
    Odometry odometry;
    odometry.T_odom_robot = *entry.odometry;
    data.odometry = odometry;
  }
  if (entry.scan) data.scan = *entry.scan;
  return data;
}

}  // namespace engram::io
