#include "reduction/frequency_limited.h"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "linalg/lapack.h"
#include "reduction/gramians.h"
#include "reduction/square_root.h"
#include "reduction/time_scaling.h"

namespace ase {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// S(w) = 1/(2 pi) int_{-w}^{w} (j v I - A)^-1 dv for one edge w of a band.
Eigen::MatrixXd band_edge(const Eigen::MatrixXd& A, double w) {
  const Eigen::Index n = A.rows();
  if (w == 0) return Eigen::MatrixXd::Zero(n, n);
  if (std::isinf(w)) return 0.5 * Eigen::MatrixXd::Identity(n, n);
  const std::complex<double> jw(0, w);
  const Eigen::MatrixXcd Ac = A.cast<std::complex<double>>();
  const Eigen::MatrixXcd I = Eigen::MatrixXcd::Identity(n, n);
  // (A + j w I)^-1 (A - j w I): the two factors commute.
  const Eigen::MatrixXcd M = (Ac + jw * I).partialPivLu().solve(Ac - jw * I);
  const Eigen::MatrixXcd L = M.log();
  // -j/(2 pi) L is real: L = j X with X real up to rounding.
  return L.imag() / (2 * M_PI);
}

}  // namespace

FrequencyBand parse_frequency_band(const std::string& text) {
  const auto colon = text.find(':');
  auto bad = [&](const std::string& why) {
    return InvalidInput("band '" + text + "': " + why + " (expected W1:W2 in rad per time unit, 0 <= W1 < W2, W2 may be inf)");
  };
  if (colon == std::string::npos) throw bad("no ':'");
  auto number = [&](const std::string& s) {
    if (s == "inf" || s == "Inf" || s == "infinity") return kInf;
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(s, &used);
    } catch (const std::exception&) {
      throw bad("'" + s + "' is not a number");
    }
    if (used != s.size()) throw bad("'" + s + "' is not a number");
    return v;
  };
  FrequencyBand b{number(text.substr(0, colon)), number(text.substr(colon + 1))};
  if (!(b.low >= 0) || !std::isfinite(b.low)) throw bad("W1 must be a finite number >= 0");
  if (!(b.high > b.low)) throw bad("W2 must be above W1");
  return b;
}

Eigen::MatrixXd band_matrix(const Eigen::MatrixXd& A, const std::vector<FrequencyBand>& bands) {
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(A.rows(), A.cols());
  for (const FrequencyBand& b : bands) S += band_edge(A, b.high) - band_edge(A, b.low);
  return S;
}

FrequencyLimitedResult frequency_limited_truncation(const StateSpace& sys, const std::vector<FrequencyBand>& bands,
                                                    const BalancedTruncationOptions& options,
                                                    const JobControl* ctl) {
  const std::string fn = "frequency-limited balanced truncation";
  sys.validate(fn);
  validate_bands(bands, fn);
  if (options.error_bound) {
    throw InvalidInput(fn + ": an error-bound order rule does not apply (the method has no a-priori error bound); "
                            "give an order or an HSV tolerance");
  }
  if (!options.order && !options.hsv_tol) throw InvalidInput(fn + ": no order rule: give an order or an HSV tolerance");
  if (options.method != BalanceMethod::kSqrt) {
    throw InvalidInput(fn + ": only the square-root method (sqrt) is offered with a band, not " +
                       to_string(options.method));
  }
  const TimeScaledSystem ts = time_scale(sys, options.alpha);
  const Eigen::MatrixXd& A = ts.sys.A;
  if (ctl) ctl->report(0.05, "Schur form");
  const lapack::RealSchur schur = lapack::real_schur(A);
  const double margin = options.marginal_tol * std::max(A.norm(), 1e-300);
  int unstable = 0;
  double max_real = -kInf;
  for (Eigen::Index i = 0; i < schur.eigenvalues.size(); ++i) {
    max_real = std::max(max_real, schur.eigenvalues(i).real());
    if (schur.eigenvalues(i).real() >= -margin) ++unstable;
  }
  if (unstable > 0) {
    std::ostringstream os;
    os << fn << " needs a stable model: " << unstable << " eigenvalue" << (unstable > 1 ? "s have" : " has")
       << " Re >= 0 (largest real part " << max_real * options.alpha
       << " per time unit); reduce it without a band, whose stable/unstable split keeps them";
    throw InvalidInput(os.str());
  }
  if (ctl) {
    ctl->check(fn.c_str());
    ctl->report(0.2, "Gramians");
  }
  const GramianFactor gc = controllability_gramian(schur, A, ts.sys.B, options.lyapunov, true, ctl);
  const GramianFactor go = observability_gramian(schur, A, ts.sys.C, options.lyapunov, true, ctl);
  if (ctl) {
    ctl->check(fn.c_str());
    ctl->report(0.5, "band matrix (matrix logarithm)");
  }
  // The band is in original units: divide by alpha for the recast model.
  std::vector<FrequencyBand> scaled = bands;
  for (FrequencyBand& b : scaled) {
    b.low /= options.alpha;
    b.high /= options.alpha;
  }
  const Eigen::MatrixXd S = band_matrix(A, scaled);
  const Eigen::MatrixXd Pb = S * gc.W + gc.W * S.transpose();
  const Eigen::MatrixXd Qb = S.transpose() * go.W + go.W * S;
  FrequencyLimitedResult out;
  out.alpha = ts.alpha;
  out.beta = ts.beta;
  {
    // [GJ]: A P_b + P_b A^T + (S B B^T + B B^T S^T) = 0, and its dual.
    const Eigen::MatrixXd SBB = S * ts.sys.B * ts.sys.B.transpose();
    const Eigen::MatrixXd Rc = A * Pb + Pb * A.transpose() + SBB + SBB.transpose();
    out.rel_residual_c = Rc.norm() / std::max(1e-300, 2 * A.norm() * Pb.norm() + 2 * SBB.norm());
    const Eigen::MatrixXd CCS = ts.sys.C.transpose() * ts.sys.C * S;
    const Eigen::MatrixXd Ro = A.transpose() * Qb + Qb * A + CCS + CCS.transpose();
    out.rel_residual_o = Ro.norm() / std::max(1e-300, 2 * A.norm() * Qb.norm() + 2 * CCS.norm());
  }
  if (ctl) {
    ctl->check(fn.c_str());
    ctl->report(0.8, "square-root truncation");
  }
  const Eigen::MatrixXd Lc = psd_factor(Pb), Lo = psd_factor(Qb);
  const Eigen::MatrixXd M = Lo.transpose() * Lc;
  Eigen::BDCSVD<Eigen::MatrixXd> bdc(M, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = bdc.singularValues();
  const int rank = numerical_rank(s);
  OrderRule rule{options.order, options.hsv_tol, std::nullopt};
  if (options.order && *options.order > rank) {
    throw InvalidInput(fn + ": order " + std::to_string(*options.order) +
                       " is above the numerical rank of the band Gramians (" + std::to_string(rank) + ")");
  }
  const int r = select_order(s, rule, 0, rank, &out.notes);
  SquareRootBases bases = square_root_bases(Lc, Lo, bdc.matrixU(), bdc.matrixV(), s, r);
  canonicalize_signs(bases.T_r, bases.T_l, ts.sys.B, ts.sys.C);  // signs by a rule (square_root.h)
  StateSpace red_tilde;
  red_tilde.A = bases.T_l.transpose() * A * bases.T_r;
  red_tilde.B = bases.T_l.transpose() * ts.sys.B;
  red_tilde.C = ts.sys.C * bases.T_r;
  red_tilde.D = ts.sys.D;
  out.reduced = unscale(red_tilde, ts.alpha, ts.beta);
  out.order = r;
  out.sigma = s * ts.beta;  // sigma~ = sigma / beta ([H] eq 62), as for the ordinary HSVs
  // x = R x~ (time_scaling.h): V = R T_r, W = R^-1 T_l.
  out.V = ts.r.asDiagonal() * bases.T_r;
  out.W = ts.r.cwiseInverse().asDiagonal() * bases.T_l;
  out.reduced_max_real = -kInf;
  if (r > 0) {
    const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(out.reduced.A, false).eigenvalues();
    for (Eigen::Index i = 0; i < ev.size(); ++i) out.reduced_max_real = std::max(out.reduced_max_real, ev(i).real());
  }
  out.reduced_stable = r == 0 || out.reduced_max_real < 0;
  if (!out.reduced_stable) {
    std::ostringstream os;
    os << (out.notes.empty() ? "" : "; ") << "the reduced model is unstable (largest real part "
       << out.reduced_max_real << "): frequency-limited balanced truncation does not preserve stability";
    out.notes += os.str();
  }
  return out;
}

}  // namespace ase
