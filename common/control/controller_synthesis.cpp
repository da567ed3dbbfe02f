#include "control/controller_synthesis.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numeric>

#include "core/errors.h"
#include "core/checks.h"
#include "linalg/lapack.h"
#include "linalg/lyapunov.h"
#include "linalg/riccati.h"

namespace ase {

std::string to_string(OptimizerMethod m) { return m == OptimizerMethod::kBfgs ? "bfgs" : "cg"; }

OptimizerMethod parse_optimizer_method(const std::string& text) {
  if (text == "bfgs") return OptimizerMethod::kBfgs;
  if (text == "cg") return OptimizerMethod::kConjugateGradient;
  throw InvalidInput("optimizer '" + text + "' is not bfgs or cg");
}
namespace {

Eigen::MatrixXd select_rows(const Eigen::MatrixXd& M, const std::vector<int>& idx) {
  Eigen::MatrixXd out(static_cast<int>(idx.size()), M.cols());
  for (size_t i = 0; i < idx.size(); ++i) out.row(static_cast<int>(i)) = M.row(idx[i]);
  return out;
}

Eigen::MatrixXd select_cols(const Eigen::MatrixXd& M, const std::vector<int>& idx) {
  Eigen::MatrixXd out(M.rows(), static_cast<int>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) out.col(static_cast<int>(i)) = M.col(idx[i]);
  return out;
}

}  // namespace

void SynthesisPlant::validate(const std::string& ctx) const {
  const int n = static_cast<int>(F.rows());
  if (n == 0 || F.cols() != n) throw InvalidInput(ctx + ": F is " + shape_string(F) + ", expected square");
  if (Gu.rows() != n || Gu.cols() == 0) throw InvalidInput(ctx + ": G_u is " + shape_string(Gu) + ", F is " + shape_string(F));
  if (Gw.rows() != n) throw InvalidInput(ctx + ": G_w is " + shape_string(Gw) + ", F is " + shape_string(F));
  if (H.cols() != n || H.rows() == 0) throw InvalidInput(ctx + ": H is " + shape_string(H) + ", F is " + shape_string(F));
  if (HD.cols() != n) throw InvalidInput(ctx + ": H_D is " + shape_string(HD) + ", F is " + shape_string(F));
  for (const Eigen::MatrixXd* M : {&F, &Gu, &Gw, &H, &HD}) {
    if (!M->allFinite()) throw InvalidInput(ctx + ": the plant has a NaN or infinite entry");
  }
}

SynthesisPlant plant_from_state_space(const StateSpace& sys, int nc) {
  sys.validate("plant_from_state_space");
  if (nc <= 0 || nc > sys.m()) {
    throw InvalidInput("plant_from_state_space: " + std::to_string(nc) + " controls of " +
                       std::to_string(sys.m()) + " inputs");
  }
  SynthesisPlant p;
  p.F = sys.A;
  p.Gu = sys.B.leftCols(nc);
  p.Gw = sys.B.rightCols(sys.m() - nc);
  p.H = sys.C;
  p.HD = sys.C;
  p.kinds = sys.state_kinds;
  return p;
}

LqgDesign design_lqg(const SynthesisPlant& p, const SynthesisWeights& w, const Eigen::MatrixXd& Ru) {
  p.validate("design_lqg");
  const Eigen::MatrixXd Q = p.HD.transpose() * w.Q1 * p.HD;
  const Eigen::MatrixXd W = p.Gw * w.Rw * p.Gw.transpose() + p.Gu * Ru * p.Gu.transpose();
  const Eigen::LLT<Eigen::MatrixXd> q2(w.Q2), rv(w.Rv);
  if (q2.info() != Eigen::Success) throw InvalidInput("design_lqg: Q2 is not positive definite");
  if (rv.info() != Eigen::Success) throw InvalidInput("design_lqg: R_v is not positive definite");
  LqgDesign d;
  // Control Riccati equation F^T S + S F - S G_u Q2^-1 G_u^T S + Q = 0.
  d.S = solve_care(p.F, p.Gu * q2.solve(p.Gu.transpose()), Q).X;
  // Filter Riccati equation F P + P F^T - P H^T R_v^-1 H P + W = 0 (dual).
  d.P = solve_care(p.F.transpose(), p.H.transpose() * rv.solve(p.H), W).X;
  d.B0 = d.P * p.H.transpose() * rv.solve(Eigen::MatrixXd::Identity(p.H.rows(), p.H.rows()));  // eq C22
  d.C0 = -q2.solve(p.Gu.transpose() * d.S);                                                    // eq C23
  d.controller.A = p.F - d.B0 * p.H + p.Gu * d.C0;                                             // eq C1
  d.controller.B = d.B0;
  d.controller.C = d.C0;
  d.controller.D = Eigen::MatrixXd::Zero(p.Gu.cols(), p.H.rows());
  d.J = (d.S * W).trace() + (d.P * d.C0.transpose() * w.Q2 * d.C0).trace();
  d.J_alt = (Q * d.P).trace() + (d.S * d.B0 * w.Rv * d.B0.transpose()).trace();
  return d;
}

Eigen::MatrixXd closed_loop(const SynthesisPlant& p, const Controller& k) {
  const int n = p.n(), m = k.order();
  Eigen::MatrixXd Fa(n + m, n + m);
  const Eigen::MatrixXd D = k.D.size() ? k.D : Eigen::MatrixXd::Zero(p.Gu.cols(), p.H.rows());
  Fa << p.F + p.Gu * D * p.H, p.Gu * k.C, k.B * p.H, k.A;  // [N] eq 10 (+ D)
  return Fa;
}

CostEvaluation evaluate_cost(const SynthesisPlant& p, const SynthesisWeights& w, const Eigen::MatrixXd& Ru,
                             const Controller& k) {
  const int n = p.n(), m = k.order();
  CostEvaluation e;
  const Eigen::MatrixXd Fa = closed_loop(p, k);
  const lapack::RealSchur schur = lapack::real_schur(Fa);
  e.spectral_abscissa = max_real_part(schur.eigenvalues);
  if (!(e.spectral_abscissa < 0.0)) return e;
  e.stable = true;
  // eq 11 with R_a of eq 13 and the input noise: G_a R_a G_a^T.
  Eigen::MatrixXd GRG = Eigen::MatrixXd::Zero(n + m, n + m);
  GRG.topLeftCorner(n, n) = p.Gw * w.Rw * p.Gw.transpose() + p.Gu * Ru * p.Gu.transpose();
  GRG.bottomRightCorner(m, m) = k.B * w.Rv * k.B.transpose();
  // eq 15: Q_a = diag(H_D^T Q1 H_D, C^T Q2 C).
  Eigen::MatrixXd Qa = Eigen::MatrixXd::Zero(n + m, n + m);
  Qa.topLeftCorner(n, n) = p.HD.transpose() * w.Q1 * p.HD;
  Qa.bottomRightCorner(m, m) = k.C.transpose() * w.Q2 * k.C;
  e.Xa = solve_lyapunov(schur, GRG, LyapunovForm::kControllability);     // eq 11
  e.Lambda = solve_lyapunov(schur, Qa, LyapunovForm::kObservability);    // eq 20
  e.J = (Qa * e.Xa).trace();                                             // eq 15
  const Eigen::MatrixXd Xs = e.Xa.topLeftCorner(n, n), Xsc = e.Xa.topRightCorner(n, m),
                        Xc = e.Xa.bottomRightCorner(m, m);
  const Eigen::MatrixXd Ls = e.Lambda.topLeftCorner(n, n), Lsc = e.Lambda.topRightCorner(n, m),
                        Lc = e.Lambda.bottomRightCorner(m, m);
  e.dJdA = 2.0 * (Lsc.transpose() * Xsc + Lc * Xc);                                            // eq 16
  e.dJdB = 2.0 * ((Lsc.transpose() * Xs + Lc * Xsc.transpose()) * p.H.transpose() + Lc * k.B * w.Rv);  // eq 17
  e.dJdC = 2.0 * (w.Q2 * k.C * Xc + p.Gu.transpose() * (Ls * Xsc + Lsc * Xc));                  // eq 18
  return e;
}

ReducedOrderProblem::ReducedOrderProblem(SynthesisPlant plant, SynthesisWeights w, Eigen::MatrixXd Ru,
                                         std::vector<int> keys)
    : plant_(std::move(plant)), w_(std::move(w)), Ru_(std::move(Ru)), keys_(std::move(keys)) {
  plant_.validate("ReducedOrderProblem");
  if (keys_.empty()) throw InvalidInput("ReducedOrderProblem: no key states (order 0)");
  std::vector<int> sorted = keys_;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < sorted.size(); ++i) {
    if (sorted[i] < 0 || sorted[i] >= plant_.n()) {
      throw InvalidInput("ReducedOrderProblem: key state " + std::to_string(sorted[i]) + " is outside 0.." +
                         std::to_string(plant_.n() - 1));
    }
    if (i > 0 && sorted[i] == sorted[i - 1]) {
      throw InvalidInput("ReducedOrderProblem: key state " + std::to_string(sorted[i]) + " appears twice");
    }
  }
  RFRt_ = select_cols(select_rows(plant_.F, keys_), keys_);
  RGu_ = select_rows(plant_.Gu, keys_);
  HRt_ = select_cols(plant_.H, keys_);
}

Controller ReducedOrderProblem::controller(const Eigen::MatrixXd& B, const Eigen::MatrixXd& C) const {
  Controller k;
  k.A = RFRt_ - B * HRt_ + RGu_ * C;  // eq 24
  k.B = B;
  k.C = C;
  k.D = Eigen::MatrixXd::Zero(C.rows(), B.cols());
  return k;
}

void ReducedOrderProblem::initial(const LqgDesign& lqg, Eigen::MatrixXd* B, Eigen::MatrixXd* C) const {
  *B = select_rows(lqg.B0, keys_);  // eq 22
  *C = select_cols(lqg.C0, keys_);  // eq 23
}

ReducedOrderProblem::Realization ReducedOrderProblem::realize(const Controller& k, Eigen::MatrixXd* B,
                                                              Eigen::MatrixXd* C) const {
  Realization out;
  const int M = order();
  if (k.order() != M || k.B.rows() != M || k.C.cols() != M || k.B.cols() != HRt_.rows() ||
      k.C.rows() != RGu_.cols()) {
    out.why = "the controller's shape does not match the problem (order " + std::to_string(M) + ")";
    return out;
  }
  if (k.D.size() > 0 && k.D.cwiseAbs().maxCoeff() > 0) {
    out.why = "the controller has a feedthrough D, which eq 24 does not have";
    return out;
  }
  const Eigen::MatrixXd Q = k.B * HRt_, S = RGu_ * k.C;
  Eigen::MatrixXd Ham(2 * M, 2 * M);
  Ham << -k.A, -Q, -S, -RFRt_;
  const Eigen::EigenSolver<Eigen::MatrixXd> es(Ham);
  if (es.info() != Eigen::Success) {
    out.why = "the eigenvalues of the Riccati equation's matrix did not converge";
    return out;
  }
  const Eigen::VectorXcd& lambda = es.eigenvalues();
  const Eigen::MatrixXcd& vectors = es.eigenvectors();
  // Units: a real eigenvalue (1 column) or a conjugate pair (2 columns: the
  // real and imaginary parts of the upper one's eigenvector).
  std::vector<std::vector<Eigen::VectorXd>> units;
  for (int i = 0; i < 2 * M; ++i) {
    const double scale = std::max(1.0, std::abs(lambda(i)));
    if (std::abs(lambda(i).imag()) <= 1e-12 * scale) {
      units.push_back({vectors.col(i).real()});
    } else if (lambda(i).imag() > 0) {
      units.push_back({vectors.col(i).real(), vectors.col(i).imag()});
    }
  }
  const double normA = std::max(k.A.norm(), std::numeric_limits<double>::min());
  double best = std::numeric_limits<double>::infinity();
  std::vector<int> chosen;
  std::function<void(size_t, int)> search = [&](size_t next, int columns) {
    if (out.subspaces >= 20000) return;
    if (columns == M) {
      ++out.subspaces;
      Eigen::MatrixXd U(2 * M, M);
      int c = 0;
      for (int u : chosen)
        for (const Eigen::VectorXd& v : units[u]) U.col(c++) = v;
      const Eigen::MatrixXd U1 = U.topRows(M), U2 = U.bottomRows(M);
      const Eigen::JacobiSVD<Eigen::MatrixXd> s1(U1);
      if (!(s1.singularValues()(M - 1) > 1e-12 * s1.singularValues()(0))) return;
      const Eigen::MatrixXd T = U1.transpose().partialPivLu().solve(U2.transpose()).transpose();  // U2 U1^-1
      const Eigen::JacobiSVD<Eigen::MatrixXd> st(T);
      const double smin = st.singularValues()(M - 1);
      if (!(smin > 0) || !T.allFinite()) return;
      const double cond = st.singularValues()(0) / smin;
      if (!(cond < best)) return;
      const Eigen::PartialPivLU<Eigen::MatrixXd> lu(T);
      const Eigen::MatrixXd Bt = T * k.B;
      // C_k T^-1 = (T^-T C_k^T)^T.
      const Eigen::MatrixXd Cs = T.transpose().partialPivLu().solve(k.C.transpose()).transpose();
      const Eigen::MatrixXd target = T * k.A * lu.inverse();
      const double residual = (RFRt_ - Bt * HRt_ + RGu_ * Cs - target).norm() / std::max(normA, target.norm());
      if (!(residual < 1e-8)) return;
      best = cond;
      out.found = true;
      out.cond_T = cond;
      out.residual = residual;
      *B = Bt;
      *C = Cs;
      return;
    }
    for (size_t u = next; u < units.size(); ++u) {
      const int w = static_cast<int>(units[u].size());
      if (columns + w > M) continue;
      chosen.push_back(static_cast<int>(u));
      search(u + 1, columns + w);
      chosen.pop_back();
    }
  };
  search(0, 0);
  if (!out.found) {
    out.why = "no invariant subspace of the Riccati equation's matrix gave a nonsingular T (" +
              std::to_string(out.subspaces) + " tried)";
  }
  return out;
}

ReducedOrderProblem::Value ReducedOrderProblem::evaluate(const Eigen::MatrixXd& B, const Eigen::MatrixXd& C) const {
  const CostEvaluation e = evaluate_cost(plant_, w_, Ru_, controller(B, C));
  Value v;
  v.stable = e.stable;
  if (!e.stable) return v;
  v.J = e.J;
  // eq 25: A = R F R^T - B H R^T + R G_u C.
  v.dJdB = e.dJdB - e.dJdA * HRt_.transpose();
  v.dJdC = e.dJdC + RGu_.transpose() * e.dJdA;
  return v;
}

OptimizeResult optimize_controller(const ReducedOrderProblem& prob, const Eigen::MatrixXd& B0,
                                   const Eigen::MatrixXd& C0, const OptimizeOptions& o, const JobControl* ctl) {
  if (o.max_iterations < 1) throw InvalidInput("optimize_controller: options.max_iterations = " + std::to_string(o.max_iterations) + " < 1");
  if (!(o.tolerance >= 0.0)) throw InvalidInput("optimize_controller: options.tolerance must be >= 0");
  if (o.newton_max_steps < 0) throw InvalidInput("optimize_controller: options.newton_max_steps must be >= 0");
  if (!(o.newton_tolerance > 0.0)) throw InvalidInput("optimize_controller: options.newton_tolerance must be > 0");
  const int nb = static_cast<int>(B0.size()), nc = static_cast<int>(C0.size());
  const int nv = nb + nc;
  // Scaled variables theta_i = s_i u_i, s_i = max(|theta0_i|, 1e-3 max |block|).
  Eigen::VectorXd s(nv), theta0(nv);
  theta0 << Eigen::Map<const Eigen::VectorXd>(B0.data(), nb), Eigen::Map<const Eigen::VectorXd>(C0.data(), nc);
  const double bmax = std::max(1e-300, B0.cwiseAbs().maxCoeff()), cmax = std::max(1e-300, C0.cwiseAbs().maxCoeff());
  for (int i = 0; i < nv; ++i) s(i) = std::max(std::abs(theta0(i)), 1e-3 * (i < nb ? bmax : cmax));
  auto unpack = [&](const Eigen::VectorXd& u, Eigen::MatrixXd* B, Eigen::MatrixXd* C) {
    const Eigen::VectorXd th = s.cwiseProduct(u);
    *B = Eigen::Map<const Eigen::MatrixXd>(th.data(), B0.rows(), B0.cols());
    *C = Eigen::Map<const Eigen::MatrixXd>(th.data() + nb, C0.rows(), C0.cols());
  };
  OptimizeResult res;
  auto f = [&](const Eigen::VectorXd& u, Eigen::VectorXd* g) {
    Eigen::MatrixXd B, C;
    unpack(u, &B, &C);
    ++res.evaluations;
    const ReducedOrderProblem::Value v = prob.evaluate(B, C);
    if (!v.stable) return std::numeric_limits<double>::infinity();
    if (g != nullptr) {
      g->resize(nv);
      g->head(nb) = Eigen::Map<const Eigen::VectorXd>(v.dJdB.data(), nb);
      g->tail(nc) = Eigen::Map<const Eigen::VectorXd>(v.dJdC.data(), nc);
      *g = g->cwiseProduct(s);
    }
    return v.J;
  };
  Eigen::VectorXd u = theta0.cwiseQuotient(s), g;
  double J = f(u, &g);
  if (!std::isfinite(J)) {
    throw InvalidInput("optimize_controller: the starting controller does not stabilize the plant "
                       "(F_a of [N] eq 10 is unstable)");
  }
  const double J0 = J;
  res.J_history.push_back(J);
  Eigen::MatrixXd Hinv = Eigen::MatrixXd::Identity(nv, nv);
  Eigen::VectorXd d = -g, g_prev = g;
  int small_changes = 0;
  res.stop_reason = "iteration limit";
  res.termination = Termination::kMaxIterations;
  for (int it = 0; it < o.max_iterations; ++it) {
    if (ctl != nullptr) ctl->check("the controller optimization");
    if (g.dot(d) >= 0.0) {  // not a descent direction: restart
      Hinv.setIdentity();
      d = -g;
    }
    // Line search for the strong Wolfe conditions (Nocedal & Wright, Algs.
    // 3.5 and 3.6): phi(a) <= phi(0) + c1 a phi'(0) and |phi'(a)| <= c2
    // |phi'(0)|, c1 = 1e-4, c2 = 0.9 (BFGS) or 0.1 (CG). A trial step that
    // makes F_a unstable has phi = +infinity: the bracket shrinks by
    // bisection ([N]'s step 8: back off). The curvature condition keeps
    // s^T y > 0, so every BFGS update is taken. The first trial step is
    // capped at a unit change of the scaled variables.
    double alpha = std::min(1.0, 1.0 / std::max(1e-300, d.cwiseAbs().maxCoeff()));
    if (it > 0 && o.method == OptimizerMethod::kBfgs) alpha = 1.0;
    const double slope = g.dot(d);
    const double c1 = 1e-4, c2 = o.method == OptimizerMethod::kBfgs ? 0.9 : 0.1;
    Eigen::VectorXd u_new, g_new;
    double J_new = std::numeric_limits<double>::infinity();
    bool found = false;
    {
      struct Trial {
        double a, phi, dphi;
        Eigen::VectorXd g;
      };
      auto trial = [&](double a) {
        Trial t{a, 0.0, 0.0, {}};
        t.phi = f(u + a * d, &t.g);
        t.dphi = std::isfinite(t.phi) ? t.g.dot(d) : 0.0;
        return t;
      };
      auto accept = [&](const Trial& t) {
        u_new = u + t.a * d;
        J_new = t.phi;
        g_new = t.g;
        found = true;
      };
      auto sufficient = [&](const Trial& t) { return std::isfinite(t.phi) && t.phi <= J + c1 * t.a * slope; };
      // zoom(lo, hi): lo satisfies sufficient decrease (or is a = 0), hi does not
      // or has phi' of the wrong sign; bisect / interpolate until Wolfe holds.
      auto zoom = [&](Trial lo, Trial hi) {
        Trial best = lo;
        for (int z = 0; z < 60; ++z) {
          double a = 0.5 * (lo.a + hi.a);
          if (std::isfinite(hi.phi)) {
            // Quadratic through phi(lo), phi'(lo), phi(hi), kept inside the bracket.
            const double da = hi.a - lo.a, denom = 2.0 * (hi.phi - lo.phi - lo.dphi * da);
            if (denom > 0.0) {
              const double aq = lo.a - lo.dphi * da * da / denom;
              const double lo_b = std::min(lo.a, hi.a) + 0.1 * std::abs(da), hi_b = std::max(lo.a, hi.a) - 0.1 * std::abs(da);
              if (aq > lo_b && aq < hi_b) a = aq;
            }
          }
          const Trial t = trial(a);
          if (!sufficient(t) || t.phi >= lo.phi) {
            hi = t;
          } else {
            if (std::abs(t.dphi) <= -c2 * slope) {
              accept(t);
              return;
            }
            if (t.dphi * (hi.a - lo.a) >= 0.0) hi = lo;
            lo = t;
            best = t;
          }
          if (std::abs(hi.a - lo.a) <= 1e-12 * std::max(std::abs(lo.a), std::abs(hi.a))) break;
        }
        if (best.a > 0.0) accept(best);  // sufficient decrease without the curvature condition
      };
      Trial prev{0.0, J, slope, g};
      for (int k = 0; k < 30 && !found; ++k) {
        const Trial t = trial(alpha);
        if (!sufficient(t) || (k > 0 && t.phi >= prev.phi)) {
          zoom(prev, t);
          break;
        }
        if (std::abs(t.dphi) <= -c2 * slope) {
          accept(t);
          break;
        }
        if (t.dphi >= 0.0) {
          zoom(t, prev);
          break;
        }
        prev = t;
        alpha *= 2.0;
      }
      if (!found && prev.a > 0.0) accept(prev);
    }
    if (!found) {
      res.stop_reason = "line search found no decrease (at a minimum to working precision)";
      res.converged = std::abs(slope) <= 1e-10 * std::max(1.0, std::abs(J));
      res.termination = res.converged ? Termination::kConverged : Termination::kStalled;
      break;
    }
    const Eigen::VectorXd step = u_new - u, y = g_new - g;
    u = u_new;
    g_prev = g;
    g = g_new;
    const double change = std::abs(J - J_new);
    J = J_new;
    res.J_history.push_back(J);
    res.iterations = it + 1;
    if (ctl != nullptr) ctl->report(std::min(0.99, double(it + 1) / o.max_iterations), "optimizer iteration " + std::to_string(it + 1));
    small_changes = change < o.tolerance * J0 ? small_changes + 1 : 0;
    if (small_changes >= 3) {
      res.converged = true;
      res.termination = Termination::kConverged;
      res.stop_reason = "J changed by less than " + std::to_string(o.tolerance) + " J_0 for three iterations";
      break;
    }
    if (o.method == OptimizerMethod::kBfgs) {
      const double sy = step.dot(y);
      if (sy > 1e-12 * step.norm() * y.norm()) {
        if (it == 0) Hinv *= sy / y.squaredNorm();  // Nocedal & Wright eq 6.20
        const double rho = 1.0 / sy;
        const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(nv, nv);
        Hinv = (I - rho * step * y.transpose()) * Hinv * (I - rho * y * step.transpose()) +
               rho * step * step.transpose();
      }
      d = -Hinv * g;
    } else {
      // Polak-Ribiere+, restarted every nv iterations.
      const double beta = std::max(0.0, g.dot(g - g_prev) / std::max(1e-300, g_prev.squaredNorm()));
      d = ((it + 1) % nv == 0) ? Eigen::VectorXd(-g) : Eigen::VectorXd(-g + beta * d);
    }
  }
  if (o.newton_refinement && o.newton_max_steps > 0) {
    // Newton refinement in the scaled variables: H from central differences
    // of the analytic gradient, h_i = 1e-5 max(1, |u_i|) (truncation error
    // O(h^2), rounding eps |g| / h), symmetrized.
    // The variables are rescaled by the magnitudes reached (the same rule as
    // at the start): the minimum may lie far from the start, and a difference
    // Hessian in badly scaled variables is inaccurate in its flat directions.
    const int bfgs_iterations = res.iterations;
    {
      const Eigen::VectorXd theta = s.cwiseProduct(u);
      const double tb = std::max(1e-300, theta.head(nb).cwiseAbs().maxCoeff()),
                   tc = std::max(1e-300, theta.tail(nc).cwiseAbs().maxCoeff());
      const Eigen::VectorXd s_old = s;
      for (int i = 0; i < nv; ++i) s(i) = std::max(std::abs(theta(i)), 1e-3 * (i < nb ? tb : tc));
      u = theta.cwiseQuotient(s);
      g = g.cwiseQuotient(s_old).cwiseProduct(s);
    }
    // The refinement's own outcome; appended to the optimizer's reason at the end.
    std::string newton = "; Newton refinement: step limit";
    res.converged = false;
    res.termination = Termination::kMaxIterations;
    for (int k = 0; k < o.newton_max_steps; ++k) {
      if (ctl != nullptr) ctl->check("the Newton refinement");
      Eigen::MatrixXd H(nv, nv);
      bool ok = true;
      for (int i = 0; i < nv && ok; ++i) {
        const double h = 1e-5 * std::max(1.0, std::abs(u(i)));
        Eigen::VectorXd up = u, um = u, gp, gm;
        up(i) += h;
        um(i) -= h;
        ok = std::isfinite(f(up, &gp)) && std::isfinite(f(um, &gm));
        if (ok) H.col(i) = (gp - gm) / (2.0 * h);
      }
      if (!ok) {
        newton = "; Newton refinement stopped: a difference step left the stabilizing set";
        res.termination = Termination::kStalled;
        break;
      }
      H = 0.5 * (H + H.transpose()).eval();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
      const Eigen::VectorXd lambda = es.eigenvalues();
      res.min_hessian_eigenvalue = lambda.minCoeff();
      const double lmax = lambda.cwiseAbs().maxCoeff();
      const Eigen::VectorXd lam = lambda.cwiseAbs().cwiseMax(std::max(1e-300, 1e-10 * lmax));
      const Eigen::VectorXd p = -(es.eigenvectors() * (es.eigenvectors().transpose() * g).cwiseQuotient(lam));
      const double predicted = -0.5 * g.dot(p);  // g^T |H|^-1 g / 2
      const bool positive = lambda.minCoeff() > 0.0;
      auto stop = [&](const std::string& why, bool converged) {
        newton = "; Newton refinement: " + why;
        res.converged = converged;
        res.termination = converged ? Termination::kConverged : Termination::kStalled;
      };
      char buf[160];
      std::snprintf(buf, sizeof buf, "predicted decrease %.2e |J|, min Hessian eigenvalue %.3g (scaled)",
                    predicted / std::max(1e-300, std::abs(J)), lambda.minCoeff());
      newton = std::string("; Newton refinement: step limit (last step: ") + buf + ")";
      if (positive && predicted < o.newton_tolerance * std::abs(J)) {
        stop(std::string("local minimum, ") + buf, true);
        break;
      }
      double alpha = 1.0, J_new = std::numeric_limits<double>::infinity();
      Eigen::VectorXd u_new, g_new;
      int bt = 0;
      for (; bt < 40; ++bt) {
        u_new = u + alpha * p;
        J_new = f(u_new, &g_new);
        if (std::isfinite(J_new) && J_new <= J - 1e-4 * alpha * 2.0 * predicted) break;
        alpha *= 0.5;
      }
      if (bt == 40) {
        // No decrease along the Newton direction: at a minimum to working
        // precision when H is positive definite and the predicted decrease
        // is at the rounding level of J.
        stop(std::string("no decrease along the Newton step, ") + buf,
             positive && predicted < 1e3 * std::numeric_limits<double>::epsilon() * std::abs(J));
        break;
      }
      u = u_new;
      g = g_new;
      J = J_new;
      res.J_history.push_back(J);
      ++res.newton_steps;
      res.iterations = bfgs_iterations + res.newton_steps;
      if (ctl != nullptr) ctl->report(0.99, "Newton step " + std::to_string(res.newton_steps));
    }
    res.stop_reason += newton;
  }
  unpack(u, &res.B, &res.C);
  res.J = J;
  return res;
}

ModalBasis modal_basis(const SynthesisPlant& p) {
  const int n = p.n();
  Eigen::EigenSolver<Eigen::MatrixXd> es(p.F);
  if (es.info() != Eigen::Success) throw NumericalError("modal_basis: the eigenvalue iteration failed");
  const Eigen::VectorXcd ev = es.eigenvalues();
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::VectorXd vnorm = V.colwise().norm().transpose();
  // One representative per real eigenvalue and per complex pair (Im > 0),
  // ordered by |lambda|, then by index.
  std::vector<int> idx;
  for (int i = 0; i < n; ++i) {
    if (ev(i).imag() >= 0.0) idx.push_back(i);
  }
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    if (std::abs(ev(a)) != std::abs(ev(b))) return std::abs(ev(a)) < std::abs(ev(b));
    return a < b;
  });
  const int nr = static_cast<int>(idx.size());
  auto size_of = [&](int i) { return ev(i).imag() > 0.0 ? 2 : 1; };
  // Clusters of (nearly) parallel eigenvectors, by union-find over the
  // representatives: 1 - |cos angle| < kParallel.
  constexpr double kParallel = 1e-6;
  std::vector<int> root(nr);
  std::iota(root.begin(), root.end(), 0);
  std::function<int(int)> find = [&](int a) { return root[a] == a ? a : root[a] = find(root[a]); };
  for (int a = 0; a < nr; ++a) {
    for (int b = a + 1; b < nr; ++b) {
      const double cosine = std::abs(V.col(idx[a]).dot(V.col(idx[b]))) / (vnorm(idx[a]) * vnorm(idx[b]));
      if (1.0 - cosine < kParallel) root[find(b)] = find(a);
    }
  }
  ModalBasis mb;
  mb.T.resize(n, n);
  int c = 0;
  std::vector<bool> done(nr, false);
  std::vector<int> block_kind;  // 1: real, 2: complex pair, 3: cluster
  for (int a = 0; a < nr; ++a) {
    if (done[a]) continue;
    std::vector<int> members;
    for (int b = a; b < nr; ++b) {
      if (!done[b] && find(b) == find(a)) members.push_back(b);
    }
    mb.block_start.push_back(c);
    if (members.size() == 1) {
      done[a] = true;
      const int i = idx[a];
      if (ev(i).imag() > 0.0) {
        mb.T.col(c) = V.col(i).real().normalized();
        mb.T.col(c + 1) = V.col(i).imag().normalized();
        mb.eigenvalue.push_back(ev(i));
        mb.eigenvalue.push_back(std::conj(ev(i)));
        block_kind.push_back(2);
        c += 2;
      } else {
        mb.T.col(c++) = V.col(i).real().normalized();
        mb.eigenvalue.push_back(ev(i));
        block_kind.push_back(1);
      }
      continue;
    }
    // The cluster's invariant subspace: the eigenvalues in the smallest disc
    // around the members' mean that holds them (with a margin of 4x the
    // spread, at least 1e-6 |center|), moved to the top of the Schur form.
    int k = 0;
    std::complex<double> center = 0.0;
    for (int b : members) {
      k += size_of(idx[b]);
      center += ev(idx[b]).imag() > 0.0 ? 2.0 * ev(idx[b]).real() : ev(idx[b]);
    }
    center /= static_cast<double>(k);
    double spread = 0.0;
    for (int b : members) spread = std::max(spread, std::abs(ev(idx[b]) - center));
    const double radius = std::max(4.0 * spread, 1e-6 * std::abs(center));
    for (int i = 0; i < n; ++i) {
      if (std::abs(ev(i) - center) <= radius &&
          std::find_if(members.begin(), members.end(), [&](int b) {
            return idx[b] == i || (ev(idx[b]).imag() > 0.0 && ev(i) == std::conj(ev(idx[b])));
          }) == members.end()) {
        throw NumericalError("modal_basis: eigenvalue " + std::to_string(ev(i).real()) + " + " +
                             std::to_string(ev(i).imag()) + "i lies in the disc of a cluster of " +
                             std::to_string(k) + " (nearly) defective eigenvalues without belonging to it");
      }
    }
    const lapack::RealSchur sch =
        lapack::real_schur(p.F, [&](std::complex<double> z) { return std::abs(z - center) <= radius; });
    if (sch.n_selected != k) {
      throw NumericalError("modal_basis: the ordered Schur form isolates " + std::to_string(sch.n_selected) +
                           " eigenvalues near " + std::to_string(center.real()) + ", the cluster has " +
                           std::to_string(k));
    }
    mb.T.middleCols(c, k) = sch.U.leftCols(k);
    for (int b : members) {
      done[b] = true;
      mb.eigenvalue.push_back(ev(idx[b]));
      if (ev(idx[b]).imag() > 0.0) mb.eigenvalue.push_back(std::conj(ev(idx[b])));
    }
    block_kind.push_back(3);
    c += k;
  }
  if (c != n) throw NumericalError("modal_basis: eigenvalue bookkeeping failed");
  Eigen::FullPivLU<Eigen::MatrixXd> lu(mb.T);
  if (!lu.isInvertible()) throw NumericalError("modal_basis: the basis is singular (F defective beyond the clusters?)");
  mb.Tinv = lu.inverse();
  // Input-output balancing of the modal coordinates: each block's columns
  // times sigma_b = 2^round(log2(sqrt(||Tinv_b [G_u G_w]||_F / ||[H; H_D]
  // T_b||_F))), its rows of Tinv divided by it (powers of 2: exact).
  const int nb_blocks = static_cast<int>(mb.block_start.size());
  Eigen::MatrixXd G(n, p.Gu.cols() + p.Gw.cols()), Y(p.H.rows() + p.HD.rows(), n);
  G << p.Gu, p.Gw;
  Y << p.H, p.HD;
  for (int bi = 0; bi < nb_blocks; ++bi) {
    const int c0 = mb.block_start[bi], k = (bi + 1 < nb_blocks ? mb.block_start[bi + 1] : n) - c0;
    const double in = (mb.Tinv.middleRows(c0, k) * G).norm(), out = (Y * mb.T.middleCols(c0, k)).norm();
    if (!(in > 0.0) || !(out > 0.0) || !std::isfinite(in / out)) continue;
    const double sigma = std::exp2(std::round(0.5 * std::log2(in / out)));
    mb.T.middleCols(c0, k) *= sigma;
    mb.Tinv.middleRows(c0, k) /= sigma;
  }
  // Structural share of each block by its participation factors |w_ik v_ki|
  // (left and right eigenvectors; scaling-invariant), summed over the
  // displacement and velocity states: the gust and lag poles drive the
  // structure (large right-eigenvector entries there) but do not belong to
  // it. For a 2x2 block, v = T_b z and w^H = y^H Tinv_b from the eigenvectors
  // of the block Tinv_b F T_b (y^H z = 1); for a cluster, the diagonal of its
  // spectral projector T_b Tinv_b.
  mb.structural_share.assign(n, 1.0);
  if (!p.kinds.empty()) {
    for (size_t bi = 0; bi < mb.block_start.size(); ++bi) {
      const int c0 = mb.block_start[bi];
      const int k = (bi + 1 < mb.block_start.size() ? mb.block_start[bi + 1] : n) - c0;
      Eigen::VectorXd pf(n);
      if (block_kind[bi] == 2) {
        const Eigen::MatrixXd Tb = mb.T.middleCols(c0, 2), Wb = mb.Tinv.middleRows(c0, 2);
        Eigen::EigenSolver<Eigen::MatrixXd> e2(Wb * p.F * Tb);
        const Eigen::MatrixXcd Z = e2.eigenvectors(), Zinv = Z.inverse();
        const Eigen::MatrixXcd v = Tb.cast<std::complex<double>>() * Z, w = Zinv * Wb.cast<std::complex<double>>();
        for (int r = 0; r < n; ++r) pf(r) = std::abs(v(r, 0) * w(0, r));
      } else {
        for (int r = 0; r < n; ++r) pf(r) = std::abs(mb.T.row(r).segment(c0, k).dot(mb.Tinv.col(r).segment(c0, k)));
      }
      double sh = 0, total = pf.sum();
      for (int r = 0; r < n; ++r) {
        if (p.kinds[r] == StateKind::kDisplacement || p.kinds[r] == StateKind::kVelocity) sh += pf(r);
      }
      for (int j = 0; j < k; ++j) mb.structural_share[c0 + j] = total > 0 ? sh / total : 0.0;
    }
  }
  return mb;
}

SynthesisPlant transform(const SynthesisPlant& p, const ModalBasis& b) {
  SynthesisPlant t;
  t.F = b.Tinv * p.F * b.T;
  t.Gu = b.Tinv * p.Gu;
  t.Gw = b.Tinv * p.Gw;
  t.H = p.H * b.T;
  t.HD = p.HD * b.T;
  return t;
}

std::vector<int> default_key_states(const ModalBasis& b, int order) {
  const int n = static_cast<int>(b.eigenvalue.size());
  if (order <= 0 || order > n) {
    throw InvalidInput("default_key_states: order " + std::to_string(order) + " for a plant of order " +
                       std::to_string(n));
  }
  std::vector<int> keys;
  // Structural oscillatory blocks, lowest frequency first (columns are ordered by |lambda|).
  for (int c = 0; c + 1 < n && static_cast<int>(keys.size()) + 2 <= order; ++c) {
    if (b.eigenvalue[c].imag() > 1e-6 * std::abs(b.eigenvalue[c]) && b.structural_share[c] >= 0.5) {
      keys.push_back(c);
      keys.push_back(c + 1);
      ++c;
    }
  }
  for (int c = 0; c < n && static_cast<int>(keys.size()) < order; ++c) {
    if (std::find(keys.begin(), keys.end(), c) != keys.end()) continue;
    if (b.eigenvalue[c].imag() == 0.0 && b.structural_share[c] >= 0.5) keys.push_back(c);
  }
  for (int c = 0; c < n && static_cast<int>(keys.size()) < order; ++c) {
    if (std::find(keys.begin(), keys.end(), c) == keys.end()) keys.push_back(c);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

Controller truncate_controller(const Controller& k, const std::vector<int>& keys) {
  Controller t;
  t.A = select_cols(select_rows(k.A, keys), keys);
  t.B = select_rows(k.B, keys);
  t.C = select_cols(k.C, keys);
  t.D = k.D.size() ? k.D : Eigen::MatrixXd::Zero(k.C.rows(), k.B.cols());
  return t;
}

Controller residualize_controller(const Controller& k, const std::vector<int>& keys) {
  std::vector<int> rest;
  for (int i = 0; i < k.order(); ++i) {
    if (std::find(keys.begin(), keys.end(), i) == keys.end()) rest.push_back(i);
  }
  const Eigen::MatrixXd A11 = select_cols(select_rows(k.A, keys), keys), A12 = select_cols(select_rows(k.A, keys), rest),
                        A21 = select_cols(select_rows(k.A, rest), keys), A22 = select_cols(select_rows(k.A, rest), rest);
  const Eigen::MatrixXd B1 = select_rows(k.B, keys), B2 = select_rows(k.B, rest);
  const Eigen::MatrixXd C1 = select_cols(k.C, keys), C2 = select_cols(k.C, rest);
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(A22);
  if (!(lu.rcond() > 1e-14)) throw NumericalError("residualize_controller: the residualized block is singular");
  Controller r;
  r.A = A11 - A12 * lu.solve(A21);
  r.B = B1 - A12 * lu.solve(B2);
  r.C = C1 - C2 * lu.solve(A21);
  r.D = (k.D.size() ? k.D : Eigen::MatrixXd::Zero(k.C.rows(), k.B.cols())) - C2 * lu.solve(B2);
  return r;
}

LoopAnalysis loop_analysis(const SynthesisPlant& p, const Controller& k, double wmin, double wmax, int points) {
  if (p.Gu.cols() != 1 || p.H.rows() != 1) {
    throw InvalidInput("loop_analysis: margins are computed for a single-input single-output loop; the "
                       "plant has " + std::to_string(p.Gu.cols()) + " controls and " + std::to_string(p.H.rows()) +
                       " sensors");
  }
  auto L = [&](double w) {
    const std::complex<double> s(0.0, w);
    const int n = p.n(), m = k.order();
    const Eigen::MatrixXcd Pp = p.H.cast<std::complex<double>>() *
                                (s * Eigen::MatrixXcd::Identity(n, n) - p.F.cast<std::complex<double>>())
                                    .partialPivLu()
                                    .solve(p.Gu.cast<std::complex<double>>());
    std::complex<double> K = k.D.size() ? k.D(0, 0) : 0.0;
    if (m > 0) {
      K += (k.C.cast<std::complex<double>>() *
            (s * Eigen::MatrixXcd::Identity(m, m) - k.A.cast<std::complex<double>>())
                .partialPivLu()
                .solve(k.B.cast<std::complex<double>>()))(0, 0);
    }
    return -K * Pp(0, 0);
  };
  LoopAnalysis out;
  out.omega.resize(points);
  out.loop.resize(points);
  for (int i = 0; i < points; ++i) {
    out.omega(i) = wmin * std::pow(wmax / wmin, double(i) / (points - 1));
    out.loop(i) = L(out.omega(i));
  }
  auto refine = [&](double a, double b, const std::function<double(std::complex<double>)>& g) {
    double ga = g(L(a));
    for (int it = 0; it < 60; ++it) {
      const double mid = std::sqrt(a * b);
      const double gm = g(L(mid));
      if ((gm > 0) == (ga > 0)) {
        a = mid;
        ga = gm;
      } else {
        b = mid;
      }
    }
    return std::sqrt(a * b);
  };
  const auto im = [](std::complex<double> z) { return z.imag(); };
  const auto mag = [](std::complex<double> z) { return std::abs(z) - 1.0; };
  for (int i = 0; i + 1 < points; ++i) {
    const std::complex<double> a = out.loop(i), b = out.loop(i + 1);
    if ((a.imag() > 0) != (b.imag() > 0)) {
      const double w = refine(out.omega(i), out.omega(i + 1), im);
      const std::complex<double> z = L(w);
      if (z.real() < 0) out.gain_margins_db.push_back({20.0 * std::log10(1.0 / -z.real()), w});
    }
    if ((std::abs(a) > 1) != (std::abs(b) > 1)) {
      const double w = refine(out.omega(i), out.omega(i + 1), mag);
      double pm = std::arg(L(w)) * 180.0 / kPi + 180.0;
      if (pm > 180.0) pm -= 360.0;
      out.phase_margins_deg.push_back({pm, w});
    }
  }
  return out;
}

RmsValues closed_loop_rms(const SynthesisPlant& p, const SynthesisWeights& w, const Controller& k,
                          const Eigen::RowVectorXd& delta_row, const Eigen::RowVectorXd& delta_rate_row) {
  const int n = p.n(), m = k.order();
  const Eigen::MatrixXd Fa = closed_loop(p, k);
  const lapack::RealSchur schur = lapack::real_schur(Fa);
  if (!(max_real_part(schur.eigenvalues) < 0.0)) {
    throw InvalidInput("closed_loop_rms: the closed loop is unstable; steady-state rms values do not exist");
  }
  Eigen::MatrixXd GRG = Eigen::MatrixXd::Zero(n + m, n + m);
  GRG.topLeftCorner(n, n) = p.Gw * w.Rw * p.Gw.transpose();
  GRG.bottomRightCorner(m, m) = k.B * w.Rv * k.B.transpose();
  if (k.D.size() && k.D.norm() > 0) {  // u = ... + D v feeds sensor noise into the plant
    const Eigen::MatrixXd GD = p.Gu * k.D;
    GRG.topLeftCorner(n, n) += GD * w.Rv * GD.transpose();
    GRG.topRightCorner(n, m) = GD * w.Rv * k.B.transpose();
    GRG.bottomLeftCorner(m, n) = GRG.topRightCorner(n, m).transpose();
  }
  const Eigen::MatrixXd X = solve_lyapunov(schur, GRG, LyapunovForm::kControllability);
  RmsValues r;
  Eigen::MatrixXd Cu(1, n + m);  // noise-free part of u = D H x + C x_c
  const Eigen::MatrixXd D = k.D.size() ? k.D : Eigen::MatrixXd::Zero(1, p.H.rows());
  Cu << (D * p.H).row(0), k.C.row(0);
  r.u = std::sqrt(std::max(0.0, (Cu * X * Cu.transpose())(0, 0)));
  Eigen::MatrixXd Cy = Eigen::MatrixXd::Zero(1, n + m);
  Cy.leftCols(n) = p.H.row(0);
  r.sensor = std::sqrt(std::max(0.0, (Cy * X * Cy.transpose())(0, 0)));
  auto rms_of = [&](const Eigen::RowVectorXd& row) {
    if (row.size() == 0) return 0.0;
    return std::sqrt(std::max(0.0, (row * X.topLeftCorner(n, n) * row.transpose())(0, 0)));
  };
  r.delta = rms_of(delta_row);
  r.delta_rate = rms_of(delta_rate_row);
  return r;
}

TransferFunctionForm controller_transfer_function(const Controller& k) {
  TransferFunctionForm tf;
  const int m = k.order();
  Eigen::EigenSolver<Eigen::MatrixXd> es(k.A, false);
  for (int i = 0; i < m; ++i) tf.poles.push_back(es.eigenvalues()(i));
  const double d = k.D.size() ? k.D(0, 0) : 0.0;
  // Zeros: finite generalized eigenvalues of the Rosenbrock pencil
  // ([A B; C D], [I 0; 0 0]).
  Eigen::MatrixXd P(m + 1, m + 1), E = Eigen::MatrixXd::Zero(m + 1, m + 1);
  P << k.A, k.B.col(0), k.C.row(0), d;
  E.topLeftCorner(m, m).setIdentity();
  Eigen::GeneralizedEigenSolver<Eigen::MatrixXd> ges(P, E, false);
  const Eigen::VectorXcd al = ges.alphas();
  const Eigen::VectorXd be = ges.betas();
  const double scale = P.norm();
  for (int i = 0; i < al.size(); ++i) {
    if (std::abs(be(i)) > 1e-10 * std::abs(al(i)) && std::abs(be(i)) > 1e-14 * scale) tf.zeros.push_back(al(i) / be(i));
  }
  if (d != 0.0) {
    tf.gain = d;
  } else {
    const int r = m - static_cast<int>(tf.zeros.size());
    Eigen::MatrixXd v = k.B.col(0);
    for (int i = 1; i < r; ++i) v = k.A * v;
    tf.gain = (k.C.row(0) * v)(0, 0);
  }
  return tf;
}

}  // namespace ase
