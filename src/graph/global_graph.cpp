#include "engram/graph/global_graph.hpp"

#include "engram/graph/components.hpp"

namespace engram::graph {

OptimizationResult optimizeGlobalGraph(const PoseGraph& graph, const Optimizer& optimizer) {
  if (graph.poses.empty()) {
    OptimizationResult result;
    result.converged = true;
    result.message = "the graph has no node";
    return result;
  }
  const NodeId root = newestNode(graph);
  PoseGraph start = graph;
  start.poses = chainedPoses(graph, root);
  return optimizer.optimize(start, root, {});
}

OptimizationResult optimizeGlobalGraph(const PoseGraph& graph, const OptimizerOptions& options) {
  return optimizeGlobalGraph(graph, PoseGraphOptimizer(options));
}

}  // namespace engram::graph
