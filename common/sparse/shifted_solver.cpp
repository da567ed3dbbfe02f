#include "sparse/shifted_solver.h"

#include <cholmod.h>
#include <umfpack.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"

namespace ase {

namespace {

std::string umfpack_status_text(int status) {
  switch (status) {
    case UMFPACK_OK: return "ok";
    case UMFPACK_WARNING_singular_matrix: return "singular matrix (a zero pivot)";
    case UMFPACK_ERROR_out_of_memory: return "out of memory";
    case UMFPACK_ERROR_invalid_matrix: return "invalid matrix";
    case UMFPACK_ERROR_argument_missing: return "argument missing";
    default: return "status " + std::to_string(status);
  }
}

std::string shift_text(double a, std::complex<double> b) {
  std::ostringstream os;
  os.precision(17);
  if (a == 0) return "E";
  if (b == 0.0) return "A";
  os << "A + p E with p = " << b.real();
  if (b.imag() != 0) os << (b.imag() < 0 ? " - " : " + ") << std::abs(b.imag()) << "i";
  return os.str();
}

}  // namespace

struct ShiftedSparseSolver::Cholmod {
  cholmod_common common;
  cholmod_factor* symbolic = nullptr;  // the analysis every shift shares
  Cholmod() {
    cholmod_start(&common);
    common.print = 0;                        // failures are reported by status
    common.quick_return_if_not_posdef = 1;   // an indefinite matrix goes to UMFPACK
  }
  ~Cholmod() {
    if (symbolic != nullptr) cholmod_free_factor(&symbolic, &common);
    cholmod_finish(&common);
  }
};

struct ShiftedSparseSolver::Factor {
  bool complex = false;
  uint64_t last_use = 0;
  std::vector<double> values;  // real: nnz; complex: 2 nnz, packed (re, im)
  void* numeric = nullptr;
  cholmod_factor* chol = nullptr;  // L L^T = sign * (the matrix), or UMFPACK's numeric
  cholmod_common* common = nullptr;
  double sign = 1;
  ~Factor() {
    if (chol != nullptr) cholmod_free_factor(&chol, common);
    if (numeric != nullptr) {
      if (complex) {
        umfpack_zi_free_numeric(&numeric);
      } else {
        umfpack_di_free_numeric(&numeric);
      }
    }
  }
};

ShiftedSparseSolver::ShiftedSparseSolver(const Eigen::SparseMatrix<double>& A,
                                         const Eigen::SparseMatrix<double>& E)
    : A_(A), E_(E) {
  if (A.rows() != A.cols() || A.rows() == 0) {
    throw InvalidInput("ShiftedSparseSolver: A is " + std::to_string(A.rows()) + " x " +
                       std::to_string(A.cols()) + ", expected square and non-empty");
  }
  n_ = static_cast<int>(A.rows());
  identity_E_ = E.rows() == 0;
  if (!identity_E_ && (E.rows() != n_ || E.cols() != n_)) {
    throw InvalidInput("ShiftedSparseSolver: E is " + std::to_string(E.rows()) + " x " +
                       std::to_string(E.cols()) + ", A is " + std::to_string(n_) + " x " +
                       std::to_string(n_));
  }
  A_.makeCompressed();
  Eigen::SparseMatrix<double> Em = identity_E_ ? Eigen::SparseMatrix<double>(n_, n_) : E_;
  if (identity_E_) Em.setIdentity();
  Em.makeCompressed();
  // Union pattern, column by column (both inputs have sorted row indices
  // once compressed; Eigen keeps inner indices sorted).
  const auto symmetric = [](const Eigen::SparseMatrix<double>& M) {
    return (M - Eigen::SparseMatrix<double>(M.transpose())).norm() == 0.0;
  };
  symmetric_ = symmetric(A_) && symmetric(Em);
  Ap_.assign(n_ + 1, 0);
  for (int j = 0; j < n_; ++j) {
    Eigen::SparseMatrix<double>::InnerIterator ia(A_, j), ie(Em, j);
    while (ia || ie) {
      int row;
      double va = 0, ve = 0;
      if (ia && (!ie || ia.row() < ie.row())) {
        row = static_cast<int>(ia.row());
        va = ia.value();
        ++ia;
      } else if (ie && (!ia || ie.row() < ia.row())) {
        row = static_cast<int>(ie.row());
        ve = ie.value();
        ++ie;
      } else {
        row = static_cast<int>(ia.row());
        va = ia.value();
        ve = ie.value();
        ++ia;
        ++ie;
      }
      // Duplicate entries cannot occur in a compressed Eigen matrix.
      Ai_.push_back(row);
      a_vals_.push_back(va);
      e_vals_.push_back(ve);
    }
    Ap_[j + 1] = static_cast<int>(Ai_.size());
  }
}

ShiftedSparseSolver::~ShiftedSparseSolver() {
  cache_.clear();
  if (symbolic_real_ != nullptr) umfpack_di_free_symbolic(&symbolic_real_);
  if (symbolic_complex_ != nullptr) umfpack_zi_free_symbolic(&symbolic_complex_);
}

void ShiftedSparseSolver::clear() { cache_.clear(); }

void ShiftedSparseSolver::set_max_cached_factorizations(int count) {
  if (count < 1) {
    throw InvalidInput("ShiftedSparseSolver: max cached factorizations = " + std::to_string(count) +
                       " must be >= 1");
  }
  max_cached_ = count;
}

ShiftedSparseSolver::Factor& ShiftedSparseSolver::factor(double a, std::complex<double> b) {
  const auto key = std::make_pair(a, std::make_pair(b.real(), b.imag()));
  auto it = cache_.find(key);
  if (it != cache_.end()) {
    it->second->last_use = ++use_clock_;
    return *it->second;
  }

  // Least recently used factorizations go first when the cache is full
  // (projection shifts bring a new shift every iteration).
  while (static_cast<int>(cache_.size()) >= max_cached_) {
    auto lru = cache_.begin();
    for (auto c = cache_.begin(); c != cache_.end(); ++c)
      if (c->second->last_use < lru->second->last_use) lru = c;
    cache_.erase(lru);
  }
  auto f = std::make_unique<Factor>();
  f->complex = b.imag() != 0;
  const std::size_t nnz = Ai_.size();
  double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
  int status = UMFPACK_OK;
  const std::string what = shift_text(a, b);
  // Every shifted matrix has the same (union) pattern: the symbolic analysis
  // (fill-reducing column ordering, the expensive part for models with a few
  // dense columns such as gust or actuator inputs) is done once per
  // arithmetic and reused for every shift, as UMFPACK allows.
  if (f->complex) {
    umfpack_zi_defaults(control);
    f->values.resize(2 * nnz);
    for (std::size_t k = 0; k < nnz; ++k) {
      f->values[2 * k] = a * a_vals_[k] + b.real() * e_vals_[k];
      f->values[2 * k + 1] = b.imag() * e_vals_[k];
    }
    if (symbolic_complex_ == nullptr) {
      status = umfpack_zi_symbolic(n_, n_, Ap_.data(), Ai_.data(), f->values.data(), nullptr,
                                   &symbolic_complex_, control, info);
    }
    if (status == UMFPACK_OK) {
      status = umfpack_zi_numeric(Ap_.data(), Ai_.data(), f->values.data(), nullptr, symbolic_complex_,
                                  &f->numeric, control, info);
    }
  } else {
    umfpack_di_defaults(control);
    f->values.resize(nnz);
    for (std::size_t k = 0; k < nnz; ++k) f->values[k] = a * a_vals_[k] + b.real() * e_vals_[k];
  }
  // After one indefinite shifted matrix the pencil's others go to UMFPACK
  // directly: an attempt costs a factorization.
  if (!f->complex && symmetric_ && use_cholesky_ && !cholesky_failed_ && a != 0 && b != 0.0) {
    cholesky_failed_ = !cholesky(*f);
  }
  if (f->chol != nullptr) {
    ++cholesky_factorizations_;
    f->values = std::vector<double>();  // the solves need only L
  } else if (!f->complex) {
    // A or E alone (Penzl's Arnoldi, the E check) get their own analysis:
    // their structural zeros (q' = v rows of a first-order form have no
    // diagonal in A) make the shifted matrices' ordering a poor one for them
    // (measured: 19 s instead of 0.03 s for A of a 20000-state wing).
    const bool own = a == 0 || b == 0.0;
    void* symbolic = own ? nullptr : symbolic_real_;
    if (symbolic == nullptr) {
      status = umfpack_di_symbolic(n_, n_, Ap_.data(), Ai_.data(), f->values.data(), &symbolic, control, info);
      if (!own) symbolic_real_ = symbolic;
    }
    if (status == UMFPACK_OK) {
      status = umfpack_di_numeric(Ap_.data(), Ai_.data(), f->values.data(), symbolic, &f->numeric, control,
                                  info);
    }
    if (own && symbolic != nullptr) umfpack_di_free_symbolic(&symbolic);
  }
  if (status == UMFPACK_WARNING_singular_matrix) {
    throw NumericalError("ShiftedSparseSolver: " + what + " is singular (UMFPACK: zero pivot in the LU "
                         "factorization of the " + std::to_string(n_) + " x " + std::to_string(n_) +
                         " matrix)");
  }
  if (status != UMFPACK_OK) {
    throw NumericalError("ShiftedSparseSolver: UMFPACK failed to factor " + what + ": " +
                         umfpack_status_text(status));
  }
  // The pivot ratio is a condition indicator, not a singularity test: a
  // stiff FE model (eigenvalues spread over 10^15 and more) has tiny ratios
  // yet backward-stable solves, which is all ADI needs. Only an exact zero
  // pivot (above) or a non-finite solution (solve_real / solve) is an error;
  // the smallest ratio is kept for the diagnostics (CHOLMOD's:
  // (min diag L / max diag L)^2, cholmod_rcond).
  const double rcond = f->chol != nullptr ? cholmod_rcond(f->chol, &chol_->common) : info[UMFPACK_RCOND];
  if (std::isfinite(rcond)) min_pivot_ratio_ = std::min(min_pivot_ratio_, rcond);
  ++factorizations_;
  f->last_use = ++use_clock_;
  Factor& ref = *f;
  cache_.emplace(key, std::move(f));
  return ref;
}

bool ShiftedSparseSolver::cholesky(Factor& f) {
  // Definite only if the diagonal has one sign throughout (a necessary
  // condition; the factorization decides).
  bool positive = true, negative = true;
  for (int j = 0; j < n_ && (positive || negative); ++j) {
    double d = 0;
    for (int k = Ap_[j]; k < Ap_[j + 1]; ++k)
      if (Ai_[k] == j) d = f.values[k];
    positive = positive && d > 0;
    negative = negative && d < 0;
  }
  if (!positive && !negative) return false;
  if (!chol_) chol_ = std::make_unique<Cholmod>();
  cholmod_common& c = chol_->common;
  const double sign = positive ? 1.0 : -1.0;
  std::vector<double> x(f.values.size());
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = sign * f.values[k];
  // The union pattern as a CHOLMOD matrix whose lower triangle is used.
  cholmod_sparse S{};
  S.nrow = S.ncol = static_cast<size_t>(n_);
  S.nzmax = Ai_.size();
  S.p = Ap_.data();
  S.i = Ai_.data();
  S.x = x.data();
  S.stype = -1;
  S.itype = CHOLMOD_INT;
  S.xtype = CHOLMOD_REAL;
  S.dtype = CHOLMOD_DOUBLE;
  S.sorted = 1;
  S.packed = 1;
  if (chol_->symbolic == nullptr) {
    chol_->symbolic = cholmod_analyze(&S, &c);
    if (chol_->symbolic == nullptr) return false;
  }
  cholmod_factor* L = cholmod_copy_factor(chol_->symbolic, &c);
  if (L == nullptr) return false;
  cholmod_factorize(&S, L, &c);
  bool definite = c.status == CHOLMOD_OK && L->minor == L->n;
  if (definite && !L->is_ll) {
    // The simplicial method computes L D L^T, which exists (without
    // pivoting) for indefinite matrices too: definite iff D > 0. D is the
    // first entry of each column.
    const int* p = static_cast<const int*>(L->p);
    const double* v = static_cast<const double*>(L->x);
    for (size_t j = 0; j < L->n && definite; ++j) definite = v[p[j]] > 0;
  }
  if (!definite) {
    cholmod_free_factor(&L, &c);
    return false;
  }
  f.chol = L;
  f.common = &c;
  f.sign = sign;
  return true;
}

namespace {

std::string singular_text(const std::string& what) {
  return "ShiftedSparseSolver: " + what + " is singular to working precision (the solution "
         "overflowed)";
}

void check_rhs(const char* fn, Eigen::Index rows, int n, bool finite) {
  if (rows != n) {
    throw InvalidInput(std::string("ShiftedSparseSolver::") + fn + ": right-hand side has " +
                       std::to_string(rows) + " rows, the matrices " + std::to_string(n));
  }
  if (!finite) throw InvalidInput(std::string("ShiftedSparseSolver::") + fn + ": right-hand side is not finite");
}

// Solves column by column with one UMFPACK call `solve_column(x, b)` each
// (umfpack_di_solve / umfpack_zi_solve), checking the status and that the
// solution is finite (a singular factor gives Inf/NaN, not an error).
template <typename Matrix, typename SolveColumn>
Matrix solve_columns(const Eigen::Ref<const Matrix>& R, int n, const std::string& what,
                     SolveColumn solve_column) {
  Matrix X(n, R.cols());
  Eigen::Matrix<typename Matrix::Scalar, Eigen::Dynamic, 1> b(n);
  for (Eigen::Index j = 0; j < R.cols(); ++j) {
    b = R.col(j);
    const int status = solve_column(X.col(j).data(), b.data());
    if (status != UMFPACK_OK) {
      throw NumericalError("ShiftedSparseSolver: UMFPACK solve with " + what + " failed: " +
                           umfpack_status_text(status));
    }
    if (!X.col(j).allFinite()) throw NumericalError(singular_text(what));
  }
  return X;
}

}  // namespace

Eigen::MatrixXd ShiftedSparseSolver::solve_real(Factor& f, const Eigen::Ref<const Eigen::MatrixXd>& R,
                                                bool transpose, const std::string& what) {
  if (f.chol != nullptr) {
    // Symmetric: the transpose is the matrix itself. All columns at once.
    Eigen::MatrixXd B = R;
    cholmod_dense b{};
    b.nrow = static_cast<size_t>(n_);
    b.ncol = static_cast<size_t>(B.cols());
    b.nzmax = b.nrow * b.ncol;
    b.d = b.nrow;
    b.x = B.data();
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* x = cholmod_solve(CHOLMOD_A, f.chol, &b, f.common);
    if (x == nullptr) {
      throw NumericalError("ShiftedSparseSolver: CHOLMOD solve with " + what + " failed (status " +
                           std::to_string(f.common->status) + ")");
    }
    B = f.sign * Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), n_, R.cols());
    cholmod_free_dense(&x, f.common);
    if (!B.allFinite()) throw NumericalError(singular_text(what));
    return B;
  }
  double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
  umfpack_di_defaults(control);
  return solve_columns<Eigen::MatrixXd>(R, n_, what, [&](double* x, const double* b) {
    return umfpack_di_solve(transpose ? UMFPACK_At : UMFPACK_A, Ap_.data(), Ai_.data(), f.values.data(), x,
                            b, f.numeric, control, info);
  });
}

Eigen::MatrixXd ShiftedSparseSolver::solve(double p, const Eigen::Ref<const Eigen::MatrixXd>& R,
                                           bool transpose) {
  check_rhs("solve", R.rows(), n_, R.allFinite());
  return solve_real(factor(1.0, p), R, transpose, shift_text(1.0, p));
}

Eigen::MatrixXcd ShiftedSparseSolver::solve(std::complex<double> p, const Eigen::Ref<const Eigen::MatrixXcd>& R,
                                            bool transpose) {
  check_rhs("solve", R.rows(), n_, R.allFinite());
  if (p.imag() == 0) {
    Eigen::MatrixXcd X(n_, R.cols());
    const Eigen::MatrixXd re = R.real(), im = R.imag();
    X.real() = solve(p.real(), re, transpose);
    if (im.size() > 0 && im.cwiseAbs().maxCoeff() > 0) {
      X.imag() = solve(p.real(), im, transpose);
    } else {
      X.imag().setZero();
    }
    return X;
  }
  Factor& f = factor(1.0, p);
  double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
  umfpack_zi_defaults(control);
  // std::complex<double> is layout compatible with double[2]: packed complex.
  return solve_columns<Eigen::MatrixXcd>(R, n_, shift_text(1.0, p), [&](std::complex<double>* x,
                                                                       const std::complex<double>* b) {
    return umfpack_zi_solve(transpose ? UMFPACK_Aat : UMFPACK_A, Ap_.data(), Ai_.data(), f.values.data(),
                            nullptr, reinterpret_cast<double*>(x), nullptr, reinterpret_cast<const double*>(b),
                            nullptr, f.numeric, control, info);
  });
}

Eigen::MatrixXd ShiftedSparseSolver::solve_E(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose) {
  check_rhs("solve_E", R.rows(), n_, R.allFinite());
  if (identity_E_) return R;
  return solve_real(factor(0.0, 1.0), R, transpose, "E");
}

Eigen::MatrixXd ShiftedSparseSolver::solve_A(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose) {
  return solve(0.0, R, transpose);
}

Eigen::MatrixXd ShiftedSparseSolver::apply_E(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose) const {
  if (identity_E_) return R;
  if (transpose) return E_.transpose() * R;
  return E_ * R;
}

Eigen::MatrixXd ShiftedSparseSolver::apply_A(const Eigen::Ref<const Eigen::MatrixXd>& R, bool transpose) const {
  if (transpose) return A_.transpose() * R;
  return A_ * R;
}

}  // namespace ase
