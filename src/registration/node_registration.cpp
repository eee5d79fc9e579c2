#include "engram/registration/node_registration.hpp"

#include "engram/core/options.hpp"

namespace engram::registration {

std::optional<std::string> RegistrationOptions::validate() const {
  if (auto error = visual.validate()) return error;
  if (auto error = correlative.validate()) return error;
  return icp.validate();
}

namespace {

// (1 mm, 1 mrad)^-2: the plane constraint on z, roll and pitch, as registerScans2d states it.
constexpr double kPlaneInformation = 1e6;

RegistrationResult prefixed(RegistrationResult result, const char* step) {
  if (!result.accepted()) result.message = std::string(step) + ": " + result.message;
  return result;
}

}  // namespace

NodeRegistration registerNodes(const NodeGeometry& from, const NodeGeometry& to,
                               const std::vector<std::pair<int, int>>& correspondences,
                               const RegistrationOptions& options) {
  requireValid(options);
  NodeRegistration registration;
  registration.visual = registerVisual(from.visual, to.visual, correspondences, options.visual);
  registration.result = prefixed(registration.visual, "visual");
  if (!registration.visual.accepted() || !options.planar) return registration;

  // Notes section 5: on a plane, the loop closure has 3 DoF (x, y, yaw): z, roll and pitch
  // are known (zero), and their information says so.
  registration.result.transform = projectToPlane(registration.visual.transform);
  for (const int fixed : {2, 3, 4}) {
    registration.result.information.row(fixed).setZero();
    registration.result.information.col(fixed).setZero();
    registration.result.information(fixed, fixed) = kPlaneInformation;
  }
  if (!options.icp_refinement || from.scan.empty() || to.scan.empty()) return registration;
  registration.icp =
      registerScans2d(from.scan, to.scan, registration.result.transform, options.icp);
  registration.result = prefixed(*registration.icp, "icp");
  return registration;
}

}  // namespace engram::registration
