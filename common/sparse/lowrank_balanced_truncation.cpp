#include "sparse/lowrank_balanced_truncation.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "core/job_control.h"
#include "core/errors.h"
#include "linalg/lapack.h"
#include "reduction/square_root.h"

namespace ase {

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
  // Each ADI run reports its own progress in [0, 1]; map it to its share.
  const JobControl ctl_c = sub_range(ctl, 0.05, 0.5, "low-rank ADI (controllability)", SubStage::kReplace);
  const JobControl ctl_o = sub_range(ctl, 0.5, 0.95, "low-rank ADI (observability)", SubStage::kReplace);
  // A strategy that does not converge gets one retry with the other one
  // (projection <-> Penzl): neither is best on every pencil (projection
  // shifts stall on a 12-state oscillator chain, Penzl's cyclic set on the
  // observability Gramian of the FE wing); the retry is reported in notes.
  const AdiShiftStrategy requested = options.adi.shift_strategy;
  auto gramian = [&](const Eigen::MatrixXd& G, AdiEquation eq, const JobControl* sub, const char* name) {
    LowRankAdiResult first = lowrank_adi(solver, G, eq, adi, sub);
    if (first.summary.converged()) return first;
    if (requested == AdiShiftStrategy::kGiven) throw NumericalError(first.summary.message);
    LowRankAdiOptions other = options.adi;
    if (requested == AdiShiftStrategy::kProjection) {
      std::string notes;
      other.shifts = penzl_shifts(solver, other.penzl_kp, other.penzl_km, other.penzl_l0, &notes);
      other.shift_strategy = AdiShiftStrategy::kGiven;
    } else {
      other.shift_strategy = AdiShiftStrategy::kProjection;
    }
    out.notes += std::string(out.notes.empty() ? "" : "; ") + name + ": " + to_string(requested) +
                 " shifts did not converge (" + first.summary.message + "), retried with " +
                 (requested == AdiShiftStrategy::kProjection ? "Penzl" : "projection") + " shifts";
    LowRankAdiResult retry = lowrank_adi(solver, G, eq, other, sub);
    if (!retry.summary.converged()) throw NumericalError(retry.summary.message);
    return retry;
  };
  if (ctl != nullptr) ctl->report(0.05, "low-rank ADI (controllability)");
  {
    TimedStage t(ctl, "low-rank ADI (controllability)");
    out.adi_c = gramian(mt.B, AdiEquation::kControllability, ctl != nullptr ? &ctl_c : nullptr, "controllability");
  }
  if (ctl != nullptr) ctl->report(0.5, "low-rank ADI (observability)");
  {
    TimedStage t(ctl, "low-rank ADI (observability)");
    out.adi_o = gramian(mt.C, AdiEquation::kObservability, ctl != nullptr ? &ctl_o : nullptr, "observability");
  }
  if (ctl != nullptr) ctl->check("low-rank balanced truncation");
  solver.clear();

  TimedStage projection_stage(ctl, "SVD and projection");
  // 3. Square root: Z_o^T E~ Z_c = U S V^T.
  const Eigen::MatrixXd& Zc = out.adi_c.Z;
  const Eigen::MatrixXd& Zo = out.adi_o.Z;
  const Eigen::MatrixXd EZc = mt.identity_E() ? Zc : Eigen::MatrixXd(mt.E * Zc);
  const lapack::Svd svd = lapack::svd(Zo.transpose() * EZc);
  if (svd.s.size() == 0 || !(svd.s(0) > 0)) {
    throw NumericalError(fn + ": Z_o^T E Z_c is zero: no state is both controllable and observable");
  }
  const Eigen::VectorXd& s = svd.s;
  out.hsv = ts.beta * s;
  const int minimal = numerical_rank(s);
  std::string cap_note;
  // A reduced model needs at least one state to project onto.
  const int r = std::max(1, select_order(out.hsv, options.order_rule(), 0, minimal, &cap_note));
  if (!cap_note.empty()) out.notes += std::string(out.notes.empty() ? "" : "; ") + cap_note;
  out.order = r;
  out.error_bound = truncation_bound(out.hsv, r);
  const SquareRootBases sr = square_root_bases(Zc, Zo, svd.U, svd.V, s, r);
  const Eigen::MatrixXd& T_l = sr.T_l;
  const Eigen::MatrixXd& T_r = sr.T_r;

  // 4. Back to the original coordinates and time units ([H] eq 63).
  const double c = std::sqrt(ts.alpha / ts.beta);
  out.V = ts.r.asDiagonal() * T_r * c;
  out.W = ts.r.cwiseInverse().asDiagonal() * T_l / c;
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
  if (ctl != nullptr) ctl->report(1.0, "low-rank balanced truncation done");
  return out;
}

}  // namespace ase
