#include "engram/graph/optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>

#include "engram/core/check.hpp"
#include "engram/core/options.hpp"
#include "graph_checks.hpp"

namespace engram::graph {

std::string_view toString(OptimizerStrategy strategy) {
  switch (strategy) {
    case OptimizerStrategy::kToro: return "toro";
    case OptimizerStrategy::kGaussNewton: return "gn";
    case OptimizerStrategy::kToroThenGaussNewton: return "toro+gn";
  }
  return "unknown";
}

std::optional<OptimizerStrategy> optimizerStrategyFromString(std::string_view name) {
  for (OptimizerStrategy strategy : {OptimizerStrategy::kToro, OptimizerStrategy::kGaussNewton,
                                     OptimizerStrategy::kToroThenGaussNewton}) {
    if (toString(strategy) == name) return strategy;
  }
  return std::nullopt;
}

std::optional<std::string> OptimizerOptions::validate() const {
  if (auto problem = toro.validate()) return problem;
  if (toro_iterations_before_refinement < 1) {
    return optionViolation("OptimizerOptions::toro_iterations_before_refinement",
                           toro_iterations_before_refinement, ">= 1");
  }
  if (auto problem = gauss_newton.validate()) return problem;
  if (!(rejection_sigmas >= 0.0) || !std::isfinite(rejection_sigmas)) {
    return optionViolation("OptimizerOptions::rejection_sigmas", rejection_sigmas, ">= 0, finite");
  }
  return std::nullopt;
}

Optimizer::~Optimizer() = default;

PoseGraphOptimizer::PoseGraphOptimizer(OptimizerOptions options) : options_(std::move(options)) {
  requireValid(options_);
}

double linkErrorInSigmas(GraphDimension dimension, const Transform& T_world_from,
                         const Transform& T_world_to, const Link& link) {
  const Vector6d e = linkError(dimension, T_world_from, T_world_to, link.transform);
  // The axes the information constrains (2D: x, y, theta only).
  std::vector<int> axes;
  for (int d = 0; d < 6; ++d) {
    const bool planar_axis = d == 0 || d == 1 || d == 5;
    if ((dimension == GraphDimension::k3D || planar_axis) && link.information(d, d) > 0.0)
      axes.push_back(d);
  }
  const auto n = static_cast<Eigen::Index>(axes.size());
  if (n == 0) return 0.0;
  Eigen::MatrixXd omega(n, n);
  for (Eigen::Index r = 0; r < n; ++r) {
    for (Eigen::Index c = 0; c < n; ++c)
      omega(r, c) =
          link.information(axes[static_cast<std::size_t>(r)], axes[static_cast<std::size_t>(c)]);
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(omega);
  Eigen::VectorXd variances;
  if (llt.info() == Eigen::Success) {
    variances = llt.solve(Eigen::MatrixXd::Identity(n, n)).diagonal();
  } else {
    // Singular: the marginal deviation of some axis is unbounded; use the conditional ones,
    // 1 / sqrt(Omega_dd), which are finite and never larger.
    variances = omega.diagonal().cwiseInverse();
  }
  double worst = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double variance = variances(k);
    if (!(variance > 0.0)) continue;
    worst = std::max(worst, std::abs(e(axes[static_cast<std::size_t>(k)])) / std::sqrt(variance));
  }
  return worst;
}

double chi2Quantile(int dof, double sigmas) {
  // Wilson-Hilferty: (X / dof)^(1/3) is nearly normal with mean 1 - 2 / (9 dof) and variance
  // 2 / (9 dof); the quantile of the normal's `sigmas` (one-sided) point.
  const double n = static_cast<double>(dof);
  const double spread = std::sqrt(2.0 / (9.0 * n));
  const double root = 1.0 - 2.0 / (9.0 * n) + sigmas * spread;
  return n * root * root * root;
}

OptimizationResult PoseGraphOptimizer::optimize(const PoseGraph& graph, NodeId root,
                                                const std::vector<std::size_t>& new_links) const {
  ENGRAM_CHECK(graph.poses.count(root) == 1, "PoseGraphOptimizer: the root ", root, " has no pose");
  requireOptimizable(graph, "PoseGraphOptimizer");
  for (std::size_t index : new_links) {
    ENGRAM_CHECK(index < graph.links.size(), "PoseGraphOptimizer: new link index ", index,
                 " is out of range (", graph.links.size(), " links)");
  }
  OptimizationResult result;
  const bool toro = options_.strategy != OptimizerStrategy::kGaussNewton;
  const bool gauss_newton = options_.strategy != OptimizerStrategy::kToro;
  if (toro) {
    ToroOptions toro_options = options_.toro;
    if (gauss_newton) toro_options.iterations = options_.toro_iterations_before_refinement;
    result = optimizeToro(graph, root, toro_options);
  }
  if (gauss_newton) {
    OptimizationResult refined;
    if (toro) {
      PoseGraph start = graph;
      start.poses = result.poses;
      refined = optimizeGaussNewton(start, root, options_.gauss_newton);
      refined.chi2_initial = result.chi2_initial;
      refined.iterations += result.iterations;
      refined.message = "toro: " + result.message + "; gn: " + refined.message;
    } else {
      refined = optimizeGaussNewton(graph, root, options_.gauss_newton);
    }
    result = std::move(refined);
  }

  // The rejection of the notes: the new links beyond k sigma after optimising go. When none
  // is, the new links may still have bent the rest of the graph out of shape (a wrong loop
  // closure with a tight information passes its own test by pushing its error into the
  // odometry): the cost they added, chi2 with them at the optimum minus chi2 without them at
  // the input (the previous optimum), is chi2-distributed with their degrees of freedom when
  // they are right, so above its k sigma quantile they all go. A test on the total rather than
  // on every link's own error: among thousands of links some exceed k sigma by chance alone.
  if (options_.rejection_sigmas > 0.0 && !new_links.empty()) {
    for (std::size_t index : new_links) {
      const Link& link = graph.links[index];
      const auto from = result.poses.find(link.from);
      const auto to = result.poses.find(link.to);
      if (from == result.poses.end() || to == result.poses.end()) continue;
      if (linkErrorInSigmas(graph.dimension, from->second, to->second, link) >
          options_.rejection_sigmas) {
        result.rejected_links.push_back(index);
      }
    }
    if (result.rejected_links.empty()) {
      PoseGraph before = graph;
      before.links.clear();
      for (std::size_t k = 0; k < graph.links.size(); ++k) {
        if (std::find(new_links.begin(), new_links.end(), k) == new_links.end())
          before.links.push_back(graph.links[k]);
      }
      PoseGraph after = graph;
      after.poses = result.poses;
      const double added = chi2(after) - chi2(before);
      const int dof =
          static_cast<int>(new_links.size()) * (graph.dimension == GraphDimension::k2D ? 3 : 6);
      const double limit = chi2Quantile(dof, options_.rejection_sigmas);
      if (added > limit) {
        result.rejected_links = new_links;
        std::ostringstream message;
        message << "; the new link(s) added chi2 " << added << " > " << limit;
        result.message += message.str();
      }
    }
  }
  std::sort(result.rejected_links.begin(), result.rejected_links.end());
  result.rejected_links.erase(
      std::unique(result.rejected_links.begin(), result.rejected_links.end()),
      result.rejected_links.end());
  if (!result.rejected_links.empty()) {
    // Keep the previous poses: the result is the input, unchanged.
    result.poses = graph.poses;
    result.chi2_final = result.chi2_initial;
    result.converged = false;
    std::ostringstream message;
    message << "; " << result.rejected_links.size() << " new link(s) beyond "
            << options_.rejection_sigmas << " sigma rejected, previous poses kept";
    result.message += message.str();
  }
  return result;
}

}  // namespace engram::graph
