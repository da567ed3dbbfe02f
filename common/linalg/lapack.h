#pragma once
// Thin, checked wrappers over the LAPACK kernels the numerics rely on
// (OpenBLAS's LAPACK, column-major). Every wrapper turns INFO != 0 into an
// ase::NumericalError naming the routine and INFO, once, here.

#include <Eigen/Dense>

#include <complex>
#include <functional>
#include <vector>

#include "core/blas_threads.h"

namespace ase::lapack {

/// Real Schur form A = U T U^T (DGEES, Francis double-shift QR, O(n^3)).
/// T is upper quasi-triangular in Schur canonical form (2x2 blocks have equal
/// diagonals and off-diagonals of opposite sign).
/// When `select` is given, the eigenvalues for which it returns true are moved
/// to the leading block (DGEES with SORT = 'S'), and `n_selected` says how many.
struct RealSchur {
  Eigen::MatrixXd T, U;
  Eigen::VectorXcd eigenvalues;  ///< in the order of the diagonal of T
  int n_selected = 0;
};
RealSchur real_schur(const Eigen::Ref<const Eigen::MatrixXd>& A,
                     const std::function<bool(std::complex<double>)>& select = nullptr);

/// Solves op(A) X + isgn X op(B) = scale C for X, A and B upper
/// quasi-triangular in Schur canonical form (DTRSYL3, the blocked level-3
/// variant of DTRSYL, LAPACK >= 3.10). Overwrites C with X and returns scale
/// (<= 1, chosen by LAPACK to avoid overflow).
/// @throws NumericalError when A and -isgn B have (nearly) common eigenvalues
///         (INFO = 1: LAPACK perturbed them) or on illegal arguments.
double trsyl(char trans_a, char trans_b, int isgn, const Eigen::Ref<const Eigen::MatrixXd>& A,
             const Eigen::Ref<const Eigen::MatrixXd>& B, Eigen::Ref<Eigen::MatrixXd> C);


}  // namespace ase::lapack

namespace ase::lapack {

/// Singular values, descending (DGESDD, JOBZ = 'N'). O(n^3).
Eigen::VectorXd singular_values(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// Thin SVD M = U diag(s) V^T (DGESDD, JOBZ = 'S'), s descending. O(n^3).
struct Svd {
  Eigen::MatrixXd U, V;
  Eigen::VectorXd s;
};
Svd svd(const Eigen::Ref<const Eigen::MatrixXd>& M);

}  // namespace ase::lapack

namespace ase::lapack {

/// The upper triangular (or trapezoidal) R of a QR factorization M = Q R,
/// min(m, n) x n (DGEQRF, blocked Householder). O(m n^2).
Eigen::MatrixXd qr_r(const Eigen::Ref<const Eigen::MatrixXd>& M);

}  // namespace ase::lapack

namespace ase::lapack {

/// R of the QR factorization of [A; B] for A and B both n x n upper
/// triangular (DTPQRT with L = M = N): R^T R = A^T A + B^T B. Overwrites A with
/// R. About (2/3) n^3 flops instead of (10/3) n^3 for a dense QR of [A; B].
void triangular_pair_qr(Eigen::MatrixXd& A, Eigen::MatrixXd& B);

}  // namespace ase::lapack

namespace ase::lapack {

/// LU factorization with partial pivoting P M = L U (DGETRF, O(n^3)) and the
/// reciprocal condition number of M in the 1-norm (DGECON, O(n^2)), as SLICOT
/// SB02MD estimates the conditioning of U11. An exactly singular M (DGETRF
/// INFO > 0) is not an error here: `singular` is set and rcond = 0, so the
/// caller can say what the singularity means.
struct Lu {
  Eigen::MatrixXd LU;     ///< L (unit lower) and U packed as DGETRF returns them
  std::vector<int> ipiv;  ///< 1-based pivot indices (DGETRF)
  double rcond = 0;       ///< 1 / (||M||_1 ||M^-1||_1), estimated
  bool singular = false;  ///< DGETRF found an exactly zero pivot
};
Lu lu_factor(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// Solves op(M) X = B with the factors of lu_factor (DGETRS); trans = 'N' or
/// 'T'. @throws NumericalError when the factorization is singular.
Eigen::MatrixXd lu_solve(const Lu& lu, char trans, const Eigen::Ref<const Eigen::MatrixXd>& B);

}  // namespace ase::lapack

namespace ase::lapack {

/// The thin Q (m x min(m, n), orthonormal columns) of M = Q R (DGEQRF +
/// DORGQR, blocked Householder). O(m n^2). For a basis of range(M), M should
/// have full column rank (no pivoting here).
Eigen::MatrixXd qr_q(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// ||D^{-1} M D||_F for LAPACK's diagonal balancing D of a square M (DGEBAL
/// with JOB = 'S': scaling only, powers of 2, so the eigenvalues and their
/// rounding are unchanged). For a badly scaled model (an FE wing's stiffness
/// and mass rows of 1e12 and 1) it is of the size of the spectrum where
/// ||M||_F is not: the scale of the eigenvalues' rounding errors. O(n^2) per
/// sweep, a few sweeps.
double balanced_frobenius_norm(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// LAPACK's diagonal balancing of a square M (DGEBAL with JOB = 'S'): the
/// scaling d, powers of 2, with D^{-1} M D of rows and columns of equal
/// 1-norm as far as powers of 2 allow (M itself is not changed). Exact in
/// floating point: applied to a state space, (D^{-1} A D, D^{-1} B, C D)
/// has the same transfer function, rounding included.
Eigen::VectorXd balancing_scaling(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// Eigenvalues of a square M (DGEEV, no eigenvectors): Hessenberg reduction
/// and the Francis QR algorithm, about 10 n^3 flops. Complex pairs adjacent,
/// positive imaginary part first.
/// @throws NumericalError when the QR algorithm fails to converge (INFO > 0).
Eigen::VectorXcd eigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& M);

/// Generalized eigenvalues lambda = alpha / beta of the pencil (A, B), A and B
/// n x n (DGGEV, no eigenvectors: Hessenberg-triangular reduction and the QZ
/// algorithm). beta = 0 marks an infinite eigenvalue.
/// @throws NumericalError when QZ fails to converge (INFO > 0).
struct GeneralizedEigenvalues {
  Eigen::VectorXcd alpha;
  Eigen::VectorXd beta;
};
GeneralizedEigenvalues generalized_eigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                               const Eigen::Ref<const Eigen::MatrixXd>& B);

}  // namespace ase::lapack

namespace ase::lapack {

/// The SVD of a square or tall M (m >= n) in two steps, for when all the
/// singular values are needed but only the leading singular vectors:
///  1. the constructor: M = Q B P^T with B upper bidiagonal (DGEBRD,
///     8/3 n^3 flops for a square M), then every singular value of B by the
///     dqds algorithm (DBDSQR without vectors, O(n^2), high relative accuracy);
///  2. leading_vectors(k): the k leading singular vector pairs of B, mapped
///     back by Q and P (DORMBR, 4 n^2 k flops), from either
///     - DBDSVDX: bisection and inverse iteration on the Golub-Kahan
///       tridiagonal, O(n k) plus reorthogonalization within clusters
///       (1.5 ms per vector at n = 2000, 0.75 ms at n = 1000), or
///     - DBDSDC: divide and conquer for every vector of B (0.20 s at
///       n = 2000, 0.037 s at n = 1000), of which k are kept;
///     kAuto takes DBDSDC when k > n / 16 (measured crossovers: k = 130 at
///     n = 2000, 50 at n = 1000).
/// DGESDD with vectors costs about 2.2x step 1 at n = 2000.
class PartialSvd {
 public:
  /// @throws InvalidInput when M has fewer rows than columns; NumericalError
  ///         when dqds does not converge.
  explicit PartialSvd(const Eigen::Ref<const Eigen::MatrixXd>& M);
  /// Descending.
  const Eigen::VectorXd& values() const { return s_; }
  /// U (m x k) and V (n x k) with M V = U diag(values().head(k)) up to
  /// rounding; 0 <= k <= n. @throws InvalidInput on a bad k, NumericalError
  /// when DBDSVDX fails.
  enum class VectorMethod { kAuto, kBisection, kDivideAndConquer };
  void leading_vectors(int k, Eigen::MatrixXd* U, Eigen::MatrixXd* V,
                       VectorMethod method = VectorMethod::kAuto) const;

 private:
  Eigen::MatrixXd a_;               // DGEBRD's output: B and the reflectors of Q and P
  std::vector<double> d_, e_, tauq_, taup_;
  Eigen::VectorXd s_;
};

}  // namespace ase::lapack

namespace ase::lapack {

/// C := alpha (A B^T + B A^T) + beta C on the lower triangle of C (DSYR2K,
/// UPLO = 'L', TRANS = 'N'); A and B n x k, C n x n. 2 n^2 k flops.
void syr2k_lower(double alpha, const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                 double beta, Eigen::Ref<Eigen::MatrixXd> C);

/// C := A^T A on the lower triangle of C (DSYRK, UPLO = 'L', TRANS = 'T');
/// A n x k, C k x k. n k^2 flops.
void gram_lower(const Eigen::Ref<const Eigen::MatrixXd>& A, Eigen::Ref<Eigen::MatrixXd> C);

/// The Frobenius norm of the symmetric matrix whose lower triangle is that
/// of S (the upper one is not read).
double symmetric_frobenius_norm_lower(const Eigen::Ref<const Eigen::MatrixXd>& S);

}  // namespace ase::lapack

namespace ase::lapack {

/// B := B T for T square triangular (DTRMM, SIDE = 'R'), upper or lower as
/// `upper` says; n^3 flops for B n x n, half a GEMM's. T's other triangle is
/// not read.
void multiply_by_triangular_right(Eigen::Ref<Eigen::MatrixXd> B, const Eigen::Ref<const Eigen::MatrixXd>& T,
                                  bool upper);
/// B := op(T) B for T square triangular (DTRMM, SIDE = 'L'), op(T) = T^T
/// when `transpose`; n^2 k flops for B n x k.
void multiply_by_triangular_left(Eigen::Ref<Eigen::MatrixXd> B, const Eigen::Ref<const Eigen::MatrixXd>& T,
                                 bool upper, bool transpose);

}  // namespace ase::lapack
