#pragma once
// The job layer: one function per job kind, turning a model and the job's
// parameters into the job's result document (JSON). Used by `ase-client
// --embedded` and by the asered workers alike, so both print the same thing.
// No DDS here.
//
// Result documents (the `--json` output; fields named in issue #2):
//   reduce: hsv, order, error_bound, hinf_error_estimate, method, alpha,
//           stable_states, unstable_states, reduced (a state-space object as in
//           the model format), diagnostics {cond_A_tilde, eps_c, eps_o,
//           rel_residual_c, rel_residual_o, ...}
//   sweep:  points [{alpha, cond_A_tilde, eps_c, eps_o {kind: value},
//           rel_residual_c, rel_residual_o {kind: value}, hsv {kind: [...]},
//           lhs, rhs}], recommended_alpha, criterion

#include <nlohmann/json.hpp>

#include <string>

#include "alpha_sweep.h"
#include "ase_model.h"
#include "flutter.h"
#include "balanced_truncation.h"
#include "job_control.h"
#include "state_space.h"
#include "thread_pool.h"

namespace ase {

struct ReduceJob {
  BalancedTruncationOptions options;
  /// Choose alpha by an alpha sweep first (its recommended alpha).
  bool auto_alpha = false;
  AlphaSweepOptions auto_sweep;  ///< the sweep used when auto_alpha
  int frequency_points = 400;    ///< grid for the ||G - G_r||_inf estimate
};

/// Runs a balanced-truncation job. @throws what balanced_truncation throws.
nlohmann::json run_reduce_job(const StateSpace& sys, const ReduceJob& job, ThreadPool* pool,
                              const JobControl* ctl);

/// Runs an alpha-sweep job. @throws what alpha_sweep throws.
nlohmann::json run_sweep_job(const StateSpace& sys, const AlphaSweepOptions& job,
                             ThreadPool* pool, const JobControl* ctl);

nlohmann::json to_json(const AlphaSweepResult& r);

/// Runs a flutter / root-locus job on an ASE model. The document:
///   { "job": "analyze", "model": {name, form, modes, states, lags},
///     "sweep": {variable: "V"|"q", from, to, points}, "density", "velocity",
///     "points": [{value, velocity, dynamic_pressure, max_real,
///                 modes: [{frequency, damping, re, im}],   // tracked branches
///                 eigenvalues: [[re, im], ...]}],
///     "flutter": null | {speed, dynamic_pressure, frequency, divergence},
///     "unstable_at_start": bool }
/// speed is in m/s (the sweep value for a V sweep, the model's velocity for a
/// q sweep), dynamic_pressure in Pa, frequency in rad/s.
nlohmann::json run_analyze_job(const AseModel& model, const FlutterOptions& job, ThreadPool* pool,
                               const JobControl* ctl);

/// Writes a reduce result: .json writes the reduced model in the model format
/// plus a "reduction" object (hsv, order, bounds, diagnostics), so the file is
/// itself a model; .mat writes A, B, C, D, hsv, order, error_bound.
void write_reduce_result(const std::string& path, const nlohmann::json& result);

}  // namespace ase
