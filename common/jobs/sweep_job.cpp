// The sweep job, dense and sparse (jobs.h).
#include "jobs/jobs.h"

#include <Eigen/Eigenvalues>

#include <fstream>

#include "core/errors.h"
#include "reduction/frequency_response.h"
#include "io/json.h"
#include "io/mat.h"
#include "sparse/lowrank_balanced_truncation.h"

#include <chrono>
#include <cmath>
#include "jobs/job_support.h"

namespace ase {

using namespace jobs_detail;

nlohmann::json to_json(const AlphaSweepResult& r) {
  nlohmann::json doc;
  doc["job"] = "sweep";
  nlohmann::json pts = nlohmann::json::array();
  for (const AlphaPoint& p : r.points) {
    nlohmann::json j;
    j["alpha"] = p.alpha;
    j["cond_A_tilde"] = p.cond_A_tilde;
    j["eps_c"] = p.eps_c;
    j["rel_residual_c"] = p.rel_residual_c;
    j["residual_probes"] = p.residual_probes;
    nlohmann::json eo = nlohmann::json::object(), ro = nlohmann::json::object(),
                   hs = nlohmann::json::object();
    for (const OutputPoint& op : p.outputs) {
      eo[to_string(op.kind)] = op.eps_o;
      ro[to_string(op.kind)] = op.rel_residual_o;
      hs[to_string(op.kind)] = vec(op.hsv);
    }
    j["eps_o"] = eo;
    j["rel_residual_o"] = ro;
    j["hsv"] = hs;
    if (p.sensitivity) {
      j["lhs"] = p.sensitivity->lhs;
      j["rhs"] = p.sensitivity->rhs;
      j["rhs_as_printed"] = p.sensitivity->rhs_as_printed;
      j["norm_H"] = p.sensitivity->norm_H;
    }
    if (!p.error.empty()) j["error"] = p.error;
    pts.push_back(j);
  }
  doc["points"] = pts;
  doc["recommended_alpha"] = r.recommended_alpha;
  doc["criterion"] = r.criterion;
  doc["stable_states"] = r.stable_states;
  doc["unstable_states"] = r.unstable_states;
  doc["note"] = r.note;
  return doc;
}

nlohmann::json run_sweep_job(const StateSpace& sys, const AlphaSweepOptions& job,
                             ThreadPool* pool, const JobControl* ctl) {
  return to_json(alpha_sweep(sys, job, pool, ctl));
}


nlohmann::json run_sweep_job(const SparseDescriptorModel& model, const SweepJob& sweep, const JobControl* ctl,
                             int max_dense_states) {
  model.validate("sweep");
  const AlphaSweepOptions& job = sweep.options;
  const LowRankAdiOptions& adi = sweep.adi;
  if (!take_lowrank(model, sweep.path, kLowRankThreshold, max_dense_states)) {
    nlohmann::json doc = run_sweep_job(densified(model), job, nullptr, ctl);
    doc["path"] = "dense";
    return doc;
  }
  const std::vector<double> alphas = sweep_alphas(job);  // the dense sweep's grid and checks
  nlohmann::json points = nlohmann::json::array();
  int best = -1, best_its = 0;
  for (size_t i = 0; i < alphas.size(); ++i) {
    nlohmann::json pt = {{"alpha", alphas[i]}};
    const JobControl sub = sub_range(ctl, static_cast<double>(i) / alphas.size(),
                                     static_cast<double>(i + 1) / alphas.size(),
                                     "alpha " + format_number(alphas[i]) + ": ", SubStage::kPrefix);
    const auto t0 = std::chrono::steady_clock::now();
    try {
      LowRankBalancedTruncationOptions o;
      o.alpha = alphas[i];
      o.order = 1;
      o.adi = adi;
      const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(model, o, ctl ? &sub : nullptr);
      pt["adi_iterations_c"] = r.adi_c.iterations;
      pt["adi_iterations_o"] = r.adi_o.iterations;
      pt["residual_c"] = r.adi_c.residual;
      pt["residual_o"] = r.adi_o.residual;
      pt["rank_c"] = static_cast<int>(r.adi_c.Z.cols());
      pt["rank_o"] = static_cast<int>(r.adi_o.Z.cols());
      pt["hsv"] = vec(r.hsv.head(std::min<Eigen::Index>(10, r.hsv.size())));
      const int its = r.adi_c.iterations + r.adi_o.iterations;
      if (best < 0 || its < best_its) {
        best = static_cast<int>(i);
        best_its = its;
      }
    } catch (const Cancelled&) {
      throw;
    } catch (const std::exception& e) {
      pt["error"] = e.what();
    }
    pt["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    points.push_back(pt);
  }
  nlohmann::json doc;
  doc["job"] = "sweep";
  doc["path"] = "lowrank";
  doc["points"] = points;
  doc["recommended_alpha"] = best >= 0 ? nlohmann::json(alphas[best]) : nlohmann::json(nullptr);
  doc["criterion"] = "fewest ADI iterations (controllability + observability) to the tolerance " +
                     format_number(adi.tol) + "; cond(A~) and eps_c/eps_o need dense matrices and are not computed";
  doc["shift_strategy"] = to_string(adi.shift_strategy);
  doc["adi_tol"] = adi.tol;
  doc["model"] = sparse_model_json(model);
  if (ctl) ctl->report(1.0, "done");
  return doc;
}


}  // namespace ase
