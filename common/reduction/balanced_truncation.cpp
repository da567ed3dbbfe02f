#include "reduction/balanced_truncation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "core/job_control.h"
#include "reduction/conditioning.h"
#include "core/errors.h"
#include "linalg/stable_split.h"
#include "reduction/time_scaling.h"

namespace ase {

std::string to_string(BalanceMethod m) {
  switch (m) {
    case BalanceMethod::kEig: return "eig";
    case BalanceMethod::kSqrt: return "sqrt";
    case BalanceMethod::kBfSqrt: return "bfsqrt";
    case BalanceMethod::kSpa: return "spa";
  }
  return "sqrt";
}

BalanceMethod parse_balance_method(const std::string& t) {
  if (t == "eig") return BalanceMethod::kEig;
  if (t == "sqrt") return BalanceMethod::kSqrt;
  if (t == "bfsqrt") return BalanceMethod::kBfSqrt;
  if (t == "spa") return BalanceMethod::kSpa;
  throw InvalidInput("parse_balance_method: unknown method '" + t +
                     "' (expected eig, sqrt, bfsqrt or spa)");
}

namespace {

// Above this order a stable model's cond(A~) is estimated (cond2_from_schur).
constexpr int kExactCondLimit = 500;
/// balanced_order: trailing balanced states are dropped from the error
/// realization while their bound 2 sum sigma_i stays below this fraction of
/// sigma_{r+1}, a lower bound of ||G - G_r||_inf.
constexpr double kBalancedTailFraction = 1e-6;

void validate_options(const BalancedTruncationOptions& o) {
  const char* fn = "balanced_truncation: ";
  if (!(o.alpha > 0) || !std::isfinite(o.alpha)) {
    std::ostringstream os;
    os << fn << "options.alpha must be a positive finite number, got " << o.alpha;
    throw InvalidInput(os.str());
  }
  if (!o.order && !o.hsv_tol && !o.error_bound) {
    throw InvalidInput(std::string(fn) +
                       "no order rule: give options.order, options.hsv_tol or options.error_bound");
  }
  if (o.order && *o.order < 0) {
    throw InvalidInput(std::string(fn) + "options.order must be >= 0, got " +
                       std::to_string(*o.order));
  }
  if (o.hsv_tol && (!(*o.hsv_tol >= 0) || !std::isfinite(*o.hsv_tol))) {
    throw InvalidInput(std::string(fn) + "options.hsv_tol must be a finite number >= 0");
  }
  if (o.error_bound && (!(*o.error_bound >= 0) || !std::isfinite(*o.error_bound))) {
    throw InvalidInput(std::string(fn) + "options.error_bound must be a finite number >= 0");
  }
  if (!std::isfinite(o.stability_boundary)) {
    throw InvalidInput(std::string(fn) + "options.stability_boundary must be finite");
  }
  if (!(o.marginal_tol >= 0) || !std::isfinite(o.marginal_tol)) {
    throw InvalidInput(std::string(fn) + "options.marginal_tol must be a finite number >= 0");
  }
}

Eigen::MatrixXd thin_q(const Eigen::MatrixXd& M) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(M);
  return qr.householderQ() * Eigen::MatrixXd::Identity(M.rows(), M.cols());
}

}  // namespace

BalancedTruncationResult balanced_truncation(const StateSpace& sys,
                                             const BalancedTruncationOptions& o,
                                             const JobControl* ctl) {
  sys.validate("balanced_truncation");
  validate_options(o);
  BalancedTruncationResult res;
  res.method = o.method;
  const double alpha = o.alpha;
  if (ctl) ctl->report(0.0, "time scaling");
  const TimeScaledSystem ts = [&] {
    TimedStage t(ctl, "time scaling");
    return time_scale(sys, alpha);  // [H] eqs 36-41
  }();
  const double beta = ts.beta;
  res.alpha = alpha;
  res.beta = beta;
  res.diagnostics.time_scaling_note = ts.note;

  if (ctl) {
    ctl->check("stable/unstable split");
    ctl->report(0.1, "stable/unstable split");
  }
  const StableSplit sp = [&] {
    TimedStage t(ctl, "Schur form and stable split");
    return stable_split(ts.sys.A, ts.sys.B, ts.sys.C, o.stability_boundary / alpha, o.marginal_tol);
  }();
  const int ns = sp.n_stable, nu = sp.n_unstable;
  // cond(A~) ([H] sec. VIII): the SVD where it is cheap; above that, for a
  // stable model, an estimate on the Schur form the split already computed
  // (the SVD alone was half a DGEES at n = 2000).
  if (nu == 0 && ns > kExactCondLimit) {
    TimedStage t(ctl, "cond(A~) (estimate on the Schur form)");
    res.diagnostics.cond_A_tilde = cond2_from_schur(sp.T_s);
    res.notes += "cond(A~) is a Lanczos estimate on the Schur form (n > " +
                 std::to_string(kExactCondLimit) + "); ";
  } else {
    TimedStage t(ctl, "cond(A~) (SVD)");
    res.diagnostics.cond_A_tilde = cond2(ts.sys.A);
  }
  res.stable_states = ns;
  res.unstable_states = nu;
  res.diagnostics.sylvester_residual = sp.sylvester_residual;

  // Gramians of the stable part ([H] eqs 53-54) on its Schur form.
  GramianResult g;
  if (ns > 0) {
    if (ctl) ctl->report(0.3, "Gramians");
    g = compute_gramians(sp.schur_s, sp.T_s, sp.B_s, sp.C_s, o.lyapunov, ctl,
                         /*residuals=*/nu > 0, /*all_singular_vectors=*/false);
    // [H] eqs 76-77 in the recast coordinates when the model is stable.
    LyapunovResidual rc = g.residual_c, ro = g.residual_o;
    if (nu == 0) {
      TimedStage t(ctl, "Lyapunov residuals ([H] eqs 76-77)");
      rc = residual_in_original_coordinates(ts.sys.A, sp.V_s, g.L_c, ts.sys.B,
                                            LyapunovForm::kControllability);
      ro = residual_in_original_coordinates(ts.sys.A, sp.V_s, g.L_o, ts.sys.C,
                                            LyapunovForm::kObservability);
    }
    if (rc.probes > 0) {
      res.notes += "eps_c, eps_o and the relative residuals are estimates from " + std::to_string(rc.probes) +
                   " Gaussian probes (n > " + std::to_string(kExactResidualLimit) + "); ";
    }
    res.diagnostics.residual_probes = rc.probes;
    res.diagnostics.eps_c = rc.eps;
    res.diagnostics.eps_o = ro.eps;
    res.diagnostics.rel_residual_c = rc.relative;
    res.diagnostics.rel_residual_o = ro.relative;
  }
  const Eigen::VectorXd hsv_tilde = ns > 0 ? g.hsv : Eigen::VectorXd();
  res.hsv = beta * hsv_tilde;  // [H] eq 62: sigma = beta sigma~
  res.minimal_order = numerical_rank(res.hsv);
  int r = 0;
  try {
    r = select_order(res.hsv, o.order_rule(), nu, res.minimal_order, &res.notes);
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string("balanced_truncation: ") + e.what());
  }
  res.stable_kept = r;
  res.error_bound = truncation_bound(res.hsv, r);

  if (ctl) {
    ctl->check("balancing transformation");
    ctl->report(0.7, "balancing transformation");
  }
  // Projection of the stable part in its Schur coordinates (recast time).
  const int k = (o.method == BalanceMethod::kSpa) ? res.minimal_order : r;
  // The balanced realization for the error estimate (see balanced_order).
  int q = res.minimal_order;
  double tail = 0;
  if (o.method != BalanceMethod::kSpa && r < q) {
    const double allowed = kBalancedTailFraction * res.hsv(r);
    while (q > r && 2 * (tail + res.hsv(q - 1)) <= allowed) tail += res.hsv(--q);
  }
  res.balanced_order = q;
  res.balanced_tail_bound = 2 * tail;
  if (ns > 0) {
    // Singular vectors only for the kept states and that realization.
    TimedStage t(ctl, "Hankel singular vectors (leading)");
    g.leading_singular_vectors(std::max(k, q));
  }
  TimedStage projection_stage(ctl, "projection");
  Eigen::MatrixXd Vs(ns, k), Ws(ns, k);
  double c = std::sqrt(alpha / beta);  // balances in the original time units
  if (k > 0) {
    switch (o.method) {
      case BalanceMethod::kSqrt:
      case BalanceMethod::kSpa: {
        SquareRootBases sr = square_root_bases(g.L_c, g.L_o, g.U_h, g.V_h, hsv_tilde, k);
        Vs = std::move(sr.T_r);
        Ws = std::move(sr.T_l);
        break;
      }
      case BalanceMethod::kBfSqrt: {
        const Eigen::MatrixXd X = thin_q(g.L_c * g.V_h.leftCols(k));
        const Eigen::MatrixXd Y = thin_q(g.L_o * g.U_h.leftCols(k));
        Vs = X;
        Ws = Y * (X.transpose() * Y).inverse();  // so that Ws^T Vs = I
        c = 1.0;
        break;
      }
      case BalanceMethod::kEig: {
        // [H] eq 60: W~c W~o T~ = T~ sigma~^2, columns scaled so that
        // T~^T W~o T~ = sigma~ (then T~^{-1} W~c T~^{-T} = sigma~ too).
        // The Gramians are formed only here (the factors suffice elsewhere).
        if (g.W_c.size() == 0) g.W_c = g.L_c * g.L_c.transpose();
        if (g.W_o.size() == 0) g.W_o = g.L_o * g.L_o.transpose();
        Eigen::EigenSolver<Eigen::MatrixXd> es(g.W_c * g.W_o);
        std::vector<int> idx(ns);
        std::iota(idx.begin(), idx.end(), 0);
        const Eigen::VectorXcd lam = es.eigenvalues();
        std::sort(idx.begin(), idx.end(),
                  [&](int a, int b) { return lam(a).real() > lam(b).real(); });
        Eigen::MatrixXd T_tilde(ns, ns);
        double worst = 0;
        for (int i = 0; i < ns; ++i) {
          Eigen::VectorXd t = es.eigenvectors().col(idx[i]).real();
          const double s2 = std::max(lam(idx[i]).real(), 0.0);
          const double q = t.dot(g.W_o * t);
          // Scale so that t^T W~o t = sigma~_i (the square-root value).
          if (q > 0 && i < k) t *= std::sqrt(hsv_tilde(i) / q);
          T_tilde.col(i) = t;
          if (i < k && hsv_tilde(i) > 0)
            worst = std::max(worst, std::abs(std::sqrt(s2) - hsv_tilde(i)) / hsv_tilde(i));
        }
        // Rows 1..k of T~^{-1} from T~^T W~o T~ = sigma~ (no inverse of the
        // full, possibly ill-conditioned T~): T~^{-1} = sigma~^{-1} T~^T W~o.
        Vs = T_tilde.leftCols(k);
        Ws = g.W_o * Vs * hsv_tilde.head(k).cwiseInverse().asDiagonal();
        for (int i = 0; i < k; ++i)
          if (std::abs(lam(idx[i]).imag()) > 1e-8 * std::abs(lam(idx[i])))
            res.notes += "eig method: a kept eigenvalue of W~c W~o is complex (numerically); ";
        std::ostringstream os;
        os << "eig method: sqrt(eig(W~c W~o)) deviates from the square-root HSVs by up to "
           << worst << " (relative) over the kept states. ";
        res.notes += os.str();
        break;
      }
    }
  }
  const Eigen::VectorXd& rdiag = ts.r;
  const Eigen::VectorXd rinv = rdiag.cwiseInverse();
  if (q > 0) {
    // The stable part in its Schur coordinates (stable_part below: alpha T_s,
    // alpha B_s, beta C_s, by [H] eq 36 and W_s^T A~ V_s = T_s), balanced
    // by the square-root bases and scaled by c as V and W are: one
    // n x n x q product with T_s instead of three with V_s, W_s and A.
    const SquareRootBases sb = square_root_bases(g.L_c, g.L_o, g.U_h, g.V_h, hsv_tilde, q);
    const double cb = std::sqrt(alpha / beta);
    res.balanced_stable.A = alpha * (sb.T_l.transpose() * (sp.T_s * sb.T_r));
    res.balanced_stable.B = (alpha / cb) * (sb.T_l.transpose() * sp.B_s);
    res.balanced_stable.C = (beta * cb) * (sp.C_s * sb.T_r);
    res.balanced_stable.D = sys.D;
    res.balanced_stable.output_kind = sys.output_kind;
  }
  // To original coordinates: x = R x~ ([H] eq 63: T = R T~), x~ = V_s x_s.
  Eigen::MatrixXd V = rdiag.asDiagonal() * (sp.V_s * Vs) * c;
  Eigen::MatrixXd W = rinv.asDiagonal() * (sp.W_s * Ws) / c;
  Eigen::MatrixXd Vu = rdiag.asDiagonal() * sp.V_u;
  Eigen::MatrixXd Wu = rinv.asDiagonal() * sp.W_u;
  // Signs by a rule, not by the SVD's or the Schur form's rounding (the same
  // request gives the same model on every server and BLAS thread count).
  canonicalize_signs(V, W, sys.B, sys.C);
  canonicalize_signs(Vu, Wu, sys.B, sys.C);

  // [H] eqs 65-68 on the ORIGINAL matrices, truncated.
  Eigen::MatrixXd Ar = W.transpose() * sys.A * V;
  Eigen::MatrixXd Br = W.transpose() * sys.B;
  Eigen::MatrixXd Cr = sys.C * V;
  Eigen::MatrixXd Dr = sys.D;
  if (o.method == BalanceMethod::kSpa && k > r) {
    // Residualize the balanced states r+1..k (x2_dot = 0): keeps G(0).
    const Eigen::PartialPivLU<Eigen::MatrixXd> A22(Ar.bottomRightCorner(k - r, k - r));
    const Eigen::MatrixXd A22i_A21 = A22.solve(Ar.bottomLeftCorner(k - r, r));
    const Eigen::MatrixXd A22i_B2 = A22.solve(Br.bottomRows(k - r));
    const Eigen::MatrixXd A11 = Ar.topLeftCorner(r, r) - Ar.topRightCorner(r, k - r) * A22i_A21;
    const Eigen::MatrixXd B1 = Br.topRows(r) - Ar.topRightCorner(r, k - r) * A22i_B2;
    const Eigen::MatrixXd C1 = Cr.leftCols(r) - Cr.rightCols(k - r) * A22i_A21;
    Dr = Dr - Cr.rightCols(k - r) * A22i_B2;
    Ar = A11;
    Br = B1;
    Cr = C1;
  }
  // Unstable part kept exactly, first (as SLICOT AB09MD orders it).
  const int nr = nu + r;
  StateSpace red;
  red.A = Eigen::MatrixXd::Zero(nr, nr);
  red.B.resize(nr, sys.m());
  red.C.resize(sys.p(), nr);
  red.A.topLeftCorner(nu, nu) = Wu.transpose() * sys.A * Vu;
  red.A.bottomRightCorner(r, r) = Ar;
  red.B.topRows(nu) = Wu.transpose() * sys.B;
  red.B.bottomRows(r) = Br;
  red.C.leftCols(nu) = sys.C * Vu;
  red.C.rightCols(r) = Cr;
  red.D = Dr;
  red.output_kind = sys.output_kind;
  red.time_unit = sys.time_unit;
  red.name = sys.name.empty() ? std::string("reduced") : sys.name + " (reduced)";
  if (nr > 0) red.validate("balanced_truncation (reduced model)");
  // Stable parts in original units (unscale of the recast Schur-coordinate part).
  res.stable_part.A = alpha * sp.T_s;
  res.stable_part.B = alpha * sp.B_s;
  res.stable_part.C = beta * sp.C_s;
  res.stable_part.D = sys.D;
  res.stable_part.output_kind = sys.output_kind;
  res.reduced_stable_part.A = Ar;
  res.reduced_stable_part.B = Br;
  res.reduced_stable_part.C = Cr;
  res.reduced_stable_part.D = Dr;
  res.reduced_stable_part.output_kind = sys.output_kind;
  res.reduced = std::move(red);
  res.order = nr;
  res.V.resize(sys.n(), nu + k);
  res.V << Vu, V;
  res.W.resize(sys.n(), nu + k);
  res.W << Wu, W;
  if (ctl) ctl->report(1.0, "done");
  return res;
}

}  // namespace ase
