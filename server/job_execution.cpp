#include "job_execution.h"

#include "core/errors.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

void check_admissible(const ase_wire::JobRequest& r, const wire::RequestLimits& limits) {
  wire::from_wire(r.kind());
  if (!r.has_inline_model() && !r.has_inline_ase() && wire::text(r.model_id()).empty()) {
    throw InvalidInput("request names no model (model_id empty, no inline model)");
  }
  wire::check_request(r, limits);
}

std::optional<ModelRef> inline_model(const ase_wire::JobRequest& r, const wire::RequestLimits& limits) {
  const std::string context = "job " + wire::text(r.job_id());
  if (r.has_inline_ase()) {
    ModelRef ref;
    ref.ase = std::make_shared<const AseModel>(
        wire::from_wire(r.inline_ase(), context + ": inline ASE model", limits.max_states));
    ref.sys = std::make_shared<const StateSpace>(assemble(*ref.ase));
    ref.hash = wire::content_hash(*ref.ase);
    return ref;
  }
  if (r.has_inline_model() && wire::is_sparse(r.inline_model())) {
    ModelRef ref;
    ref.sparse = std::make_shared<const SparseDescriptorModel>(
        wire::sparse_from_wire(r.inline_model(), context + ": inline model", limits.max_sparse_states));
    ref.hash = wire::content_hash(*ref.sparse);
    return ref;
  }
  if (r.has_inline_model()) {
    ModelRef ref;
    ref.sys = std::make_shared<const StateSpace>(
        wire::from_wire(r.inline_model(), context + ": inline model", limits.max_states));
    ref.hash = wire::content_hash(*ref.sys);
    return ref;
  }
  return std::nullopt;
}

JobResult execute(const ase_wire::JobRequest& r, const ModelRef& model, const JobControl* ctl,
                  const wire::RequestLimits& limits, const RunContext& context) {
  using Seconds = std::chrono::duration<double>;
  if (!r.has_inline_model() && !r.has_inline_ase()) {
    // A published model's size is known only now: the same budget as an inline one.
    wire::ModelSize size;
    if (model.sparse) {
      size = {model.sparse->n(), model.sparse->m(), model.sparse->p(),
              model.sparse->A.nonZeros() + model.sparse->E.nonZeros(), true};
    } else if (model.sys) {
      size = {model.sys->n(), model.sys->m(), model.sys->p(), 0, false};
    }
    wire::check_job_memory(r.kind(), size, wire::adi_iterations_of(r), limits);
  }
  const JobParameters parameters = wire::parameters_from_wire(r);
  const JobModel job_model{model.sys, model.ase, model.sparse,
                           wire::text(r.model_id()).empty() ? std::string("the inline model")
                                                            : wire::text(r.model_id())};
  JobResult result = ase::run_job(parameters, job_model, ctl, JobLimits{limits.max_states}, context.study_points);
  result.document["server"] = context.server_id;
  result.document["server_info"] = {{"id", context.server_id}, {"version", ASE_VERSION}, {"workers", context.workers}};
  nlohmann::json& t = result.document["timings"];
  t["queue_wait_s"] = Seconds(context.start - context.received).count();
  t["model_conversion_s"] = context.model_conversion_s;
  const auto now = std::chrono::steady_clock::now();
  t["total_s"] = Seconds(now - context.received).count();
  // When a worker took it, on the server's wall clock (a study's points are
  // placed in time against other jobs with it: tests/service/study_test.sh).
  t["started_unix_s"] =
      Seconds(std::chrono::system_clock::now().time_since_epoch()).count() - Seconds(now - context.start).count();
  // Which job and which model exactly: a result is traceable on its own.
  result.document["job_id"] = wire::text(r.job_id());
  result.document["model_hash"] = model.hash;
  return result;
}

}  // namespace ase::server
