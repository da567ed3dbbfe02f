#include "sparse/lowrank_frequency_limited.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "linalg/lapack.h"
#include "reduction/square_root.h"
#include "sparse/lowrank_adi.h"

namespace ase {

namespace {

using cplx = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;

std::string num(double x) {
  std::ostringstream os;
  os.precision(4);
  os << x;
  return os.str();
}

// One interval of the partition, in v (finite) or in u = W / v (the tail
// [W, inf)), with its Kronrod factors and error estimates.
struct Interval {
  double a = 0, b = 0;
  bool tail = false;
  double w = 0;  // the tail's W
  Eigen::MatrixXd Fc, Fo;  // compressed factors of the interval's K15 contribution
  double norm_c = 0, norm_o = 0, err_c = 0, err_o = 0;
};

Interval interval(double a, double b, bool tail, double w) {
  Interval I;
  I.a = a;
  I.b = b;
  I.tail = tail;
  I.w = w;
  return I;
}

// The K15 contribution's compressed factor, its 2-norm and the 2-norm of the
// Kronrod-Gauss difference, from the raw columns Y (2 columns per input per
// node, unweighted) and the per-column weights. Y = Q R: the difference is
// Q R diag(wk - wg) R^T Q^T, whose 2-norm is that of the small middle factor.
void condense(const Eigen::MatrixXd& Y, const Eigen::VectorXd& wk, const Eigen::VectorXd& wg, double compression_tol,
              Eigen::MatrixXd* F, double* norm, double* err) {
  const Eigen::MatrixXd R = lapack::qr_r(Y);
  const Eigen::MatrixXd M = R * (wk - wg).asDiagonal() * R.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M, Eigen::EigenvaluesOnly);
  const double difference = es.eigenvalues().cwiseAbs().maxCoeff();
  const Eigen::VectorXd sq = wk.cwiseSqrt();
  const lapack::Svd s = lapack::svd(R * sq.asDiagonal());
  if (s.s.size() == 0 || !(s.s(0) > 0)) {
    *F = Eigen::MatrixXd(Y.rows(), 0);
    *norm = 0;
    return;
  }
  int r = 0;
  while (r < s.s.size() && s.s(r) >= compression_tol * s.s(0)) ++r;
  *F = Y * (sq.asDiagonal() * s.V.leftCols(r));
  *norm = s.s(0) * s.s(0);
  // QUADPACK qk15's estimate: resasc min(1, (200 |K - G| / resasc)^1.5),
  // with resasc (the integral of |f - mean f|) taken as ||P_I||_2. The raw
  // difference |K - G| is the error of the 7-point rule, not of the 15-point
  // one: on the zeta = 1e-3 test it was 1.8e-9 against a true 1.3e-14.
  *err = *norm * std::min(1.0, std::pow(200.0 * difference / *norm, 1.5));
}

// rho(M) of M = op(x) by power iteration from a fixed start (deterministic);
// an order of magnitude is all the partition needs.
template <class Op>
double spectral_radius_estimate(int n, Op op) {
  Eigen::VectorXd x = Eigen::VectorXd::Ones(n) / std::sqrt(static_cast<double>(n));
  for (int i = 0; i < n && i < 60; i += 1) x(i) += 0.5 / (1 + i);  // break symmetry of the ones vector
  x.normalize();
  double rho = 0;
  for (int it = 0; it < 30; ++it) {
    Eigen::VectorXd y = op(x);
    const double ny = y.norm();
    if (!(ny > 0) || !std::isfinite(ny)) break;
    rho = ny;
    x = y / ny;
  }
  return rho;
}

}  // namespace

const GaussKronrod15& gauss_kronrod15() {
  // QUADPACK qk15 (Piessens et al. 1983): xgk, wgk, wg.
  static const GaussKronrod15 rule = [] {
    const double xgk[8] = {0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                           0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                           0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                           0.207784955007898467600689403773245, 0.0};
    const double wgk[8] = {0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                           0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                           0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                           0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
    const double wg[4] = {0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                          0.381830050505118944950369775488975, 0.417959183673469387755102040816327};
    GaussKronrod15 g{};
    for (int k = 0; k < 7; ++k) {
      const double gauss = (k % 2 == 1) ? wg[k / 2] : 0.0;  // xgk[1], [3], [5] are Gauss nodes
      g.node[k] = -xgk[k];
      g.kronrod[k] = wgk[k];
      g.gauss[k] = gauss;
      g.node[14 - k] = xgk[k];
      g.kronrod[14 - k] = wgk[k];
      g.gauss[14 - k] = gauss;
    }
    g.node[7] = 0.0;
    g.kronrod[7] = wgk[7];
    g.gauss[7] = wg[3];
    return g;
  }();
  return rule;
}

BandGramianFactors band_gramian_factors(ShiftedSparseSolver& solver, const Eigen::MatrixXd& B,
                                        const Eigen::MatrixXd& C, const std::vector<FrequencyBand>& bands,
                                        const BandQuadratureOptions& options, const JobControl* ctl) {
  const std::string fn = "band_gramian_factors";
  validate_bands(bands, fn);
  const int n = solver.n();
  if (B.rows() != n || B.cols() == 0) {
    throw InvalidInput(fn + ": B is " + std::to_string(B.rows()) + " x " + std::to_string(B.cols()) +
                       ", needs " + std::to_string(n) + " rows and at least one column");
  }
  if (C.cols() != n || C.rows() == 0) {
    throw InvalidInput(fn + ": C is " + std::to_string(C.rows()) + " x " + std::to_string(C.cols()) +
                       ", needs " + std::to_string(n) + " columns and at least one row");
  }
  if (!B.allFinite() || !C.allFinite()) throw InvalidInput(fn + ": B or C has a NaN or infinite entry");
  if (!(options.tol > 0 && options.tol < 1)) throw InvalidInput(fn + ": options.tol = " + num(options.tol) + " must be in (0, 1)");
  if (options.max_nodes < 15) {
    throw InvalidInput(fn + ": options.max_nodes = " + std::to_string(options.max_nodes) + " must be >= 15");
  }
  if (!(options.compression_tol >= 0 && options.compression_tol < 1)) {
    throw InvalidInput(fn + ": options.compression_tol = " + num(options.compression_tol) + " must be in [0, 1)");
  }
  // Every node is a new shift: keep few factorizations (complex LUs).
  solver.set_max_cached_factorizations(2);
  BandGramianFactors out;

  // Scales of the pencil's eigenvalues for the initial partition.
  out.largest_scale = spectral_radius_estimate(n, [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    return solver.solve_E(solver.apply_A(x));
  });
  out.smallest_scale = 1.0 / spectral_radius_estimate(n, [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    return solver.solve_A(solver.apply_E(x));
  });
  if (!(out.smallest_scale > 0) || !std::isfinite(out.smallest_scale)) out.smallest_scale = 1.0;
  if (!(out.largest_scale >= out.smallest_scale) || !std::isfinite(out.largest_scale)) {
    out.largest_scale = out.smallest_scale;
  }
  const double lo = 0.5 * out.smallest_scale, hi = 2.0 * out.largest_scale, ratio = 8.0;

  // Lightly damped pole hints (zeta < hint_damping), least damped first, at most 200.
  std::vector<std::pair<double, double>> peaks;  // (centre Im l, width |Re l|)
  for (const cplx& l : options.pole_hints) {
    const double mod = std::abs(l);
    if (!std::isfinite(mod) || !(mod > 0) || !(l.real() < 0) || l.imag() <= 0) continue;
    if (-l.real() / mod < options.hint_damping) peaks.emplace_back(l.imag(), -l.real());
  }
  std::sort(peaks.begin(), peaks.end(), [](const auto& x, const auto& y) { return x.second / x.first < y.second / y.first; });
  if (peaks.size() > 200) peaks.resize(200);
  std::vector<bool> hint_used(peaks.size(), false);

  std::vector<Interval> parts;
  for (const FrequencyBand& band : bands) {
    std::vector<double> points{band.low};
    if (band.low < lo && lo < band.high) points.push_back(lo);
    const double top = std::min(band.high, hi);
    if (points.back() > 0) {
      while (points.back() * ratio < top) points.push_back(points.back() * ratio);
    }
    if (std::isfinite(band.high)) {
      if (points.back() < band.high) points.push_back(band.high);
    } else if (points.back() < top) {
      points.push_back(top);
    }
    // Breakpoints graded around each hinted peak inside the finite part.
    const double finite_top = points.back();
    for (size_t h = 0; h < peaks.size(); ++h) {
      const auto [centre, width] = peaks[h];
      if (!(centre > band.low && centre < finite_top)) continue;
      hint_used[h] = true;
      // Grading by 4: a Lorentzian 1 / ((v - c)^2 + d^2) on [c + d, c + 4 d]
      // has its pole at t = -1.67 +- 0.67j of the panel's [-1, 1], a
      // Bernstein ellipse of 3.4 (G7 to ~1e-7, K15 far below); up to 16 d
      // either side: beyond, the peak is smooth on the partition's scale.
      points.push_back(centre);
      for (double d = width; d < centre && d <= 16 * width; d *= 4) {
        const double below = centre - d, above = centre + d;
        if (below > band.low) points.push_back(below);
        if (above < finite_top) points.push_back(above);
        if (below <= band.low && above >= finite_top) break;
      }
    }
    std::sort(points.begin(), points.end());
    // Drop breakpoints closer than 1e-12 relative (repeated or nearly equal hints).
    std::vector<double> kept;
    for (double x : points) {
      if (kept.empty() || x - kept.back() > 1e-12 * std::max(std::abs(x), 1e-300)) kept.push_back(x);
    }
    points.swap(kept);
    for (size_t i = 0; i + 1 < points.size(); ++i) parts.push_back(interval(points[i], points[i + 1], false, 0));
    // [W, inf) as u = W / v in (0, 1]; W = points.back() > 0 (lo < inf was
    // pushed after a low edge of 0).
    if (!std::isfinite(band.high)) parts.push_back(interval(0, 1, true, points.back()));
  }

  const GaussKronrod15& gk = gauss_kronrod15();
  const Eigen::MatrixXcd Bc = B.cast<cplx>();
  const Eigen::MatrixXcd Ct = C.transpose().cast<cplx>();
  const int m = static_cast<int>(B.cols()), p = static_cast<int>(C.rows());
  auto evaluate = [&](Interval& I) {
    const double W = I.w;
    const double c = 0.5 * (I.a + I.b), h = 0.5 * (I.b - I.a);
    Eigen::MatrixXd Yc(n, 30 * m), Yo(n, 30 * p);
    Eigen::VectorXd wkc(30 * m), wgc(30 * m), wko(30 * p), wgo(30 * p);
    for (int k = 0; k < 15; ++k) {
      const double x = c + h * gk.node[k];
      double v = x, jac = h / kPi;
      if (I.tail) {
        v = W / x;
        jac *= W / (x * x);
      }
      const cplx shift(0.0, -v);  // A + shift E = A - j v E = -(j v E - A)
      const Eigen::MatrixXcd X = solver.solve(shift, Bc);
      const Eigen::MatrixXcd Y = solver.solve(shift, Ct, /*transpose=*/true);
      if (!X.allFinite() || !Y.allFinite()) {
        throw NumericalError(fn + ": j v E - A is singular at v = " + num(v) + " (a pole on the imaginary axis?)");
      }
      Yc.middleCols(2 * m * k, m) = X.real();
      Yc.middleCols(2 * m * k + m, m) = X.imag();
      Yo.middleCols(2 * p * k, p) = Y.real();
      Yo.middleCols(2 * p * k + p, p) = Y.imag();
      wkc.segment(2 * m * k, 2 * m).setConstant(gk.kronrod[k] * jac);
      wgc.segment(2 * m * k, 2 * m).setConstant(gk.gauss[k] * jac);
      wko.segment(2 * p * k, 2 * p).setConstant(gk.kronrod[k] * jac);
      wgo.segment(2 * p * k, 2 * p).setConstant(gk.gauss[k] * jac);
      ++out.nodes;
    }
    condense(Yc, wkc, wgc, options.compression_tol, &I.Fc, &I.norm_c, &I.err_c);
    condense(Yo, wko, wgo, options.compression_tol, &I.Fo, &I.norm_o, &I.err_o);
  };
  for (size_t i = 0; i < parts.size(); ++i) {
    if (ctl != nullptr) ctl->check("frequency-limited Gramians");
    evaluate(parts[i]);
  }

  out.hints_used = static_cast<int>(std::count(hint_used.begin(), hint_used.end(), true));
  // Bisect the worst interval until the summed estimates are below tol.
  auto relative_errors = [&](double* ec, double* eo) {
    double nc = 0, no = 0, sc = 0, so = 0;
    for (const Interval& I : parts) {
      nc = std::max(nc, I.norm_c);
      no = std::max(no, I.norm_o);
      sc += I.err_c;
      so += I.err_o;
    }
    *ec = nc > 0 ? sc / nc : 0;
    *eo = no > 0 ? so / no : 0;
    return std::make_pair(nc, no);
  };
  for (;;) {
    double ec = 0, eo = 0;
    const auto norms = relative_errors(&ec, &eo);
    if (ctl != nullptr) {
      const double worst = std::max(ec, eo);
      const double f = worst > options.tol ? std::log(options.tol) / std::log(std::max(worst, 1e-300)) : 1.0;
      ctl->report(std::clamp(f, 0.0, 1.0), "frequency-limited Gramians (quadrature, " + std::to_string(out.nodes) +
                                               " nodes)");
      ctl->check("frequency-limited Gramians");
    }
    if (ec <= options.tol && eo <= options.tol) break;
    if (out.nodes + 30 > options.max_nodes) {
      throw NumericalError(fn + ": the band Gramians' quadrature did not converge: estimated relative error " +
                           num(std::max(ec, eo)) + " after " + std::to_string(out.nodes) + " nodes (tolerance " +
                           num(options.tol) + ", at most " + std::to_string(options.max_nodes) + " nodes)");
    }
    size_t worst = 0;
    double worst_share = -1;
    for (size_t i = 0; i < parts.size(); ++i) {
      const double share = std::max(norms.first > 0 ? parts[i].err_c / norms.first : 0,
                                    norms.second > 0 ? parts[i].err_o / norms.second : 0);
      if (share > worst_share) {
        worst_share = share;
        worst = i;
      }
    }
    Interval left = parts[worst], right = parts[worst];
    const double mid = 0.5 * (left.a + left.b);
    left.b = mid;
    right.a = mid;
    evaluate(left);
    evaluate(right);
    parts[worst] = std::move(left);
    parts.insert(parts.begin() + static_cast<std::ptrdiff_t>(worst) + 1, std::move(right));
    ++out.bisections;
  }
  out.intervals = static_cast<int>(parts.size());

  // The whole factors, compressed, and the estimates relative to their norms.
  Eigen::Index kc = 0, ko = 0;
  double sc = 0, so = 0;
  for (const Interval& I : parts) {
    kc += I.Fc.cols();
    ko += I.Fo.cols();
    sc += I.err_c;
    so += I.err_o;
  }
  Eigen::MatrixXd Zc(n, kc), Zo(n, ko);
  kc = ko = 0;
  for (const Interval& I : parts) {
    Zc.middleCols(kc, I.Fc.cols()) = I.Fc;
    Zo.middleCols(ko, I.Fo.cols()) = I.Fo;
    kc += I.Fc.cols();
    ko += I.Fo.cols();
  }
  parts.clear();
  out.Zc = compress_columns(Zc, options.compression_tol);
  out.Zo = compress_columns(Zo, options.compression_tol);
  auto norm2 = [](const Eigen::MatrixXd& Z) {
    if (Z.cols() == 0) return 0.0;
    const Eigen::VectorXd s = lapack::singular_values(lapack::qr_r(Z));
    return s.size() > 0 ? s(0) * s(0) : 0.0;
  };
  const double nP = norm2(out.Zc), nQ = norm2(out.Zo);
  out.error_c = nP > 0 ? sc / nP : 0;
  out.error_o = nQ > 0 ? so / nQ : 0;
  solver.clear();
  return out;
}

LowRankFrequencyLimitedResult lowrank_frequency_limited_truncation(const SparseDescriptorModel& model,
                                                                  const std::vector<FrequencyBand>& bands,
                                                                  const LowRankBalancedTruncationOptions& options,
                                                                  const BandQuadratureOptions& quadrature,
                                                                  const JobControl* ctl) {
  const std::string fn = "lowrank_frequency_limited_truncation";
  model.validate(fn);
  validate_bands(bands, fn);
  if (!options.order && !options.hsv_tol) {
    throw InvalidInput(fn + (options.error_bound
                                 ? ": an error_bound rule has nothing to bound here (frequency-limited balanced "
                                   "truncation has no error bound): give options.order or options.hsv_tol"
                                 : ": no order rule: set options.order or options.hsv_tol"));
  }
  if (options.order && *options.order < 1) {
    throw InvalidInput(fn + ": options.order = " + std::to_string(*options.order) + " must be >= 1");
  }
  if (!(options.alpha > 0) || !std::isfinite(options.alpha)) {
    throw InvalidInput(fn + ": options.alpha = " + num(options.alpha) + " must be positive and finite");
  }
  LowRankFrequencyLimitedResult out;
  const SparseTimeScaledModel ts = time_scale(model, options.alpha);
  const SparseDescriptorModel& mt = ts.model;
  out.alpha = ts.alpha;
  out.beta = ts.beta;
  // Frequencies of the recast model are omega / alpha ([H] sec. III).
  std::vector<FrequencyBand> scaled = bands;
  for (FrequencyBand& b : scaled) {
    b.low /= ts.alpha;
    b.high /= ts.alpha;
  }
  BandQuadratureOptions q = quadrature;
  for (cplx& l : q.pole_hints) l /= ts.alpha;
  ShiftedSparseSolver solver(mt.A, mt.E);
  if (!mt.identity_E()) {
    try {
      solver.solve_E(mt.B.col(0));
    } catch (const NumericalError& e) {
      throw InvalidInput(fn + ": E is singular; the low-rank path needs a nonsingular E (" + e.what() + ")");
    }
  }
  {
    TimedStage t(ctl, "frequency-limited Gramians (quadrature)");
    out.factors = band_gramian_factors(solver, mt.B, mt.C, scaled, q, ctl);
  }
  TimedStage t(ctl, "frequency-limited SVD and projection");
  OrderRule rule{options.order, options.order ? std::nullopt : options.hsv_tol, std::nullopt};
  LowRankSquareRoot sr = lowrank_square_root(model, ts, out.factors.Zc, out.factors.Zo, rule, fn);
  out.reduced = std::move(sr.reduced);
  out.sigma = std::move(sr.hsv);
  out.order = sr.order;
  out.V = std::move(sr.V);
  out.W = std::move(sr.W);
  out.projected_E_deviation = sr.projected_E_deviation;
  out.notes = sr.notes;
  const Eigen::VectorXcd ev = lapack::eigenvalues(out.reduced.A);
  out.reduced_max_real = ev.size() > 0 ? ev.real().maxCoeff() : -std::numeric_limits<double>::infinity();
  out.reduced_stable = out.reduced_max_real < 0;
  return out;
}

}  // namespace ase
