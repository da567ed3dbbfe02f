#include "reduction/conditioning.h"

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

// Largest eigenvalue of the symmetric positive definite operator `apply` by
// power iteration from a fixed start (deterministic diagnostics).
template <typename Apply>
double power_iteration(Eigen::Index n, Apply apply) {
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x(i) = 1.0 + 0.5 * std::sin(1.0 + static_cast<double>(i));
  x.normalize();
  double est = 0;
  for (int k = 0; k < 100; ++k) {
    Eigen::VectorXd y = apply(x);
    const double next = y.norm();  // ||M x|| -> lambda_max(M) for unit x
    if (!std::isfinite(next)) return std::numeric_limits<double>::infinity();
    if (next == 0) return 0;
    x = y / next;
    const bool converged = std::abs(next - est) <= 1e-10 * next;
    est = next;
    if (converged) break;
  }
  return est;
}

}  // namespace

double cond2_from_schur(const Eigen::Ref<const Eigen::MatrixXd>& T) {
  const Eigen::Index n = T.rows();
  if (n == 0) return 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool in_block = (i + 1 < n && T(i + 1, i) != 0.0) || (i > 0 && T(i, i - 1) != 0.0);
    if (!in_block && T(i, i) == 0.0) return std::numeric_limits<double>::infinity();
  }
  const double smax2 = power_iteration(n, [&](const Eigen::VectorXd& x) {
    const Eigen::VectorXd y = T * x;
    return Eigen::VectorXd(T.transpose() * y);
  });
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(1, 1);
  const double inv_smin2 = power_iteration(n, [&](const Eigen::VectorXd& x) {
    // (T^T T)^-1 x = T^-1 T^-T x.
    Eigen::VectorXd z = x;
    const double s1 = lapack::trsyl('T', 'N', 1, T, zero, z);
    const double s2 = lapack::trsyl('N', 'N', 1, T, zero, z);
    return Eigen::VectorXd(z / (s1 * s2));
  });
  if (!std::isfinite(inv_smin2)) return inv_smin2;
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
