#pragma once
// What asered does with one request once a worker holds it, without DDS:
// the checks before it is queued, the conversion of an inline model, and the
// job layer's run with the document's server, timing and identity fields.
// ReductionServer runs every job through here; so does `ase-client
// --embedded`, which runs the job in its own process (client/cli/embedded.cpp),
// so both give the same checks, messages and documents.

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "aeroelastic/ase_model.h"
#include "ase.h"
#include "core/job_control.h"
#include "core/state_space.h"
#include "jobs/job.h"
#include "sparse/sparse_model.h"
#include "wire/request_limits.h"

namespace ase::server {

/// A job's model: the state space, and for an ASE model also its
/// ingredients (sys is then the ASE model at its nominal condition).
/// A sparse model has only `sparse` (no dense sys).
struct ModelRef {
  std::shared_ptr<const StateSpace> sys;
  std::shared_ptr<const AseModel> ase;
  std::shared_ptr<const SparseDescriptorModel> sparse;
  std::string hash;  ///< content hash (wire::content_hash), named in the result
};

/// The checks every request passes before it is queued: a known kind, a model
/// (inline or by id), and wire::check_request's shapes, counts and memory.
/// @throws InvalidInput naming the problem.
void check_admissible(const ase_wire::JobRequest& r, const wire::RequestLimits& limits);

/// The model a request carries inline, converted and checked against the
/// limits; nullopt when the request names a published model instead.
/// @throws InvalidInput for a malformed model.
std::optional<ModelRef> inline_model(const ase_wire::JobRequest& r, const wire::RequestLimits& limits);

/// Where a job ran and when, for its document.
struct RunContext {
  std::string server_id;
  int workers = 1;
  std::chrono::steady_clock::time_point received;  ///< the request arrived
  std::chrono::steady_clock::time_point start;     ///< a worker took it
  double model_conversion_s = 0;
  StudyPointRunner* study_points = nullptr;  ///< a study's points (null: run in the job)
};

/// Runs the request's job on `model` and completes its document: server,
/// server_info {id, version, workers}, timings (queue wait, model
/// conversion, total, the start on the wall clock), job_id and model_hash.
/// @throws what the job layer throws (InvalidInput, Cancelled, ...).
JobResult execute(const ase_wire::JobRequest& r, const ModelRef& model, const JobControl* ctl,
                  const wire::RequestLimits& limits, const RunContext& context);

}  // namespace ase::server
