#include "jobs/job.h"

#include <chrono>
#include <optional>

#include "core/blas_threads.h"
#include "core/errors.h"
#include "jobs/job_support.h"

namespace ase {

namespace {

// The options a job was given that the path it ran on does not use (issue
// 34: an option that cannot apply is said, never dropped): given = unlike
// its default (an option given at its default value changes nothing). From
// the document's "path" (the sparse-model jobs say which they took).
std::vector<std::string> unused_options(const JobParameters& p, const nlohmann::json& doc) {
  std::vector<std::string> out;
  if (p.kind != JobKind::kReduce && p.kind != JobKind::kSweep) return out;
  const bool lowrank = doc.value("path", "dense") == "lowrank";
  const LowRankAdiOptions& adi = p.kind == JobKind::kReduce ? p.reduce.adi : p.sweep.adi;
  const LowRankAdiOptions adi_default;
  const std::string ran = lowrank ? "this job ran on the low-rank path" : "this job ran on the dense path";
  if (!lowrank) {
    if (adi.tol != adi_default.tol) out.push_back("--adi-tol: the low-rank path's ADI tolerance; " + ran);
    if (adi.shift_strategy != adi_default.shift_strategy) {
      out.push_back("--adi-shifts: the low-rank path's ADI shifts; " + ran);
    }
    return out;
  }
  const BalancedTruncationOptions bt_default;
  const LyapunovMethod lyapunov = p.kind == JobKind::kReduce ? p.reduce.options.lyapunov : p.sweep.options.lyapunov;
  if (lyapunov != bt_default.lyapunov) {
    out.push_back("--lyapunov: the dense path's Lyapunov solver; " + ran +
                  ", whose Gramian factors come from low-rank ADI (--adi-tol, --adi-shifts)");
  }
  if (p.kind == JobKind::kReduce) {
    if (p.reduce.options.marginal_tol != bt_default.marginal_tol) {
      out.push_back("--marginal-tol: the dense path's stable/unstable split; " + ran + ", which needs a stable model");
    }
    if (p.reduce.options.stability_boundary != bt_default.stability_boundary) {
      out.push_back("--stability-boundary: the dense path's stable/unstable split; " + ran +
                    ", which needs a stable model");
    }
  } else if (!p.sweep.options.sensitivity) {
    out.push_back("--no-sensitivity: " + ran + ", whose sweep computes no sensitivity bound (eqs 71-72) anyway");
  }
  return out;
}

}  // namespace

std::string to_string(JobKind kind) {
  switch (kind) {
    case JobKind::kSweep: return "sweep";
    case JobKind::kReduce: return "reduce";
    case JobKind::kAnalyze: return "analyze";
    case JobKind::kStudy: return "study";
    case JobKind::kSynthesize: return "synthesize";
  }
  return "unknown";
}

namespace {

const AseModel& require_ase(JobKind kind, const JobModel& model) {
  if (model.sparse) {
    throw InvalidInput(to_string(kind) + " needs an ASE model; '" + model.name + "' is a sparse " +
                       std::to_string(model.sparse->n()) +
                       "-state descriptor model (sweep and reduce take it)");
  }
  if (!model.ase) {
    throw InvalidInput(kind == JobKind::kSynthesize
                           ? "synthesize needs an ASE plant of the nasa form (ase-aeroelastic/1); '" +
                                 model.name + "' is a plain state space"
                           : "analyze needs an ASE model (ase-aeroelastic/1: structure, aerodynamics, "
                             "flight condition); '" +
                                 model.name + "' is a plain state space");
  }
  return *model.ase;
}

const StateSpace& require_state_space(const JobModel& model) {
  if (!model.state_space) throw InvalidInput("'" + model.name + "' has no state-space form");
  return *model.state_space;
}

}  // namespace

JobResult run_job(const JobParameters& p, const JobModel& model, const JobControl* caller_ctl,
                  const JobLimits& limits, StudyPointRunner* study_points) {
  // Every stage's wall time goes to the document's "timings".
  StageTimings timings;
  JobControl timed = caller_ctl ? *caller_ctl : JobControl{};
  timed.timings = &timings;
  const JobControl* ctl = &timed;
  const auto start = std::chrono::steady_clock::now();
  const int blas_threads = lapack::blas_threads();
  JobResult out;
  out.kind = p.kind;
  // --path lowrank on a dense model: run as asked, on A as a sparse matrix
  // with E = I (never silently on the dense path), and say so.
  std::optional<SparseDescriptorModel> as_sparse;
  const bool lowrank_asked = (p.kind == JobKind::kReduce && p.reduce.path == ReducePath::kLowRank) ||
                             (p.kind == JobKind::kSweep && p.sweep.path == ReducePath::kLowRank);
  if (lowrank_asked && !model.sparse) {
    std::optional<StateSpace> assembled;
    if (model.ase && p.kind == JobKind::kSweep) assembled = assemble_for_outputs(*model.ase, p.sweep.options.output_kinds);
    const StateSpace& dense = assembled ? *assembled : require_state_space(model);
    as_sparse.emplace();
    as_sparse->A = dense.A.sparseView();
    as_sparse->B = dense.B;
    as_sparse->C = dense.C;
    as_sparse->D = dense.D;
    as_sparse->state_kinds = dense.state_kinds;
    as_sparse->output_kind = dense.output_kind;
    as_sparse->name = dense.name;
  }
  const SparseDescriptorModel* sparse = model.sparse ? model.sparse.get() : as_sparse ? &*as_sparse : nullptr;
  switch (p.kind) {
    case JobKind::kSweep:
      if (sparse) {
        out.document = run_sweep_job(*sparse, p.sweep, ctl, limits.max_dense_states);
      } else {
        std::optional<StateSpace> assembled;
        if (model.ase) {
          TimedStage t(ctl, "ASE model assembly");
          assembled = assemble_for_outputs(*model.ase, p.sweep.options.output_kinds);
        }
        const StateSpace& sys = assembled ? *assembled : require_state_space(model);
        AlphaSweepResult s = alpha_sweep(sys, p.sweep.options, nullptr, ctl);
        out.document = to_json(s);
        out.document["model"] = jobs_detail::state_space_json_summary(sys);
        out.sweep = std::move(s);
      }
      break;
    case JobKind::kReduce: {
      if (p.study_check) {
        StudyCheckResult c = run_study_check(require_ase(p.kind, model), p.study, *p.study_check, ctl);
        nlohmann::json modes = nlohmann::json::array();
        for (const StudyMode& m : c.modes) modes.push_back({{"frequency", m.frequency}, {"damping", m.damping}});
        out.document = {{"job", "reduce"},
                        {"study_check", {{"index", c.index}, {"variable", to_string(p.study.variable)},
                                         {"value", c.value}, {"projection_error", c.projection_error},
                                         {"errors", c.errors},
                                         {"full_mode", {{"frequency", c.full_mode.frequency}, {"damping", c.full_mode.damping}}},
                                         {"modes", modes}}}};
        out.study_check = std::move(c);
        break;
      }
      if (p.study_point) {
        if (p.study.values.size() != 1) throw InvalidInput("study point: expected one value, got " + std::to_string(p.study.values.size()));
        StudyPointResult pt = run_study_point(require_ase(p.kind, model), p.study, *p.study_point, p.study.values[0], ctl);
        out.document = {{"job", "reduce"},
                        {"study_point", {{"index", pt.index}, {"variable", to_string(p.study.variable)},
                                         {"value", pt.value}, {"order", *p.study.reduce.order},
                                         {"basis_columns", pt.V.cols()}, {"unstable_states", pt.unstable_states},
                                         {"local_bound", pt.local_bound}, {"local_error", pt.local_error},
                                         {"norm", pt.norm}}}};
        out.hsv = pt.hsv;
        out.study_point = std::move(pt);
        break;
      }
      ReduceJobResult r = sparse
                              ? run_reduce_job(*sparse, p.reduce, ctl, limits.max_dense_states)
                              : run_reduce_job(require_state_space(model), p.reduce, nullptr, ctl);
      out.document = std::move(r.document);
      out.reduced = std::move(r.reduced);
      out.hsv = std::move(r.hsv);
      break;
    }
    case JobKind::kAnalyze:
      out.document = run_analyze_job(require_ase(p.kind, model), p.analyze, nullptr, ctl);
      break;
    case JobKind::kSynthesize:
      out.document = run_synthesize_job(require_ase(p.kind, model), p.synthesize, ctl);
      break;
    case JobKind::kStudy:
      out.document = run_study_job(require_ase(p.kind, model), p.study, ctl, study_points);
      break;
  }
  if (std::vector<std::string> unused = unused_options(p, out.document); !unused.empty()) {
    out.document["unused_options"] = unused;
  }
  if (as_sparse) {
    out.document["path_note"] = "the dense model was run on the low-rank path as asked (--path lowrank): A as a "
                                "sparse matrix with " + std::to_string(as_sparse->A.nonZeros()) +
                                " nonzeros, E = I; without --path it runs on the dense path, exactly";
  }
  nlohmann::json stages = nlohmann::json::array();
  for (const StageTimings::Entry& e : timings.entries()) {
    stages.push_back({{"stage", e.stage}, {"seconds", e.seconds}, {"count", e.count}});
  }
  out.document["timings"] = {
      {"job_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()},
      {"stages", stages},
      {"note", "wall time per stage, summed over repeats; stages nest and may run in parallel"},
      // What the last bits depend on (issue 31): the reduced model agrees
      // to about 1e-12 relative across thread counts (the signs by rule,
      // canonicalize_signs), bit for bit only on the same three.
      {"blas", {{"threads", blas_threads}, {"config", lapack::blas_config()}, {"core", lapack::blas_core()}}}};
  return out;
}

}  // namespace ase
