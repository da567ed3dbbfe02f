#pragma once
// Alpha sweep, [H] sec. IX: recast the model for each time-scale factor alpha
// and measure how well conditioned the Gramian computation is.
//
// Per alpha (independent, run in parallel on a ThreadPool):
//   cond(A~) (2-norm, [H] Table 1, Figs 4, 10),
//   eps_c and, per requested output kind, eps_o ([H] eqs 76-77, Figs 5, 11),
//   the scale-invariant relative residuals (lyapunov.h),
//   the Hankel singular values per output kind (original units, eq 62),
//   optionally the sensitivity bound LHS/RHS of eqs 71-72 (Fig 3), under the
//   Table 1 perturbation (every non-identity entry of A and B changed by 1%).
// Unstable models: the quantities refer to the stable part (stable_split.h).
//
// Recommended alpha (documented criterion): the alpha minimizing
//   max(eps_c, eps_o(k) for every requested output kind k),
// i.e. eps_c and eps_o weighed equally as in [H] sec. X.B ("considering the
// controllability and observability Gramians equally"); with opposite trends
// this is their crossing. Ties within a factor 2 go to the smaller cond(A~).

#include <Eigen/Dense>

#include <optional>
#include <string>
#include <vector>

#include "reduction/conditioning.h"
#include "reduction/gramians.h"
#include "core/job_control.h"
#include "core/state_space.h"
#include "core/thread_pool.h"

namespace ase {

struct AlphaSweepOptions {
  /// Explicit alphas; when empty, `points` values log-spaced in [alpha_min, alpha_max].
  std::vector<double> alphas;
  double alpha_min = 1.0, alpha_max = 1e5;
  int points = 11;
  /// Output kinds to evaluate eps_o for; empty means the model's own output.
  /// Other kinds are derived by differentiating the output (with_output_kind).
  std::vector<OutputKind> output_kinds;
  LyapunovMethod lyapunov = LyapunovMethod::kHammarling;
  bool sensitivity = true;
  double perturbation = 0.01;  ///< relative change of A and B for LHS/RHS
  double stability_boundary = 0.0, marginal_tol = 1e-10;
};

struct OutputPoint {
  OutputKind kind = OutputKind::kUnspecified;
  double eps_o = 0, rel_residual_o = 0;
  Eigen::VectorXd hsv;  ///< original units, descending
};

struct AlphaPoint {
  double alpha = 1;
  double cond_A_tilde = 0;
  double eps_c = 0, rel_residual_c = 0;
  /// 0 when eps_c/eps_o are exact, else the probes of their estimate
  /// (residual_in_original_coordinates, above kExactResidualLimit states).
  int residual_probes = 0;
  std::vector<OutputPoint> outputs;
  std::optional<SensitivityBound> sensitivity;
  std::string error;  ///< non-empty when this alpha failed (others still run)
};

struct AlphaSweepResult {
  std::vector<AlphaPoint> points;
  double recommended_alpha = 1;
  std::string criterion;
  int stable_states = 0, unstable_states = 0;
  std::string note;
};

/// Resolves the alpha list of the options (log grid or the explicit list).
/// @throws InvalidInput when an alpha is not positive and finite or the grid
///         is malformed (points < 1, alpha_min > alpha_max).
std::vector<double> sweep_alphas(const AlphaSweepOptions& options);

/// @throws InvalidInput for an invalid model or options, or when every alpha failed.
/// Cost: O(K n^3) for K alphas, spread over the pool's workers.
AlphaSweepResult alpha_sweep(const StateSpace& sys, const AlphaSweepOptions& options,
                             ThreadPool* pool = nullptr, const JobControl* ctl = nullptr);

}  // namespace ase
