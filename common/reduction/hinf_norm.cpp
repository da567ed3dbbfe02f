#include "reduction/hinf_norm.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "reduction/frequency_response.h"

namespace ase {

namespace {

double sigma_max(const Eigen::MatrixXcd& G) {
  if (G.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(G).singularValues()(0);
}

double sigma_max(const Eigen::MatrixXd& D) {
  if (D.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Eigen::MatrixXd>(D).singularValues()(0);
}

// H(gamma) of [BS] eq. 3 (gamma > sigma_max(D), so R and S are negative
// definite and invertible).
Eigen::MatrixXd hamiltonian(const StateSpace& s, double gamma) {
  const Eigen::Index n = s.n(), m = s.B.cols(), p = s.C.rows();
  const double g2 = gamma * gamma;
  const Eigen::MatrixXd R = s.D.transpose() * s.D - g2 * Eigen::MatrixXd::Identity(m, m);
  const Eigen::MatrixXd S = s.D * s.D.transpose() - g2 * Eigen::MatrixXd::Identity(p, p);
  const Eigen::LDLT<Eigen::MatrixXd> Rf(R), Sf(S);
  const Eigen::MatrixXd Ad = s.A - s.B * Rf.solve(s.D.transpose() * s.C);
  Eigen::MatrixXd H(2 * n, 2 * n);
  H.topLeftCorner(n, n) = Ad;
  H.topRightCorner(n, n) = -gamma * s.B * Rf.solve(s.B.transpose());
  H.bottomLeftCorner(n, n) = gamma * s.C.transpose() * Sf.solve(s.C);
  H.bottomRightCorner(n, n) = -Ad.transpose();
  return H;
}

// The nonnegative imaginary parts of H's eigenvalues on the imaginary axis,
// sorted.
std::vector<double> imaginary_eigenvalues(const Eigen::MatrixXd& H) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(H, false);
  if (es.info() != Eigen::Success) {
    throw NumericalError("certified_hinf_norm: the Hamiltonian's eigenvalues did not converge");
  }
  const double normH = H.cwiseAbs().colwise().sum().maxCoeff();
  std::vector<double> w;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
    const std::complex<double> l = es.eigenvalues()(i);
    if (std::abs(l.real()) <= 1e-8 * (std::abs(l) + 1e-6 * normH) && l.imag() >= 0) w.push_back(l.imag());
  }
  std::sort(w.begin(), w.end());
  return w;
}

}  // namespace

StateSpace error_system(const StateSpace& g, const StateSpace& gr) {
  if (g.B.cols() != gr.B.cols() || g.C.rows() != gr.C.rows()) {
    throw InvalidInput("error_system: G has " + std::to_string(g.B.cols()) + " inputs and " +
                       std::to_string(g.C.rows()) + " outputs, Gr " + std::to_string(gr.B.cols()) + " and " +
                       std::to_string(gr.C.rows()));
  }
  const Eigen::Index n = g.n(), r = gr.n();
  StateSpace e;
  e.A = Eigen::MatrixXd::Zero(n + r, n + r);
  e.A.topLeftCorner(n, n) = g.A;
  e.A.bottomRightCorner(r, r) = gr.A;
  e.B.resize(n + r, g.B.cols());
  e.B << g.B, gr.B;
  e.C.resize(g.C.rows(), n + r);
  e.C << g.C, -gr.C;
  e.D = g.D - gr.D;
  return e;
}

CertifiedHinf certified_hinf_norm(const StateSpace& sys, double tol, const std::vector<double>& start_omegas) {
  sys.validate("certified_hinf_norm");
  if (!(tol > 0 && tol < 1e-2)) {
    throw InvalidInput("certified_hinf_norm: tolerance " + std::to_string(tol) + " is not in (0, 1e-2)");
  }
  CertifiedHinf out;
  out.tolerance = tol;
  out.method = "Bruinsma-Steinbuch level set on the Hamiltonian (as SLICOT AB13DD), relative tolerance";
  const double d = sigma_max(sys.D);
  out.lower = d;
  out.omega_peak = std::numeric_limits<double>::infinity();
  if (sys.n() == 0 || sys.B.cols() == 0 || sys.C.rows() == 0) {
    out.upper = d;
    return out;
  }
  const Eigen::VectorXcd poles = Eigen::EigenSolver<Eigen::MatrixXd>(sys.A, false).eigenvalues();
  const double normA = std::max(1e-300, sys.A.cwiseAbs().colwise().sum().maxCoeff());
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    if (std::abs(poles(i).real()) <= 1e-12 * normA) {
      std::ostringstream why;
      why << "certified_hinf_norm: A has the eigenvalue " << poles(i).real() << (poles(i).imag() < 0 ? " - " : " + ")
          << std::abs(poles(i).imag()) << "j on the imaginary axis: the norm is infinite";
      throw InvalidInput(why.str());
    }
  }
  const FrequencyResponseEvaluator ev(sys);
  auto raise = [&](double w) {
    const double s = sigma_max(ev.evaluate(w));
    if (s > out.lower) {
      out.lower = s;
      out.omega_peak = w;
    }
  };
  // [BS] step 1: DC, and the most lightly damped pole's frequency (the
  // pole maximizing |Im / Re| / |lambda|; all real: the smallest |lambda|).
  raise(0.0);
  double best = -1, w_p = 0, smallest = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    const std::complex<double> l = poles(i);
    smallest = std::min(smallest, std::abs(l));
    if (l.imag() != 0) {
      const double score = std::abs(l.imag() / l.real()) / std::abs(l);
      if (score > best) {
        best = score;
        w_p = std::abs(l);
      }
    }
  }
  raise(best >= 0 ? w_p : smallest);
  for (double w : start_omegas)
    if (std::isfinite(w) && w >= 0) raise(w);
  if (!(out.lower > 0)) {  // G = 0
    out.upper = 0;
    return out;
  }
  for (out.iterations = 1; out.iterations <= 30; ++out.iterations) {
    // [BS] step 2: the level (1 + 2 tol) gamma_lb.
    const double gamma = (1 + 2 * tol) * out.lower;
    const std::vector<double> w = imaginary_eigenvalues(hamiltonian(sys, gamma));
    if (w.empty()) {
      out.upper = gamma;
      return out;
    }
    // [BS] step 3: sigma_max at the midpoints of consecutive crossings (and
    // at the crossings themselves, which the tolerance may have admitted).
    const double before = out.lower;
    for (size_t k = 0; k + 1 < w.size(); ++k) raise(0.5 * (w[k] + w[k + 1]));
    if (out.lower <= before) {
      for (double wk : w) raise(wk);
      if (out.lower <= before) {
        // Every "crossing" is below the level: eigenvalues the tolerance
        // admitted off the axis, not singular values equal to gamma.
        out.upper = gamma;
        return out;
      }
    }
  }
  throw NumericalError("certified_hinf_norm: 30 level-set iterations did not certify the norm (last lower bound " +
                       std::to_string(out.lower) + ")");
}

}  // namespace ase
