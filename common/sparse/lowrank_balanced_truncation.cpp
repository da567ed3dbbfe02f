#include "sparse/lowrank_balanced_truncation.h"

#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/job_control.h"
#include "core/errors.h"
#include "core/blas_threads.h"
#include "linalg/lapack.h"
#include "reduction/square_root.h"

namespace ase {

LowRankSquareRoot lowrank_square_root(const SparseDescriptorModel& model, const SparseTimeScaledModel& ts,
                                      const Eigen::MatrixXd& Zc, const Eigen::MatrixXd& Zo, const OrderRule& rule,
                                      const std::string& fn) {
  LowRankSquareRoot out;
  const SparseDescriptorModel& mt = ts.model;
  // 3. Square root: Z_o^T E~ Z_c = U S V^T.
  const Eigen::MatrixXd EZc = mt.identity_E() ? Zc : Eigen::MatrixXd(mt.E * Zc);
  const lapack::Svd svd = lapack::svd(Zo.transpose() * EZc);
  if (svd.s.size() == 0 || !(svd.s(0) > 0)) {
    throw NumericalError(fn + ": Z_o^T E Z_c is zero: no state is both controllable and observable");
  }
  const Eigen::VectorXd& s = svd.s;
  out.hsv = ts.beta * s;
  const int minimal = numerical_rank(s);
  // A reduced model needs at least one state to project onto.
  const int r = std::max(1, select_order(out.hsv, rule, 0, minimal, &out.notes));
  out.order = r;
  out.error_bound = truncation_bound(out.hsv, r);
  const SquareRootBases sr = square_root_bases(Zc, Zo, svd.U, svd.V, s, r);

  // 4. Back to the original coordinates and time units ([H] eq 63).
  const double c = std::sqrt(ts.alpha / ts.beta);
  out.V = ts.r.asDiagonal() * sr.T_r * c;
  out.W = ts.r.cwiseInverse().asDiagonal() * sr.T_l / c;
  canonicalize_signs(out.V, out.W, model.B, model.C);  // signs by a rule (square_root.h)
  const Eigen::MatrixXd EV = model.identity_E() ? out.V : Eigen::MatrixXd(model.E * out.V);
  const Eigen::MatrixXd Er = out.W.transpose() * EV;
  out.projected_E_deviation = (Er - Eigen::MatrixXd::Identity(r, r)).norm();
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(Er);
  StateSpace& red = out.reduced;
  red.A = lu.solve(out.W.transpose() * (model.A * out.V));
  red.B = lu.solve(out.W.transpose() * model.B);
  red.C = model.C * out.V;
  red.D = model.feedthrough();
  red.output_kind = model.output_kind;
  red.name = model.name.empty() ? std::string("reduced") : model.name + "_reduced";
  red.validate(fn + ": reduced model");
  return out;
}

LowRankBalancedTruncationResult lowrank_balanced_truncation(const SparseDescriptorModel& model,
                                                            const LowRankBalancedTruncationOptions& options,
                                                            const JobControl* ctl) {
  const std::string fn = "lowrank_balanced_truncation";
  model.validate(fn);
  if (!options.order && !options.hsv_tol && !options.error_bound) {
    throw InvalidInput(fn + ": no order rule: set options.order, options.hsv_tol or options.error_bound");
  }
  if (options.order && *options.order < 1) {
    throw InvalidInput(fn + ": options.order = " + std::to_string(*options.order) + " must be >= 1");
  }
  if (!options.order && options.hsv_tol && !(*options.hsv_tol >= 0)) {
    throw InvalidInput(fn + ": options.hsv_tol must be >= 0");
  }
  if (!options.order && !options.hsv_tol && !(*options.error_bound >= 0)) {
    throw InvalidInput(fn + ": options.error_bound must be >= 0");
  }
  if (!(options.alpha > 0) || !std::isfinite(options.alpha)) {
    std::ostringstream os;
    os << fn << ": options.alpha = " << options.alpha << " must be positive and finite";
    throw InvalidInput(os.str());
  }

  LowRankBalancedTruncationResult out;
  // 1. Recast in tau = alpha t.
  const SparseTimeScaledModel ts = time_scale(model, options.alpha);
  const SparseDescriptorModel& mt = ts.model;
  out.alpha = ts.alpha;
  out.beta = ts.beta;

  // 2. Both Gramian factors, sharing the shifts and the LU factors.
  ShiftedSparseSolver solver(mt.A, mt.E);
  // Projection shifts are new every iteration: keep few factors (each a
  // complex LU of n-state size; 32 of them were 1.2 GB at n = 1e5).
  if (options.adi.shift_strategy == AdiShiftStrategy::kProjection) solver.set_max_cached_factorizations(4);
  LowRankAdiOptions adi = options.adi;
  if (adi.shift_strategy == AdiShiftStrategy::kPenzl) {
    if (!model.identity_E()) {
      try {
        solver.solve_E(mt.B.col(0));
      } catch (const NumericalError& e) {
        throw InvalidInput(fn + ": E is singular; the low-rank ADI needs a nonsingular E (" + e.what() + ")");
      }
    }
    std::string notes;
    adi.shifts = penzl_shifts(solver, adi.penzl_kp, adi.penzl_km, adi.penzl_l0, &notes);
    adi.shift_strategy = AdiShiftStrategy::kGiven;
    out.notes = notes;
  }
  // A strategy that does not converge gets one retry with the other one
  // (projection <-> Penzl): neither is best on every pencil (projection
  // shifts stall on a 12-state oscillator chain, Penzl's cyclic set on the
  // observability Gramian of the FE wing); the retry is reported in notes.
  const AdiShiftStrategy requested = options.adi.shift_strategy;
  auto gramian = [&](ShiftedSparseSolver& s, const Eigen::MatrixXd& G, AdiEquation eq, const JobControl* sub,
                     const char* name, std::string* notes) {
    LowRankAdiResult first = lowrank_adi(s, G, eq, adi, sub);
    if (first.summary.converged()) return first;
    if (requested == AdiShiftStrategy::kGiven) throw NumericalError(first.summary.message);
    LowRankAdiOptions other = options.adi;
    if (requested == AdiShiftStrategy::kProjection) {
      std::string ignored;
      other.shifts = penzl_shifts(s, other.penzl_kp, other.penzl_km, other.penzl_l0, &ignored);
      other.shift_strategy = AdiShiftStrategy::kGiven;
    } else {
      other.shift_strategy = AdiShiftStrategy::kProjection;
    }
    *notes += std::string(notes->empty() ? "" : "; ") + name + ": " + to_string(requested) +
              " shifts did not converge (" + first.summary.message + "), retried with " +
              (requested == AdiShiftStrategy::kProjection ? "Penzl" : "projection") + " shifts";
    LowRankAdiResult retry = lowrank_adi(s, G, eq, other, sub);
    if (!retry.summary.converged()) throw NumericalError(retry.summary.message);
    return retry;
  };
  std::string notes_c, notes_o;
  // Projection shifts differ between the two equations, so a shared solver
  // saves almost nothing: when this job has the BLAS threads of two cores or
  // more, the two Gramians run on two threads instead, each with its own
  // solver (at most 4 factorizations each) and a single-threaded BLAS (two
  // ADI threads over two-thread BLAS calls were slower than one: rail_1357
  // 0.55-0.63 s against 0.33-0.35 s). With one BLAS thread (a server whose
  // workers share the cores, the points of a sweep) they run one after the
  // other on the shared solver.
  const int blas_threads = lapack::blas_threads();
  const bool parallel = requested == AdiShiftStrategy::kProjection && blas_threads >= 2;
  if (!parallel) {
    // Penzl's or given shifts are the same for both equations: one solver,
    // so the second Gramian reuses every factorization of the first.
    const JobControl ctl_c = sub_range(ctl, 0.05, 0.5, "low-rank ADI (controllability)", SubStage::kReplace);
    const JobControl ctl_o = sub_range(ctl, 0.5, 0.95, "low-rank ADI (observability)", SubStage::kReplace);
    if (ctl != nullptr) ctl->report(0.05, "low-rank ADI (controllability)");
    {
      TimedStage t(ctl, "low-rank ADI (controllability)");
      out.adi_c = gramian(solver, mt.B, AdiEquation::kControllability, ctl != nullptr ? &ctl_c : nullptr,
                          "controllability", &notes_c);
    }
    if (ctl != nullptr) ctl->report(0.5, "low-rank ADI (observability)");
    {
      TimedStage t(ctl, "low-rank ADI (observability)");
      out.adi_o = gramian(solver, mt.C, AdiEquation::kObservability, ctl != nullptr ? &ctl_o : nullptr,
                          "observability", &notes_o);
    }
  } else {
    const lapack::SingleThreadedBlas single_threaded_blas;
    ShiftedSparseSolver solver_o(mt.A, mt.E);
    solver_o.set_max_cached_factorizations(4);
    // Both report into one monotone progress, and either stops the other when
    // it fails; the caller's cancel flag is polled at every iteration.
    std::atomic<bool> stop{false};
    std::mutex mu;
    double fraction[2] = {0, 0}, shown = 0.05;
    auto control = [&](int which) {
      JobControl c;
      c.cancel = &stop;
      c.timings = ctl != nullptr ? ctl->timings : nullptr;
      c.progress = [&, which](double f, const std::string&) {
        if (ctl == nullptr) return;
        if (ctl->cancel != nullptr && ctl->cancel->load()) stop = true;
        std::lock_guard<std::mutex> lock(mu);
        fraction[which] = std::max(fraction[which], f);
        const double p = 0.05 + 0.45 * (fraction[0] + fraction[1]);
        if (p > shown) {
          shown = p;
          ctl->report(p, "low-rank ADI (both Gramians)");
        }
      };
      return c;
    };
    const JobControl ctl_c = control(0), ctl_o = control(1);
    if (ctl != nullptr) ctl->report(0.05, "low-rank ADI (both Gramians)");
    std::exception_ptr error_c, error_o;
    // One Gramian; a failure is kept for after the join and stops the other.
    auto run = [&](ShiftedSparseSolver& s, const Eigen::MatrixXd& G, AdiEquation eq, const JobControl* sub,
                   const char* name, std::string* notes, LowRankAdiResult* result, std::exception_ptr* error) {
      try {
        TimedStage t(ctl, std::string("low-rank ADI (") + name + ")");
        *result = gramian(s, G, eq, sub, name, notes);
      } catch (...) {
        *error = std::current_exception();
        stop = true;
      }
    };
    std::thread observability(run, std::ref(solver_o), std::cref(mt.C), AdiEquation::kObservability, &ctl_o,
                              "observability", &notes_o, &out.adi_o, &error_o);
    run(solver, mt.B, AdiEquation::kControllability, &ctl_c, "controllability", &notes_c, &out.adi_c, &error_c);
    observability.join();
    out.factorizations = solver_o.factorizations();
    // The error to report: not a Cancelled that one run caused in the other.
    const bool cancelled = ctl != nullptr && ctl->cancel != nullptr && ctl->cancel->load();
    auto is_cancel = [](const std::exception_ptr& e) {
      try {
        std::rethrow_exception(e);
      } catch (const Cancelled&) {
        return true;
      } catch (...) {
        return false;
      }
    };
    for (const std::exception_ptr& e : {error_c, error_o}) {
      if (e && (cancelled || !is_cancel(e))) std::rethrow_exception(e);
    }
    for (const std::exception_ptr& e : {error_c, error_o}) {
      if (e) std::rethrow_exception(e);
    }
  }
  for (const std::string* n : {&notes_c, &notes_o}) {
    if (!n->empty()) out.notes += std::string(out.notes.empty() ? "" : "; ") + *n;
  }
  out.factorizations += solver.factorizations();
  if (ctl != nullptr) ctl->check("low-rank balanced truncation");
  solver.clear();

  TimedStage projection_stage(ctl, "SVD and projection");
  LowRankSquareRoot sr = lowrank_square_root(model, ts, out.adi_c.Z, out.adi_o.Z, options.order_rule(), fn);
  out.reduced = std::move(sr.reduced);
  out.hsv = std::move(sr.hsv);
  out.order = sr.order;
  out.error_bound = sr.error_bound;
  out.V = std::move(sr.V);
  out.W = std::move(sr.W);
  out.projected_E_deviation = sr.projected_E_deviation;
  if (!sr.notes.empty()) out.notes += std::string(out.notes.empty() ? "" : "; ") + sr.notes;
  if (ctl != nullptr) ctl->report(1.0, "low-rank balanced truncation done");
  return out;
}

}  // namespace ase
