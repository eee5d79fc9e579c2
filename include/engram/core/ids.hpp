// Identifiers of nodes (places) and maps (mapping sessions).
#pragma once

#include <cstdint>

namespace engram {

/// Identifies a node of the map graph. Valid ids are > 0 and increase with time across
/// sessions; kInvalidNodeId (0) means "none" (e.g. no loop closure accepted).
using NodeId = std::int64_t;
inline constexpr NodeId kInvalidNodeId = 0;

/// Identifies a mapping session. The first session is 0; a new session (odometry reset, or a
/// database reopened by a new process) takes the next id.
using MapId = std::int32_t;

}  // namespace engram
