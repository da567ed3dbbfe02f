#include "linalg/riccati.h"

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "core/checks.h"
#include "linalg/lapack.h"

namespace ase {
namespace {

using Mat = Eigen::MatrixXd;
using MatRef = Eigen::Ref<const Eigen::MatrixXd>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
/// Relative asymmetry ||M - M^T||_F / ||M||_F above which G, Q, R count as
/// non-symmetric.
constexpr double kSymmetryRtol = 1e-12;

std::string num(double v) {
  std::ostringstream os;
  os << std::setprecision(3) << std::scientific << v;
  return os.str();
}

void require_shape(const std::string& fn, const char* name, const MatRef& M, Eigen::Index rows,
                   Eigen::Index cols) {
  if (M.rows() != rows || M.cols() != cols) {
    throw InvalidInput(fn + ": " + name + " is " + shape_string(M) + ", expected " + std::to_string(rows) +
                       " x " + std::to_string(cols));
  }
}

void require_symmetric(const std::string& fn, const char* name, const MatRef& M) {
  const double asym = (M - M.transpose()).norm();
  const double norm = M.norm();
  if (asym > kSymmetryRtol * norm) {
    throw InvalidInput(fn + ": " + name + " is not symmetric (||" + name + " - " + name +
                       "^T||_F / ||" + name + "||_F = " + num(asym / norm) + " > " +
                       num(kSymmetryRtol) + ")");
  }
}

void validate_options(const std::string& fn, const RiccatiOptions& o) {
  if (!(o.imag_axis_rtol >= 0) || !std::isfinite(o.imag_axis_rtol)) {
    throw InvalidInput(fn + ": options.imag_axis_rtol = " + num(o.imag_axis_rtol) +
                       ", expected a finite value >= 0");
  }
  if (!(o.rcond_factor >= 0) || !std::isfinite(o.rcond_factor)) {
    throw InvalidInput(fn + ": options.rcond_factor = " + num(o.rcond_factor) +
                       ", expected a finite value >= 0");
  }
  if (!(o.residual_factor > 0) || !std::isfinite(o.residual_factor)) {
    throw InvalidInput(fn + ": options.residual_factor = " + num(o.residual_factor) +
                       ", expected a finite value > 0");
  }
}

/// Cholesky factor L (R = L L^T) of a symmetric positive definite R.
Eigen::LLT<Mat> cholesky(const std::string& fn, const char* name, const MatRef& R) {
  Eigen::LLT<Mat> llt(R);
  if (llt.info() != Eigen::Success) {
    throw InvalidInput(fn + ": " + name +
                       " is not positive definite (its Cholesky factorization fails)");
  }
  return llt;
}

Mat symmetric_part(const MatRef& M) { return 0.5 * (M + M.transpose()); }

double norm1(const MatRef& M) {
  return M.size() == 0 ? 0.0 : M.cwiseAbs().colwise().sum().maxCoeff();
}

}  // namespace

double riccati_residual(const MatRef& A, const MatRef& G, const MatRef& Q, const MatRef& X) {
  const std::string fn = "riccati_residual";
  const Eigen::Index n = A.rows();
  require_shape(fn, "A", A, n, n);
  require_shape(fn, "G", G, n, n);
  require_shape(fn, "Q", Q, n, n);
  require_shape(fn, "X", X, n, n);
  const Mat AtX = A.transpose() * X;
  const Mat XA = X * A;
  const Mat XGX = X * G * X;
  const double denom = AtX.norm() + XA.norm() + XGX.norm() + Q.norm();
  if (denom == 0) return 0;
  return (AtX + XA - XGX + Q).norm() / denom;
}

RiccatiSolution solve_care(const MatRef& A, const MatRef& G, const MatRef& Q,
                           const RiccatiOptions& options) {
  const std::string fn = "solve_care";
  validate_options(fn, options);
  const Eigen::Index n = A.rows();
  require_shape(fn, "A", A, n, n);
  require_shape(fn, "G", G, n, n);
  require_shape(fn, "Q", Q, n, n);
  require_finite(fn, "A", A);
  require_finite(fn, "G", G);
  require_finite(fn, "Q", Q);
  require_symmetric(fn, "G", G);
  require_symmetric(fn, "Q", Q);

  RiccatiSolution sol;
  sol.X = Mat::Zero(n, n);
  sol.closed_loop_eigenvalues.resize(n);
  sol.rcond = 1;
  if (n == 0) return sol;

  // SB02MD SCAL = 'G': s = sqrt(||Q||_1) / sqrt(||G||_1) when ||Q||_1 > ||G||_1 > 0.
  double s = 1;
  if (options.scale) {
    const double q_norm = std::sqrt(norm1(Q)), g_norm = std::sqrt(norm1(G));
    if (q_norm > g_norm && g_norm > 0) s = q_norm / g_norm;
  }
  sol.scaling = s;

  // Laub 1979 eq. (5): H = [[A, -G], [-Q, -A^T]], here with G_s = s G, Q_s = Q / s
  // (a similarity of H: the eigenvalues do not change).
  Mat H(2 * n, 2 * n);
  H.topLeftCorner(n, n) = A;
  H.topRightCorner(n, n) = -s * symmetric_part(G);
  H.bottomLeftCorner(n, n) = -(1.0 / s) * symmetric_part(Q);
  H.bottomRightCorner(n, n) = -A.transpose();
  const double H_norm = norm1(H);

  const lapack::RealSchur schur =
      lapack::real_schur(H, [](std::complex<double> lambda) { return lambda.real() < 0; });

  // Eigenvalues on (or within roundoff of) the imaginary axis: no stabilizing solution.
  double min_abs_re = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < schur.eigenvalues.size(); ++i) {
    min_abs_re = std::min(min_abs_re, std::abs(schur.eigenvalues(i).real()));
  }
  const double axis_tol = options.imag_axis_rtol * H_norm;
  if (min_abs_re <= axis_tol) {
    throw NumericalError(
        fn +
        ": the Hamiltonian has eigenvalues on the imaginary axis (the pair is not "
        "stabilizable/detectable): min |Re lambda| = " +
        num(min_abs_re) + " <= imag_axis_rtol * ||H||_1 = " + num(axis_tol));
  }
  if (schur.n_selected != n) {
    throw NumericalError(fn + ": the ordered Schur form of the Hamiltonian has " +
                         std::to_string(schur.n_selected) + " eigenvalues with Re < 0, expected " +
                         std::to_string(n) + " (ill-conditioned Hamiltonian)");
  }

  // Laub 1979 eq. (9): X = U21 U11^-1, solved as U11^T X^T = U21^T.
  const Mat U11 = schur.U.topLeftCorner(n, n);
  const Mat U21 = schur.U.bottomLeftCorner(n, n);
  const lapack::Lu lu = lapack::lu_factor(U11);
  sol.rcond = lu.rcond;
  const double rcond_tol = options.rcond_factor * static_cast<double>(n) * kEps;
  if (lu.singular || lu.rcond < rcond_tol) {
    throw NumericalError(fn + ": U11 (the upper block of the stable invariant subspace) is singular "
                              "to working precision (rcond = " +
                         num(lu.rcond) + " < rcond_factor * n * eps = " + num(rcond_tol) +
                         "): there is no stabilizing solution; is (A, G) stabilizable (an "
                         "uncontrollable unstable mode)?");
  }
  const Mat Xt = lapack::lu_solve(lu, 'T', U21.transpose());
  sol.X = s * symmetric_part(Xt.transpose());
  sol.closed_loop_eigenvalues = schur.eigenvalues.head(n);

  sol.residual = riccati_residual(A, G, Q, sol.X);
  const double res_tol = options.residual_factor * static_cast<double>(n) * kEps;
  if (!(sol.residual <= res_tol)) {
    sol.status = RiccatiStatus::kInaccurate;
    sol.message = fn + ": relative residual " + num(sol.residual) +
                  " > residual_factor * n * eps = " + num(res_tol) + " (rcond(U11) = " +
                  num(sol.rcond) + ")";
  }
  return sol;
}

RiccatiSolution solve_care(const MatRef& A, const MatRef& B, const MatRef& Q, const MatRef& R,
                           const std::optional<Eigen::MatrixXd>& S,
                           const RiccatiOptions& options) {
  const std::string fn = "solve_care";
  const Eigen::Index n = A.rows(), m = B.cols();
  require_shape(fn, "A", A, n, n);
  require_shape(fn, "B", B, n, m);
  require_shape(fn, "Q", Q, n, n);
  require_shape(fn, "R", R, m, m);
  if (S) require_shape(fn, "S", *S, n, m);
  require_finite(fn, "A", A);
  require_finite(fn, "B", B);
  require_finite(fn, "Q", Q);
  require_finite(fn, "R", R);
  if (S) require_finite(fn, "S", *S);
  require_symmetric(fn, "Q", Q);
  require_symmetric(fn, "R", R);
  const Eigen::LLT<Mat> llt = cholesky(fn, "R", symmetric_part(R));

  // R = L L^T, B~ = B L^-T, S~ = S L^-T: G = B~ B~^T, A_r = A - B~ S~^T, Q_r = Q - S~ S~^T.
  const Mat B_tilde = llt.matrixL().solve(B.transpose()).transpose();
  const Mat G = symmetric_part(B_tilde * B_tilde.transpose());
  if (!S) return solve_care(A, G, Q, options);
  const Mat S_tilde = llt.matrixL().solve(S->transpose()).transpose();
  const Mat A_r = A - B_tilde * S_tilde.transpose();
  const Mat Q_r = symmetric_part(Q - S_tilde * S_tilde.transpose());
  return solve_care(A_r, G, Q_r, options);
}

Eigen::MatrixXd lqr_gain(const MatRef& A, const MatRef& B, const MatRef& Q, const MatRef& R,
                         const std::optional<Eigen::MatrixXd>& S, const RiccatiOptions& options) {
  const RiccatiSolution sol = solve_care(A, B, Q, R, S, options);
  // K = R^-1 (B^T X + S^T); R was validated (symmetric, PD) by solve_care.
  Mat rhs = B.transpose() * sol.X;
  if (S) rhs += S->transpose();
  return Eigen::LLT<Mat>(symmetric_part(R)).solve(rhs);
}

Eigen::MatrixXd kalman_gain(const MatRef& A, const MatRef& H, const MatRef& G_w, const MatRef& R_w,
                            const MatRef& R_v, const RiccatiOptions& options) {
  const std::string fn = "kalman_gain";
  const Eigen::Index n = A.rows(), p = H.rows(), q = G_w.cols();
  require_shape(fn, "A", A, n, n);
  require_shape(fn, "H", H, p, n);
  require_shape(fn, "G_w", G_w, n, q);
  require_shape(fn, "R_w", R_w, q, q);
  require_shape(fn, "R_v", R_v, p, p);
  require_finite(fn, "A", A);
  require_finite(fn, "H", H);
  require_finite(fn, "G_w", G_w);
  require_finite(fn, "R_w", R_w);
  require_finite(fn, "R_v", R_v);
  require_symmetric(fn, "R_w", R_w);
  require_symmetric(fn, "R_v", R_v);
  const Eigen::LLT<Mat> llt = cholesky(fn, "R_v", symmetric_part(R_v));

  // Dual CARE: A^T -> A, G = H^T R_v^-1 H = H~^T H~ with H~ = L^-1 H, Q = G_w R_w G_w^T.
  const Mat H_tilde = llt.matrixL().solve(H);
  const Mat G = symmetric_part(H_tilde.transpose() * H_tilde);
  const Mat W = symmetric_part(G_w * symmetric_part(R_w) * G_w.transpose());
  const RiccatiSolution sol = solve_care(A.transpose(), G, W, options);
  // L = P H^T R_v^-1 = (R_v^-1 H P)^T.
  return llt.solve(H * sol.X).transpose();
}

}  // namespace ase
