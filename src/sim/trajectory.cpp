#include "engram/sim/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "engram/core/check.hpp"

namespace engram::sim {
namespace {

Eigen::Vector2d direction(double heading) {
  return {std::cos(heading), std::sin(heading)};
}

// The unit normal to the left of a heading.
Eigen::Vector2d leftOf(double heading) {
  return {-std::sin(heading), std::cos(heading)};
}

// One piece of the motion: a straight leg (turn == 0) or a circular arc of `radius` turning by
// `turn` (radius 0: a turn on the spot). Both start at `from` facing `heading`.
struct Piece {
  Eigen::Vector2d from;
  double heading = 0.0;
  double length = 0.0;  // straight distance
  double turn = 0.0;    // signed angle of an arc
  double radius = 0.0;
  double duration = 0.0;

  Transform poseAfter(double time) const {
    const double fraction = duration > 0.0 ? std::clamp(time / duration, 0.0, 1.0) : 1.0;
    if (turn == 0.0) {
      const Eigen::Vector2d p = from + fraction * length * direction(heading);
      return makePlanarTransform(p.x(), p.y(), heading);
    }
    // Centre on the inner side; the robot stays at `radius` from it, tangent to the circle.
    const double side = turn > 0.0 ? 1.0 : -1.0;
    const Eigen::Vector2d centre = from + side * radius * leftOf(heading);
    const double angle = heading + fraction * turn;
    const Eigen::Vector2d p = centre - side * radius * leftOf(angle);
    return makePlanarTransform(p.x(), p.y(), normalizeAngle(angle));
  }
};

}  // namespace

std::vector<PoseSample> samplePath(const std::vector<Eigen::Vector2d>& waypoints,
                                   const MotionOptions& options, double start_stamp) {
  ENGRAM_CHECK(waypoints.size() >= 2, "samplePath: a path needs two waypoints, got ",
               waypoints.size());
  ENGRAM_CHECK(options.speed > 0.0 && options.turn_rate > 0.0 && options.rate_hz > 0.0,
               "samplePath: speed, turn_rate and rate_hz must be > 0");
  ENGRAM_CHECK(options.turn_radius >= 0.0, "samplePath: turn_radius must be >= 0, got ",
               options.turn_radius);
  const std::size_t legs = waypoints.size() - 1;
  std::vector<double> heading(legs), length(legs);
  for (std::size_t k = 0; k < legs; ++k) {
    const Eigen::Vector2d leg = waypoints[k + 1] - waypoints[k];
    length[k] = leg.norm();
    ENGRAM_CHECK(length[k] > 1e-9, "samplePath: waypoints ", k, " and ", k + 1,
                 " coincide; a leg needs a direction");
    heading[k] = std::atan2(leg.y(), leg.x());
  }

  // Each corner is rounded by the arc tangent to both legs. It starts and ends at the tangent
  // distance d = r tan(|turn| / 2) from the waypoint, with r = turn_radius, but d is at most r
  // and half of either leg: then the radius shrinks to fit, so sharp turns are tighter and a
  // U-turn is a turn on the spot, and the robot still comes within d of every waypoint. On the
  // arc the robot slows down so that its yaw rate stays <= turn_rate.
  std::vector<double> tangent(waypoints.size(), 0.0), radius(waypoints.size(), 0.0),
      turn(waypoints.size(), 0.0);
  for (std::size_t k = 1; k < legs; ++k) {  // the interior waypoints
    turn[k] = normalizeAngle(heading[k] - heading[k - 1]);
    const double half = 0.5 * std::abs(turn[k]);
    const double room = 0.5 * std::min(length[k - 1], length[k]);
    if (half < 1e-12) continue;
    const double tan_half = std::tan(half);
    tangent[k] = std::min({options.turn_radius * tan_half, options.turn_radius, room});
    radius[k] = std::isfinite(tan_half) && tan_half > 0.0 ? tangent[k] / tan_half : 0.0;
    if (M_PI_2 - half < 1e-9) tangent[k] = radius[k] = 0.0;  // a U-turn: on the spot
  }

  std::vector<Piece> pieces;
  for (std::size_t k = 0; k < legs; ++k) {
    const double straight = length[k] - tangent[k] - tangent[k + 1];
    Piece leg;
    leg.from = waypoints[k] + tangent[k] * direction(heading[k]);
    leg.heading = heading[k];
    leg.length = std::max(0.0, straight);
    leg.duration = leg.length / options.speed;
    pieces.push_back(leg);
    if (k + 1 < legs && turn[k + 1] != 0.0) {
      Piece arc;
      arc.from = waypoints[k + 1] - tangent[k + 1] * direction(heading[k]);
      arc.heading = heading[k];
      arc.turn = turn[k + 1];
      arc.radius = radius[k + 1];
      arc.duration = std::max(arc.radius * std::abs(arc.turn) / options.speed,
                              std::abs(arc.turn) / options.turn_rate);
      pieces.push_back(arc);
    }
  }
  double total = 0.0;
  for (const Piece& piece : pieces) total += piece.duration;

  const auto poseAt = [&](double time) {
    for (const Piece& piece : pieces) {
      if (time <= piece.duration || &piece == &pieces.back()) return piece.poseAfter(time);
      time -= piece.duration;
    }
    return Transform(Transform::Identity());  // unreachable: there is at least one piece
  };
  std::vector<PoseSample> samples;
  const double period = 1.0 / options.rate_hz;
  // A constant rate to the end: the robot waits at the last waypoint for the last frame.
  const auto frames = static_cast<long>(std::ceil(total / period - 1e-9));
  for (long k = 0; k <= frames; ++k)
    samples.push_back({start_stamp + k * period, poseAt(std::min(k * period, total))});
  return samples;
}

std::vector<Transform> integrateOdometry(const std::vector<PoseSample>& truth,
                                         const OdometryNoise& noise, Random& random) {
  std::vector<Transform> odometry;
  odometry.reserve(truth.size());
  Transform pose = Transform::Identity();
  for (std::size_t k = 0; k < truth.size(); ++k) {
    if (k > 0) {
      const Eigen::Vector3d delta =
          toPlanarVector(truth[k - 1].T_world_robot.inverse() * truth[k].T_world_robot);
      const double root_distance = std::sqrt(std::abs(delta.x()));
      const double root_angle = std::sqrt(std::abs(delta.z()));
      // Named draws: the order of evaluation of one expression's operands is unspecified.
      const double n1 = random.gaussian();
      const double n2 = random.gaussian();
      const double n3 = random.gaussian();
      const double n4 = random.gaussian();
      const double dx = delta.x() + noise.translation * root_distance * n1;
      const double dy = delta.y() + noise.lateral * root_distance * n2;
      const double dtheta = delta.z() + noise.rotation * root_angle * n3 +
                            noise.rotation_per_metre * root_distance * n4;
      pose = pose * makePlanarTransform(dx, dy, dtheta);
    }
    odometry.push_back(pose);
  }
  return odometry;
}

}  // namespace engram::sim
