#include "reduction/conditioning.h"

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
