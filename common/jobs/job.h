#pragma once
// The job layer's one entry point: a job's kind and typed parameters, and the
// model it runs on, in; its typed result out. The server hands every request
// here (it never branches on the kind, nor on dense vs sparse); the wire layer
// converts parameters and results at the edges (wire/convert.h).

#include <nlohmann/json.hpp>

#include <Eigen/Dense>

#include <memory>
#include <optional>
#include <string>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/flutter.h"
#include "core/job_control.h"
#include "core/state_space.h"
#include "jobs/jobs.h"
#include "jobs/study_job.h"
#include "jobs/synthesis_job.h"
#include "reduction/alpha_sweep.h"
#include "sparse/sparse_model.h"

namespace ase {

enum class JobKind { kSweep, kReduce, kAnalyze, kSynthesize, kStudy };
/// "sweep", "reduce", "analyze", "synthesize", "study".
std::string to_string(JobKind kind);

/// The parameters of the job's kind (the others are unused).
struct JobParameters {
  JobKind kind = JobKind::kReduce;
  SweepJob sweep;
  ReduceJob reduce;
  FlutterOptions analyze;
  SynthesizeJob synthesize;
  StudyJob study;
  /// A study's point job (kind kReduce, submitted by the study's server):
  /// its index; study.values holds its one value. Runs run_study_point.
  std::optional<int> study_point;
  /// A study's check job (kind kReduce): runs run_study_check.
  std::optional<StudyCheckTask> study_check;
};

/// The model a job runs on: an ASE model (which may also carry its assembled
/// state space), a dense state space, or a sparse descriptor model.
struct JobModel {
  std::shared_ptr<const StateSpace> state_space;
  std::shared_ptr<const AseModel> ase;
  std::shared_ptr<const SparseDescriptorModel> sparse;
  std::string name;  ///< for messages: the model_id, or "the inline model"
};

struct JobLimits {
  /// Sparse models above this take the low-rank path even when asked for
  /// dense (their dense E^-1 A would not fit the server's dense limit).
  int max_dense_states = 5000;
};

/// A job's result: the document (the `--json` output, to_json at the edge),
/// and what the wire carries typed.
struct JobResult {
  JobKind kind = JobKind::kReduce;
  nlohmann::json document;
  std::optional<StateSpace> reduced;      ///< reduce, order > 0
  Eigen::VectorXd hsv;                    ///< reduce
  std::optional<AlphaSweepResult> sweep;  ///< dense alpha sweeps
  std::optional<StudyPointResult> study_point;  ///< a study's point job
  std::optional<StudyCheckResult> study_check;  ///< a study's check job
};

/// Runs one job.
/// @throws InvalidInput when the model does not suit the kind (analyze and
///   synthesize need an ASE model; synthesize one of the nasa form), or what
///   the job's numerics throw; Cancelled when ctl's cancel flag is set.
/// A study's points go through `study_points` (nullptr: run here).
JobResult run_job(const JobParameters& parameters, const JobModel& model, const JobControl* ctl,
                  const JobLimits& limits, StudyPointRunner* study_points = nullptr);

}  // namespace ase
