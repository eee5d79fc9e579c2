#include "sessions.hpp"

#include <engram/core/errors.hpp>
#include <engram/io/carmen.hpp>

#include <Eigen/Geometry>

#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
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

std::vector<Session> Session::open(const std::string& path, const std::vector<double>& split_at) {
  Session whole(path);
  if (split_at.empty()) return {std::move(whole)};
  if (!whole.laserOnly()) {
    throw engram::DataError(path + ": --split-at cuts CARMEN logs; this is a TUM RGB-D folder");
  }
  const std::vector<engram::SensorData>& frames = whole.laser_frames_;
  const double start = frames.front().stamp, end = frames.back().stamp;
  double previous = 0.0;
  for (const double cut : split_at) {
    if (!(cut > previous) || !(start + cut < end)) {
      char message[160];
      std::snprintf(message, sizeof message,
                    ": --split-at %g s, violated: increasing, within the log's %.1f s", cut,
                    end - start);
      throw engram::DataError(path + message);
    }
    previous = cut;
  }
  std::vector<Session> sessions;
  std::size_t k = 0;
  for (std::size_t piece = 0; piece <= split_at.size(); ++piece) {
    const double until = piece < split_at.size() ? start + split_at[piece]
                                                 : std::numeric_limits<double>::infinity();
    std::vector<engram::SensorData> part;
    std::optional<engram::Transform> origin;
    for (; k < frames.size() && frames[k].stamp < until; ++k) {
      engram::SensorData frame = frames[k];
      if (!origin) origin = frame.odometry->T_odom_robot.inverse();
      frame.odometry->T_odom_robot = *origin * frame.odometry->T_odom_robot;
      part.push_back(std::move(frame));
    }
    if (part.empty()) {
      throw engram::DataError(path + ": --split-at leaves session " + std::to_string(piece + 1) +
                              " without a laser line");
    }
    sessions.push_back(Session(path + " (session " + std::to_string(piece + 1) + ")",
                               std::move(part)));
  }
  return sessions;
}

std::size_t Session::size() const {
  return tum_ ? tum_->size() : laser_frames_.size();
}

engram::SensorData Session::frame(std::size_t k) const {
  return tum_ ? tum_->frame(k) : laser_frames_.at(k);
}

LaserFrontEnd::LaserFrontEnd(LaserOdometry odometry,
                             const engram::registration::ScanOdometryOptions& options)
    : mode_(odometry), options_(options), odometry_(options) {}

bool LaserFrontEnd::track(engram::SensorData& frame) {
  ++tracked_;
  if (mode_ == LaserOdometry::kWheels) {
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
      mode_ == LaserOdometry::kScans ? odometry_.track(frame.scan, frame.stamp)
                                     : odometry_.track(frame.scan, frame.odometry->T_odom_robot);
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
