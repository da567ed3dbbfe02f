#pragma once
// An envelope study: an ASE model reduced at every flight condition of a
// grid, the reduced models brought into ONE state basis (reduction/
// parametric.h), and the family's interpolation checked at the midpoints
// against the full model assembled there.

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/flutter.h"
#include "core/job_control.h"
#include "jobs/synthesis_job.h"
#include "reduction/balanced_truncation.h"

namespace ase {

/// The family's common coordinates (reduction/parametric.h, study_job.cpp).
enum class StudyBasis {
  kAligned,  ///< each point's own balanced truncation, aligned to its neighbour (orthogonal Procrustes)
  kGlobal,   ///< one Petrov-Galerkin pair from the summed Gramians of the points
};

struct StudyJob {
  SweepVariable variable = SweepVariable::kVelocity;
  std::vector<double> values;        ///< the grid, strictly ascending, >= 3 points
  BalancedTruncationOptions reduce;  ///< each point's local balanced truncation (order required)
  int frequency_points = 200;        ///< grid of every ||G - G_r||_inf estimate (with refinement)
  bool flutter = true;               ///< compare the family's flutter point with the full model's
  StudyBasis basis = StudyBasis::kAligned;
  /// A Mach axis: run_study_job's model at mach[0], mach_models at
  /// mach[1..]. A reduce study reduces every (Mach, grid value) point into
  /// one family; an analyze study runs each model's flutter sweep over the
  /// grid and gives the flutter boundary (V_f or q_f, and the frequency,
  /// against Mach), and with an order also the family's flutter per Mach.
  bool analyze = false;
  /// A synthesize study: at every q of the grid an ordinary synthesize job
  /// (`synthesis` with design_q = that q), the designs side by side and each
  /// (method, R_u)'s controllers stacked over the grid (a gain schedule).
  bool synthesize = false;
  SynthesizeJob synthesis;
  std::vector<double> mach;
  std::vector<AseModel> mach_models;
};

/// One flight condition of a study as its point job computes it: the
/// model assembled there, its balanced truncation at twice the order (the
/// leading columns are the order-r truncation, nested in balanced
/// coordinates), the balanced bases and every Hankel singular value.
struct StudyPointResult {
  int index = 0;                ///< mach_index * grid size + the index in the grid
  double value = 0;             ///< the flight condition (job.variable)
  Eigen::MatrixXd V, W;         ///< n x k, W^T V = I: the point's balanced bases (unstable states first)
  Eigen::VectorXd hsv;          ///< every Hankel singular value of the stable part, descending
  int unstable_states = 0;      ///< kept exactly, first in V and W
  double local_bound = 0;       ///< 2 sum of the discarded HSVs of the order-r truncation
  double local_error = 0;       ///< relative ||G - G_r||_inf of the order-r truncation (lower bound)
  double norm = 0;              ///< ||G||_inf at this point (the errors' denominator; a lower bound)
  // Where and how it ran (the server's runner fills these; "" when local).
  std::string job_id, server;
  double elapsed_s = 0;         ///< from its request to its end (queue wait included)
  double run_s = 0;             ///< the job's own run time (its document's timings.job_s)
  double started_unix_s = 0;    ///< when a worker took it, on its server's clock (0: local)
  int attempts = 1;             ///< submissions (more than 1: run again after its server left)
};

/// The model of a study at Mach index k (0: `model`, k: job.mach_models[k - 1]).
/// @throws InvalidInput when there is no such model.
const AseModel& study_model(const AseModel& model, const StudyJob& job, int mach_index);

/// The point job: the model at `value`, reduced (see StudyPointResult).
/// @throws InvalidInput when the model fails to assemble there, or its
/// unstable states or its reduction do not fit the order (naming the value).
/// Cost: one balanced truncation O(n^3) and one error estimate.
StudyPointResult run_study_point(const AseModel& model, const StudyJob& job, int index, double value,
                                 const JobControl* ctl);

/// One check of a study's family at a flight condition, as its check job
/// computes it: the full model assembled at `value` against the family's
/// pair (V, W) (the projection error) and against reduced models given.
struct StudyCheckTask {
  int index = 0;          ///< 0..N-1: the points; N..: the midpoints (N = Mach numbers x grid values)
  int mach_index = 0;     ///< the model checked (0: the study's model, k: mach_models[k - 1])
  double value = 0;
  Eigen::MatrixXd V, W;   ///< the family's pair, n x r
  std::vector<StateSpace> candidates;  ///< measured there (the interpolants at a midpoint)
  bool modes = false;     ///< the least-damped mode of the full model and of each candidate
};
struct StudyMode {
  double frequency = 0, damping = 0;
};
struct StudyCheckResult {
  int index = 0;
  double value = 0;
  double projection_error = 0;  ///< relative ||G - W^T G V||_inf (the family's model there)
  std::vector<double> errors;   ///< relative ||G - candidate||_inf, one per candidate
  StudyMode full_mode;
  std::vector<StudyMode> modes;  ///< one per candidate (when asked)
  std::string job_id, server;
  double elapsed_s = 0;
  double run_s = 0;
  double started_unix_s = 0;  ///< when a worker took it, on its server's clock (0: local)
  int attempts = 1;
};

/// The check job (see StudyCheckTask). Errors are lower bounds from the
/// frequency grid with refinement (estimate_hinf_error), relative to
/// ||G||_inf there. @throws InvalidInput when the model fails to assemble
/// at `value` or a candidate's shape does not fit it.
/// Cost: 1 + candidates error estimates of the full model.
StudyCheckResult run_study_check(const AseModel& model, const StudyJob& job, const StudyCheckTask& task,
                                 const JobControl* ctl);

/// Who runs a study's points: the server spreads them over every live server
/// as ordinary jobs (server/study_points.h); without one, run_study_job runs
/// them here, one after the other.
class StudyPointRunner {
 public:
  virtual ~StudyPointRunner() = default;
  /// One result per point, Mach-major (point i: job.values[i % grid size]
  /// of the model mach_index = i / grid size), in that order.
  /// @throws InvalidInput (a point failed, with its reason), Cancelled.
  virtual std::vector<StudyPointResult> run_points(const AseModel& model, const StudyJob& job,
                                                   const JobControl* ctl) = 0;
  /// An analyze study's flutter sweeps: one analyze document per model
  /// (models[k] at job.mach[k]), in order; `where` gets each job's id and
  /// server (empty when run here).
  virtual std::vector<nlohmann::json> run_analyses(const std::vector<const AseModel*>& models,
                                                   const StudyJob& job, const FlutterOptions& sweep,
                                                   const JobControl* ctl) = 0;
  /// A synthesize study's designs: one synthesize document per grid value
  /// (job.synthesis at design_q = job.values[k]), in order.
  virtual std::vector<nlohmann::json> run_syntheses(const AseModel& model, const StudyJob& job,
                                                    const JobControl* ctl) = 0;
  /// One result per task, in the tasks' order.
  virtual std::vector<StudyCheckResult> run_checks(const AseModel& model, const StudyJob& job,
                                                   const std::vector<StudyCheckTask>& tasks,
                                                   const JobControl* ctl) = 0;
};

/// The study (see above); the points through `runner` (nullptr: here). Document: job "study", variable, grid, order;
/// basis {sigma_V, sigma_W, cond_WtV}; points[] {value, hsv (leading
/// order + 1), local_bound, local_error (the point's own balanced truncation,
/// relative), error (the family's model there, relative ||G - G_r||_inf /
/// ||G||_inf)}; family {A, B, C, D: N x r x r, N x r x m, N x p x r, N x p x m};
/// midpoints[] {value, projection_error, linear_error, cubic_error, full and
/// cubic least-damped mode: frequency, damping}; flutter {full, family: value,
/// frequency; relative_error}. Errors are lower bounds from the frequency
/// grid with refinement (estimate_hinf_error), relative to ||G||_inf there.
/// @throws InvalidInput for a grid of fewer than 3 points, not ascending,
/// no order, or a model that fails to assemble (naming the value).
/// Cost: N balanced truncations O(n^3) each, 2 N - 1 error estimates, two
/// SVDs of n x N r.
nlohmann::json run_study_job(const AseModel& model, const StudyJob& job, const JobControl* ctl,
                             StudyPointRunner* runner = nullptr);

/// The study's checks before any point runs (grid, order).
/// @throws InvalidInput naming the problem.
void check_study(const StudyJob& job);

/// "60:200:15" (first:last:count, evenly spaced) or "60,80,100": the grid.
/// @throws InvalidInput naming the text.
std::vector<double> parse_grid(const std::string& text);

}  // namespace ase
