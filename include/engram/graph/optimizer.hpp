// The pose-graph optimizer behind Rtabmap (algorithm notes section 6): TORO for robustness to
// poor initial guesses, Levenberg-Marquardt for the exact optimum, and the rejection of new
// links that the optimised map contradicts.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engram/core/ids.hpp"
#include "engram/core/pose_graph.hpp"
#include "engram/export.hpp"
#include "engram/graph/gauss_newton.hpp"
#include "engram/graph/optimization_result.hpp"
#include "engram/graph/toro.hpp"

namespace engram::graph {

/// Which solvers run, in order.
enum class OptimizerStrategy {
  kToro,                 ///< "toro": TORO alone (the paper's).
  kGaussNewton,          ///< "gn": Levenberg-Marquardt from the input poses.
  kToroThenGaussNewton,  ///< "toro+gn": TORO, then Levenberg-Marquardt from its result.
};

/// "toro", "gn", "toro+gn".
ENGRAM_EXPORT std::string_view toString(OptimizerStrategy strategy);
/// Inverse of toString(OptimizerStrategy); std::nullopt for an unknown name.
ENGRAM_EXPORT std::optional<OptimizerStrategy> optimizerStrategyFromString(std::string_view name);

struct ENGRAM_EXPORT OptimizerOptions {
  /// Default toro+gn: TORO reaches the right basin from poor guesses, Levenberg-Marquardt
  /// then makes the map the exact optimum.
  OptimizerStrategy strategy = OptimizerStrategy::kToroThenGaussNewton;
  /// TORO's options for strategy toro.
  ToroOptions toro;
  /// TORO's passes in toro+gn (>= 1; default 10; its other options are `toro`'s). There TORO
  /// only has to bring the map into the basin of the optimum for Levenberg-Marquardt, which
  /// 5 passes did on every benchmark graph where it matters (MIT, M3500, measured) and 100
  /// cost 10x more time for the same optimum.
  int toro_iterations_before_refinement = 10;
  GaussNewtonOptions gauss_newton;
  /// After optimising with new links, the new links whose error exceeds this many standard
  /// deviations on one of their axes are rejected; when none does, all are when the chi2 they
  /// added (with them at the optimum minus without them at the input poses) exceeds the
  /// chi2 quantile of their degrees of freedom at this many sigmas (they bent the rest of the
  /// graph). >= 0, 0 disables; default 3, the notes' value (RTAB-Map's RGBD/OptimizeMaxError).
  double rejection_sigmas = 3.0;

  std::optional<std::string> validate() const;
};

/// The optimizer interface: implement it to plug another solver into Rtabmap.
class ENGRAM_EXPORT Optimizer {
 public:
  virtual ~Optimizer();
  /// Optimises the poses of `graph` connected to `root`; `root` stays where it is and the
  /// other components keep their poses. `new_links` indexes the links of `graph` added since
  /// the poses were last optimised: those the result contradicts are rejected (see
  /// OptimizationResult::rejected_links). Precondition: `root` has a pose (checked).
  virtual OptimizationResult optimize(const PoseGraph& graph, NodeId root,
                                      const std::vector<std::size_t>& new_links) const = 0;
};

/// Engram's optimizer: the strategy of OptimizerOptions, then the rejection test.
class ENGRAM_EXPORT PoseGraphOptimizer final : public Optimizer {
 public:
  /// Throws InvalidOptionsError for invalid options.
  explicit PoseGraphOptimizer(OptimizerOptions options = {});

  OptimizationResult optimize(const PoseGraph& graph, NodeId root,
                              const std::vector<std::size_t>& new_links) const override;
  const OptimizerOptions& options() const { return options_; }

 private:
  OptimizerOptions options_;
};

/// The chi2 value that a chi2 variable with `dof` degrees of freedom exceeds with the
/// probability of a standard normal exceeding `sigmas` (Wilson-Hilferty approximation, within
/// 5 % of the exact quantile; 15.9 for 3 dof and 3 sigmas, 21.9 for 6).
ENGRAM_EXPORT double chi2Quantile(int dof, double sigmas);

/// The error of `link` at the given poses in standard deviations: the largest over its axes
/// of |e_d| / sigma_d, with e the g2o error (engram::linkError) and sigma_d the marginal
/// standard deviation sqrt((Omega^-1)_dd) over the axes its information constrains (x, y,
/// theta in 2D).
ENGRAM_EXPORT double linkErrorInSigmas(GraphDimension dimension, const Transform& T_world_from,
                                       const Transform& T_world_to, const Link& link);

}  // namespace engram::graph
