#pragma once
// Dense continuous-time Lyapunov solvers.
//
//   controllability form:  A X + X A^T + Q = 0      ([H] eqs 51, 53)
//   observability form:    A^T X + X A + Q = 0      ([H] eqs 52, 54)
//
// Both solvers start from one real Schur form A = U T U^T (DGEES), which the
// caller may compute once and reuse for the two Gramians of a system.
// - Bartels-Stewart [Bartels & Stewart 1972, CACM 15(9)]: transform Q, solve
//   the quasi-triangular Sylvester equation with LAPACK DTRSYL3 (blocked,
//   level 3), transform back. O(n^3).
// - Hammarling's method [Hammarling 1982, IMA J. Numer. Anal. 2] for the
//   Cholesky factor when Q = G G^T (or G^T G) is given by a factor, as SLICOT
//   SB03OD/SB03OT do: the factor is computed directly, never the product, so
//   tiny Gramian eigenvalues (and Hankel singular values) keep their relative
//   accuracy. Complex arithmetic for the 2x2 blocks, as Hammarling 1982
//   sec. 5 treats complex eigenvalues; blocked after Kressner [ACM TOMS 34(1),
//   2008] so that the work is level-3 (one triangular Sylvester equation and
//   one small QR per block of 64 eigenvalues). O(n^3), about (2/3) n^3 flops:
//   both factors take half a DGEES of the same matrix at n = 1000 and 2000.

#include <Eigen/Dense>

#include "core/job_control.h"
#include "linalg/lapack.h"

namespace ase {

enum class LyapunovForm { kControllability, kObservability };

/// Bartels-Stewart with a precomputed real Schur form of A.
/// @pre Q symmetric (its symmetric part is used), lambda_i + lambda_j != 0.
/// @throws InvalidInput on wrong shapes; NumericalError when the equation is
///         singular to working precision (DTRSYL3 INFO = 1).
/// Cost: O(n^3) (two GEMM pairs and one DTRSYL3).
Eigen::MatrixXd solve_lyapunov(const lapack::RealSchur& schur,
                               const Eigen::Ref<const Eigen::MatrixXd>& Q, LyapunovForm form);

/// Bartels-Stewart, computing the real Schur form of A itself.
Eigen::MatrixXd solve_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& Q, LyapunovForm form);

/// Hammarling's method: returns L (n x n) with X = L L^T, where
///   controllability: A X + X A^T + G G^T = 0   (G is n x m, e.g. B)
///   observability:   A^T X + X A + G^T G = 0   (G is p x n, e.g. C)
/// L = U F with F triangular: lower for the observability form, upper for
/// the controllability form (so that F_o^T F_c is upper triangular). With
/// U = I (a Schur form that is already quasi-triangular) L = F.
/// @pre A Hurwitz (every eigenvalue has negative real part).
/// @throws InvalidInput when G has the wrong shape or A is not Hurwitz (the
///         message gives the largest real part).
/// Cost: O(n^3) given the Schur form (hammarling_factor, then one GEMM with
///       the Schur vectors unless they are the identity).
/// `ctl` (optional) is checked once per block of 64 eigenvalues: cancellation
/// takes effect inside the solve, not only between solves.
Eigen::MatrixXd lyapunov_factor(const lapack::RealSchur& schur,
                                const Eigen::Ref<const Eigen::MatrixXd>& G, LyapunovForm form,
                                const JobControl* ctl = nullptr);

/// The kernel of lyapunov_factor: for T upper quasi-triangular in Schur
/// canonical form and stable, and R0 (k x n), the real n x n factor F with
///   T^T Y + Y T = -R0^T R0,   Y = F F^T,
/// by Hammarling's method in complex arithmetic (each 2x2 block is
/// triangularized by a 2x2 unitary, so every step is a well-conditioned 1x1
/// step), blocked after Kressner (ACM TOMS 34(1), 2008): the steps of a block
/// of `block_size` columns (0: the default, 64) run on the block alone, and
/// their effect on the trailing columns is one triangular Sylvester equation
/// solved by recursive blocking (real GEMMs against T) and a QR of the new
/// right-hand side, whose row count stays min(k, n). block_size = 1 is the
/// unblocked method. O(n^3): about (2/3) n^3 flops of GEMM plus O(n^2 nb).
Eigen::MatrixXd hammarling_factor(const Eigen::Ref<const Eigen::MatrixXd>& T,
                                  const Eigen::Ref<const Eigen::MatrixXd>& R0,
                                  const JobControl* ctl = nullptr, int block_size = 0);

/// For tests: for T upper
/// quasi-triangular in Schur canonical form and stable, and R0 (k x n), returns
/// the upper triangular U with  T^T (U^T U) + (U^T U) T = -R0^T R0.
Eigen::MatrixXd hammarling_upper(const Eigen::Ref<const Eigen::MatrixXd>& T,
                                 const Eigen::Ref<const Eigen::MatrixXd>& R0);

/// Residual measures of a computed solution X.
struct LyapunovResidual {
  /// ||A X + X A^T + Q||_F / ||A||_F: the paper's normalized error ([H] eqs
  /// 76-77). Not scale invariant: it scales with ||X|| and with alpha.
  double eps = 0;
  /// ||A X + X A^T + Q||_F / (2 ||A||_F ||X||_F + ||Q||_F): scale invariant,
  /// of the order of n * machine epsilon for a backward-stable solver.
  double relative = 0;
  /// 0 when both norms are exact; else the number of random probes of
  /// their estimate (residual_in_original_coordinates).
  int probes = 0;
};
LyapunovResidual lyapunov_residual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                   const Eigen::Ref<const Eigen::MatrixXd>& X,
                                   const Eigen::Ref<const Eigen::MatrixXd>& Q, LyapunovForm form);

/// Largest real part of the eigenvalues in a Schur form.
double spectral_abscissa(const lapack::RealSchur& schur);

}  // namespace ase
