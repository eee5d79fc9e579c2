// The offline global optimisation of a whole map graph (algorithm notes section 6; the paper's
// global map): every node and link, each session in its own odometry frame.
#pragma once

#include "engram/core/pose_graph.hpp"
#include "engram/export.hpp"
#include "engram/graph/optimization_result.hpp"
#include "engram/graph/optimizer.hpp"

namespace engram::graph {

/// The offline global optimisation of a whole map graph (e.g. storage::loadStoredGraph's) by
/// `optimizer`: the component of the newest node, rooted there, starting from chainedPoses
/// (each session's odometry poses are in their own frame). Sessions not joined to the newest
/// one keep their poses; chi2_initial is that of the chained guess.
ENGRAM_EXPORT OptimizationResult optimizeGlobalGraph(const PoseGraph& graph,
                                                     const Optimizer& optimizer);
/// The same with a PoseGraphOptimizer of `options`.
ENGRAM_EXPORT OptimizationResult optimizeGlobalGraph(const PoseGraph& graph,
                                                     const OptimizerOptions& options = {});

}  // namespace engram::graph
