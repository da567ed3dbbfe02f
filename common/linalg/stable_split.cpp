#include "linalg/stable_split.h"

#include "core/errors.h"

namespace ase {

StableSplit stable_split(const Eigen::Ref<const Eigen::MatrixXd>& A,
                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& C, double boundary,
                         double marginal_tol) {
  const Eigen::Index n = A.rows();
  StableSplit s;
  // The margin scales with the balanced norm (lapack.h), the size of the
  // eigenvalues' rounding errors: ||A||_F of a badly scaled model (generated
  // FE wing, 999 states: 4.5e12 against a spectral radius of 2.1e8) put 423
  // of its stable modes, Re <= -3.28, in the "unstable or marginal" part.
  const double edge = boundary - marginal_tol * lapack::balanced_frobenius_norm(A);
  s.boundary = boundary;
  lapack::RealSchur schur =
      lapack::real_schur(A, [edge](std::complex<double> l) { return l.real() < edge; });
  const int ns = schur.n_selected;
  const int nu = static_cast<int>(n) - ns;
  s.n_stable = ns;
  s.n_unstable = nu;
  const Eigen::MatrixXd& T = schur.T;
  const Eigen::MatrixXd& U = schur.U;
  // T11 X - X T22 = -T12.
  Eigen::MatrixXd X = -T.topRightCorner(ns, nu);
  if (ns > 0 && nu > 0) {
    const double scale = lapack::trsyl('N', 'N', -1, T.topLeftCorner(ns, ns),
                                       T.bottomRightCorner(nu, nu), X);
    if (scale != 1.0) X /= scale;
    const Eigen::MatrixXd r = T.topLeftCorner(ns, ns) * X - X * T.bottomRightCorner(nu, nu) +
                              T.topRightCorner(ns, nu);
    s.sylvester_residual = r.norm() / (T.norm() * X.norm() + T.topRightCorner(ns, nu).norm());
  }
  const Eigen::MatrixXd UtB = U.transpose() * B;
  const Eigen::MatrixXd CU = C * U;
  if (nu == 0) {
    // All stable (the common case): no coupling, and the n x n matrices move
    // instead of being copied (each fresh n x n copy costs page faults of the
    // order of a GEMM on this kind of machine).
    s.B_s = UtB;
    s.C_s = CU;
    s.A_u.resize(0, 0);
    s.B_u.resize(0, B.cols());
    s.C_u.resize(C.rows(), 0);
    s.schur_s.T = T;
    s.T_s = std::move(schur.T);
    s.W_s = U;
    s.V_s = std::move(schur.U);
    s.V_u.resize(n, 0);
    s.W_u.resize(n, 0);
    s.schur_s.U = Eigen::MatrixXd::Identity(ns, ns);
    s.schur_s.eigenvalues = schur.eigenvalues;
    s.schur_s.n_selected = ns;
    s.eigenvalues_unstable.resize(0);
    return s;
  }
  s.T_s = T.topLeftCorner(ns, ns);
  s.B_s = UtB.topRows(ns) - X * UtB.bottomRows(nu);
  s.C_s = CU.leftCols(ns);
  s.A_u = T.bottomRightCorner(nu, nu);
  s.B_u = UtB.bottomRows(nu);
  s.C_u = CU.leftCols(ns) * X + CU.rightCols(nu);
  s.V_s = U.leftCols(ns);
  s.W_s = U.leftCols(ns) - U.rightCols(nu) * X.transpose();  // W_s^T = [I, -X] U^T
  s.V_u = U.leftCols(ns) * X + U.rightCols(nu);              // U [X; I]
  s.W_u = U.rightCols(nu);
  s.schur_s.T = s.T_s;
  s.schur_s.U = Eigen::MatrixXd::Identity(ns, ns);
  s.schur_s.eigenvalues = schur.eigenvalues.head(ns);
  s.schur_s.n_selected = ns;
  s.eigenvalues_unstable = schur.eigenvalues.tail(nu);
  return s;
}

}  // namespace ase
