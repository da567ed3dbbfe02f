#pragma once
// Balanced truncation with time-scale conversion, [H] Hammerand et al. 2011,
// sec. VI, for stable and unstable models.
//
// Steps (each cited where it is implemented):
//  1. recast the model in tau = alpha t (time_scaling.h, [H] eqs 30-45);
//  2. split the recast model into its stable part and its unstable/marginal
//     part (stable_split.h, as SLICOT AB09MD); the unstable part is kept exactly;
//  3. Gramians of the stable part from one Schur form ([H] eqs 53-54);
//  4. a balancing (or balancing-free) projection of the stable part, by one of
//       kEig     the paper's method: eigenvectors T~ of W~c W~o ([H] eqs 59-64)
//       kSqrt    square root (Laub, Heath, Paige, Ward 1987; SLICOT AB09AD JOB='B')
//       kBfSqrt  balancing-free square root (Varga 1991; AB09AD JOB='N')
//       kSpa     singular perturbation approximation (Liu & Anderson 1989;
//                AB09BD): balanced realization, then residualization, DC gain kept;
//  5. mapped to the ORIGINAL time units by T = R T~ ([H] eq 63) and applied to
//     the original matrices ([H] eqs 65-68): A_r = W^T A V, B_r = W^T B,
//     C_r = C V, D_r = D, with V = R V~ c, W = R^{-1} W~ / c and
//     c = sqrt(alpha / beta), which makes the stable part balanced in the
//     original time units as well (W_c,r = W_o,r = diag(sigma)).
//
// The Hankel singular values reported are those of the original model
// (sigma = beta sigma~, [H] eq 62), so they do not depend on alpha.

#include <Eigen/Dense>

#include <optional>
#include <string>

#include "reduction/gramians.h"
#include "reduction/square_root.h"
#include "core/job_control.h"
#include "core/state_space.h"

namespace ase {

enum class BalanceMethod { kEig, kSqrt, kBfSqrt, kSpa };
std::string to_string(BalanceMethod m);
/// "eig", "sqrt", "bfsqrt", "spa". @throws InvalidInput otherwise.
BalanceMethod parse_balance_method(const std::string& text);

struct BalancedTruncationOptions {
  BalanceMethod method = BalanceMethod::kSqrt;
  /// Time-scale factor tau = alpha t ([H] eq 30). Must be > 0.
  double alpha = 1.0;
  /// Exactly one of the three order rules is used, in this priority:
  /// order: total order of the reduced model (kept unstable states included,
  ///        as SLICOT AB09MD's NR), must be >= the number of unstable states;
  /// hsv_tol: keep the stable states with sigma_i > hsv_tol;
  /// error_bound: the smallest order with 2 * sum_{i > r} sigma_i <= error_bound.
  /// (The rule itself is square_root.h's select_order, shared with the sparse path.)
  std::optional<int> order;
  std::optional<double> hsv_tol;
  std::optional<double> error_bound;
  OrderRule order_rule() const { return {order, hsv_tol, error_bound}; }
  /// Eigenvalues with Re(lambda) < stability_boundary (original time units)
  /// are "stable"; the rest are kept exactly (SLICOT AB09MD's ALPHA).
  double stability_boundary = 0.0;
  /// Eigenvalues within marginal_tol * ||D^-1 A~ D||_F of the boundary (D:
  /// DGEBAL's balancing, stable_split.h) count as unstable (poles on the
  /// imaginary axis are kept, never reduced).
  double marginal_tol = 1e-10;
  /// States whose sigma_i <= n * eps * sigma_1 are treated as uncontrollable
  /// or unobservable: they are never kept (the minimal-realization cut).
  LyapunovMethod lyapunov = LyapunovMethod::kHammarling;
};

struct ReductionDiagnostics {
  double cond_A_tilde = 0;   ///< 2-norm condition number of the full A~
  double eps_c = 0, eps_o = 0;                    ///< [H] eqs 76-77, stable part
  double rel_residual_c = 0, rel_residual_o = 0;  ///< scale-invariant residuals
  double sylvester_residual = 0;                  ///< of the stable/unstable split
  /// 0 when eps and the residuals are exact, else the Gaussian probes of
  /// their estimate (residual_in_original_coordinates).
  int residual_probes = 0;
  std::string time_scaling_note;
};

struct BalancedTruncationResult {
  StateSpace reduced;      ///< in the original time units
  Eigen::VectorXd hsv;     ///< all HSVs of the stable part, original units, descending
  int order = 0;           ///< states of the reduced model (stable kept + unstable)
  int stable_kept = 0;
  int stable_states = 0, unstable_states = 0;
  int minimal_order = 0;   ///< stable HSVs above n * eps * sigma_1
  double error_bound = 0;  ///< 2 * sum of the truncated stable HSVs
  double alpha = 1, beta = 1;
  BalanceMethod method = BalanceMethod::kSqrt;
  ReductionDiagnostics diagnostics;
  /// The projection in original coordinates: x ~ V x_r, x_r = W^T x (W^T V = I).
  /// For kSpa these span the balanced realization before residualization.
  Eigen::MatrixXd V, W;
  /// The stable part G_s of the model and of the reduced model (original time
  /// units; the reduced model's D goes with them). G - G_r = G_s - G_r,s exactly,
  /// since the unstable part is kept: error estimates use these.
  StateSpace stable_part, reduced_stable_part;
  /// The square-root balanced realization of the stable part at order
  /// balanced_order (original units): W_c = W_o = diag(hsv(1:balanced_order)).
  /// Its leading stable_kept states are the kSqrt truncation; used for the
  /// cancellation-free error estimate (estimate_truncation_error).
  StateSpace balanced_stable;
  /// The order of balanced_stable: the minimal order, less the trailing
  /// states whose bound 2 sum_{i > q} sigma_i is at most 1e-6 sigma_{r+1}
  /// (so the error estimate on it is within 1e-6, relative, of that on the
  /// minimal realization, since ||G - G_r|| >= sigma_{r+1}); the minimal
  /// order for kSpa. Only this many singular vectors are computed: a random
  /// 2000-state model has a minimal order of about 2000.
  int balanced_order = 0;
  /// 2 sum of the HSVs from balanced_order + 1 to minimal_order.
  double balanced_tail_bound = 0;
  std::string notes;  ///< warnings (order capped at the minimal order, ...)
};

/// @throws InvalidInput on an invalid model or options (no order rule, order
///         below the number of unstable states, alpha <= 0, ...), naming the
///         field; NumericalError when a LAPACK kernel fails; Cancelled via ctl.
/// Cost: O(n^3): two Schur forms (ordered split and, for kEig, none extra),
/// two Lyapunov factors, one SVD, and the projections.
BalancedTruncationResult balanced_truncation(const StateSpace& sys,
                                             const BalancedTruncationOptions& options,
                                             const JobControl* ctl = nullptr);

}  // namespace ase
