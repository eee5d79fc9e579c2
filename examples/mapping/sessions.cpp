#include "sessions.hpp"

#include <engram/io/carmen.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace mapping {
namespace {

bool endsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool moved(const engram::Transform& from, const engram::Transform& to, const MotionFilter& filter) {
  const engram::Transform delta = from.inverse() * to;
  return delta.translation().norm() >= filter.min_translation ||
         Eigen::AngleAxisd(delta.linear()).angle() >= filter.min_rotation;
}

}  // namespace

bool isCarmenLog(const std::string& path) {
  std::string name = path;
  for (const char* compressed : {".gz", ".bz2"}) {
    if (endsWith(name, compressed)) name.resize(name.size() - std::string(compressed).size());
  }
  return !std::filesystem::is_directory(path) && (endsWith(name, ".clf") || endsWith(name, ".log"));
}

Session::Session(const std::string& path, const MotionFilter& filter) : path_(path) {
  if (!isCarmenLog(path)) {
    tum_.emplace(path);
    return;
  }
  const engram::io::CarmenLog log = engram::io::readCarmenLog(path);
  std::optional<engram::Transform> last;
  for (const engram::io::CarmenLaser& laser : log.lasers) {
    // The rear laser sees the other side: the front (or robot) laser is the map's sensor.
    if (laser.source == engram::io::CarmenLaser::Source::kRearLaser) continue;
    engram::SensorData frame;
    frame.id = static_cast<std::int64_t>(laser_frames_.size()) + 1;
    frame.stamp = laser.logger_stamp;
    frame.scan = laser.scan;
    frame.odometry = engram::Odometry{};
    frame.odometry->T_odom_robot = laser.T_odom_robot;
    const bool keep = !last || moved(*last, laser.T_odom_robot, filter);
    if (keep) last = laser.T_odom_robot;
    processed_.push_back(keep);
    laser_frames_.push_back(std::move(frame));
  }
}

std::size_t Session::size() const {
  return tum_ ? tum_->size() : laser_frames_.size();
}

engram::SensorData Session::frame(std::size_t k) const {
  return tum_ ? tum_->frame(k) : laser_frames_.at(k);
}

std::size_t Session::processedCount() const {
  return processed_.empty()
             ? size()
             : static_cast<std::size_t>(std::count(processed_.begin(), processed_.end(), true));
}

}  // namespace mapping
