#include "reduction/hinf_norm.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "linalg/lapack.h"
#include "reduction/frequency_response.h"

namespace ase {

namespace {

double sigma_max(const Eigen::MatrixXcd& G) {
  if (G.size() == 0) return 0.0;
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(G).singularValues()(0);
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

// The frequencies |Im lambda| of H's eigenvalues that may lie on the
// imaginary axis, sorted. An unstructured eigensolver (Hessenberg QR) moves an
// imaginary eigenvalue off the axis by about eps ||H|| cond(lambda): on the
// CDplayer error system (||H||_1 = 2e7) crossings at 44.4j and 53.1j came out
// with real parts 3.1e-6 and -1.7e-6, which a relative 1e-8 test rejected,
// and the norm was "certified" at 0.153 below AB13DD's 0.204. Two tests
// admit an eigenvalue; either suffices:
//  - SLICOT AB13DD's: |Re lambda| <= sqrt(eps) sqrt(100 + rho(H)) (its
//    bound for the sqrt(eps rho) perturbation of a double eigenvalue);
//  - its own mirror: the eigenvalues of a real Hamiltonian come as lambda,
//    -conj(lambda), so one off the axis has a partner near -conj(lambda),
//    found with the same error; one on the axis has none, and -conj(lambda)
//    is then nearer to lambda itself (2 |Re lambda| away) than to any other
//    eigenvalue. This needs no tolerance.
// Admitting too many is safe (the level-set step evaluates sigma_max there
// and only an attained value raises the lower bound); missing one is not.
std::vector<double> imaginary_eigenvalues(const Eigen::MatrixXd& H) {
  const Eigen::VectorXcd l = lapack::eigenvalues(H);  // DGEEV: balanced, then Hessenberg QR
  const double rho = l.cwiseAbs().maxCoeff();
  const double admit = std::sqrt(std::numeric_limits<double>::epsilon()) * std::sqrt(100 + rho);
  std::vector<double> w;
  for (Eigen::Index i = 0; i < l.size(); ++i) {
    if (l(i).imag() < 0) continue;
    bool on_axis = std::abs(l(i).real()) <= admit;
    if (!on_axis) {
      const std::complex<double> mirror = -std::conj(l(i));
      const double self = std::abs(mirror - l(i));
      on_axis = true;
      for (Eigen::Index k = 0; k < l.size() && on_axis; ++k) {
        if (k != i && std::abs(mirror - l(k)) <= self) on_axis = false;
      }
    }
    if (on_axis) w.push_back(l(i).imag());
  }
  std::sort(w.begin(), w.end());
  return w;
}

}  // namespace

std::string to_string(const FrequencyBand& band) {
  std::ostringstream os;
  os << band.low << ":";
  if (std::isinf(band.high)) {
    os << "inf";
  } else {
    os << band.high;
  }
  return os.str();
}

void validate_bands(const std::vector<FrequencyBand>& bands, const std::string& fn) {
  if (bands.empty()) throw InvalidInput(fn + ": no frequency band");
  for (const FrequencyBand& b : bands) {
    if (!(b.low >= 0) || !std::isfinite(b.low) || !(b.high > b.low) || std::isnan(b.high)) {
      throw InvalidInput(fn + ": band " + to_string(b) + " is not 0 <= W1 < W2");
    }
  }
  std::vector<FrequencyBand> sorted = bands;
  std::sort(sorted.begin(), sorted.end(), [](const FrequencyBand& a, const FrequencyBand& b) { return a.low < b.low; });
  for (size_t k = 1; k < sorted.size(); ++k) {
    if (sorted[k].low < sorted[k - 1].high) {
      throw InvalidInput(fn + ": bands " + to_string(sorted[k - 1]) + " and " + to_string(sorted[k]) + " overlap");
    }
  }
}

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

namespace {

bool in_bands(double w, const std::vector<FrequencyBand>& bands) {
  for (const FrequencyBand& b : bands)
    if (w >= b.low && w <= b.high) return true;
  return false;
}

// The level-set iteration of [BS] over the frequencies of `bands` (the whole
// axis [0, inf] for the H-infinity norm).
CertifiedHinf certify(const StateSpace& sys, double tol, const std::vector<double>& start_omegas,
                      const std::vector<FrequencyBand>& bands, const char* fn) {
  sys.validate(fn);
  if (!(tol >= 1e-9 && tol < 1e-2)) {
    std::ostringstream why;
    why << fn << ": tolerance " << tol << " is not in [1e-9, 1e-2)";
    throw InvalidInput(why.str());
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  CertifiedHinf out;
  out.tolerance = tol;
  out.method = "Bruinsma-Steinbuch level set on the Hamiltonian (as SLICOT AB13DD), relative tolerance";
  const bool to_infinity = std::any_of(bands.begin(), bands.end(), [](const FrequencyBand& b) {
    return std::isinf(b.high);
  });
  // sigma_max(D) is the limit at omega -> inf, in the set only when a band
  // reaches infinity.
  const Eigen::VectorXd d_sv = sys.D.size() == 0 ? Eigen::VectorXd()
                                                 : Eigen::JacobiSVD<Eigen::MatrixXd>(sys.D).singularValues();
  const double d = d_sv.size() ? d_sv(0) : 0.0;
  out.lower = to_infinity ? d : 0.0;
  out.omega_peak = to_infinity ? kInf : bands.front().low;
  if (sys.n() == 0 || sys.B.cols() == 0 || sys.C.rows() == 0) {
    out.lower = d;
    out.upper = d;
    return out;
  }
  const Eigen::VectorXcd poles = lapack::eigenvalues(sys.A);
  const double normA = std::max(1e-300, sys.A.cwiseAbs().colwise().sum().maxCoeff());
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    if (std::abs(poles(i).real()) <= 1e-12 * normA) {
      std::ostringstream why;
      why << fn << ": A has the eigenvalue " << poles(i).real() << (poles(i).imag() < 0 ? " - " : " + ")
          << std::abs(poles(i).imag()) << "j on the imaginary axis: the norm is infinite";
      throw InvalidInput(why.str());
    }
  }
  const FrequencyResponseEvaluator ev(sys);
  auto raise = [&](double w) {
    if (!in_bands(w, bands) || std::isinf(w)) return;
    const double s = sigma_max(ev.evaluate(w));
    if (s > out.lower) {
      out.lower = s;
      out.omega_peak = w;
    }
  };
  // [BS] step 1, with SLICOT AB13DD's start set: DC and every pole's peak
  // frequency |lambda| sqrt(max(1/4, 1 - 2 (Re lambda / |lambda|)^2)) (the
  // resonant peak of a second-order mode; [BS] take only the most lightly
  // damped pole's, which missed CDplayer's peak at 48.5 rad/s); and the
  // bands' finite edges.
  raise(0.0);
  for (const FrequencyBand& b : bands) {
    raise(b.low);
    raise(b.high);
  }
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    const std::complex<double> l = poles(i);
    if (l.imag() < 0) continue;
    const double mod = std::abs(l), ratio = std::abs(l.real()) / mod;
    raise(mod * std::sqrt(std::max(0.25, 1 - 2 * ratio * ratio)));
  }
  for (double w : start_omegas)
    if (std::isfinite(w) && w >= 0) raise(w);
  if (!(out.lower > 0)) {  // G = 0 on the bands
    out.upper = 0;
    return out;
  }
  for (out.iterations = 1; out.iterations <= 30; ++out.iterations) {
    // [BS] step 2: the level (1 + 2 tol) gamma_lb. H(gamma) needs gamma to
    // be no singular value of D (R and S invertible).
    const double gamma = (1 + 2 * tol) * out.lower;
    for (Eigen::Index k = 0; k < d_sv.size(); ++k) {
      if (std::abs(d_sv(k) - gamma) <= 1e-8 * gamma) {
        throw NumericalError(std::string(fn) + ": the level " + std::to_string(gamma) +
                             " is a singular value of D (the Hamiltonian is undefined there)");
      }
    }
    const std::vector<double> w = imaginary_eigenvalues(hamiltonian(sys, gamma));
    // [BS] step 3: sigma_max at the midpoints of consecutive crossings and
    // at the crossings themselves (the admitted eigenvalues may include some
    // off the axis; a midpoint between those of a true crossing pair is still
    // inside the interval where sigma_max > gamma). In a band the edges join
    // the crossings: sigma_max - gamma changes sign only at a crossing, so an
    // interval of the band where it is positive is bounded by crossings or
    // edges, and a midpoint of two consecutive points lies inside it (above
    // the last crossing of a band reaching infinity it tends to
    // sigma_max(D) - gamma < 0). No test point above gamma: no interval of the
    // level set was found, and gamma is the upper end.
    double top = 0, w_top = 0;
    auto test = [&](double wk) {
      const double s = sigma_max(ev.evaluate(wk));
      if (s > top) {
        top = s;
        w_top = wk;
      }
    };
    for (const FrequencyBand& b : bands) {
      std::vector<double> pts{b.low};
      for (double wk : w)
        if (wk > b.low && wk < b.high) pts.push_back(wk);
      if (std::isfinite(b.high)) pts.push_back(b.high);
      for (size_t k = 0; k + 1 < pts.size(); ++k) test(0.5 * (pts[k] + pts[k + 1]));
      for (size_t k = 1; k < pts.size(); ++k) test(pts[k]);
    }
    if (top > out.lower) {
      out.lower = top;
      out.omega_peak = w_top;
    }
    if (top <= gamma) {
      out.upper = gamma;
      return out;
    }
  }
  throw NumericalError(std::string(fn) + ": 30 level-set iterations did not certify the norm (last lower bound " +
                       std::to_string(out.lower) + ")");
}

}  // namespace

CertifiedHinf certified_hinf_norm(const StateSpace& sys, double tol, const std::vector<double>& start_omegas) {
  return certify(sys, tol, start_omegas, {FrequencyBand{0.0, std::numeric_limits<double>::infinity()}},
                 "certified_hinf_norm");
}

CertifiedHinf certified_band_norm(const StateSpace& sys, const std::vector<FrequencyBand>& bands, double tol,
                                  const std::vector<double>& start_omegas) {
  validate_bands(bands, "certified_band_norm");
  CertifiedHinf c = certify(sys, tol, start_omegas, bands, "certified_band_norm");
  c.method = "Bruinsma-Steinbuch level set on the Hamiltonian restricted to the bands, relative tolerance";
  return c;
}

}  // namespace ase
