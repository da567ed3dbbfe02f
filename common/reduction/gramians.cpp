#include "reduction/gramians.h"

#include <sstream>

#include "core/job_control.h"
#include "core/errors.h"

namespace ase {

std::string to_string(LyapunovMethod m) {
  return m == LyapunovMethod::kHammarling ? "hammarling" : "bartels-stewart";
}

LyapunovMethod parse_lyapunov_method(const std::string& text) {
  if (text == "hammarling") return LyapunovMethod::kHammarling;
  if (text == "bartels-stewart" || text == "bs") return LyapunovMethod::kBartelsStewart;
  throw InvalidInput("Lyapunov method '" + text + "' is not hammarling or bartels-stewart");
}

Eigen::MatrixXd psd_factor(const Eigen::Ref<const Eigen::MatrixXd>& X) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (X + X.transpose()));
  const Eigen::VectorXd d = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return es.eigenvectors() * d.asDiagonal();
}

namespace {

void check_shapes(const lapack::RealSchur& schur, const Eigen::Ref<const Eigen::MatrixXd>& A,
                  Eigen::Index rows, Eigen::Index cols, bool input) {
  const Eigen::Index n = A.rows();
  const bool ok = A.cols() == n && schur.T.rows() == n && (input ? rows == n : cols == n);
  if (!ok) {
    std::ostringstream os;
    os << (input ? "controllability_gramian: B is " : "observability_gramian: C is ") << rows
       << "x" << cols << ", A is " << A.rows() << "x" << A.cols() << ", Schur form "
       << schur.T.rows();
    throw InvalidInput(os.str());
  }
  const double abscissa = spectral_abscissa(schur);
  if (!(abscissa < 0)) {
    std::ostringstream os;
    os << (input ? "controllability_gramian" : "observability_gramian")
       << ": A is not Hurwitz (largest eigenvalue real part " << abscissa
       << "); Gramians need a stable system, split off the unstable part first";
    throw InvalidInput(os.str());
  }
}

// One kernel for both Gramians: G is B (n x m, controllability) or C
// (p x n, observability).
GramianFactor gramian(const lapack::RealSchur& schur, const Eigen::Ref<const Eigen::MatrixXd>& A,
                      const Eigen::Ref<const Eigen::MatrixXd>& G, LyapunovForm form,
                      LyapunovMethod method, bool residual, const JobControl* ctl) {
  const bool input = form == LyapunovForm::kControllability;
  check_shapes(schur, A, G.rows(), G.cols(), input);
  GramianFactor g;
  const Eigen::MatrixXd Q = input ? Eigen::MatrixXd(G * G.transpose())
                                  : Eigen::MatrixXd(G.transpose() * G);
  if (method == LyapunovMethod::kHammarling) {
    g.L = lyapunov_factor(schur, G, form, ctl);
    if (residual) g.W = g.L * g.L.transpose();
  } else {
    g.W = solve_lyapunov(schur, Q, form);
    g.L = psd_factor(g.W);
  }
  if (residual) g.residual = lyapunov_residual(A, g.W, Q, form);
  return g;
}

}  // namespace

GramianFactor controllability_gramian(const lapack::RealSchur& schur,
                                      const Eigen::Ref<const Eigen::MatrixXd>& A,
                                      const Eigen::Ref<const Eigen::MatrixXd>& B,
                                      LyapunovMethod method, bool residual,
                                      const JobControl* ctl) {
  return gramian(schur, A, B, LyapunovForm::kControllability, method, residual, ctl);
}

GramianFactor observability_gramian(const lapack::RealSchur& schur,
                                    const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& C,
                                    LyapunovMethod method, bool residual,
                                    const JobControl* ctl) {
  return gramian(schur, A, C, LyapunovForm::kObservability, method, residual, ctl);
}

LyapunovResidual residual_in_original_coordinates(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& U,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& L_s,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& G,
                                                  LyapunovForm form) {
  const Eigen::MatrixXd UL = U * L_s;
  const Eigen::MatrixXd W = UL * UL.transpose();
  const Eigen::MatrixXd Q = form == LyapunovForm::kControllability
                                ? Eigen::MatrixXd(G * G.transpose())
                                : Eigen::MatrixXd(G.transpose() * G);
  return lyapunov_residual(A, W, Q, form);
}

GramianResult compute_gramians(const lapack::RealSchur& schur,
                               const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& B,
                               const Eigen::Ref<const Eigen::MatrixXd>& C, LyapunovMethod method,
                               const JobControl* ctl, bool residuals, bool all_singular_vectors) {
  if (ctl) ctl->check("controllability Gramian");
  GramianFactor c = [&] {
    TimedStage t(ctl, "controllability Gramian");
    return controllability_gramian(schur, A, B, method, residuals, ctl);
  }();
  if (ctl) ctl->check("observability Gramian");
  GramianFactor o = [&] {
    TimedStage t(ctl, "observability Gramian");
    return observability_gramian(schur, A, C, method, residuals, ctl);
  }();
  if (ctl) ctl->check("Hankel singular values");
  TimedStage svd_stage(ctl, "Hankel singular values (SVD)");
  GramianResult g;
  g.L_c = std::move(c.L);
  g.W_c = std::move(c.W);
  g.residual_c = c.residual;
  g.L_o = std::move(o.L);
  g.W_o = std::move(o.W);
  g.residual_o = o.residual;
  if (all_singular_vectors) {
    lapack::Svd s = lapack::svd(g.L_o.transpose() * g.L_c);
    g.hsv = std::move(s.s);
    g.U_h = std::move(s.U);
    g.V_h = std::move(s.V);
  } else {
    g.hsv_svd = std::make_shared<const lapack::PartialSvd>(g.L_o.transpose() * g.L_c);
    g.hsv = g.hsv_svd->values();
    g.U_h.resize(g.hsv.size(), 0);
    g.V_h.resize(g.hsv.size(), 0);
  }
  return g;
}

void GramianResult::leading_singular_vectors(int k) {
  if (U_h.cols() >= k && V_h.cols() >= k) return;
  if (!hsv_svd) {
    throw InvalidInput("GramianResult::leading_singular_vectors: " + std::to_string(k) +
                       " vectors asked for, " + std::to_string(U_h.cols()) + " kept and no bidiagonal form");
  }
  hsv_svd->leading_vectors(k, &U_h, &V_h);
}

}  // namespace ase
