#include "sessions.hpp"

#include <engram/core/errors.hpp>
#include <engram/io/carmen.hpp>

#include <Eigen/Geometry>

#include <filesystem>
#include <utility>

namespace mapping {
namespace {

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool moved(const engram::Transform& from, const engram::Transform& to,
           const engram::registration::ScanOdometryOptions& options) {
  const engram::Transform delta = from.inverse() * to;
  return delta.translation().norm() >= options.keyframe_translation ||
         Eigen::AngleAxisd(delta.linear()).angle() >= options.keyframe_rotation;
}

}  // namespace

bool isCarmenLog(const std::string& path) {
  std::string name = path;
  for (const std::string compressed : {".gz", ".bz2"}) {
    if (endsWith(name, compressed)) name.resize(name.size() - compressed.size());
  }
  return !std::filesystem::is_directory(path) && (endsWith(name, ".clf") || endsWith(name, ".log"));
}

Session::Session(const std::string& path) : path_(path) {
  if (!isCarmenLog(path)) {
    tum_.emplace(path);
    return;
  }
  const engram::io::CarmenLog log = engram::io::readCarmenLog(path);
  for (const engram::io::CarmenLaser& laser : log.lasers) {
    // The rear laser sees the other side: the front (or robot) laser is the map's sensor.
    if (laser.source == engram::io::CarmenLaser::Source::kRearLaser) continue;
    engram::SensorData frame;
    frame.id = static_cast<std::int64_t>(laser_frames_.size()) + 1;
    frame.stamp = laser.logger_stamp;
    frame.scan = laser.scan;
    frame.odometry = engram::Odometry{};
    frame.odometry->T_odom_robot = laser.T_odom_robot;
    laser_frames_.push_back(std::move(frame));
  }
  if (laser_frames_.empty()) {
    throw engram::DataError(path +
                            ": no FLASER or ROBOTLASER1 line, violated: a CARMEN log "
                            "to map has front laser scans");
  }
}

std::size_t Session::size() const {
  return tum_ ? tum_->size() : laser_frames_.size();
}

engram::SensorData Session::frame(std::size_t k) const {
  return tum_ ? tum_->frame(k) : laser_frames_.at(k);
}

LaserFrontEnd::LaserFrontEnd(bool scan_odometry,
                             const engram::registration::ScanOdometryOptions& options)
    : scan_odometry_(scan_odometry), options_(options), odometry_(options) {}

bool LaserFrontEnd::track(engram::SensorData& frame) {
  ++tracked_;
  if (!scan_odometry_) {
    const engram::Transform& wheel = frame.odometry->T_odom_robot;
    const bool keyframe = !last_keyframe_ || moved(*last_keyframe_, wheel, options_);
    if (keyframe) {
      // The neighbour link's covariance: the error model of the wheels over the motion.
      if (last_keyframe_)
        frame.odometry->covariance = odometry_.wheelCovariance(last_keyframe_->inverse() * wheel);
      last_keyframe_ = wheel;
    }
    return keyframe;
  }
  const engram::registration::ScanOdometryPose pose =
      odometry_.track(frame.scan, frame.odometry->T_odom_robot);
  registered_ += pose.registered;
  frame.odometry->T_odom_robot = pose.pose;
  frame.odometry->covariance = pose.covariance;
  return pose.keyframe;
}

void LaserFrontEnd::reset() {
  odometry_.reset();
  last_keyframe_.reset();
}

}  // namespace mapping
