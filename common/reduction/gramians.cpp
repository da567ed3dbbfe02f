#include "reduction/gramians.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <future>

#include "core/blas_threads.h"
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
  // Q only where it is used (an n x n matrix: 0.05 s of fresh pages at n = 2000).
  const bool need_Q = residual || method == LyapunovMethod::kBartelsStewart;
  const Eigen::MatrixXd Q = !need_Q ? Eigen::MatrixXd()
                            : input ? Eigen::MatrixXd(G * G.transpose())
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

namespace {

/// Whether the strictly lower (below) or strictly upper triangle of M is zero.
bool zero_triangle(const Eigen::Ref<const Eigen::MatrixXd>& M, bool below) {
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    const Eigen::Index begin = below ? j + 1 : 0, end = below ? M.rows() : std::min(j, M.rows());
    for (Eigen::Index i = begin; i < end; ++i) {
      if (M(i, j) != 0) return false;
    }
  }
  return true;
}

}  // namespace

namespace {

// The two measures of lyapunov_residual from the norms r = ||R||_F,
// a = ||A||_F, w = ||W||_F and q = ||Q||_F.
LyapunovResidual residual_measures(double r, double a, double w, double q) {
  LyapunovResidual out;
  out.eps = a > 0 ? r / a : r;
  const double denom = 2 * a * w + q;
  out.relative = denom > 0 ? r / denom : r;
  return out;
}

// L X and L^T X for the Gramian factor L, by DTRMM when it is triangular.
struct FactorProducts {
  const Eigen::Ref<const Eigen::MatrixXd>& L;
  bool upper = false, lower = false;
  Eigen::MatrixXd times(const Eigen::MatrixXd& X) const {  // L X
    if (!upper && !lower) return L * X;
    Eigen::MatrixXd Y = X;
    lapack::multiply_by_triangular_left(Y, L, upper, /*transpose=*/false);
    return Y;
  }
  Eigen::MatrixXd transposed_times(const Eigen::MatrixXd& X) const {  // L^T X
    if (!upper && !lower) return L.transpose() * X;
    Eigen::MatrixXd Y = X;
    lapack::multiply_by_triangular_left(Y, L, upper, /*transpose=*/true);
    return Y;
  }
};

// The Gaussian estimate of ||R||_F and ||W||_F (see the header).
LyapunovResidual estimated_residual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& U,
                                    const FactorProducts& L, const Eigen::Ref<const Eigen::MatrixXd>& G,
                                    bool ctrl) {
  const Eigen::Index n = A.rows();
  const int k = kResidualProbes;
  std::mt19937_64 rng(0x5eedu + static_cast<std::uint64_t>(n));
  std::normal_distribution<double> normal;
  Eigen::MatrixXd Omega(n, k);
  for (Eigen::Index j = 0; j < k; ++j)
    for (Eigen::Index i = 0; i < n; ++i) Omega(i, j) = normal(rng);
  // W X = U L L^T U^T X.
  auto W_times = [&](const Eigen::MatrixXd& X) -> Eigen::MatrixXd {
    return U * L.times(L.transposed_times(U.transpose() * X));
  };
  const Eigen::MatrixXd WO = W_times(Omega);
  // Controllability R = A W + W A^T + G G^T, observability A^T W + W A + G^T G.
  Eigen::MatrixXd RO = ctrl ? Eigen::MatrixXd(A * WO) : Eigen::MatrixXd(A.transpose() * WO);
  RO += W_times(ctrl ? Eigen::MatrixXd(A.transpose() * Omega) : Eigen::MatrixXd(A * Omega));
  if (ctrl) RO += G * (G.transpose() * Omega);
  else RO += G.transpose() * (G * Omega);
  const Eigen::MatrixXd GG = ctrl ? Eigen::MatrixXd(G.transpose() * G) : Eigen::MatrixXd(G * G.transpose());
  LyapunovResidual out = residual_measures(RO.norm() / std::sqrt(double(k)), A.norm(),
                                           WO.norm() / std::sqrt(double(k)), GG.norm());
  out.probes = k;
  return out;
}

// L_o^T L_c, by DTRMM when L_o is lower and L_c upper triangular
// (lyapunov_factor's factors with U = I): n^3 flops instead of 2 n^3.
Eigen::MatrixXd hankel_product(const Eigen::MatrixXd& L_o, const Eigen::MatrixXd& L_c) {
  const bool square = L_o.rows() == L_o.cols() && L_c.rows() == L_c.cols() && L_o.rows() == L_c.rows();
  if (!square || !zero_triangle(L_o, /*below=*/false) || !zero_triangle(L_c, /*below=*/true)) {
    return L_o.transpose() * L_c;
  }
  Eigen::MatrixXd M = L_c;
  lapack::multiply_by_triangular_left(M, L_o, /*upper=*/false, /*transpose=*/true);
  return M;
}

}  // namespace

LyapunovResidual residual_in_original_coordinates(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& U,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& L_s,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& G,
                                                  LyapunovForm form, ResidualEvaluation how) {
  // With Y = U L_s: op(A) W + W op(A)^T + Q = Z Y^T + Y Z^T + Q, Z = op(A) Y,
  // by one DSYR2K on the lower triangle, and ||W||_F = ||Y^T Y||_F by DSYRK:
  // the quantities of lyapunov_residual without forming W (three n x n
  // matrices instead of five: 0.71 s against 0.94 s per Gramian at n = 2000,
  // the fresh pages of a 2000 x 2000 matrix alone cost about 0.1 s here).
  const bool ctrl = form == LyapunovForm::kControllability;
  const Eigen::Index n = A.rows();
  if (A.cols() != n || U.rows() != n || U.cols() != L_s.rows() || (ctrl ? G.rows() : G.cols()) != n) {
    std::ostringstream os;
    os << "residual_in_original_coordinates: A is " << A.rows() << "x" << A.cols() << ", U " << U.rows()
       << "x" << U.cols() << ", L " << L_s.rows() << "x" << L_s.cols() << ", " << (ctrl ? "B " : "C ")
       << G.rows() << "x" << G.cols();
    throw InvalidInput(os.str());
  }
  // Products with L_s: half the flops when it is triangular (both factors
  // of the stable split are).
  const bool square = L_s.rows() == L_s.cols();
  const bool upper = square && zero_triangle(L_s, /*below=*/true);
  const bool lower = square && !upper && zero_triangle(L_s, /*below=*/false);
  const bool estimate = how == ResidualEvaluation::kEstimate ||
                        (how == ResidualEvaluation::kAuto && n > kExactResidualLimit);
  if (estimate) return estimated_residual(A, U, FactorProducts{L_s, upper, lower}, G, ctrl);
  Eigen::MatrixXd Y;
  if (upper || lower) {
    Y = U;
    lapack::multiply_by_triangular_right(Y, L_s, upper);
  } else {
    Y = U * L_s;
  }
  Eigen::MatrixXd Z = ctrl ? Eigen::MatrixXd(A * Y) : Eigen::MatrixXd(A.transpose() * Y);
  Eigen::MatrixXd R = ctrl ? Eigen::MatrixXd(G * G.transpose()) : Eigen::MatrixXd(G.transpose() * G);
  const double q = R.norm();
  lapack::syr2k_lower(1.0, Z, Y, 1.0, R);
  const double r = lapack::symmetric_frobenius_norm_lower(R);
  R.resize(0, 0);
  Eigen::Ref<Eigen::MatrixXd> YtY = Z.topLeftCorner(Y.cols(), Y.cols());  // Z is no longer needed
  lapack::gram_lower(Y, YtY);
  const double w = lapack::symmetric_frobenius_norm_lower(YtY);
  return residual_measures(r, A.norm(), w, q);
}

GramianResult compute_gramians(const lapack::RealSchur& schur,
                               const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& B,
                               const Eigen::Ref<const Eigen::MatrixXd>& C, LyapunovMethod method,
                               const JobControl* ctl, bool residuals, bool all_singular_vectors) {
  GramianFactor c, o;
  const bool concurrent = method == LyapunovMethod::kHammarling && !residuals &&
                          schur.T.rows() >= kConcurrentGramianOrder && lapack::blas_threads() >= 2;
  if (concurrent) {
    // The two factors are independent; Hammarling's kernel gains nothing
    // from a second BLAS thread (n = 2000, the benchmark's random model: the
    // controllability factor 0.47 s on one, 0.52 s on two), so each takes
    // one core: 0.57 s for both against 0.82 s one after the other on two
    // BLAS threads. Residuals (W = L L^T and its products) stay sequential,
    // on every BLAS thread.
    if (ctl) ctl->check("Gramians");
    TimedStage t(ctl, kConcurrentGramiansStage);
    const lapack::SingleThreadedBlas single_threaded_blas;
    // The future carries the observability factor's exception; when the
    // controllability factor throws first, its destructor waits for the
    // other thread before the BLAS count is restored.
    std::future<GramianFactor> observability = std::async(
        std::launch::async, [&] { return observability_gramian(schur, A, C, method, residuals, ctl); });
    c = controllability_gramian(schur, A, B, method, residuals, ctl);
    o = observability.get();
  } else {
    if (ctl) ctl->check("controllability Gramian");
    {
      TimedStage t(ctl, "controllability Gramian");
      c = controllability_gramian(schur, A, B, method, residuals, ctl);
    }
    if (ctl) ctl->check("observability Gramian");
    TimedStage t(ctl, "observability Gramian");
    o = observability_gramian(schur, A, C, method, residuals, ctl);
  }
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
    lapack::Svd s = lapack::svd(hankel_product(g.L_o, g.L_c));
    g.hsv = std::move(s.s);
    g.U_h = std::move(s.U);
    g.V_h = std::move(s.V);
  } else {
    g.hsv_svd = std::make_shared<const lapack::PartialSvd>(hankel_product(g.L_o, g.L_c));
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
