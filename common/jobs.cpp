#include "jobs.h"

#include <fstream>

#include "errors.h"
#include "frequency_response.h"
#include "io/json.h"
#include "io/mat.h"

namespace ase {

namespace {

nlohmann::json vec(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

Eigen::VectorXd vec_from(const nlohmann::json& a) {
  Eigen::VectorXd v(a.size());
  for (size_t i = 0; i < a.size(); ++i) v(i) = a[i].get<double>();
  return v;
}

}  // namespace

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

nlohmann::json run_reduce_job(const StateSpace& sys, const ReduceJob& job, ThreadPool* pool,
                              const JobControl* ctl) {
  sys.validate("reduce");
  BalancedTruncationOptions options = job.options;
  nlohmann::json doc;
  doc["job"] = "reduce";
  if (job.auto_alpha) {
    AlphaSweepOptions so = job.auto_sweep;
    so.stability_boundary = options.stability_boundary;
    so.marginal_tol = options.marginal_tol;
    so.lyapunov = options.lyapunov;
    so.sensitivity = false;
    JobControl sub;
    if (ctl) {
      sub.cancel = ctl->cancel;
      sub.progress = [ctl](double f, const std::string& s) { ctl->report(0.5 * f, s); };
    }
    const AlphaSweepResult sr = alpha_sweep(sys, so, pool, ctl ? &sub : nullptr);
    options.alpha = sr.recommended_alpha;
    doc["alpha_selection"] = {{"mode", "auto"},
                              {"criterion", sr.criterion},
                              {"points", static_cast<int>(sr.points.size())}};
  }
  JobControl bt_ctl;
  if (ctl) {
    bt_ctl.cancel = ctl->cancel;
    const double base = job.auto_alpha ? 0.5 : 0.0;
    bt_ctl.progress = [ctl, base](double f, const std::string& s) {
      ctl->report(base + (1 - base) * 0.9 * f, s);
    };
  }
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
  // ||G - G_r||_inf = ||G_s - G_r,s||_inf, estimated on a grid (lower bound).
  nlohmann::json hinf;
  if (r.stable_states > 0) {
    const Eigen::VectorXd grid = default_frequency_grid(r.stable_part, job.frequency_points);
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
    const HinfEstimate e =
        truncation ? estimate_truncation_error(r.balanced_stable, r.stable_kept, grid)
                   : estimate_hinf_error(r.stable_part, rs, grid);
    doc["hinf_error_estimate"] = e.value;
    doc["hinf_error_method"] = truncation ? "balanced error system (no cancellation)"
                                          : "difference of the two responses";
    doc["hinf_error_omega"] = std::isfinite(e.omega_peak) ? nlohmann::json(e.omega_peak)
                                                          : nlohmann::json("inf");
    doc["hinf_error_evaluations"] = e.evaluations;
  } else {
    doc["hinf_error_estimate"] = 0.0;
  }
  if (r.order > 0) {
    doc["reduced"] = state_space_to_json(r.reduced);
  } else {
    doc["reduced"] = nullptr;
  }
  doc["diagnostics"] = {{"cond_A_tilde", r.diagnostics.cond_A_tilde},
                        {"eps_c", r.diagnostics.eps_c},
                        {"eps_o", r.diagnostics.eps_o},
                        {"rel_residual_c", r.diagnostics.rel_residual_c},
                        {"rel_residual_o", r.diagnostics.rel_residual_o},
                        {"sylvester_residual", r.diagnostics.sylvester_residual},
                        {"time_scaling", r.diagnostics.time_scaling_note},
                        {"lyapunov", options.lyapunov == LyapunovMethod::kHammarling
                                         ? "hammarling"
                                         : "bartels-stewart"}};
  if (!r.notes.empty()) doc["notes"] = r.notes;
  doc["model"] = {{"name", sys.name}, {"n", sys.n()}, {"m", sys.m()}, {"p", sys.p()},
                  {"output_kind", to_string(sys.output_kind)},
                  {"state_kinds", sys.has_state_kinds()}};
  if (ctl) ctl->report(1.0, "done");
  return doc;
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

nlohmann::json run_analyze_job(const AseModel& model, const FlutterOptions& job, ThreadPool* pool,
                               const JobControl* ctl) {
  const FlutterResult r = analyze_flutter(model, job, pool, ctl);
  const StateSpace nominal = assemble(model);
  nlohmann::json points = nlohmann::json::array();
  for (const RootLocusPoint& p : r.points) {
    nlohmann::json modes = nlohmann::json::array(), ev = nlohmann::json::array();
    for (const TrackedMode& m : p.modes) {
      modes.push_back({{"frequency", m.frequency}, {"damping", m.damping},
                       {"re", m.eigenvalue.real()}, {"im", m.eigenvalue.imag()}});
    }
    for (int i = 0; i < p.eigenvalues.size(); ++i) {
      ev.push_back({p.eigenvalues(i).real(), p.eigenvalues(i).imag()});
    }
    points.push_back({{"value", p.value}, {"velocity", p.velocity},
                      {"dynamic_pressure", p.dynamic_pressure}, {"max_real", p.max_real},
                      {"modes", modes}, {"eigenvalues", ev}});
  }
  nlohmann::json flutter = nullptr;
  if (r.flutter) {
    flutter = {{"speed", r.flutter->velocity},
               {"dynamic_pressure", r.flutter->dynamic_pressure},
               {"frequency", r.flutter->frequency},
               {"divergence", r.flutter->divergence},
               {"branch", r.flutter->branch}};
  }
  return {{"job", "analyze"},
          {"model", {{"name", model.name}, {"form", to_string(model.form)},
                     {"modes", model.n_modes()}, {"states", nominal.n()},
                     {"lags", model.aero.lags}}},
          {"sweep", {{"variable", to_string(job.variable)}, {"from", job.from}, {"to", job.to},
                     {"points", job.points}}},
          {"density", model.density},
          {"velocity", model.flight.velocity},
          {"points", points},
          {"flutter", flutter},
          {"unstable_at_start", r.unstable_at_start},
          {"bisection_steps", r.bisection_steps}};
}

}  // namespace ase
