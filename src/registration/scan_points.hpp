// The valid returns of a laser scan in its robot frame (x, y). Private to the registration.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "engram/core/sensor_data.hpp"

namespace engram::registration {

/// LaserScan::toPoints() mapped by T_robot_laser. Throws DataError naming the scan `name` when
/// T_robot_laser is not a finite rigid transform.
std::vector<Eigen::Vector2f> robotFramePoints(const LaserScan& scan, const char* name);

}  // namespace engram::registration
