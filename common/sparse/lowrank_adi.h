#pragma once
// Low-rank ADI for the generalized Lyapunov equations of a stable descriptor
// pencil (A, E), E nonsingular:
//   controllability:  A X E^T + E X A^T + G G^T = 0    (G = B, n x m)
//   observability:    A^T Y E + E^T Y A + G^T G = 0    (G = C, p x n; the
//                     first equation for (A^T, E^T, C^T), by transposed solves)
// with X ~ Z Z^T, Z real n x k, k << n.
//
// Sources:
// [P]   T. Penzl, "A cyclic low-rank Smith method for large sparse Lyapunov
//       equations", SIAM J. Sci. Comput. 21(4), 2000: the LR-ADI factor
//       iteration and the shift heuristic (sec. 5, Algorithm 5.1: Ritz values
//       of E^{-1}A and of (E^{-1}A)^{-1} by Arnoldi, then the min-max
//       selection lp_mnmx).
// [BKS] P. Benner, P. Kuerschner, J. Saak, "Efficient handling of complex
//       shift parameters in the low-rank ADI method", Numer. Algorithms 62,
//       2013, Algorithm 3: the residual-factor form
//         W_0 = G;  V_i = (A + p_i E)^{-1} W_{i-1};
//         real p_i:      W_i = W_{i-1} - 2 Re(p_i) E V_i,
//                        Z <- [Z, sqrt(-2 Re p_i) V_i];
//         pair p_i, p_{i+1} = conj(p_i):  gamma = 2 sqrt(-Re p_i),
//                        delta = Re p_i / Im p_i,
//                        W_{i+1} = W_{i-1} + gamma^2 E (Re V_i + delta Im V_i),
//                        Z <- [Z, gamma (Re V_i + delta Im V_i),
//                                 gamma sqrt(delta^2 + 1) Im V_i],
//       one complex solve per pair and a real factor; the residual is
//       A X_i E^T + E X_i A^T + G G^T = W_i W_i^T, so its 2-norm is
//       ||W_i^T W_i||_2 (an m x m eigenvalue problem).
// [BKS14] P. Benner, P. Kuerschner, J. Saak, "Self-generating and efficient
//       shift parameters in ADI methods for large Lyapunov and Sylvester
//       equations", ETNA 43, 2014: projection shifts (Ritz values of the pencil
//       projected onto the span of the latest ADI block).
//
// Shifts p lie in the open left half plane (Re p < 0); a complex shift is
// immediately followed by its conjugate.

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <complex>
#include <string>
#include <vector>

#include "core/termination.h"
#include "core/job_control.h"
#include "sparse/shifted_solver.h"

namespace ase {

enum class AdiEquation { kControllability, kObservability };

enum class AdiShiftStrategy {
  kPenzl,       ///< [P] heuristic, the selected shifts used cyclically
  kProjection,  ///< [BKS14]: Ritz values of the pencil projected onto span(G),
                ///< then, each time a set is used up, onto the latest ADI block
                ///< (last 2 m columns of Z); one new LU per iteration
  kGiven,       ///< LowRankAdiOptions::shifts, used cyclically
};

/// kProjection: the subspace the pencil is projected onto each time a shift
/// set is used up.
enum class AdiProjectionSpace {
  /// The latest ADI block until a shift set ends with the residual less than
  /// a factor 10 below the lowest at a set's end 25 or more iterations
  /// before, then the whole factor for the rest of the run (noted in
  /// LowRankAdiResult::notes). Switching at the first set that ends no lower
  /// than an earlier one was too eager: it switched the FE wing of
  /// sparse_wing.h, which the latest block converges, and there the shifts
  /// close to eigenvalues made the residual recurrence drift from the true
  /// residual (2.6e-12 true for 9.6e-14 measured; sigma_1 off by 1.6e-4).
  kAdaptive,
  kLatestBlock,  ///< the last 2 m columns of Z ([BKS14]'s choice)
  kWholeFactor,  ///< all of Z, column-compressed
};
std::string to_string(AdiShiftStrategy s);
/// "projection" or "penzl" ("given" shifts come with their values, not by name).
/// @throws InvalidInput naming the text.
AdiShiftStrategy parse_adi_shift_strategy(const std::string& text);

struct LowRankAdiOptions {
  /// Stop when ||W_i^T W_i||_2 <= tol * ||G^T G||_2 (relative residual 2-norm,
  /// ||R_i||_2 / ||G G^T||_2). Must be in (0, 1).
  double tol = 1e-10;
  /// Maximum number of shifts used (a complex pair counts two). Must be >= 1.
  /// Reaching it without convergence throws NumericalError.
  int max_iterations = 500;
  /// Projection shifts by default: on the FE wing of sparse_wing.h Penzl's
  /// cyclic set stalls above 1e-10 for the observability Gramian (4e-8 after
  /// 2000 iterations at n = 10009) where projection shifts converge in 113;
  /// on the rail models both converge (docs/benchmarks.md).
  AdiShiftStrategy shift_strategy = AdiShiftStrategy::kProjection;
  /// kGiven: Re p < 0, conjugate pairs adjacent.
  std::vector<std::complex<double>> shifts;
  /// [P] Algorithm 5.1: Arnoldi steps with E^{-1}A (k_+) and with A^{-1}E
  /// (k_-), and the number of shifts selected (l_0). k_+ + k_- > 2 l_0 is
  /// recommended; each must be >= 1 (k_+ and k_- are capped at n - 1).
  int penzl_kp = 50, penzl_km = 25, penzl_l0 = 20;
  /// Column compression of Z: singular values s_j < compression_tol * s_1 of
  /// Z are dropped (X changes by < compression_tol^2 ||X||_2, rounding level
  /// for the default sqrt(eps)). Applied at the end and whenever Z has more
  /// than max(compress_columns, 2 * its last compressed rank) columns.
  /// 0 disables compression. Must be in [0, 1).
  double compression_tol = 1.4901161193847656e-08;
  int compress_columns = 400;
  /// kProjection only. The latest block is cheap and best on the rail models
  /// (rail_1357: 50/46 iterations against 256/216 with the whole factor); it
  /// stalls on lightly damped or strongly non-normal pencils, where its few
  /// Ritz values are poor (many lie in the right half plane) and miss the
  /// modes the residual is made of. There the whole factor's Ritz values
  /// approximate those modes: NICONET iss converges in 475/531 iterations and
  /// ISS12A in 3477/2382 where the latest block had not after 3000 (docs/benchmarks.md).
  AdiProjectionSpace projection_space = AdiProjectionSpace::kAdaptive;
};

struct LowRankAdiResult {
  Eigen::MatrixXd Z;                ///< X ~ Z Z^T, real n x rank
  int iterations = 0;               ///< shifts used (a complex pair counts two)
  /// ||W_i^T W_i||_2 / ||G^T G||_2 after each real step and after each pair.
  std::vector<double> residual_history;
  double residual = 0;              ///< the last entry of residual_history
  std::vector<std::complex<double>> shifts_used;  ///< in order of use
  int columns_before_compression = 0;
  /// LU factorizations done by the solver so far (cache misses; with a solver
  /// shared between calls, e.g. by balanced truncation, the running total).
  int factorizations = 0;
  std::string notes;                ///< e.g. unstable Ritz values mirrored
  /// kConverged when the residual met tol; kMaxIterations (with the residual
  /// and tol in the message) when max_iterations came first: Z is then the
  /// factor reached, the caller decides (retry with other shifts, or fail).
  SolverSummary summary;
};

/// Solves the equation `eq` for the pencil held by `solver` (its A and E)
/// with right-hand side factor G (n x m for kControllability, p x n for
/// kObservability).
/// @pre the pencil is stable (Re lambda < 0 for all A v = lambda E v); E nonsingular.
/// @throws InvalidInput on a G of the wrong shape or non-finite, invalid
///   options (naming the field), given shifts with Re p >= 0 or unpaired
///   complex shifts, or a singular E ("E is singular"); NumericalError when a
///   shifted matrix A + p E is singular (naming p), when no stable Ritz
///   value is found; Cancelled via ctl (checked every iteration; progress,
///   reported every iteration, is the running maximum of log(residual)/log(tol)).
/// Cost per shift: one sparse LU of A + p E (cached per shift value; complex
///   for complex p), m sparse triangular solve pairs, one multiply by E, and
///   O(n m^2) for the residual; compression O(n k^2).
LowRankAdiResult lowrank_adi(ShiftedSparseSolver& solver, const Eigen::Ref<const Eigen::MatrixXd>& G,
                             AdiEquation eq, const LowRankAdiOptions& options = {},
                             const JobControl* ctl = nullptr);

/// Convenience overload: builds the solver for (A, E) (empty E = identity).
LowRankAdiResult lowrank_adi(const Eigen::SparseMatrix<double>& A, const Eigen::SparseMatrix<double>& E,
                             const Eigen::Ref<const Eigen::MatrixXd>& G, AdiEquation eq,
                             const LowRankAdiOptions& options = {}, const JobControl* ctl = nullptr);

/// [P] Algorithm 5.1: k_+ Arnoldi steps with E^{-1}A and k_- with A^{-1}E
/// (start vector: all ones), Ritz values R_+ and 1 / R_-; unstable ones are
/// mirrored to -|Re| + i Im (noted in *notes); then lp_mnmx selects l_0 (or
/// l_0 + 1, to complete a pair) shifts greedily minimising
/// max_{t in R} prod_j |(t - p_j) / (t + p_j)|.
/// @throws InvalidInput on bad k_+, k_-, l_0; NumericalError when E or A is
///   singular or no Ritz value is usable. Cost: (k_+ + k_-) sparse solves
///   and O(n (k_+^2 + k_-^2)) for the orthogonalization.
std::vector<std::complex<double>> penzl_shifts(ShiftedSparseSolver& solver, int kp, int km, int l0,
                                               std::string* notes = nullptr);

/// lp_mnmx of [P]: the greedy min-max selection of l0 shifts from the
/// candidate set (Re < 0, closed under conjugation up to rounding).
std::vector<std::complex<double>> penzl_minmax_selection(const std::vector<std::complex<double>>& candidates,
                                                         int l0);

/// Column compression: returns Z V_r where Z = Q R, R = U S V^T (DGEQRF +
/// DGESDD) and s_j >= rel_tol * s_1 for j <= r, so Z_r Z_r^T = Q U_r S_r^2
/// U_r^T Q^T (the best rank-r approximation of Z Z^T). O(n k^2).
Eigen::MatrixXd compress_columns(const Eigen::Ref<const Eigen::MatrixXd>& Z, double rel_tol);

}  // namespace ase
