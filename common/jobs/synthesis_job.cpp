#include "jobs/synthesis_job.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "core/errors.h"
#include "core/checks.h"
#include "aeroelastic/flutter.h"
#include "io/json.h"

namespace ase {
namespace {

std::string fmt_g(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}

double spectral_abscissa(const Eigen::MatrixXd& A) {
  return max_real_part(Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues());
}

SynthesisPlant plant_at(const AseModel& m, double q) {
  return plant_from_state_space(assemble(m, FlightCondition{m.flight.velocity, q}),
                                static_cast<int>(m.controls.size()));
}

// Lowest q above q_lo at which the closed loop with k fixed is unstable, by
// a grid to q_hi and bisection; nullopt when stable up to q_hi.
std::optional<double> closed_loop_flutter_q(const AseModel& m, const ModalBasis& basis, const Controller& k,
                                            double q_from, double q_hi) {
  auto unstable = [&](double q) {
    const SynthesisPlant p = transform(plant_at(m, q), basis);
    return spectral_abscissa(closed_loop(p, k)) >= 0.0;
  };
  if (unstable(q_from)) return std::nullopt;
  const int points = 40;
  double prev = q_from;
  for (int i = 1; i <= points; ++i) {
    const double q = q_from + (q_hi - q_from) * i / points;
    if (unstable(q)) {
      double lo = prev, hi = q;
      for (int it = 0; it < 40 && hi - lo > 1e-6 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        (unstable(mid) ? hi : lo) = mid;
      }
      return 0.5 * (lo + hi);
    }
    prev = q;
  }
  return std::nullopt;
}

nlohmann::json complex_list(const std::vector<std::complex<double>>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& z : v) a.push_back({z.real(), z.imag()});
  return a;
}

nlohmann::json margins_json(const std::vector<Margin>& ms) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& m : ms) a.push_back({{"value", m.value}, {"frequency", m.frequency}});
  return a;
}

// Command pulse of 1 degree for 0.01 s at the actuator command, RK4 with
// h = 1e-4 s over 1 s; returns peaks and a 2 ms time history of the
// surface (delta, its rate), the control u (controller output + pulse) and
// the sensor.
nlohmann::json pulse_response(const SynthesisPlant& p, const Controller& k, const Eigen::RowVectorXd& delta_row,
                              const Eigen::RowVectorXd& delta_rate_row) {
  const int n = p.n(), m = k.order();
  const Eigen::MatrixXd Fa = closed_loop(p, k);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n + m);
  b.head(n) = p.Gu.col(0);
  const double amp = kPi / 180.0, width = 0.01, h = 1e-4, T = 1.0;
  auto f = [&](double t, const Eigen::VectorXd& x) {
    return (Fa * x + b * ((t < width) ? amp : 0.0)).eval();
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n + m);
  nlohmann::json t_s = nlohmann::json::array(), delta = t_s, rate = t_s, y = t_s, u = t_s;
  double peak_delta = 0, peak_y = 0;
  const int steps = static_cast<int>(T / h + 0.5);
  for (int i = 0; i <= steps; ++i) {
    const double t = i * h;
    const double d = delta_row.size() ? (delta_row * x.head(n))(0, 0) : 0.0;
    const double yy = (p.H.row(0) * x.head(n))(0, 0);
    peak_delta = std::max(peak_delta, std::abs(d));
    peak_y = std::max(peak_y, std::abs(yy));
    if (i % 20 == 0) {
      t_s.push_back(t);
      delta.push_back(d * 180.0 / kPi);
      rate.push_back(delta_rate_row.size() ? (delta_rate_row * x.head(n))(0, 0) * 180.0 / kPi : 0.0);
      y.push_back(yy);
      // The controller's output u = C x_c + D y, plus the command pulse.
      double uu = (t < width) ? amp : 0.0;
      if (m > 0) uu += (k.C.row(0) * x.tail(m))(0, 0);
      if (k.D.size()) uu += k.D(0, 0) * yy;
      u.push_back(uu * 180.0 / kPi);
    }
    if (i == steps) break;
    const Eigen::VectorXd k1 = f(t, x), k2 = f(t + h / 2, x + h / 2 * k1), k3 = f(t + h / 2, x + h / 2 * k2),
                          k4 = f(t + h, x + h * k3);
    x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return {{"t", t_s}, {"delta_deg", delta}, {"delta_rate_deg_s", rate}, {"u_deg", u}, {"sensor", y},
          {"peak_delta_deg", peak_delta * 180.0 / kPi},
          {"peak_sensor", peak_y}, {"final_sensor", std::abs(y.back().get<double>())}};
}

}  // namespace

nlohmann::json run_synthesize_job(const AseModel& model, const SynthesizeJob& job, const JobControl* ctl) {
  const std::string ctx = "synthesize";
  model.validate(ctx);
  if (model.form != AseForm::kNasa) {
    throw InvalidInput(ctx + ": the plant must be of the nasa form (actuator transfer function, gust, noise "
                       "inputs: ase-client generate goland --form nasa); this model is of the " +
                       to_string(model.form) + " form");
  }
  if (model.controls.size() != 1) {
    throw InvalidInput(ctx + ": one control surface is supported (margins of the SISO loop); the model has " +
                       std::to_string(model.controls.size()));
  }
  if (job.order < 1) throw InvalidInput(ctx + ": SynthesizeJob::order must be >= 1");
  for (double r : job.Ru) {
    if (!(r >= 0.0) || !std::isfinite(r)) throw InvalidInput(ctx + ": every R_u must be >= 0");
  }
  for (double v : {job.Q1, job.Q2, job.Rw, job.Rv}) {
    if (!(v > 0.0) || !std::isfinite(v)) throw InvalidInput(ctx + ": Q1, Q2, R_w and R_v must be > 0");
  }
  const double V = model.flight.velocity;
  // Open-loop flutter q at the model's V (the root locus of [N] Fig. 4).
  FlutterOptions fo;
  fo.variable = SweepVariable::kDynamicPressure;
  fo.from = 0.0;
  fo.to = 10.0 * std::max(model.flight.dynamic_pressure, 1000.0);
  fo.points = 200;
  const FlutterResult fr = [&] {
    TimedStage t(ctl, "open-loop flutter (root locus over q)");
    return analyze_flutter(model, fo, nullptr, nullptr);
  }();
  std::optional<double> q_flutter;
  if (fr.flutter) q_flutter = fr.flutter->dynamic_pressure;
  double qd;
  if (job.design_q) {
    qd = *job.design_q;
  } else {
    if (!q_flutter) {
      throw InvalidInput(ctx + ": no open-loop flutter crossing below q = " + std::to_string(fo.to) +
                         " Pa at V = " + std::to_string(V) + " m/s; give SynthesizeJob::design_q");
    }
    qd = job.design_q_factor * *q_flutter;
  }
  if (!(qd > 0.0) || !std::isfinite(qd)) throw InvalidInput(ctx + ": the design q must be > 0");
  if (ctl) ctl->report(0.02, "open-loop flutter located");

  const SynthesisPlant phys = plant_at(model, qd);
  const int Ns = phys.n();
  if (job.order > Ns) throw InvalidInput(ctx + ": SynthesizeJob::order " + std::to_string(job.order) + " exceeds the plant order " + std::to_string(Ns));
  const ModalBasis basis = modal_basis(phys);
  const SynthesisPlant plant = transform(phys, basis);
  // Surface deflection and rate (the first two actuator states, xi_C and
  // xi_C') over the modal states z: the rows of T (x = T z).
  Eigen::RowVectorXd delta_row, delta_rate_row;
  for (int i = 0; i + 1 < Ns; ++i) {
    if (!phys.kinds.empty() && phys.kinds[i] == StateKind::kActuator) {
      delta_row = basis.T.row(i);
      delta_rate_row = basis.T.row(i + 1);
      break;
    }
  }
  std::vector<int> keys = job.key_states.empty() ? default_key_states(basis, job.order) : job.key_states;
  if (static_cast<int>(keys.size()) != job.order) {
    throw InvalidInput(ctx + ": " + std::to_string(keys.size()) + " key states for order " + std::to_string(job.order));
  }
  SynthesisWeights w;
  w.Q1 = Eigen::MatrixXd::Constant(1, 1, job.Q1);
  w.Q2 = Eigen::MatrixXd::Constant(1, 1, job.Q2);
  w.Rw = Eigen::MatrixXd::Identity(phys.Gw.cols(), phys.Gw.cols()) * job.Rw;
  w.Rv = Eigen::MatrixXd::Identity(phys.H.rows(), phys.H.rows()) * job.Rv;

  // The physical-coordinate plant with the controller expressed in modal
  // coordinates: analyses use the modal plant (same input-output behaviour).
  auto analyze = [&](const Controller& k, nlohmann::json& d) {
    const double sa = spectral_abscissa(closed_loop(plant, k));
    d["closed_loop_stable"] = sa < 0.0;
    d["closed_loop_spectral_abscissa"] = sa;
    const TransferFunctionForm tf = controller_transfer_function(k);
    StateSpace ks = make_state_space(k.A, k.B, k.C, k.D);
    d["controller"] = state_space_to_json(ks);
    d["controller"]["zeros"] = complex_list(tf.zeros);
    d["controller"]["poles"] = complex_list(tf.poles);
    d["controller"]["gain"] = tf.gain;
    TimedStage analysis_stage(ctl, "margins, rms, closed-loop flutter, pulse response");
    const LoopAnalysis la = loop_analysis(plant, k);
    d["gain_margins_db"] = margins_json(la.gain_margins_db);
    d["phase_margins_deg"] = margins_json(la.phase_margins_deg);
    nlohmann::json nyq = nlohmann::json::array();
    for (int i = 0; i < la.omega.size(); i += 4) nyq.push_back({la.omega(i), la.loop(i).real(), la.loop(i).imag()});
    d["nyquist"] = nyq;  // [omega, Re L, Im L], every 4th grid point (100 per decade)
    if (sa < 0.0) {
      const RmsValues r = closed_loop_rms(plant, w, k, delta_row, delta_rate_row);
      d["rms"] = {{"u", r.u * 180.0 / kPi},
                  {"delta", r.delta * 180.0 / kPi},
                  {"delta_rate", r.delta_rate * 180.0 / kPi},
                  {"sensor", r.sensor}};
      d["rms_units"] = "u, delta in deg, delta_rate in deg/s, sensor in m/s^2";
      const std::optional<double> qf = closed_loop_flutter_q(model, basis, k, qd, 3.0 * qd);
      d["closed_loop_flutter_q"] = qf ? nlohmann::json(*qf) : nlohmann::json(nullptr);
      d["pulse_response"] = pulse_response(plant, k, delta_row, delta_rate_row);
    } else {
      d["rms"] = nullptr;
      d["closed_loop_flutter_q"] = nullptr;
    }
  };

  nlohmann::json designs = nlohmann::json::array();
  auto has = [&](const std::string& m) {
    return std::find(job.methods.begin(), job.methods.end(), m) != job.methods.end();
  };
  const int nru = static_cast<int>(job.Ru.size());
  for (int ri = 0; ri < nru; ++ri) {
    const double ru = job.Ru[ri];
    const Eigen::MatrixXd Ru = Eigen::MatrixXd::Constant(1, 1, ru);
    if (ctl) ctl->check("the controller synthesis");
    const LqgDesign lqg = [&] {
      TimedStage t(ctl, "LQG design (two Riccati equations)");
      return design_lqg(plant, w, Ru);
    }();
    const double J_lqg_cov = evaluate_cost(plant, w, Ru, lqg.controller).J;
    auto base = [&](const std::string& method, int order) {
      return nlohmann::json{{"method", method}, {"order", order}, {"R_u", ru}};
    };
    if (has("lqg")) {
      nlohmann::json d = base("lqg", Ns);
      d["J"] = J_lqg_cov;
      d["J_riccati"] = lqg.J;
      d["iterations"] = 0;
      d["J_history"] = nlohmann::json::array({J_lqg_cov});
      analyze(lqg.controller, d);
      designs.push_back(d);
    }
    if (has("truncated") || has("residualized")) {
      for (const std::string method : {"truncated", "residualized"}) {
        if (!has(method)) continue;
        nlohmann::json d = base(method, job.order);
        try {
          const Controller k = method == "truncated" ? truncate_controller(lqg.controller, keys)
                                                     : residualize_controller(lqg.controller, keys);
          const CostEvaluation e = evaluate_cost(plant, w, Ru, k);
          d["J"] = e.stable ? nlohmann::json(e.J) : nlohmann::json(nullptr);
          d["iterations"] = 0;
          d["J_history"] = nlohmann::json::array();
          analyze(k, d);
        } catch (const std::exception& ex) {
          d["error"] = ex.what();
        }
        designs.push_back(d);
      }
    }
    // The full LQG controller reduced by closed-loop frequency-weighted
    // balanced truncation (control/closed_loop.h): a design of its own, and
    // the reoptimization's start when it stabilizes.
    std::optional<Controller> balanced;
    std::string balanced_error;
    Eigen::VectorXd sigma;
    if (has("balanced") || (has("reoptimized") && job.reoptimize_from_balanced)) {
      try {
        TimedStage t(ctl, "closed-loop balanced controller reduction");
        balanced = balanced_controller(plant, lqg.controller, job.order, &sigma);
      } catch (const std::exception& ex) {
        balanced_error = ex.what();
      }
    }
    if (has("balanced")) {
      nlohmann::json d = base("balanced", job.order);
      try {
        if (!balanced) throw InvalidInput(balanced_error);
        const Controller& k = *balanced;
        const CostEvaluation e = evaluate_cost(plant, w, Ru, k);
        d["J"] = e.stable ? nlohmann::json(e.J) : nlohmann::json(nullptr);
        d["J_lqg"] = J_lqg_cov;
        d["iterations"] = 0;
        d["J_history"] = nlohmann::json::array();
        d["weighted_hsv"] = std::vector<double>(sigma.data(), sigma.data() + sigma.size());
        d["weights"] = "closed loop: (I - K G)^-1 (K - K_r) (I - G K)^-1, on the full LQG controller";
        analyze(k, d);
      } catch (const std::exception& ex) {
        d["error"] = ex.what();
        d["J"] = nullptr;
        d["closed_loop_stable"] = false;
      }
      designs.push_back(d);
    }
    if (has("reoptimized")) {
      nlohmann::json d = base("reoptimized", job.order);
      const ReducedOrderProblem prob(plant, w, Ru, keys);
      Eigen::MatrixXd B, C;
      std::string start = "eqs 21-23 at the design point";
      OptimizeResult opt;
      int iterations = 0, evaluations = 0, steps = 0;
      prob.initial(lqg, &B, &C);
      bool ok = prob.evaluate(B, C).stable;
      if (!ok) {
        // [N] step 5 says: another R_u or other key states. A start that does
        // not depend on luck: a two-stage continuation. (1) With a cheap
        // control weight Q2 / 1e4 the optimal controller damps the flutter
        // mode strongly, so walking q from below the open-loop flutter q
        // (0.8 q_f, where the truncated LQG controller of the stable plant
        // stabilizes) up to the design q keeps a stability margin; (2) at the
        // design q, walk Q2 back up to its design value (every optimum on the
        // way stabilizes the unstable plant, and the path is continuous).
        // Steps that lose stability are halved.
        const double q0 = q_flutter ? 0.8 * *q_flutter : 0.5 * qd;
        SynthesisWeights wc = w;
        const double cheap = 1e-4;
        wc.Q2 = w.Q2 * cheap;
        // The continuation runs at R_u = 0: F_a does not depend on R_u, so
        // its end point stabilizes the design plant for every R_u and the
        // final optimization below starts from it.
        const Eigen::MatrixXd Ru0 = Eigen::MatrixXd::Zero(1, 1);
        const SynthesisPlant p0 = transform(plant_at(model, q0), basis);
        ReducedOrderProblem pr0(p0, wc, Ru0, keys);
        pr0.initial(design_lqg(p0, wc, Ru0), &B, &C);
        if (!pr0.evaluate(B, C).stable) {
          throw InvalidInput(ctx + ": the truncated LQG controller does not stabilize the plant even at q = " +
                             std::to_string(q0) + " Pa; choose other key states (SynthesizeJob::key_states)");
        }
        // Each step only has to track the path of stabilizing optima: at most
        // 60 iterations, [N]'s rule with 1e-5 J_0 (the final optimization
        // below uses job.optimizer).
        OptimizeOptions so = job.optimizer;
        so.max_iterations = std::min(so.max_iterations, 60);
        so.tolerance = std::max(so.tolerance, 1e-5);
        so.newton_refinement = false;
        auto walk = [&](auto make_problem, double from, double to, bool geometric, const char* what) {
          double x = from;
          double dx = geometric ? std::pow(to / from, 1.0 / job.continuation_steps) : (to - from) / job.continuation_steps;
          while (geometric ? x < to * (1 - 1e-12) : x < to) {
            if (ctl) ctl->check("the continuation");
            const double xn = geometric ? std::min(to, x * dx) : std::min(to, x + dx);
            const ReducedOrderProblem prn = make_problem(xn);
            if (!prn.evaluate(B, C).stable) {
              dx = geometric ? std::sqrt(dx) : 0.5 * dx;
              if ((geometric && dx < 1.0 + 1e-6) || (!geometric && dx < 1e-6 * to)) {
                throw InvalidInput(ctx + ": the continuation in " + what + " lost stability near " +
                                   std::to_string(x));
              }
              continue;
            }
            TimedStage t(ctl, "continuation (optimizer)");
            const OptimizeResult r = optimize_controller(prn, B, C, so, nullptr);
            B = r.B;
            C = r.C;
            iterations += r.iterations;
            evaluations += r.evaluations;
            x = xn;
            ++steps;
          }
        };
        walk([&](double q) {
               return ReducedOrderProblem(q == qd ? plant : transform(plant_at(model, q), basis), wc, Ru0, keys);
             },
             q0, qd, false, "q");
        walk([&](double f) {
               SynthesisWeights wf = w;
               wf.Q2 = w.Q2 * f;
               return ReducedOrderProblem(plant, wf, Ru0, keys);
             },
             cheap, 1.0, true, "Q2");
        start = "continuation at R_u = 0: q from " + std::to_string(q0) + " Pa (0.8 x open-loop flutter q) to the "
                "design q at Q2 x 1e-4, then Q2 up to its design value (" + std::to_string(steps) +
                " re-optimized steps)";
      }
      const JobControl inner =
          sub_range(ctl, 0.05 + 0.9 * ri / nru, 0.05 + 0.9 * (ri + 1) / nru,
                    "R_u " + std::to_string(ri + 1) + "/" + std::to_string(nru) + ": ", SubStage::kPrefix);
      {
        TimedStage t(ctl, "optimizer at the design q");
        opt = optimize_controller(prob, B, C, job.optimizer, ctl ? &inner : nullptr);
      }
      // A second start: the balanced controller in eq 24's structure (the
      // same transfer function, so the same J, when it stabilizes). Both
      // runs are kept apart and the lower J is the design: on the 25-state
      // plant at 1.3 q_f the balanced start needs 35 + 6 iterations where
      // [N]'s needs 302 + 14 for the same J, but at 1.44 q_f, R_u = 4e-4, it
      // ends in another local minimum (+11.9% against +8.7% above LQG).
      nlohmann::json balanced_start = {{"used", false}};
      nlohmann::json paper_start = {{"start", start},
                                    {"J", opt.J},
                                    {"iterations", opt.iterations + iterations},
                                    {"newton_steps", opt.newton_steps},
                                    {"evaluations", opt.evaluations + evaluations},
                                    {"continuation_steps", steps}};
      int extra_iterations = 0, extra_evaluations = 0;
      if (job.reoptimize_from_balanced) {
        Eigen::MatrixXd Bb, Cb;
        if (!balanced) {
          balanced_start["why_not"] = "no balanced controller: " + balanced_error;
        } else if (!(evaluate_cost(plant, w, Ru, *balanced).stable)) {
          balanced_start["why_not"] = "the balanced controller does not stabilize the plant";
        } else {
          const ReducedOrderProblem::Realization z = prob.realize(*balanced, &Bb, &Cb);
          balanced_start["subspaces_tried"] = z.subspaces;
          if (!z.found) {
            balanced_start["why_not"] = z.why;
          } else if (!prob.evaluate(Bb, Cb).stable) {
            balanced_start["why_not"] = "its eq 24 realization does not stabilize (rounding; cond T " + fmt_g(z.cond_T) + ")";
          } else {
            OptimizeResult ob;
            {
              TimedStage t(ctl, "optimizer at the design q (from the balanced controller)");
              ob = optimize_controller(prob, Bb, Cb, job.optimizer, nullptr);
            }
            balanced_start = {{"used", true},
                              {"cond_T", z.cond_T},
                              {"realization_residual", z.residual},
                              {"subspaces_tried", z.subspaces},
                              {"J_start", prob.evaluate(Bb, Cb).J},
                              {"J", ob.J},
                              {"iterations", ob.iterations},
                              {"newton_steps", ob.newton_steps},
                              {"evaluations", ob.evaluations},
                              {"converged", ob.converged}};
            if (ob.J < opt.J) {
              // The balanced start's run is the design; [N]'s counts as extra work.
              extra_iterations = opt.iterations + iterations;
              extra_evaluations = opt.evaluations + evaluations;
              opt = ob;
              iterations = evaluations = 0;
              steps = 0;
              start = "the closed-loop balanced controller in eq 24's structure (T of the Riccati equation "
                      "T A_b - P T + T Q T - S = 0, cond " + fmt_g(z.cond_T) + ")";
            } else {
              extra_iterations = ob.iterations;
              extra_evaluations = ob.evaluations;
            }
          }
        }
      }
      if (ctl) ctl->report(0.05 + 0.9 * (ri + 0.99) / nru, "R_u " + std::to_string(ri + 1) + "/" + std::to_string(nru) + ": reoptimized controller found");
      d["J"] = opt.J;
      d["J_lqg"] = J_lqg_cov;
      d["iterations"] = opt.iterations + iterations;
      d["optimizer_iterations_at_design_q"] = opt.iterations;
      d["newton_steps"] = opt.newton_steps;
      d["evaluations"] = opt.evaluations + evaluations;  // J + gradient evaluations, continuation included
      d["continuation_steps"] = steps;                   // 0: eqs 21-23 stabilized at the design point
      d["J_history"] = opt.J_history;
      d["converged"] = opt.converged;
      d["stop_reason"] = opt.stop_reason;
      d["termination"] = to_string(opt.termination);
      d["start"] = start;
      d["starts"] = {{"paper", paper_start}, {"balanced", balanced_start}};
      d["other_start_iterations"] = extra_iterations;
      d["other_start_evaluations"] = extra_evaluations;
      d["key_states"] = keys;
      analyze(prob.controller(opt.B, opt.C), d);
      designs.push_back(d);
    }
    if (ctl) ctl->report(0.05 + 0.9 * (ri + 1) / nru, "R_u " + std::to_string(ri + 1) + " done");
  }
  nlohmann::json keys_desc = nlohmann::json::array();
  for (int k : keys) {
    keys_desc.push_back({{"column", k}, {"eigenvalue", {basis.eigenvalue[k].real(), basis.eigenvalue[k].imag()}}});
  }
  return {{"job", "synthesize"},
          {"model", {{"name", model.name}, {"modes", model.n_modes()}}},
          {"plant_order", Ns},
          {"velocity", V},
          {"open_loop_flutter_q", q_flutter ? nlohmann::json(*q_flutter) : nlohmann::json(nullptr)},
          {"open_loop_flutter_frequency", fr.flutter ? nlohmann::json(fr.flutter->frequency) : nlohmann::json(nullptr)},
          {"design_q", qd},
          {"weights", {{"Q1", job.Q1}, {"Q2", job.Q2}, {"R_w", job.Rw}, {"R_v", job.Rv}, {"R_u", job.Ru}}},
          {"key_states", keys_desc},
          {"optimizer", job.optimizer.method == OptimizerMethod::kBfgs ? "bfgs" : "conjugate-gradient"},
          {"designs", designs}};
}

}  // namespace ase
