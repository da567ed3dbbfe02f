#pragma once
// Low-rank square-root balanced truncation of a large sparse descriptor model
// E x' = A x + B u, y = C x + D u (stable pencil, E nonsingular), with the
// time-scale conversion of [H] Hammerand, Gariffo, Roughen (2011) sec. III.
//
// Steps:
//  1. recast the model in tau = alpha t, keeping the descriptor form
//     (sparse_model.h: E~ = R^{-1} E R, A~ = R^{-1} A R / alpha, ...);
//  2. low-rank factors of the two Gramians of the recast pencil by LR-ADI
//     (lowrank_adi.h), sharing one set of shifts and the cached LU factors:
//       A~ P E~^T + E~ P A~^T + B~ B~^T = 0,     P ~ Z_c Z_c^T,
//       A~^T Q E~ + E~^T Q A~ + C~^T C~ = 0,     Q ~ Z_o Z_o^T;
//  3. the square-root method (Laub, Heath, Paige, Ward 1987; for descriptor
//     systems Stykel 2004, "Gramian-based model reduction for descriptor
//     systems", MCSS 16, and Penzl 2006 "Algorithms for model reduction of
//     large dynamical systems", LAA 415, sec. 4 (LRSRM)):
//       Z_o^T E~ Z_c = U S V^T,  T_l = Z_o U_r S_r^{-1/2},  T_r = Z_c V_r S_r^{-1/2};
//  4. mapped to the ORIGINAL time units as balanced_truncation.h does ([H]
//     eq 63): V = R T_r c, W = R^{-1} T_l / c, c = sqrt(alpha / beta), and
//       A_r = W^T A V,  B_r = W^T B,  C_r = C V,  D_r = D
//     (W^T E V = T_l^T E~ T_r = I up to rounding; it is divided out anyway:
//     A_r = (W^T E V)^{-1} W^T A V, B_r = (W^T E V)^{-1} W^T B).
// The Hankel singular values are beta * S (original units, [H] eq 62).
// Only as many as the factors' rank are computed: the error bound
// 2 * sum_{i > r} sigma_i covers the COMPUTED tail only; the neglected
// part is of the order of the ADI tolerance.

#include <Eigen/Dense>

#include <optional>
#include <string>

#include "core/job_control.h"
#include "reduction/square_root.h"
#include "sparse/lowrank_adi.h"
#include "sparse/sparse_model.h"
#include "core/state_space.h"

namespace ase {

struct LowRankBalancedTruncationOptions {
  /// Time-scale factor tau = alpha t ([H] eq 30). Must be > 0 and finite.
  double alpha = 1.0;
  /// Exactly one order rule is used, in this priority (as balanced_truncation.h):
  /// order (1 <= order), hsv_tol (keep sigma_i > hsv_tol), error_bound (the
  /// smallest r with 2 sum_{i > r} sigma_i <= error_bound, computed HSVs).
  /// The order is capped at the number of HSVs above rank * eps * sigma_1.
  std::optional<int> order;
  std::optional<double> hsv_tol;
  std::optional<double> error_bound;
  OrderRule order_rule() const { return {order, hsv_tol, error_bound}; }
  /// ADI options for both Gramians. With kPenzl the shifts are computed once
  /// (for the pencil, which the two equations share) and used for both.
  LowRankAdiOptions adi;
};

struct LowRankBalancedTruncationResult {
  StateSpace reduced;      ///< dense, original time units, no state kinds
  Eigen::VectorXd hsv;     ///< the computed HSVs (original units), descending
  int order = 0;
  /// 2 * sum of the computed HSVs beyond `order` (the bound of the computed part).
  double error_bound = 0;
  double alpha = 1, beta = 1;
  LowRankAdiResult adi_c, adi_o;  ///< factors of the recast model's Gramians
  /// Sparse LU factorizations of the whole job (both Gramians; with two
  /// solvers, see lowrank_balanced_truncation.cpp, their sum).
  int factorizations = 0;
  /// Projection in original coordinates: x ~ V x_r, x_r = W^T E x.
  Eigen::MatrixXd V, W;
  double projected_E_deviation = 0;  ///< ||W^T E V - I||_F
  std::string notes;
};

/// @throws InvalidInput on an invalid model or options (no order rule,
///   order < 1, alpha <= 0, ADI options), naming the field; what lowrank_adi
///   throws (singular E, singular shifted matrices, no convergence);
///   NumericalError when Z_o^T E Z_c is zero (no controllable and observable
///   part); Cancelled via ctl.
/// Cost: two LR-ADI runs (one sparse LU per distinct shift, shared), one
///   dense SVD of the k_o x k_c matrix Z_o^T E Z_c, O(n k r) projections.
LowRankBalancedTruncationResult lowrank_balanced_truncation(const SparseDescriptorModel& model,
                                                            const LowRankBalancedTruncationOptions& options,
                                                            const JobControl* ctl = nullptr);

/// Steps 3 and 4 for given factors Z_c, Z_o of two Gramians of the recast
/// pencil ts.model (the ordinary ones, or the band Gramians of
/// lowrank_frequency_limited.h): the SVD of Z_o^T E~ Z_c, the order by `rule`
/// (capped at the numerical rank, with a note), the bases and the reduced
/// model in the original coordinates and time units. `hsv` are beta times
/// the singular values; error_bound = 2 sum beyond the order (meaningful for
/// the ordinary Gramians only). `fn` names the caller in errors.
/// @throws NumericalError when Z_o^T E Z_c is zero.
struct LowRankSquareRoot {
  StateSpace reduced;
  Eigen::VectorXd hsv;
  int order = 0;
  double error_bound = 0;
  Eigen::MatrixXd V, W;
  double projected_E_deviation = 0;
  std::string notes;
};
LowRankSquareRoot lowrank_square_root(const SparseDescriptorModel& model, const SparseTimeScaledModel& ts,
                                      const Eigen::MatrixXd& Zc, const Eigen::MatrixXd& Zo, const OrderRule& rule,
                                      const std::string& fn);

}  // namespace ase
