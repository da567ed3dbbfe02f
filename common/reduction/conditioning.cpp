#include "reduction/conditioning.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"
#include "linalg/lapack.h"
#include "linalg/lyapunov.h"

namespace ase {

double cond2(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const Eigen::VectorXd s = lapack::singular_values(A);
  if (s.size() == 0) return 0;
  const double smin = s(s.size() - 1);
  if (smin <= 0) return std::numeric_limits<double>::infinity();
  return s(0) / smin;
}

namespace {

// Largest eigenvalue of the symmetric positive semidefinite operator `apply`
// by the Lanczos process with full reorthogonalization (Golub and Van Loan,
// Matrix Computations, 4th ed., sec. 10.1) from a fixed start (deterministic
// diagnostics). It stops when the largest Ritz value theta has the residual
// bound beta_k |s_k| <= kLanczosTol theta (some eigenvalue lies within it of
// theta, Parlett, The Symmetric Eigenvalue Problem, sec. 13.2), or after
// kLanczosSteps steps. theta is a lower bound of lambda_max. Power iteration
// (up to 60 steps to a relative change of 1e-6) took 0.22 s at n = 2000.
constexpr double kLanczosTol = 1e-6;
constexpr int kLanczosSteps = 60;

template <typename Apply>
double largest_eigenvalue(Eigen::Index n, Apply apply) {
  const Eigen::Index steps = std::min<Eigen::Index>(kLanczosSteps, n);
  Eigen::MatrixXd Q(n, steps + 1);
  for (Eigen::Index i = 0; i < n; ++i) Q(i, 0) = 1.0 + 0.5 * std::sin(1.0 + static_cast<double>(i));
  Q.col(0).normalize();
  Eigen::VectorXd alpha(steps), beta(steps);
  double theta = 0;
  for (Eigen::Index k = 0; k < steps; ++k) {
    Eigen::VectorXd w = apply(Eigen::VectorXd(Q.col(k)));
    if (!w.allFinite()) return std::numeric_limits<double>::infinity();
    alpha(k) = Q.col(k).dot(w);
    // Full reorthogonalization, twice ("twice is enough").
    for (int pass = 0; pass < 2; ++pass) w -= Q.leftCols(k + 1) * (Q.leftCols(k + 1).transpose() * w);
    beta(k) = w.norm();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ritz;
    ritz.computeFromTridiagonal(alpha.head(k + 1), beta.head(k), Eigen::ComputeEigenvectors);
    theta = ritz.eigenvalues()(k);
    const double bound = beta(k) * std::abs(ritz.eigenvectors()(k, k));
    if (!(theta > 0)) return theta == 0 && beta(k) == 0 ? 0.0 : std::max(theta, 0.0);
    if (bound <= kLanczosTol * theta || k + 1 == n) break;
    Q.col(k + 1) = w / beta(k);
  }
  return theta;
}

// x <- T^-1 x (trans = false) or T^-T x, T upper quasi-triangular in Schur
// canonical form: substitution by columns of T (contiguous), 2x2 blocks by
// Cramer's rule. Returns false when a diagonal block is singular.
bool quasi_triangular_solve(const Eigen::Ref<const Eigen::MatrixXd>& T, bool trans,
                            Eigen::VectorXd& x) {
  const Eigen::Index n = T.rows();
  auto solve2 = [&](Eigen::Index j, bool tr) {
    const double a = T(j, j), b = tr ? T(j + 1, j) : T(j, j + 1), c = tr ? T(j, j + 1) : T(j + 1, j),
                 d = T(j + 1, j + 1);
    const double det = a * d - b * c;
    if (det == 0.0) return false;
    const double x0 = x(j), x1 = x(j + 1);
    x(j) = (d * x0 - b * x1) / det;
    x(j + 1) = (a * x1 - c * x0) / det;
    return true;
  };
  if (!trans) {  // back substitution, column axpys
    Eigen::Index j = n - 1;
    while (j >= 0) {
      const bool block = j > 0 && T(j, j - 1) != 0.0;
      const Eigen::Index j0 = block ? j - 1 : j;
      if (block) {
        if (!solve2(j0, false)) return false;
      } else {
        if (T(j, j) == 0.0) return false;
        x(j) /= T(j, j);
      }
      for (Eigen::Index c = j0; c <= j; ++c) x.head(j0) -= x(c) * T.col(c).head(j0);
      j = j0 - 1;
    }
  } else {  // forward substitution, column dots
    Eigen::Index j = 0;
    while (j < n) {
      const bool block = j + 1 < n && T(j + 1, j) != 0.0;
      const Eigen::Index w = block ? 2 : 1;
      for (Eigen::Index c = j; c < j + w; ++c) x(c) -= T.col(c).head(j).dot(x.head(j));
      if (block) {
        if (!solve2(j, true)) return false;
      } else {
        if (T(j, j) == 0.0) return false;
        x(j) /= T(j, j);
      }
      j += w;
    }
  }
  return true;
}

}  // namespace

double cond2_from_schur(const Eigen::Ref<const Eigen::MatrixXd>& T) {
  const Eigen::Index n = T.rows();
  if (n == 0) return 0;
  const double smax2 = largest_eigenvalue(n, [&](const Eigen::VectorXd& x) {
    const Eigen::VectorXd y = T * x;
    return Eigen::VectorXd(T.transpose() * y);
  });
  bool singular = false;
  const double inv_smin2 = largest_eigenvalue(n, [&](const Eigen::VectorXd& x) {
    // (T^T T)^-1 x = T^-1 T^-T x.
    Eigen::VectorXd z = x;
    if (!quasi_triangular_solve(T, true, z) || !quasi_triangular_solve(T, false, z)) {
      singular = true;
      return Eigen::VectorXd(Eigen::VectorXd::Constant(x.size(), std::numeric_limits<double>::infinity()));
    }
    return z;
  });
  if (singular || !std::isfinite(inv_smin2)) return std::numeric_limits<double>::infinity();
  return std::sqrt(smax2 * inv_smin2);
}

double norm2(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const Eigen::VectorXd s = lapack::singular_values(A);
  return s.size() ? s(0) : 0.0;
}

SensitivityBound lyapunov_sensitivity(const Eigen::Ref<const Eigen::MatrixXd>& A_tilde,
                                      const Eigen::Ref<const Eigen::MatrixXd>& B_tilde,
                                      const Eigen::Ref<const Eigen::MatrixXd>& dA_tilde,
                                      const Eigen::Ref<const Eigen::MatrixXd>& dB_tilde) {
  const Eigen::Index n = A_tilde.rows();
  if (dA_tilde.rows() != n || dA_tilde.cols() != n || dB_tilde.rows() != B_tilde.rows() ||
      dB_tilde.cols() != B_tilde.cols()) {
    throw InvalidInput("lyapunov_sensitivity: the perturbations must have the shapes of A~ and B~");
  }
  const lapack::RealSchur schur = lapack::real_schur(A_tilde);
  if (!(spectral_abscissa(schur) < 0)) {
    throw InvalidInput("lyapunov_sensitivity: A~ is not Hurwitz");
  }
  const Eigen::MatrixXd Ap = A_tilde + dA_tilde;
  const lapack::RealSchur schur_p = lapack::real_schur(Ap);
  if (!(spectral_abscissa(schur_p) < 0)) {
    throw InvalidInput("lyapunov_sensitivity: the perturbed A~ + dA~ is not Hurwitz");
  }
  const Eigen::MatrixXd Bp = B_tilde + dB_tilde;
  const Eigen::MatrixXd Q = B_tilde * B_tilde.transpose();
  const Eigen::MatrixXd Qp = Bp * Bp.transpose();
  // Gramians from Hammarling factors (most accurate available here).
  const Eigen::MatrixXd Lc = lyapunov_factor(schur, B_tilde, LyapunovForm::kControllability);
  const Eigen::MatrixXd Lcp = lyapunov_factor(schur_p, Bp, LyapunovForm::kControllability);
  const Eigen::MatrixXd Wc = Lc * Lc.transpose(), Wcp = Lcp * Lcp.transpose();
  const Eigen::MatrixXd H =
      solve_lyapunov(schur, Eigen::MatrixXd::Identity(n, n), LyapunovForm::kControllability);
  SensitivityBound s;
  s.norm_H = norm2(H);
  const double nAp = norm2(Ap);
  s.rel_A = norm2(dA_tilde) / nAp;
  s.rel_Q = norm2(Qp - Q) / norm2(Qp);
  s.rhs = 2 * nAp * s.norm_H * (s.rel_A + s.rel_Q);
  s.rhs_as_printed = 2 * nAp * s.norm_H * s.rel_A + s.rel_Q;
  s.lhs = norm2(Wcp - Wc) / norm2(Wcp);
  return s;
}

Perturbation table1_perturbation(const StateSpace& sys, double relative) {
  Perturbation p;
  p.dA = relative * sys.A;
  p.dB = relative * sys.B;
  for (int i = 0; i < sys.n(); ++i) {
    const bool kinematic_row =
        !sys.has_state_kinds() || sys.state_kinds[i] == StateKind::kDisplacement;
    if (!kinematic_row) continue;
    for (int j = 0; j < sys.n(); ++j)
      if (sys.A(i, j) == 1.0) p.dA(i, j) = 0;
  }
  return p;
}

}  // namespace ase
