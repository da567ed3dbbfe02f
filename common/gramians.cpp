#include "gramians.h"

#include <sstream>

#include "errors.h"

namespace ase {

Eigen::MatrixXd psd_factor(const Eigen::Ref<const Eigen::MatrixXd>& X) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (X + X.transpose()));
  const Eigen::VectorXd d = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * d.asDiagonal();
}

GramianResult compute_gramians(const lapack::RealSchur& schur,
                               const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& B,
                               const Eigen::Ref<const Eigen::MatrixXd>& C, LyapunovMethod method,
                               const JobControl* ctl) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || B.rows() != n || C.cols() != n || schur.T.rows() != n) {
    std::ostringstream os;
    os << "compute_gramians: shapes disagree (A " << A.rows() << "x" << A.cols() << ", B "
       << B.rows() << "x" << B.cols() << ", C " << C.rows() << "x" << C.cols() << ", Schur "
       << schur.T.rows() << ")";
    throw InvalidInput(os.str());
  }
  const double abscissa = spectral_abscissa(schur);
  if (!(abscissa < 0)) {
    std::ostringstream os;
    os << "compute_gramians: A is not Hurwitz (largest eigenvalue real part " << abscissa
       << "); split off the unstable part first";
    throw InvalidInput(os.str());
  }
  GramianResult g;
  const Eigen::MatrixXd BBt = B * B.transpose();
  const Eigen::MatrixXd CtC = C.transpose() * C;
  if (ctl) ctl->check("controllability Gramian");
  if (method == LyapunovMethod::kHammarling) {
    g.L_c = lyapunov_factor(schur, B, LyapunovForm::kControllability);
    if (ctl) ctl->check("observability Gramian");
    g.L_o = lyapunov_factor(schur, C, LyapunovForm::kObservability);
    g.W_c = g.L_c * g.L_c.transpose();
    g.W_o = g.L_o * g.L_o.transpose();
  } else {
    g.W_c = solve_lyapunov(schur, BBt, LyapunovForm::kControllability);
    if (ctl) ctl->check("observability Gramian");
    g.W_o = solve_lyapunov(schur, CtC, LyapunovForm::kObservability);
    g.L_c = psd_factor(g.W_c);
    g.L_o = psd_factor(g.W_o);
  }
  g.residual_c = lyapunov_residual(A, g.W_c, BBt, LyapunovForm::kControllability);
  g.residual_o = lyapunov_residual(A, g.W_o, CtC, LyapunovForm::kObservability);
  if (ctl) ctl->check("Hankel singular values");
  lapack::Svd s = lapack::svd(g.L_o.transpose() * g.L_c);
  g.hsv = std::move(s.s);
  g.U_h = std::move(s.U);
  g.V_h = std::move(s.V);
  return g;
}

}  // namespace ase
