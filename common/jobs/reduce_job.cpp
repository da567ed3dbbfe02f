// The reduce job, dense and sparse, and its result files (jobs.h).
#include "jobs/jobs.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>

#include "core/errors.h"
#include "io/json.h"
#include "io/mat.h"
#include "jobs/job_support.h"
#include "linalg/lapack.h"
#include "reduction/frequency_response.h"
#include "reduction/frequency_limited.h"
#include "reduction/hinf_norm.h"
#include "sparse/lowrank_balanced_truncation.h"
#include "sparse/lowrank_frequency_limited.h"

namespace ase {

using namespace jobs_detail;

namespace {

// Largest error realization certified (its Hamiltonian has twice as many
// rows; LAPACK DGEEV takes 0.57 s at 1200 rows here, Eigen's EigenSolver
// took 4.3 s).
constexpr Eigen::Index kMaxCertifiedStates = 600;

// ||G - G_r||_inf certified (reduction/hinf_norm.h) on the balanced
// realization of the stable part the job built (r.balanced_stable, of
// balanced_order states) against the reduced stable part, widened on both
// ends by the neglected tail t = 2 sum_{i > balanced_order} sigma_i: G_s and
// its balanced realization G_q differ by at most t (the balanced-truncation
// bound, Enns 1984 / Glover 1984), so by the triangle inequality
// ||G_q - G_r|| - t <= ||G_s - G_r|| <= ||G_q - G_r|| + t.
nlohmann::json certify_error(const BalancedTruncationResult& r, const StateSpace& reduced_stable, double omega_hint) {
  const StateSpace e = error_system(r.balanced_stable, reduced_stable);
  if (e.n() > kMaxCertifiedStates) {
    return {{"certified", false},
            {"reason", "the balanced error realization has " + std::to_string(e.n()) +
                           " states; certification runs up to " + std::to_string(kMaxCertifiedStates)}};
  }
  double tail = 0;
  for (Eigen::Index i = r.balanced_stable.n(); i < r.hsv.size(); ++i) tail += 2 * r.hsv(i);
  CertifiedHinf c;
  try {
    c = certified_hinf_norm(e, 1e-7, {omega_hint});
  } catch (const std::exception& ex) {
    return {{"certified", false}, {"reason", ex.what()}};
  }
  return {{"certified", true},
          {"lower", std::max(0.0, c.lower - tail)},
          {"upper", c.upper + tail},
          {"omega_peak", std::isfinite(c.omega_peak) ? nlohmann::json(c.omega_peak) : nlohmann::json("inf")},
          {"tolerance", c.tolerance},
          {"tail_added", tail},
          {"realization_states", e.n()},
          {"iterations", c.iterations},
          {"method", c.method}};
}

// The tail both reduce paths share: notes and model summary into the
// document, the reduced model (none at order 0) and the HSVs alongside.
// What a Bode plot of the reduction needs, on `omega`: sigma_max of G, G_r
// and G - G_r, and the phase (deg, unwrapped along omega) of the (1,1)
// entries of G and G_r. sigma_max by Eigen::JacobiSVD.
nlohmann::json frequency_samples(const Eigen::VectorXd& omega, const std::vector<Eigen::MatrixXcd>& G,
                                 const std::vector<Eigen::MatrixXcd>& Gr) {
  nlohmann::json w = nlohmann::json::array(), full = w, reduced = w, error = w, ph = w, ph_r = w;
  double unwrap = 0, unwrap_r = 0, last = 0, last_r = 0;
  const auto sigma_max = [](const Eigen::MatrixXcd& M) {
    return M.size() ? Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues()(0) : 0.0;
  };
  const auto phase = [](const std::complex<double>& z, double& prev, double& offset, bool first) {
    double a = std::arg(z) * 180.0 / M_PI;
    if (!first) {
      while (a + offset - prev > 180) offset -= 360;
      while (a + offset - prev < -180) offset += 360;
    }
    prev = a + offset;
    return prev;
  };
  for (size_t k = 0; k < G.size(); ++k) {
    w.push_back(omega(static_cast<Eigen::Index>(k)));
    full.push_back(sigma_max(G[k]));
    reduced.push_back(sigma_max(Gr[k]));
    error.push_back(sigma_max(G[k] - Gr[k]));
    ph.push_back(G[k].size() ? phase(G[k](0, 0), last, unwrap, k == 0) : 0.0);
    ph_r.push_back(Gr[k].size() ? phase(Gr[k](0, 0), last_r, unwrap_r, k == 0) : 0.0);
  }
  return {{"omega", w},
          {"sigma_max_full", full},
          {"sigma_max_reduced", reduced},
          {"sigma_max_error", error},
          {"phase_11_full_deg", ph},
          {"phase_11_reduced_deg", ph_r},
          {"units", "omega in rad per model time unit; sigma_max of G(j omega), G_r and G - G_r"}};
}

ReduceJobResult finish_reduce(nlohmann::json doc, const std::string& notes, nlohmann::json model_summary,
                              int order, const StateSpace& reduced, const Eigen::VectorXd& hsv,
                              const JobControl* ctl) {
  if (!notes.empty()) doc["notes"] = notes;
  doc["model"] = std::move(model_summary);
  if (ctl) ctl->report(1.0, "done");
  ReduceJobResult out;
  out.document = std::move(doc);
  if (order > 0) out.reduced = reduced;
  out.hsv = hsv;
  return out;
}

// A certified norm as the document states it: over the bands, or over all
// frequencies (L-infinity when the reduced model is unstable).
nlohmann::json certified_json(const StateSpace& e, const std::vector<FrequencyBand>& bands, bool stable) {
  if (e.n() > kMaxCertifiedStates) {
    return {{"certified", false},
            {"reason", "the error system has " + std::to_string(e.n()) + " states; certification runs up to " +
                           std::to_string(kMaxCertifiedStates)}};
  }
  try {
    const CertifiedHinf c = certified_band_norm(e, bands, 1e-7);
    return {{"certified", true},
            {"lower", c.lower},
            {"upper", c.upper},
            {"omega_peak", std::isfinite(c.omega_peak) ? nlohmann::json(c.omega_peak) : nlohmann::json("inf")},
            {"tolerance", c.tolerance},
            {"norm", stable ? "H-infinity" : "L-infinity (the reduced model is unstable)"},
            {"iterations", c.iterations}};
  } catch (const std::exception& ex) {
    return {{"certified", false}, {"reason", ex.what()}};
  }
}

// The frequency-limited reduction of a band job (ReduceJob::bands) beside
// ordinary balanced truncation at the same order (bt, the job's): the
// in-band and all-frequency certified errors of both, on G - G_r formed
// from the full model (n + r states); ordinary truncation's all-frequency
// error is the job's own certificate (`bt_certificate`, its hinf_error).
struct BandOutcome {
  FrequencyLimitedResult fl;
  nlohmann::json doc;
};
BandOutcome frequency_limited_part(const StateSpace& sys, const ReduceJob& job, const BalancedTruncationOptions& options,
                                   const BalancedTruncationResult& bt, const nlohmann::json& bt_certificate,
                                   const JobControl* ctl) {
  BandOutcome out;
  {
    TimedStage t(ctl, "frequency-limited balanced truncation");
    BalancedTruncationOptions o = options;
    o.order = bt.order;
    out.fl = frequency_limited_truncation(sys, job.bands, o, nullptr);
  }
  TimedStage t(ctl, "in-band and all-frequency error certificates");
  const FrequencyBand all{0, std::numeric_limits<double>::infinity()};
  const StateSpace e_fl = error_system(sys, out.fl.reduced), e_bt = error_system(sys, bt.reduced);
  nlohmann::json bands = nlohmann::json::array();
  for (const FrequencyBand& b : job.bands) {
    bands.push_back({b.low, std::isfinite(b.high) ? nlohmann::json(b.high) : nlohmann::json("inf")});
  }
  out.doc = {
      {"method", "frequency-limited balanced truncation (Gawronski and Juang 1990), square root"},
      {"bands", bands},
      {"order", out.fl.order},
      {"sigma", vec(out.fl.sigma)},
      {"reduced_stable", out.fl.reduced_stable},
      {"reduced_max_real", out.fl.reduced_max_real},
      {"rel_residual_c", out.fl.rel_residual_c},
      {"rel_residual_o", out.fl.rel_residual_o},
      {"in_band",
       {{"frequency_limited", certified_json(e_fl, job.bands, out.fl.reduced_stable)},
        {"balanced", certified_json(e_bt, job.bands, true)}}},
      {"all_frequencies",
       {{"frequency_limited", certified_json(e_fl, {all}, out.fl.reduced_stable)},
        {"balanced", bt_certificate}}},
      {"error_bound_note",
       "frequency-limited balanced truncation has no a-priori error bound and need not keep stability: the "
       "certified in-band error is the figure to sign off; error_bound (2 sum of the tail HSVs) bounds ordinary "
       "balanced truncation's error at this order, not this model's"}};
  if (!out.fl.notes.empty()) out.doc["notes"] = out.fl.notes;
  return out;
}

std::string fmt_short(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}

// The largest sigma_max(G - G_r) over the grid's frequencies inside `bands`
// (all of them when bands is empty), and where.
struct GridPeak {
  double value = 0, omega = 0;
  int evaluations = 0;
};
GridPeak grid_peak(const Eigen::VectorXd& w, const std::vector<Eigen::MatrixXcd>& G,
                   const std::vector<Eigen::MatrixXcd>& Gr, const std::vector<FrequencyBand>& bands) {
  GridPeak p;
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    bool inside = bands.empty();
    for (const FrequencyBand& b : bands) inside = inside || (w(k) >= b.low && w(k) <= b.high);
    if (!inside) continue;
    ++p.evaluations;
    const double e = Eigen::JacobiSVD<Eigen::MatrixXcd>(G[k] - Gr[k]).singularValues()(0);
    if (e > p.value) {
      p.value = e;
      p.omega = w(k);
    }
  }
  return p;
}

// 60 frequencies in each band: log-spaced from its low edge (from lo / 100
// for a band from 0) to its high edge (to hi * 100 for one up to infinity).
std::vector<double> in_band_grid(const std::vector<FrequencyBand>& bands, double lo, double hi) {
  std::vector<double> out;
  for (const FrequencyBand& b : bands) {
    const double a = b.low > 0 ? b.low : std::min(lo / 100, b.high / 1e4);
    const double c = std::isfinite(b.high) ? b.high : std::max(hi * 100, a * 1e4);
    for (int k = 0; k < 60; ++k) out.push_back(a * std::pow(c / a, k / 59.0));
  }
  return out;
}

// The low-rank band job's frequency_limited section: as the dense one's, with
// grid estimates (labelled so) in place of certificates.
nlohmann::json lowrank_band_document(const LowRankFrequencyLimitedResult& fl, const std::vector<FrequencyBand>& bands,
                                     const GridPeak& fl_in, const GridPeak& bt_in, const GridPeak& fl_all,
                                     const GridPeak& bt_all) {
  auto estimate = [](const GridPeak& p) {
    return nlohmann::json{{"certified", false},
                          {"estimate", p.value},
                          {"omega_peak", p.omega},
                          {"evaluations", p.evaluations},
                          {"reason", "the low-rank path estimates (a lower bound: G solved sparsely at the peaks of the "
                                     "reference model's errors)"}};
  };
  nlohmann::json band_list = nlohmann::json::array();
  for (const FrequencyBand& b : bands) {
    band_list.push_back({b.low, std::isfinite(b.high) ? nlohmann::json(b.high) : nlohmann::json("inf")});
  }
  const BandGramianFactors& f = fl.factors;
  nlohmann::json doc = {
      {"method", "frequency-limited balanced truncation (Gawronski and Juang 1990), low-rank band Gramians by "
                 "adaptive Gauss-Kronrod (7, 15) quadrature of the band integrals, square root"},
      {"bands", band_list},
      {"order", fl.order},
      {"sigma", vec(fl.sigma)},
      {"reduced_stable", fl.reduced_stable},
      {"reduced_max_real", fl.reduced_max_real},
      {"projected_E_deviation", fl.projected_E_deviation},
      {"quadrature",
       {{"nodes", f.nodes},
        {"intervals", f.intervals},
        {"bisections", f.bisections},
        {"pole_hints_used", f.hints_used},
        {"estimated_error_c", f.error_c},
        {"estimated_error_o", f.error_o},
        {"rank_c", static_cast<int>(f.Zc.cols())},
        {"rank_o", static_cast<int>(f.Zo.cols())}}},
      {"in_band", {{"frequency_limited", estimate(fl_in)}, {"balanced", estimate(bt_in)}}},
      {"all_frequencies", {{"frequency_limited", estimate(fl_all)}, {"balanced", estimate(bt_all)}}},
      {"error_bound_note",
       "frequency-limited balanced truncation has no a-priori error bound and need not keep stability: the in-band "
       "error is the figure to sign off (here a grid estimate, a lower bound); error_bound (2 sum of the tail HSVs) "
       "bounds ordinary balanced truncation's error at this order, not this model's"}};
  if (!fl.notes.empty()) doc["notes"] = fl.notes;
  return doc;
}

}  // namespace

ReduceJobResult run_reduce_job(const StateSpace& sys, const ReduceJob& job, ThreadPool* pool,
                               const JobControl* ctl) {
  sys.validate("reduce");
  if (job.options.order && *job.options.order < 1) {
    throw InvalidInput("reduce: ReduceJob::order must be >= 1, got " + std::to_string(*job.options.order) +
                       " (a reduced model has at least one state)");
  }
  BalancedTruncationOptions options = job.options;
  if (!job.bands.empty()) {
    validate_bands(job.bands, "reduce --band");
    if (!options.order) {
      throw InvalidInput("reduce --band: give --order (the frequency-limited and the ordinary reductions are "
                         "compared at one order; the method has no error bound to choose it by)");
    }
  }
  nlohmann::json doc;
  doc["job"] = "reduce";
  if (job.auto_alpha) {
    AlphaSweepOptions so = job.auto_sweep;
    so.stability_boundary = options.stability_boundary;
    so.marginal_tol = options.marginal_tol;
    so.lyapunov = options.lyapunov;
    so.sensitivity = false;
    const JobControl sub = sub_range(ctl, 0.0, 0.5);
    TimedStage t(ctl, "alpha sweep (auto alpha)");
    const AlphaSweepResult sr = alpha_sweep(sys, so, pool, ctl ? &sub : nullptr);
    options.alpha = sr.recommended_alpha;
    doc["alpha_selection"] = {{"mode", "auto"},
                              {"criterion", sr.criterion},
                              {"points", static_cast<int>(sr.points.size())}};
  }
  const double base = job.auto_alpha ? 0.5 : 0.0;
  const JobControl bt_ctl = sub_range(ctl, base, base + (1 - base) * 0.9);
  const BalancedTruncationResult r = balanced_truncation(sys, options, ctl ? &bt_ctl : nullptr);
  if (ctl) ctl->report(job.auto_alpha ? 0.95 : 0.9, "frequency response");

  doc["method"] = to_string(r.method);
  doc["alpha"] = r.alpha;
  doc["beta"] = r.beta;
  doc["hsv"] = vec(r.hsv);
  doc["order"] = r.order;
  doc["stable_kept"] = r.stable_kept;
  doc["stable_states"] = r.stable_states;
  doc["unstable_states"] = r.unstable_states;
  doc["minimal_order"] = r.minimal_order;
  doc["error_bound"] = r.error_bound;
  doc["balanced_order"] = r.balanced_order;  // the error realization's order
  // ||G - G_r||_inf = ||G_s - G_r,s||_inf, estimated on a grid (lower bound).
  nlohmann::json hinf;
  // One frequency grid (its eigenvalues cost O(n^3)) for the H-infinity
  // estimate and the plot samples.
  Eigen::VectorXd grid;
  // Frequencies the plot samples must hold: the error's local maxima on the
  // grid and its peaks (estimated and certified).
  std::vector<double> peaks;
  if (r.stable_states > 0) {
    grid = default_frequency_grid(r.stable_part, job.frequency_points);
    StateSpace rs = r.reduced_stable_part;
    if (rs.A.rows() == 0) {  // static gain: no states left
      rs.A = Eigen::MatrixXd::Zero(1, 1);
      rs.A(0, 0) = -1;
      rs.B = Eigen::MatrixXd::Zero(1, sys.m());
      rs.C = Eigen::MatrixXd::Zero(sys.p(), 1);
    }
    // Truncation methods share G_r with the square-root truncation of the
    // balanced realization: use the cancellation-free error formula there.
    const bool truncation = r.method != BalanceMethod::kSpa && r.minimal_order > 0;
    TimedStage t(ctl, "H-infinity error estimate");
    const HinfEstimate e =
        truncation ? estimate_truncation_error(r.balanced_stable, r.stable_kept, grid)
                   : estimate_hinf_error(r.stable_part, rs, grid);
    doc["hinf_error_estimate"] = e.value;
    doc["hinf_error_method"] = truncation ? "balanced error system (no cancellation)"
                                          : "difference of the two responses";
    doc["hinf_error_omega"] = std::isfinite(e.omega_peak) ? nlohmann::json(e.omega_peak)
                                                          : nlohmann::json("inf");
    doc["hinf_error_evaluations"] = e.evaluations;
    TimedStage tc(ctl, "H-infinity error certificate");
    doc["hinf_error"] = certify_error(r, rs, e.omega_peak);
    peaks = e.local_maxima;
    peaks.push_back(e.omega_peak);
    if (doc["hinf_error"].value("certified", false) && doc["hinf_error"]["omega_peak"].is_number()) {
      peaks.push_back(doc["hinf_error"]["omega_peak"].get<double>());
    }
  } else {
    doc["hinf_error_estimate"] = 0.0;
  }
  // A band job returns the frequency-limited model (doc["frequency_limited"]).
  std::optional<BandOutcome> band;
  if (!job.bands.empty() && r.order > 0) {
    band = frequency_limited_part(sys, job, options, r, doc["hinf_error"], ctl);
    doc["frequency_limited"] = band->doc;
    doc["reduced_by"] = "frequency_limited";
  }
  const StateSpace& returned = band ? band->fl.reduced : r.reduced;
  if (r.order > 0) {
    doc["reduced"] = state_space_to_json(returned);
    // Samples for a Bode plot of G, G_r and G - G_r (ase-client plot), on
    // the grid of the stable part (poles two decades inside it).
    try {
      TimedStage t(ctl, "frequency samples (plot)");
      if (grid.size() == 0) grid = default_frequency_grid(sys, job.frequency_points);
      // A stable model's G is its stable part, already in Schur form: its
      // evaluator skips the O(n^3) Hessenberg reduction of A.
      const StateSpace& full = r.unstable_states == 0 && r.stable_states == sys.n() ? r.stable_part : sys;
      // Every k-th frequency of the estimate's grid, about plot_frequency_points
      // (fewer above 300 states: each costs an O(n^2) complex Hessenberg solve
      // of the full model, measured 16 ms at n = 1000).
      const int points = sys.n() <= 300 ? job.plot_frequency_points
                                        : std::max(24, static_cast<int>(job.plot_frequency_points * 300.0 / sys.n()));
      // The thinning keeps every local maximum of the error the grid saw and
      // the certified peak, so that the |G - G_r| curve reaches
      // hinf_error.lower (issue 30: CDplayer's curve of every third point
      // peaked at 3.01 under an error of 6.37).
      const Eigen::Index step = std::max<Eigen::Index>(1, grid.size() / std::max(1, points));
      std::vector<double> ws;
      for (Eigen::Index i = 0; i < grid.size(); i += step) ws.push_back(grid(i));
      for (double p : peaks)
        if (std::isfinite(p) && p > 0) ws.push_back(p);
      std::sort(ws.begin(), ws.end());
      ws.erase(std::unique(ws.begin(), ws.end()), ws.end());
      const Eigen::VectorXd w = Eigen::Map<const Eigen::VectorXd>(ws.data(), static_cast<Eigen::Index>(ws.size()));
      doc["frequency_response"] =
          frequency_samples(w, frequency_response(full, w).G, frequency_response(returned, w).G);
    } catch (const NumericalError& e) {
      doc["frequency_response_note"] = std::string("no frequency samples: ") + e.what();
    }
  } else {
    doc["reduced"] = nullptr;
  }
  doc["diagnostics"] = {{"cond_A_tilde", r.diagnostics.cond_A_tilde},
                        {"eps_c", r.diagnostics.eps_c},
                        {"eps_o", r.diagnostics.eps_o},
                        {"rel_residual_c", r.diagnostics.rel_residual_c},
                        {"rel_residual_o", r.diagnostics.rel_residual_o},
                        {"sylvester_residual", r.diagnostics.sylvester_residual},
                        {"residual_probes", r.diagnostics.residual_probes},
                        {"time_scaling", r.diagnostics.time_scaling_note},
                        {"lyapunov", to_string(options.lyapunov)}};
  return finish_reduce(std::move(doc), r.notes, state_space_json_summary(sys), r.order, returned, r.hsv, ctl);
}

std::string to_string(ReducePath p) {
  switch (p) {
    case ReducePath::kAuto: return "auto";
    case ReducePath::kDense: return "dense";
    case ReducePath::kLowRank: return "lowrank";
  }
  return "auto";
}

ReducePath parse_reduce_path(const std::string& text) {
  if (text == "auto" || text.empty()) return ReducePath::kAuto;
  if (text == "dense") return ReducePath::kDense;
  if (text == "lowrank" || text == "low-rank") return ReducePath::kLowRank;
  throw InvalidInput("reduce path '" + text + "' is not one of auto, dense, lowrank");
}


ReduceJobResult run_reduce_job(const SparseDescriptorModel& model, const ReduceJob& job, const JobControl* ctl,
                               int max_dense_states) {
  model.validate("reduce");
  const bool lowrank = take_lowrank(model, job.path, job.lowrank_threshold, max_dense_states);
  if (lowrank && !job.bands.empty()) {
    validate_bands(job.bands, "reduce --band");
    if (!job.options.order) {
      throw InvalidInput("reduce --band: give --order (the frequency-limited and the ordinary reductions are "
                         "compared at one order; the method has no error bound to choose it by)");
    }
  }
  if (!lowrank) {
    ReduceJobResult out = run_reduce_job(densified(model), job, nullptr, ctl);
    out.document["path"] = "dense";
    out.document["model"] = sparse_model_json(model);
    return out;
  }
  if (job.auto_alpha) {
    throw InvalidInput("reduce: auto alpha (an alpha sweep of cond(A~)) needs the dense path; give BalancedTruncationOptions::alpha "
                       "for the low-rank path");
  }
  if (job.options.method != BalanceMethod::kSqrt) {
    throw InvalidInput("reduce: the low-rank path implements the square-root method only (got " +
                       to_string(job.options.method) + ")");
  }
  LowRankBalancedTruncationOptions o;
  o.alpha = job.options.alpha;
  o.order = job.options.order;
  o.hsv_tol = job.options.hsv_tol;
  o.error_bound = job.options.error_bound;
  o.adi = job.adi;
  const JobControl sub = sub_range(ctl, 0.0, 0.9);
  const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(model, o, ctl ? &sub : nullptr);
  if (ctl) ctl->report(0.9, "frequency response (sparse solves)");
  nlohmann::json doc;
  doc["job"] = "reduce";
  doc["path"] = "lowrank";
  doc["method"] = "sqrt";
  doc["alpha"] = r.alpha;
  doc["beta"] = r.beta;
  doc["hsv"] = vec(r.hsv);
  doc["order"] = r.order;
  doc["stable_kept"] = r.order;
  doc["stable_states"] = model.n();
  doc["unstable_states"] = 0;
  doc["minimal_order"] = static_cast<int>(r.hsv.size());
  doc["error_bound"] = r.error_bound;
  doc["error_bound_note"] = "2 sum of the computed HSVs beyond the order (the factors' rank " +
                            std::to_string(r.hsv.size()) + "); the neglected part is of the order of the ADI tolerance";
  // The grid on which the reference model's error peaks are found (below).
  const int points = model.n() > 20000 ? std::min(job.frequency_points, 60) : std::min(job.frequency_points, 200);
  double lo = 1e300, hi = 0;
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(r.reduced.A, false).eigenvalues();
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    lo = std::min(lo, std::abs(ev(i)));
    hi = std::max(hi, std::abs(ev(i)));
  }
  if (!(lo > 0) || !std::isfinite(hi)) lo = hi = 1.0;
  std::vector<double> ws;
  for (int k = 0; k < points; ++k) {
    ws.push_back(std::pow(10.0, std::log10(lo) - 2 + (std::log10(hi) - std::log10(lo) + 4) * k / std::max(1, points - 1)));
  }
  // Where a lightly damped peak may lie between the grid's points (issue 30:
  // a grid misses a zeta = 1e-4 peak): the resonant frequency
  // |l| sqrt(max(1/4, 1 - 2 zeta^2)) of every pole with zeta < 0.3 of the
  // reduced model and of the ADI shifts (Ritz values of A: the full model's
  // poles as the projection shifts see them). Still an estimate, a lower bound.
  int resonances = 0;
  auto add_resonance = [&](std::complex<double> l) {
    const double mod = std::abs(l), zeta = mod > 0 ? -l.real() / mod : 1.0;
    if (!(mod > 0) || !(zeta < 0.3) || l.imag() <= 0) return;
    ws.push_back(mod * std::sqrt(std::max(0.25, 1 - 2 * zeta * zeta)));
    ++resonances;
  };
  for (Eigen::Index i = 0; i < ev.size(); ++i) add_resonance(ev(i));
  for (const auto& shifts : {r.adi_c.shifts_used, r.adi_o.shifts_used}) {
    for (const std::complex<double>& l : shifts) add_resonance(l * r.alpha);  // shifts are in tau = alpha t
  }
  // A band job: the frequency-limited reduction at the same order, its poles'
  // and the in-band frequencies added to the grid (in_band_grid).
  std::optional<LowRankFrequencyLimitedResult> fl;
  if (!job.bands.empty()) {
    if (ctl) ctl->report(0.9, "frequency-limited balanced truncation (low rank)");
    BandQuadratureOptions q;
    for (Eigen::Index i = 0; i < ev.size(); ++i) q.pole_hints.push_back(ev(i));
    for (const auto& shifts : {r.adi_c.shifts_used, r.adi_o.shifts_used}) {
      for (const std::complex<double>& l : shifts) q.pole_hints.push_back(l * r.alpha);
    }
    LowRankBalancedTruncationOptions fo = o;
    fo.order = r.order;
    const JobControl fl_ctl = sub_range(ctl, 0.9, 0.95);
    fl = lowrank_frequency_limited_truncation(model, job.bands, fo, q, ctl ? &fl_ctl : nullptr);
    const Eigen::VectorXcd fev = lapack::eigenvalues(fl->reduced.A);
    for (Eigen::Index i = 0; i < fev.size(); ++i) add_resonance(fev(i));
    for (double x : in_band_grid(job.bands, lo, hi)) ws.push_back(x);
  }
  std::sort(ws.begin(), ws.end());
  ws.erase(std::unique(ws.begin(), ws.end()), ws.end());
  const Eigen::VectorXd w = Eigen::Map<const Eigen::VectorXd>(ws.data(), static_cast<Eigen::Index>(ws.size()));
  TimedStage hinf_stage(ctl, "H-infinity error estimate (reference model and sparse solves, all)");
  // ||G - G_r||_inf (issue 32: the estimate was 2.7 s of rail_5177's 3.2 s
  // job, one sparse complex LU at each of 200+ frequencies). The reference
  // G_K is the square-root truncation at every computed HSV (K of them,
  // beyond which the factors hold nothing): the best model of G the job has,
  // dense and small. The peaks of G_K - G_r (and G_K - G_fl), refined on the
  // grid w and certified by the level set where the realization is small
  // enough, choose the few frequencies where G itself is solved; the
  // estimate is the largest sigma_max(G - G_r) there (a lower bound, G's
  // own values), and G_K's distance from G at them is reported.
  std::optional<TimedStage> stage;
  stage.emplace(ctl, "estimate: reference model G_K");
  const SparseTimeScaledModel ts = time_scale(model, r.alpha);
  OrderRule every;
  every.order = static_cast<int>(r.hsv.size());
  const StateSpace GK = lowrank_square_root(model, ts, r.adi_c.Z, r.adi_o.Z, every, "reduce (reference model)").reduced;
  stage.emplace(ctl, "estimate: peaks of G_K - G_r (dense)");
  const FrequencyResponse GKw = frequency_response(GK, w);
  std::vector<double> checks{0.0};
  // The refined peak, the 8 largest local maxima on w, and (within `bands`)
  // the largest sample in each band, of G_K - M.
  auto add_peaks = [&](const StateSpace& M) {
    const HinfEstimate e = estimate_hinf_error(GK, M, w);
    if (std::isfinite(e.omega_peak)) checks.push_back(e.omega_peak);
    const std::vector<Eigen::MatrixXcd> Mw = frequency_response(M, w).G;
    std::vector<std::pair<double, double>> maxima;  // (value, omega)
    for (double x : e.local_maxima) {
      const Eigen::Index k = std::lower_bound(w.data(), w.data() + w.size(), x) - w.data();
      if (k < w.size() && w(k) == x) {
        maxima.emplace_back(Eigen::JacobiSVD<Eigen::MatrixXcd>(GKw.G[k] - Mw[k]).singularValues()(0), x);
      }
    }
    std::sort(maxima.rbegin(), maxima.rend());
    for (size_t i = 0; i < maxima.size() && i < 8; ++i) checks.push_back(maxima[i].second);
    for (const FrequencyBand& b : job.bands) {
      const GridPeak in = grid_peak(w, GKw.G, Mw, {b});
      if (in.evaluations > 0) checks.push_back(in.omega);
    }
    return e;
  };
  const HinfEstimate ref_bt = add_peaks(r.reduced);
  if (fl) add_peaks(fl->reduced);
  // Certified on the reference (its realization: K + r states).
  stage.emplace(ctl, "estimate: certified ||G_K - G_r||");
  nlohmann::json ref_cert;
  const FrequencyBand all_omega{0, std::numeric_limits<double>::infinity()};
  const StateSpace e_ref = error_system(GK, r.reduced);
  ref_cert = certified_json(e_ref, {all_omega}, true);
  if (ref_cert.value("certified", false) && ref_cert["omega_peak"].is_number()) {
    checks.push_back(ref_cert["omega_peak"].get<double>());
  }
  if (fl && fl->reduced_stable) {
    for (const std::vector<FrequencyBand>& bs : {job.bands, std::vector<FrequencyBand>{all_omega}}) {
      const nlohmann::json c = certified_json(error_system(GK, fl->reduced), bs, true);
      if (c.value("certified", false) && c["omega_peak"].is_number()) checks.push_back(c["omega_peak"].get<double>());
    }
  }
  // And 4 frequencies spread over the grid, where G_K is checked against G.
  for (int k = 0; k < 4 && w.size() > 0; ++k) checks.push_back(w((w.size() - 1) * (2 * k + 1) / 8));
  std::sort(checks.begin(), checks.end());
  checks.erase(std::unique(checks.begin(), checks.end()), checks.end());
  const Eigen::VectorXd wc = Eigen::Map<const Eigen::VectorXd>(checks.data(), static_cast<Eigen::Index>(checks.size()));
  stage.emplace(ctl, "estimate: sparse solves of G");
  const std::vector<Eigen::MatrixXcd> G = sparse_frequency_response(model, wc);
  const std::vector<Eigen::MatrixXcd> Gr = frequency_response(r.reduced, wc).G;
  const std::vector<Eigen::MatrixXcd> GKc = frequency_response(GK, wc).G;
  double apart = 0, scale = 0;
  for (size_t k = 0; k < G.size(); ++k) {
    apart = std::max(apart, Eigen::JacobiSVD<Eigen::MatrixXcd>(G[k] - GKc[k]).singularValues()(0));
    scale = std::max(scale, Eigen::JacobiSVD<Eigen::MatrixXcd>(G[k]).singularValues()(0));
  }
  const GridPeak all = grid_peak(wc, G, Gr, {});
  const double err = all.value, w_peak = all.omega;
  if (fl) {
    const std::vector<Eigen::MatrixXcd> Gf = frequency_response(fl->reduced, wc).G;
    doc["frequency_limited"] = lowrank_band_document(*fl, job.bands, grid_peak(wc, G, Gf, job.bands),
                                                     grid_peak(wc, G, Gr, job.bands), grid_peak(wc, G, Gf, {}), all);
    doc["reduced_by"] = "frequency_limited";
  }
  // The figure's samples: G_K on the whole grid (labelled), the model returned.
  stage.emplace(ctl, "frequency samples (plot)");
  doc["frequency_response"] = frequency_samples(w, GKw.G, frequency_response(fl ? fl->reduced : r.reduced, w).G);
  doc["frequency_response"]["full_model"] =
      "the full model's rank-" + std::to_string(GK.n()) + " balanced realization (every computed HSV), within " +
      fmt_short(apart) + " of the full model at the " + std::to_string(wc.size()) + " frequencies solved sparsely";
  doc["frequency_response"]["full_model_states"] = GK.n();
  stage.reset();
  doc["hinf_error_estimate"] = err;
  doc["hinf_error_method"] =
      "estimate (a lower bound, not certified): sigma_max(G - G_r) by sparse solves at " + std::to_string(wc.size()) +
      " frequencies, the peaks of G_K - G_r (G_K the rank-" + std::to_string(GK.n()) +
      " balanced realization of the computed factors) on " + std::to_string(w.size()) +
      " frequencies (log-spaced around the reduced model's poles and " + std::to_string(resonances) +
      " resonant frequencies of lightly damped poles, the reduced model's and the ADI shifts), refined, and certified";
  doc["hinf_error_omega"] = w_peak;
  doc["hinf_error_evaluations"] = static_cast<int>(wc.size());
  doc["hinf_error"] = {{"certified", false},
                       {"reason", "the low-rank path estimates (a lower bound)"}};
  doc["hinf_error_reference"] = {{"states", GK.n()},
                                 {"estimate", ref_bt.value},
                                 {"certified", ref_cert},
                                 {"sparse_frequencies", static_cast<int>(wc.size())},
                                 {"max_difference_from_full", apart},
                                 {"relative_difference_from_full", scale > 0 ? apart / scale : 0.0},
                                 {"note", "||G_K - G_r||inf; G_K and G differ by the HSVs the factors do not hold "
                                          "(of the order of the ADI tolerance) and by max_difference_from_full at "
                                          "the frequencies checked"}};
  const StateSpace& returned = fl ? fl->reduced : r.reduced;
  doc["reduced"] = r.order > 0 ? state_space_to_json(returned) : nlohmann::json(nullptr);
  doc["diagnostics"] = {{"adi", {{"controllability", adi_json(r.adi_c)}, {"observability", adi_json(r.adi_o)}}},
                        {"shift_strategy", to_string(job.adi.shift_strategy)},
                        {"adi_tol", job.adi.tol},
                        {"projected_E_deviation", r.projected_E_deviation},
                        {"time_scaling", model.state_kinds.empty()
                                             ? "no state kinds: plain scaling A/alpha (R = I)"
                                             : "R from the state kinds ([H] eq 35), kept sparse"}};
  return finish_reduce(std::move(doc), r.notes, sparse_model_json(model), r.order, returned, r.hsv, ctl);
}


void write_reduce_result(const std::string& path, const nlohmann::json& result) {
  const auto ends_with = [&](const char* ext) {
    const std::string e(ext);
    return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
  };
  if (result.value("reduced", nlohmann::json()).is_null()) {
    throw InvalidInput("write_reduce_result: the reduced model has no states; nothing to write");
  }
  const StateSpace red = state_space_from_json(result["reduced"], "write_reduce_result");
  if (ends_with(".json")) {
    nlohmann::json doc = model_to_json(red);
    nlohmann::json info = result;
    info.erase("reduced");
    doc["metadata"]["reduction"] = info;
    std::ofstream f(path);
    if (!f) throw InvalidInput("write_reduce_result: cannot write " + path);
    f << doc.dump(2) << "\n";
  } else if (ends_with(".mat")) {
    Eigen::MatrixXd order(1, 1), bound(1, 1), alpha(1, 1);
    order(0, 0) = result["order"].get<double>();
    bound(0, 0) = result["error_bound"].get<double>();
    alpha(0, 0) = result["alpha"].get<double>();
    const Eigen::VectorXd hsv = vec_from(result["hsv"]);
    write_mat_variables(path, {{"A", red.A}, {"B", red.B}, {"C", red.C}, {"D", red.D},
                               {"hsv", hsv}, {"order", order}, {"error_bound", bound},
                               {"alpha", alpha}});
  } else {
    throw InvalidInput("write_reduce_result: " + path + ": unknown extension (use .json or .mat)");
  }
}


}  // namespace ase
