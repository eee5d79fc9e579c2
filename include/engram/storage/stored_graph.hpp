// The whole map graph kept in a storage (LTM, WM and STM nodes alike), for the offline global
// optimisation of every node and link (graph::optimizeGlobalGraph).
#pragma once

#include "engram/core/pose_graph.hpp"
#include "engram/export.hpp"

namespace engram::storage {

class Storage;

/// Every stored node with its odometry pose (identity for nodes stored without odometry;
/// each session's poses are in that session's own odometry frame) and every stored link
/// between two stored nodes, each once. A 3D graph.
ENGRAM_EXPORT PoseGraph loadStoredGraph(const Storage& storage);

}  // namespace engram::storage
