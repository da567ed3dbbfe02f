#pragma once
// Frequency-limited balanced truncation of a large sparse descriptor model
// E x' = A x + B u, y = C x + D u (stable pencil, E nonsingular): the
// low-rank counterpart of reduction/frequency_limited.h.
//
// The band Gramians ([GJ] W. Gawronski and J.-N. Juang, Int. J. Systems
// Science 21(2), 1990; for descriptor systems and low-rank factors
// [BKS16] P. Benner, P. Kuerschner, J. Saak, "Frequency-limited balanced
// truncation with low-rank approximations", SIAM J. Sci. Comput. 38(1),
// A471-A499, 2016, eqs (2.3)-(2.4)) are the integrals over the band
// Omega = {w1 <= |v| <= w2}:
//   P_b = 1/(2 pi) int_Omega X(v) X(v)^H dv,  X(v) = (j v E - A)^-1 B,
//   Q_b = 1/(2 pi) int_Omega Y(v)^H Y(v) dv,  Y(v) = C (j v E - A)^-1,
// which with Omega = R are the Gramians of A P E^T + E P A^T + B B^T = 0 and
// A^T Q E + E^T Q A + C^T C = 0 (lowrank_adi.h). The integrand at -v is the
// complex conjugate of that at v, so
//   P_b = 1/pi int_{w1}^{w2} Re(X X^H) dv = 1/pi int [Re X, Im X][Re X, Im X]^T dv.
// [BKS16] approximate the matrix logarithm of [GJ]'s closed form by rational
// Krylov subspaces and solve a Lyapunov equation with an indefinite right-hand
// side; here the integral itself is computed, by adaptive Gauss-Kronrod
// (7, 15) quadrature (QUADPACK's qk15 rule, R. Piessens et al., "QUADPACK",
// Springer 1983, with a matrix-valued integrand): every node is one sparse
// complex LU of A - j v E (shifted_solver.h) and two solves with it (B, and
// C^T with the transpose), and contributes 2m columns to the factor of P_b
// and 2p to that of Q_b, all real. Why this way: the factors come out
// positive semidefinite by construction (sums of X X^H with positive Kronrod
// weights), the Kronrod-Gauss difference on every interval is an error
// estimate of the computed Gramians themselves (not of a residual), and a
// lightly damped mode inside the band is resolved by bisecting where it
// lies. The cost is one factorization per node, where the ADI needs one per
// shift.
//
// Partition: the band is first split geometrically (ratio 8) between
// 0.5 / rho(A^-1 E) and 2 rho(E^-1 A) (power iterations: the scales of the
// pencil's smallest and largest eigenvalues), so that poles spread over many
// decades (the rail models') each fall into an interval of their scale; a band
// up to infinity ends with [W, inf) mapped to u = W / v in (0, 1]; known
// very lightly damped poles (options.pole_hints) add breakpoints graded around
// their peaks. The
// interval with the largest estimated error is then bisected until the summed
// estimate is at most tol times the largest interval's ||P_I||_2 (a lower
// bound of ||P_b||_2, so the test is conservative), for both Gramians.
//
// The factors are then truncated by the square-root method on the recast
// pencil and mapped back ([H] sec. III, eq 63), as lowrank_balanced_truncation.h
// does for the ordinary Gramians; the band is divided by alpha in the recast
// time tau = alpha t. As for the dense method: no a-priori error bound, and
// the reduced model need not be stable (reported, not refused).

#include <Eigen/Dense>

#include <complex>
#include <string>
#include <vector>

#include "core/job_control.h"
#include "core/state_space.h"
#include "reduction/hinf_norm.h"
#include "sparse/lowrank_balanced_truncation.h"
#include "sparse/shifted_solver.h"
#include "sparse/sparse_model.h"

namespace ase {

/// The Gauss-Kronrod (7, 15) rule on [-1, 1] (QUADPACK qk15): 15 nodes in
/// ascending order, Kronrod weights, and the 7-point Gauss weights at the
/// Gauss nodes (0 at the 8 Kronrod-only nodes).
struct GaussKronrod15 {
  double node[15];
  double kronrod[15];
  double gauss[15];
};
const GaussKronrod15& gauss_kronrod15();

struct BandQuadratureOptions {
  /// The summed Kronrod-Gauss error estimate of each Gramian must be at most
  /// tol times its norm (a lower bound of it, see the header). In (0, 1).
  double tol = 1e-8;
  /// At most this many nodes (each one sparse complex LU). >= 15.
  int max_nodes = 3000;
  /// Columns of each interval's factor and of the final factors with singular
  /// values below compression_tol * s_1 are dropped (lowrank_adi.h's
  /// compress_columns; the Gramian changes by compression_tol^2 relatively).
  double compression_tol = 1.4901161193847656e-08;
  /// Approximate poles of the pencil (any, e.g. Ritz values or a reduced
  /// model's poles; in the pencil's units). Each one damped less than
  /// hint_damping inside a band adds breakpoints at Im(l) and
  /// Im(l) +- |Re(l)| 4^k, k = 0..2, so that its peak, |Re(l)| wide, starts
  /// inside panels of its own scale instead of being found by bisection.
  /// At most 200 are used, the least damped first. Measured (the tests): a
  /// zeta = 1e-3 mode among eleven of zeta = 0.05, 1605 nodes without hints,
  /// 1230 with every pole hinted at 0.3; the FE wing (309 states, 0:150 rad/s,
  /// the ADI's Ritz values as hints) 270 nodes without, 690 at 0.3: so only
  /// the peaks the geometric partition cannot resolve, zeta < 0.02 by default.
  std::vector<std::complex<double>> pole_hints;
  double hint_damping = 0.02;
};

struct BandGramianFactors {
  Eigen::MatrixXd Zc, Zo;      ///< P_b ~ Zc Zc^T, Q_b ~ Zo Zo^T, of the pencil given
  double error_c = 0, error_o = 0;  ///< summed Kronrod-Gauss estimates / ||P_b||_2 (||Q_b||_2)
  int nodes = 0;               ///< quadrature nodes = complex LU factorizations
  int intervals = 0;           ///< intervals of the final partition
  int bisections = 0;          ///< adaptive bisections after the initial partition
  int hints_used = 0;          ///< pole hints that added breakpoints
  double smallest_scale = 0;   ///< 1 / rho(A^-1 E) as estimated
  double largest_scale = 0;    ///< rho(E^-1 A) as estimated
};

/// The band Gramians' factors of the pencil (A, E) of `solver`, for the
/// input matrix B (n x m) and output matrix C (p x n), over `bands` (rad per
/// time unit of the pencil).
/// @throws InvalidInput on bad bands (validate_bands), shapes, non-finite B or
///   C, or options out of range; NumericalError "... did not converge:
///   estimated relative error e after N nodes" past options.max_nodes, or when
///   j v E - A is singular at a node; Cancelled via ctl.
/// Cost: per node one sparse complex LU and m + p solve pairs; per interval
///   one QR of n x 15 (2m) and of n x 15 (2p).
BandGramianFactors band_gramian_factors(ShiftedSparseSolver& solver, const Eigen::MatrixXd& B,
                                        const Eigen::MatrixXd& C, const std::vector<FrequencyBand>& bands,
                                        const BandQuadratureOptions& options = {}, const JobControl* ctl = nullptr);

struct LowRankFrequencyLimitedResult {
  StateSpace reduced;        ///< dense, original time units
  Eigen::VectorXd sigma;     ///< singular values of Zo^T E Zc (beta times, original units), descending
  int order = 0;
  double alpha = 1, beta = 1;
  BandGramianFactors factors;  ///< of the recast model (band / alpha)
  double reduced_max_real = 0; ///< largest real part of the reduced model's eigenvalues
  bool reduced_stable = false;
  Eigen::MatrixXd V, W;      ///< x ~ V x_r, x_r = W^T E x (original coordinates)
  double projected_E_deviation = 0;  ///< ||W^T E V - I||_F
  std::string notes;
};

/// Frequency-limited balanced truncation on the low-rank path. options.alpha
/// and options.order (or options.hsv_tol, on sigma) apply; options.error_bound
/// is refused (the method has no error bound), options.adi is not used.
/// @throws InvalidInput naming the problem (bad bands, no order rule or an
///   error_bound rule, alpha, E singular); what band_gramian_factors throws.
LowRankFrequencyLimitedResult lowrank_frequency_limited_truncation(const SparseDescriptorModel& model,
                                                                  const std::vector<FrequencyBand>& bands,
                                                                  const LowRankBalancedTruncationOptions& options,
                                                                  const BandQuadratureOptions& quadrature = {},
                                                                  const JobControl* ctl = nullptr);

}  // namespace ase
