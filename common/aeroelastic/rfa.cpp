#include "aeroelastic/rfa.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace ase {
namespace {

void check_lags(const std::vector<double>& lags, const std::string& context) {
  for (size_t l = 0; l < lags.size(); ++l) {
    if (!(lags[l] > 0.0) || !std::isfinite(lags[l])) {
      throw InvalidInput(context + ": lag " + std::to_string(l) + " = " + format_number(lags[l]) +
                         " is not a finite value > 0 (a lag pole -2V beta/c must be stable)");
    }
    for (size_t m = 0; m < l; ++m) {
      if (std::abs(lags[l] - lags[m]) <= 1e-12 * std::max(lags[l], lags[m])) {
        throw InvalidInput(context + ": lags " + std::to_string(m) + " and " +
                           std::to_string(l) + " are equal (" + format_number(lags[l]) +
                           "): the fit would be singular");
      }
    }
  }
}

}  // namespace

void GafTable::validate(const std::string& context) const {
  if (n_modes <= 0) throw InvalidInput(context + ": n_modes must be > 0");
  if (n_controls < 0 || n_gusts < 0) {
    throw InvalidInput(context + ": n_controls and n_gusts must be >= 0");
  }
  if (k.empty()) throw InvalidInput(context + ": no reduced frequencies");
  if (k.size() != Q.size()) {
    throw InvalidInput(context + ": " + std::to_string(k.size()) + " reduced frequencies but " +
                       std::to_string(Q.size()) + " GAF matrices");
  }
  const int cols = n_modes + n_controls + n_gusts;
  for (size_t j = 0; j < k.size(); ++j) {
    if (!std::isfinite(k[j]) || k[j] < 0.0) {
      throw InvalidInput(context + ": k[" + std::to_string(j) + "] = " + format_number(k[j]) +
                         " is not a finite value >= 0");
    }
    if (j > 0 && !(k[j] > k[j - 1])) {
      throw InvalidInput(context + ": reduced frequencies must increase strictly (k[" +
                         std::to_string(j) + "] = " + format_number(k[j]) + " after " + format_number(k[j - 1]) + ")");
    }
    if (Q[j].rows() != n_modes || Q[j].cols() != cols) {
      throw InvalidInput(context + ": Q at k[" + std::to_string(j) + "] is " +
                         std::to_string(Q[j].rows()) + " x " + std::to_string(Q[j].cols()) +
                         ", expected " + std::to_string(n_modes) + " x " + std::to_string(cols) +
                         " (modes x (modes + controls + gusts))");
    }
    for (int c = 0; c < cols; ++c) {
      for (int r = 0; r < n_modes; ++r) {
        if (!std::isfinite(Q[j](r, c).real()) || !std::isfinite(Q[j](r, c).imag())) {
          throw InvalidInput(context + ": Q(" + std::to_string(r) + "," + std::to_string(c) +
                             ") at k[" + std::to_string(j) + "] is not finite");
        }
      }
    }
  }
}

Eigen::MatrixXcd RogerRfa::evaluate(std::complex<double> p) const {
  Eigen::MatrixXcd Q = A0.cast<std::complex<double>>() + p * A1.cast<std::complex<double>>() +
                       (p * p) * A2.cast<std::complex<double>>();
  for (size_t l = 0; l < B.size(); ++l) {
    Q += (p / (p + lags[l])) * B[l].cast<std::complex<double>>();
  }
  return Q;
}

void RogerRfa::validate(const std::string& context) const {
  const int r = rows(), c = cols();
  if (r <= 0 || r != n_modes || c != n_modes + n_controls + n_gusts) {
    throw InvalidInput(context + ": A0 is " + std::to_string(r) + " x " + std::to_string(c) +
                       ", expected n_modes x (n_modes + n_controls + n_gusts) = " +
                       std::to_string(n_modes) + " x " +
                       std::to_string(n_modes + n_controls + n_gusts));
  }
  auto check = [&](const Eigen::MatrixXd& M, const std::string& name) {
    if (M.rows() != r || M.cols() != c) {
      throw InvalidInput(context + ": " + name + " is " + std::to_string(M.rows()) + " x " +
                         std::to_string(M.cols()) + ", A0 is " + std::to_string(r) + " x " +
                         std::to_string(c));
    }
    if (!M.allFinite()) throw InvalidInput(context + ": " + name + " has a NaN or infinite entry");
  };
  check(A0, "A0");
  check(A1, "A1");
  check(A2, "A2");
  if (B.size() != lags.size()) {
    throw InvalidInput(context + ": " + std::to_string(B.size()) + " lag matrices B^l but " +
                       std::to_string(lags.size()) + " lags");
  }
  for (size_t l = 0; l < B.size(); ++l) check(B[l], "B^" + std::to_string(l + 1));
  check_lags(lags, context);
}

std::vector<double> default_lags(int n_lags, double k_max) {
  std::vector<double> lags;
  for (int l = 1; l <= n_lags; ++l) {
    const double f = static_cast<double>(l) / (n_lags + 1);
    lags.push_back(1.7 * k_max * f * f);
  }
  return lags;
}

RfaFitReport rfa_fit_error(const GafTable& table, const RogerRfa& rfa) {
  table.validate("rfa_fit_error");
  rfa.validate("rfa_fit_error");
  if (rfa.rows() != table.n_modes || rfa.n_controls != table.n_controls ||
      rfa.n_gusts != table.n_gusts) {
    throw InvalidInput("rfa_fit_error: the approximation's columns do not match the table's");
  }
  const int nm = table.n_modes, nc = table.n_controls;
  double max_q[3] = {0, 0, 0}, max_e[3] = {0, 0, 0}, sum_e2[3] = {0, 0, 0}, sum_q2[3] = {0, 0, 0};
  for (size_t j = 0; j < table.k.size(); ++j) {
    const Eigen::MatrixXcd F = rfa.evaluate(std::complex<double>(0.0, table.k[j]));
    for (int c = 0; c < F.cols(); ++c) {
      const int cls = c < nm ? 0 : (c < nm + nc ? 1 : 2);
      for (int r = 0; r < F.rows(); ++r) {
        const double q = std::abs(table.Q[j](r, c));
        const double e = std::abs(F(r, c) - table.Q[j](r, c));
        max_q[cls] = std::max(max_q[cls], q);
        max_e[cls] = std::max(max_e[cls], e);
        sum_e2[cls] += e * e;
        sum_q2[cls] += q * q;
      }
    }
  }
  auto ratio = [](double a, double b) { return b > 0.0 ? a / b : 0.0; };
  RfaFitReport rep;
  rep.modes = ratio(max_e[0], max_q[0]);
  rep.controls = ratio(max_e[1], max_q[1]);
  rep.gusts = ratio(max_e[2], max_q[2]);
  rep.modes_rms = std::sqrt(ratio(sum_e2[0], sum_q2[0]));
  rep.controls_rms = std::sqrt(ratio(sum_e2[1], sum_q2[1]));
  rep.gusts_rms = std::sqrt(ratio(sum_e2[2], sum_q2[2]));
  const double mq = std::max({max_q[0], max_q[1], max_q[2]});
  rep.overall = ratio(std::max({max_e[0], max_e[1], max_e[2]}), mq);
  rep.term_norms = {rfa.A0.norm(), rfa.A1.norm(), rfa.A2.norm()};
  for (const auto& B : rfa.B) rep.term_norms.push_back(B.norm());
  return rep;
}

namespace {
RfaFit fit_fixed(const GafTable& table, const RfaFitOptions& opt);

double worst(const RfaFitReport& r) { return std::max({r.modes, r.controls, r.gusts}); }
}  // namespace

RfaFit fit_roger(const GafTable& table, const RfaFitOptions& opt) {
  RfaFit best = fit_fixed(table, opt);
  best.initial_lags = best.rfa.lags;
  if (!opt.optimize_lags || best.rfa.lags.empty()) return best;
  // Nelder-Mead on u = log(beta), lags kept sorted; a trial whose lags come
  // within 2% of each other is rejected (the fit would be ill-conditioned).
  const int L = static_cast<int>(best.rfa.lags.size());
  const double k_max = table.k.back();
  auto cost = [&](const std::vector<double>& u, RfaFit* out) {
    std::vector<double> lags(L);
    for (int i = 0; i < L; ++i) lags[i] = std::exp(u[i]);
    std::sort(lags.begin(), lags.end());
    for (int i = 1; i < L; ++i) {
      if (lags[i] < 1.02 * lags[i - 1]) return std::numeric_limits<double>::infinity();
    }
    // Lags stay inside the tabulated range (up to 2 k_max): a lag far above
    // it mimics p A1 with a huge B^l whose sum extrapolates badly beyond
    // k_max (a spurious instability at low speed on the Goland wing).
    if (lags.front() < 1e-3 * k_max || lags.back() > 2.0 * k_max) {
      return std::numeric_limits<double>::infinity();
    }
    RfaFitOptions o = opt;
    o.lags = lags;
    try {
      RfaFit f = fit_fixed(table, o);
      const double c = worst(f.report);
      if (out != nullptr) *out = std::move(f);
      return c;
    } catch (const std::exception&) {
      return std::numeric_limits<double>::infinity();
    }
  };
  std::vector<std::vector<double>> simplex(L + 1, std::vector<double>(L));
  for (int i = 0; i < L; ++i) simplex[0][i] = std::log(best.rfa.lags[i]);
  for (int v = 1; v <= L; ++v) {
    simplex[v] = simplex[0];
    simplex[v][v - 1] += 0.5;
  }
  std::vector<double> f(L + 1);
  int evals = 0;
  for (int v = 0; v <= L; ++v, ++evals) f[v] = cost(simplex[v], nullptr);
  while (evals < opt.optimize_evaluations) {
    std::vector<int> idx(L + 1);
    for (int i = 0; i <= L; ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return f[a] < f[b]; });
    const int hi = idx[L], lo = idx[0];
    if (std::isfinite(f[hi]) && f[hi] - f[lo] <= 1e-6 * std::max(1e-12, f[lo])) break;
    std::vector<double> centroid(L, 0.0);
    for (int i = 0; i < L; ++i) {
      for (int v = 0; v < L; ++v) centroid[i] += simplex[idx[v]][i] / L;
    }
    auto along = [&](double t) {
      std::vector<double> p(L);
      for (int i = 0; i < L; ++i) p[i] = centroid[i] + t * (simplex[hi][i] - centroid[i]);
      return p;
    };
    const std::vector<double> xr = along(-1.0);
    const double fr = cost(xr, nullptr);
    ++evals;
    if (fr < f[lo]) {
      const std::vector<double> xe = along(-2.0);
      const double fe = cost(xe, nullptr);
      ++evals;
      if (fe < fr) {
        simplex[hi] = xe;
        f[hi] = fe;
      } else {
        simplex[hi] = xr;
        f[hi] = fr;
      }
    } else if (fr < f[idx[L - 1]]) {
      simplex[hi] = xr;
      f[hi] = fr;
    } else {
      const std::vector<double> xc = along(fr < f[hi] ? -0.5 : 0.5);
      const double fc = cost(xc, nullptr);
      ++evals;
      if (fc < std::min(fr, f[hi])) {
        simplex[hi] = xc;
        f[hi] = fc;
      } else {  // shrink toward the best vertex
        for (int v = 0; v <= L; ++v) {
          if (v == lo) continue;
          for (int i = 0; i < L; ++i) simplex[v][i] = simplex[lo][i] + 0.5 * (simplex[v][i] - simplex[lo][i]);
          f[v] = cost(simplex[v], nullptr);
          ++evals;
        }
      }
    }
  }
  int b = 0;
  for (int v = 1; v <= L; ++v) {
    if (f[v] < f[b]) b = v;
  }
  RfaFit opt_fit;
  if (f[b] < worst(best.report) && std::isfinite(cost(simplex[b], &opt_fit))) {
    opt_fit.initial_lags = best.initial_lags;
    best = std::move(opt_fit);
  }
  best.lag_evaluations = evals;
  return best;
}

namespace {
RfaFit fit_fixed(const GafTable& table, const RfaFitOptions& opt) {
  const std::string ctx = "fit_roger";
  table.validate(ctx);
  const double k_max = table.k.back();
  if (!(k_max > 0.0)) throw InvalidInput(ctx + ": the table needs a reduced frequency > 0");
  std::vector<double> lags = opt.lags.empty() ? default_lags(opt.n_lags, k_max) : opt.lags;
  check_lags(lags, ctx);
  const bool steady = opt.match_steady;
  if (steady && table.k.front() != 0.0) {
    throw InvalidInput(ctx + ": match_steady needs the table to start at k = 0");
  }
  const int L = static_cast<int>(lags.size());
  const int nm = table.n_modes, nc = table.n_controls, ng = table.n_gusts;
  const int cols = nm + nc + ng;

  // Unknown layout per entry: [A0 (unless steady), A1, A2 (if used), B^1..B^L].
  // Two design matrices: with and without the A2 term (gust columns).
  auto build = [&](bool with_a2) {
    const int nu = (steady ? 0 : 1) + 1 + (with_a2 ? 1 : 0) + L;
    std::vector<Eigen::RowVectorXd> rows;
    for (double k : table.k) {
      Eigen::RowVectorXd re = Eigen::RowVectorXd::Zero(nu), im = Eigen::RowVectorXd::Zero(nu);
      int u = 0;
      if (!steady) re(u++) = 1.0;
      im(u++) = k;                        // A1: p A1 -> i k A1
      if (with_a2) re(u++) = -k * k;      // A2: p^2 A2 -> -k^2 A2
      for (int l = 0; l < L; ++l, ++u) {  // p/(p+beta) = (k^2 + i k beta)/(k^2 + beta^2)
        const double d = k * k + lags[l] * lags[l];
        re(u) = k * k / d;
        im(u) = k * lags[l] / d;
      }
      rows.push_back(re);
      if (k > 0.0) rows.push_back(im);
    }
    Eigen::MatrixXd M(static_cast<int>(rows.size()), nu);
    for (size_t i = 0; i < rows.size(); ++i) M.row(static_cast<int>(i)) = rows[i];
    return M;
  };
  auto rhs_for = [&](int r, int c) {
    std::vector<double> v;
    const double q0 = steady ? table.Q[0](r, c).real() : 0.0;
    for (size_t j = 0; j < table.k.size(); ++j) {
      v.push_back(table.Q[j](r, c).real() - q0);
      if (table.k[j] > 0.0) v.push_back(table.Q[j](r, c).imag());
    }
    return Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<int>(v.size())).eval();
  };

  RfaFit out;
  RogerRfa& rfa = out.rfa;
  rfa.lags = lags;
  rfa.n_modes = nm;
  rfa.n_controls = nc;
  rfa.n_gusts = ng;
  rfa.A0 = Eigen::MatrixXd::Zero(nm, cols);
  rfa.A1 = rfa.A0;
  rfa.A2 = rfa.A0;
  rfa.B.assign(L, rfa.A0);

  for (int pass = 0; pass < 2; ++pass) {
    const bool with_a2 = pass == 0;
    std::vector<int> columns;
    for (int c = 0; c < cols; ++c) {
      const bool gust = c >= nm + nc;
      if ((gust && !opt.gust_acceleration_term) != with_a2) columns.push_back(c);
    }
    if (columns.empty()) continue;
    const Eigen::MatrixXd M = build(with_a2);
    if (M.rows() < M.cols()) {
      throw InvalidInput(ctx + ": " + std::to_string(M.rows()) + " real equations for " +
                         std::to_string(M.cols()) + " unknowns per entry: tabulate more " +
                         "reduced frequencies or use fewer lags");
    }
    Eigen::MatrixXd R(M.rows(), nm * static_cast<int>(columns.size()));
    for (size_t ci = 0; ci < columns.size(); ++ci) {
      for (int r = 0; r < nm; ++r) R.col(static_cast<int>(ci) * nm + r) = rhs_for(r, columns[ci]);
    }
    // Column scaling for a well-conditioned QR (the lag columns differ in size).
    Eigen::VectorXd scale = M.colwise().norm().transpose();
    for (int i = 0; i < scale.size(); ++i) scale(i) = scale(i) > 0 ? 1.0 / scale(i) : 1.0;
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(M * scale.asDiagonal());
    if (qr.rank() < M.cols()) {
      throw NumericalError(ctx + ": the least-squares problem is rank deficient (rank " +
                           std::to_string(qr.rank()) + " of " + std::to_string(M.cols()) +
                           "); choose lags that differ more");
    }
    const Eigen::MatrixXd X = scale.asDiagonal() * qr.solve(R);
    for (size_t ci = 0; ci < columns.size(); ++ci) {
      const int c = columns[ci];
      for (int r = 0; r < nm; ++r) {
        const Eigen::VectorXd x = X.col(static_cast<int>(ci) * nm + r);
        int u = 0;
        rfa.A0(r, c) = steady ? table.Q[0](r, c).real() : x(u++);
        rfa.A1(r, c) = x(u++);
        rfa.A2(r, c) = with_a2 ? x(u++) : 0.0;
        for (int l = 0; l < L; ++l) rfa.B[l](r, c) = x(u++);
      }
    }
  }
  out.report = rfa_fit_error(table, rfa);
  return out;
}
}  // namespace

}  // namespace ase
