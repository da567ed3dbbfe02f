#pragma once
// Sparse LU solves with the shifted matrices a A + b E of a descriptor pencil
// (A, E), for real or complex b, by UMFPACK (T. A. Davis, "Algorithm 832:
// UMFPACK V4.3, an unsymmetric-pattern multifrontal method", ACM TOMS 30(2),
// 2004): umfpack_di_* for real coefficients, umfpack_zi_* (packed complex) for
// complex ones. Factorizations are kept, keyed by (a, b), so a shift that
// repeats (cyclic ADI shifts, the two Gramians of balanced truncation, the
// Arnoldi runs of Penzl's heuristic) is factored once; the least recently
// used are freed beyond a bound. The symbolic analysis (ordering) is done once
// per arithmetic: every a A + b E has the union pattern of A and E.
//
// Symmetric pencils (A and E symmetric, as the rail models' are) factor real
// shifted matrices that are definite by CHOLMOD instead (T. A. Davis et al.,
// "Algorithm 887: CHOLMOD, supernodal sparse Cholesky factorization and
// update/downdate", ACM TOMS 35(3), 2008): L L^T of s (a A + b E), s = +-1
// by the sign of the diagonal, one symbolic analysis shared by every shift;
// a shifted matrix that turns out indefinite falls back to UMFPACK, and so
// do the later ones (each attempt costs a factorization).
//
// Used by the low-rank ADI method (lowrank_adi.h), its shift heuristics and
// the sparse frequency response (sparse_model.h).

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <complex>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace ase {

class ShiftedSparseSolver {
 public:
  /// A and E n x n; an E with 0 rows stands for the identity. The solver keeps
  /// copies of the matrices on the union of their sparsity patterns.
  /// @throws InvalidInput when A is not square or E is neither empty nor the
  ///         size of A. Cost: O(nnz(A) + nnz(E)).
  ShiftedSparseSolver(const Eigen::SparseMatrix<double>& A, const Eigen::SparseMatrix<double>& E);
  ~ShiftedSparseSolver();
  ShiftedSparseSolver(const ShiftedSparseSolver&) = delete;
  ShiftedSparseSolver& operator=(const ShiftedSparseSolver&) = delete;

  int n() const { return n_; }
  /// True when E was given empty (the identity).
  bool identity_E() const { return identity_E_; }

  /// X = (A + p E)^{-1} R, or (A + p E)^{-T} R when transpose (the plain
  /// transpose, not the conjugate one, also for complex p).
  /// @throws NumericalError "A + p E ... is singular" when UMFPACK reports a
  ///         zero pivot or the solution is not finite; InvalidInput when R
  ///         does not have n rows or is not finite. A small pivot ratio alone
  ///         is not an error (stiff models have them): see min_pivot_ratio().
  /// Cost: one sparse LU (cached) + O(nnz(L + U)) per column of R.
  Eigen::MatrixXd solve(double p, const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose = false);
  Eigen::MatrixXcd solve(std::complex<double> p, const Eigen::Ref<const Eigen::MatrixXcd>& R,
                         bool transpose = false);
  /// X = E^{-1} R (or E^{-T} R); the identity when E is empty.
  /// @throws NumericalError "E is singular ..." as solve does.
  Eigen::MatrixXd solve_E(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose = false);
  /// X = A^{-1} R (or A^{-T} R). @throws NumericalError "A is singular ...".
  Eigen::MatrixXd solve_A(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose = false);

  /// E R (E^T R when transpose); R itself when E is empty.
  Eigen::MatrixXd apply_E(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose = false) const;
  /// A R (A^T R when transpose).
  Eigen::MatrixXd apply_A(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose = false) const;

  /// The smallest UMFPACK pivot ratio min|u_ii| / max|u_ii| (Info[UMFPACK_RCOND],
  /// after UMFPACK's row scaling) over the factorizations so far: a rough
  /// inverse condition number of the shifted matrices (1 before any).
  double min_pivot_ratio() const { return min_pivot_ratio_; }
  /// Number of factorizations computed so far (cache misses), LU or Cholesky.
  int factorizations() const { return factorizations_; }
  /// How many of them were Cholesky factorizations (CHOLMOD).
  int cholesky_factorizations() const { return cholesky_factorizations_; }
  /// True when A and E are symmetric (E = I counts), so that definite real
  /// shifted matrices are factored by CHOLMOD.
  bool symmetric() const { return symmetric_; }
  /// Whether symmetric pencils use CHOLMOD (default true); false: UMFPACK
  /// for every matrix (for comparisons). Applies to factorizations to come.
  void set_use_cholesky(bool use) { use_cholesky_ = use; }
  /// Drops every cached factorization (frees the LU factors).
  void clear();
  /// At most this many factorizations are kept (least recently used ones
  /// are freed first); default 32. @throws InvalidInput when < 1.
  void set_max_cached_factorizations(int count);

 private:
  struct Factor;
  /// The factorization of a A + b E, computed on first use.
  Factor& factor(double a, std::complex<double> b);
  /// Column-by-column real UMFPACK solve with a cached factorization;
  /// `what` names the matrix in the error message.
  Eigen::MatrixXd solve_real(Factor& f, const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose,
                             const std::string& what);

  int n_ = 0;
  bool identity_E_ = false;
  double min_pivot_ratio_ = 1.0;
  Eigen::SparseMatrix<double> A_, E_;   // as given (E_ empty for the identity)
  std::vector<int> Ap_, Ai_;            // union pattern of A and E (CSC)
  std::vector<double> a_vals_, e_vals_; // A and E on that pattern
  std::map<std::pair<double, std::pair<double, double>>, std::unique_ptr<Factor>> cache_;
  int factorizations_ = 0;
  int cholesky_factorizations_ = 0;
  bool symmetric_ = false;
  bool use_cholesky_ = true;
  bool cholesky_failed_ = false;  // a shifted matrix was indefinite: UMFPACK from then on
  struct Cholmod;                  // CHOLMOD's workspace and symbolic factor
  std::unique_ptr<Cholmod> chol_;  // created on the first Cholesky attempt
  /// s (a A + b E) = L L^T by CHOLMOD into f (values set); false when it is
  /// not positive definite for either sign.
  bool cholesky(Factor& f);
  int max_cached_ = 32;
  uint64_t use_clock_ = 0;
  void* symbolic_real_ = nullptr;     // UMFPACK symbolic analyses of the union
  void* symbolic_complex_ = nullptr;  // pattern, shared by every shift
};

}  // namespace ase
