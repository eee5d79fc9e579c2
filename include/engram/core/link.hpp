// Links: rigid constraints between two nodes of the map graph.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "engram/core/ids.hpp"
#include "engram/core/transform.hpp"
#include "engram/export.hpp"

namespace engram {

/// What produced a link (algorithm notes section 1).
enum class LinkKind {
  kNeighbor,              ///< Odometry between consecutive nodes of one session.
  kGlobalLoopClosure,     ///< Loop closure by place recognition: the Bayes filter's appearance
                          ///< hypothesis, or the scan search over WM (not near the pose).
  kProximityLoopClosure,  ///< Local loop closure by scan matching near the current pose.
  kMerged,                ///< Trace of a node merged into another by rehearsal.
};

/// "neighbor", "global_loop_closure", "proximity_loop_closure", "merged".
ENGRAM_EXPORT std::string_view toString(LinkKind kind);
/// Inverse of toString(LinkKind); std::nullopt for an unknown name.
ENGRAM_EXPORT std::optional<LinkKind> linkKindFromString(std::string_view name);

/// A rigid constraint from node `from` to node `to`: `transform` is T_from_to (the pose of
/// `to` in the frame of `from`), `information` the 6x6 inverse covariance of that measurement
/// in the order (x, y, z, rx, ry, rz), translation first.
struct ENGRAM_EXPORT Link {
  NodeId from = kInvalidNodeId;
  NodeId to = kInvalidNodeId;
  LinkKind kind = LinkKind::kNeighbor;
  Transform transform = Transform::Identity();
  Matrix6d information = Matrix6d::Identity();

  /// The same constraint seen from `to`: T_to_from, with the information matrix rotated into
  /// the new frame (first-order, exact for the translation-rotation block structure of SE(3)).
  Link inverse() const;

  /// Empty when the link is well formed; otherwise names the broken field: ids > 0 and
  /// distinct, a rigid finite transform, a symmetric positive semi-definite information.
  std::optional<std::string> validate() const;
};

}  // namespace engram
