#include "reduction/alpha_sweep.h"

#include <atomic>
#include <cmath>
#include <sstream>

#include "core/job_control.h"
#include "core/errors.h"
#include "linalg/stable_split.h"
#include "reduction/time_scaling.h"

namespace ase {

std::vector<double> sweep_alphas(const AlphaSweepOptions& o) {
  std::vector<double> a = o.alphas;
  if (a.empty()) {
    if (o.points < 1) throw InvalidInput("alpha_sweep: options.points must be >= 1");
    if (!(o.alpha_min > 0) || !(o.alpha_max > 0) || !std::isfinite(o.alpha_min) ||
        !std::isfinite(o.alpha_max) || o.alpha_min > o.alpha_max) {
      std::ostringstream os;
      os << "alpha_sweep: need 0 < alpha_min <= alpha_max, got [" << o.alpha_min << ", "
         << o.alpha_max << "]";
      throw InvalidInput(os.str());
    }
    const double l0 = std::log10(o.alpha_min), l1 = std::log10(o.alpha_max);
    for (int i = 0; i < o.points; ++i) {
      const double t = o.points == 1 ? 0.0 : static_cast<double>(i) / (o.points - 1);
      a.push_back(std::pow(10.0, l0 + t * (l1 - l0)));
    }
  }
  for (double x : a) {
    if (!(x > 0) || !std::isfinite(x)) {
      std::ostringstream os;
      os << "alpha_sweep: every alpha must be positive and finite, got " << x;
      throw InvalidInput(os.str());
    }
  }
  return a;
}

namespace {

AlphaPoint sweep_point(const StateSpace& sys, const std::vector<StateSpace>& outputs, double alpha,
                       const AlphaSweepOptions& o, int* ns_out, int* nu_out) {
  AlphaPoint pt;
  pt.alpha = alpha;
  const TimeScaledSystem ts = time_scale(sys, alpha);
  pt.cond_A_tilde = cond2(ts.sys.A);
  // Stack the recast C~ of every output kind so one split serves them all.
  std::vector<double> betas;
  Eigen::MatrixXd C_all(0, sys.n());
  for (const StateSpace& sk : outputs) {
    const TimeScaledSystem tk = time_scale(sk, alpha);
    betas.push_back(tk.beta);
    Eigen::MatrixXd next(C_all.rows() + tk.sys.C.rows(), sys.n());
    next << C_all, tk.sys.C;
    C_all = std::move(next);
  }
  const StableSplit sp =
      stable_split(ts.sys.A, ts.sys.B, C_all, o.stability_boundary / alpha, o.marginal_tol);
  *ns_out = sp.n_stable;
  *nu_out = sp.n_unstable;
  if (sp.n_stable == 0) {
    pt.error = "no stable part: every eigenvalue is unstable or marginal";
    return pt;
  }
  const bool whole = sp.n_unstable == 0;
  const GramianFactor gc =
      controllability_gramian(sp.schur_s, sp.T_s, sp.B_s, o.lyapunov, /*residual=*/!whole);
  // eps of [H] eqs 76-77 in the recast coordinates when the model is stable
  // (the split is then only an orthogonal change of basis); in the Schur
  // coordinates of the stable part otherwise.
  const LyapunovResidual rc =
      whole ? residual_in_original_coordinates(ts.sys.A, sp.V_s, gc.L, ts.sys.B,
                                               LyapunovForm::kControllability)
            : gc.residual;
  pt.eps_c = rc.eps;
  pt.residual_probes = rc.probes;
  pt.rel_residual_c = rc.relative;
  Eigen::Index row = 0;
  for (size_t k = 0; k < outputs.size(); ++k) {
    const Eigen::Index p = outputs[k].p();
    const GramianFactor go =
        observability_gramian(sp.schur_s, sp.T_s, sp.C_s.middleRows(row, p), o.lyapunov,
                              /*residual=*/!whole);
    const LyapunovResidual ro =
        whole ? residual_in_original_coordinates(ts.sys.A, sp.V_s, go.L,
                                                 C_all.middleRows(row, p),
                                                 LyapunovForm::kObservability)
              : go.residual;
    row += p;
    OutputPoint op;
    op.kind = outputs[k].output_kind;
    op.eps_o = ro.eps;
    op.rel_residual_o = ro.relative;
    op.hsv = betas[k] * lapack::singular_values(go.L.transpose() * gc.L);  // [H] eq 62
    pt.outputs.push_back(std::move(op));
  }
  if (o.sensitivity) {
    if (sp.n_unstable > 0) {
      pt.error = "sensitivity bound skipped: it needs a stable A~";
    } else {
      // [H] eqs 85-86: dA~ = (1/alpha) R^-1 dA R, dB~ = (1/alpha) R^-1 dB.
      const Perturbation d = table1_perturbation(sys, o.perturbation);
      const Eigen::VectorXd& r = ts.r;
      const Eigen::MatrixXd dA_t =
          r.cwiseInverse().asDiagonal() * d.dA * r.asDiagonal() / alpha;
      const Eigen::MatrixXd dB_t = r.cwiseInverse().asDiagonal() * d.dB / alpha;
      try {
        pt.sensitivity = lyapunov_sensitivity(ts.sys.A, ts.sys.B, dA_t, dB_t);
      } catch (const std::exception& e) {
        pt.error = std::string("sensitivity bound skipped: ") + e.what();
      }
    }
  }
  return pt;
}

}  // namespace

AlphaSweepResult alpha_sweep(const StateSpace& sys, const AlphaSweepOptions& o, ThreadPool* pool,
                             const JobControl* ctl) {
  sys.validate("alpha_sweep");
  const std::vector<double> alphas = sweep_alphas(o);
  std::vector<StateSpace> outputs;
  if (o.output_kinds.empty()) {
    outputs.push_back(sys);
  } else {
    for (OutputKind k : o.output_kinds) outputs.push_back(with_output_kind(sys, k));
  }
  AlphaSweepResult res;
  res.points.resize(alphas.size());
  std::vector<int> ns(alphas.size(), 0), nu(alphas.size(), 0);
  std::atomic<int> done{0};
  const int total = static_cast<int>(alphas.size());
  auto body = [&](int i) {
    if (ctl) ctl->check("alpha sweep");
    try {
      TimedStage t(ctl, "sweep point (Schur form, Gramians, bounds)");
      res.points[i] = sweep_point(sys, outputs, alphas[i], o, &ns[i], &nu[i]);
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      res.points[i].alpha = alphas[i];
      res.points[i].error = e.what();
    }
    const int d = ++done;
    if (ctl) ctl->report(static_cast<double>(d) / total, "alpha sweep");
  };
  if (pool) {
    pool->parallel_for(total, body);
  } else {
    for (int i = 0; i < total; ++i) body(i);
  }
  // Recommended alpha: minimize max(eps_c, eps_o(k)); ties (factor 2) by cond.
  int best = -1;
  double best_score = 0;
  for (int i = 0; i < total; ++i) {
    const AlphaPoint& p = res.points[i];
    if (p.outputs.empty()) continue;
    double score = p.eps_c;
    for (const OutputPoint& op : p.outputs) score = std::max(score, op.eps_o);
    const bool better =
        best < 0 || score < 0.5 * best_score ||
        (score <= 2 * best_score && p.cond_A_tilde < res.points[best].cond_A_tilde);
    if (better) {
      best = i;
      best_score = score;
    }
  }
  if (best < 0) {
    std::string why = res.points.empty() ? "no alphas" : res.points.front().error;
    throw InvalidInput("alpha_sweep: every alpha failed (first error: " + why + ")");
  }
  res.recommended_alpha = res.points[best].alpha;
  res.criterion =
      "argmin over alpha of max(eps_c, eps_o for each output kind) ([H] eqs 76-77, weighed "
      "equally); ties within a factor 2 go to the smaller cond(A~)";
  res.stable_states = ns[best];
  res.unstable_states = nu[best];
  res.note = time_scale(sys, 1.0).note;
  return res;
}

}  // namespace ase
