#pragma once
// The job layer: one function per job kind, turning a model and the job's
// parameters into the job's result document (JSON). Used by `ase-client
// --embedded` and by the asered workers alike, so both print the same thing.
// No DDS here.
//
// Result documents (the `--json` output):
//   reduce: hsv, order, error_bound, hinf_error_estimate, method, alpha,
//           stable_states, unstable_states, reduced (a state-space object as in
//           the model format), diagnostics {cond_A_tilde, eps_c, eps_o,
//           rel_residual_c, rel_residual_o, ...}
//   sweep:  points [{alpha, cond_A_tilde, eps_c, eps_o {kind: value},
//           rel_residual_c, rel_residual_o {kind: value}, hsv {kind: [...]},
//           lhs, rhs}], recommended_alpha, criterion

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "reduction/alpha_sweep.h"
#include "aeroelastic/ase_model.h"
#include "aeroelastic/flutter.h"
#include "reduction/balanced_truncation.h"
#include "reduction/hinf_norm.h"
#include "core/job_control.h"
#include "sparse/lowrank_adi.h"
#include "sparse/sparse_model.h"
#include "core/state_space.h"
#include "core/thread_pool.h"

namespace ase {

/// Which numerics a reduce or sweep job on a SPARSE model runs.
enum class ReducePath {
  kAuto,     ///< low-rank when n > ReduceJob::lowrank_threshold, else dense
  kDense,    ///< E^-1 A formed densely, the core library (n <= the server's limit)
  kLowRank,  ///< low-rank ADI + square root (lowrank_balanced_truncation.h)
};
std::string to_string(ReducePath p);
/// "auto", "dense", "lowrank". @throws InvalidInput naming the text.
ReducePath parse_reduce_path(const std::string& text);

/// The auto rule's crossover for sparse models: sparse_benchmark measured the
/// dense path faster at 99 states (0.014 vs 0.024 s) and slower at 249 (0.097
/// vs 0.072 s) on the FE wing; 500 keeps the dense path's extra diagnostics
/// (cond(A~), eps_c, eps_o) where it costs little (0.45 s at 499).
constexpr int kLowRankThreshold = 500;

struct ReduceJob {
  BalancedTruncationOptions options;
  /// Sparse models only (a dense model always takes the dense path).
  ReducePath path = ReducePath::kAuto;
  int lowrank_threshold = kLowRankThreshold;
  LowRankAdiOptions adi;  ///< the low-rank path's ADI options
  /// Choose alpha by an alpha sweep first (its recommended alpha).
  bool auto_alpha = false;
  AlphaSweepOptions auto_sweep;  ///< the sweep used when auto_alpha
  int frequency_points = 400;    ///< grid for the ||G - G_r||_inf estimate
  /// Frequencies of the document's "frequency_response" samples (dense
  /// path, at most; fewer above 300 states, at least 24; the low-rank path
  /// stores its ||G - G_r|| grid instead).
  int plot_frequency_points = 120;
  /// Frequency-limited balanced truncation over these bands (rad per time
  /// unit of the model; stable models, fixed order): the result's model is
  /// then the frequency-limited one and the document's "frequency_limited"
  /// section compares it with ordinary balanced truncation at the same order
  /// (reduction/frequency_limited.h, certified errors; on the low-rank path
  /// sparse/lowrank_frequency_limited.h, grid estimates).
  std::vector<FrequencyBand> bands;
};

/// An alpha-sweep job: the sweep, and for sparse models the path and the
/// low-rank ADI options.
struct SweepJob {
  AlphaSweepOptions options;
  ReducePath path = ReducePath::kAuto;
  LowRankAdiOptions adi;
};

/// A reduce job's result: the document (the --json output), and the parts
/// the wire carries typed.
struct ReduceJobResult {
  nlohmann::json document;
  std::optional<StateSpace> reduced;  ///< nullopt when the order is 0
  Eigen::VectorXd hsv;
};

/// Runs a balanced-truncation job. @throws what balanced_truncation throws.
ReduceJobResult run_reduce_job(const StateSpace& sys, const ReduceJob& job, ThreadPool* pool,
                               const JobControl* ctl);

/// A reduce job on a sparse descriptor model: the path by job.path (the
/// document's "path": "dense" or "lowrank"). The low-rank document has the
/// dense one's fields (hsv are the computed ones, error_bound covers their
/// tail) plus diagnostics.adi {controllability, observability: iterations,
/// residual, rank, factorizations, residual_history}, the LU pivot ratio, and
/// hinf_error_estimate: G solved sparsely at the peaks of G_K - G_r, G_K the
/// rank-K balanced realization of the computed factors, found on a grid of
/// frequency_points (capped at 60 above 2e4 states) and refined
/// (hinf_error_reference). The dense path densifies E^-1 A (to_dense_state_space).
/// @throws what the chosen path throws; InvalidInput for kDense above
/// max_dense_states.
ReduceJobResult run_reduce_job(const SparseDescriptorModel& model, const ReduceJob& job,
                               const JobControl* ctl, int max_dense_states = 5000);

/// An alpha sweep on a sparse model. Dense path as run_sweep_job. Low-rank
/// path ([H] sec. III carried over to the descriptor form, sparse_model.h):
/// for each alpha both Gramian factors by ADI, reported per point as
/// {alpha, adi_iterations_c/o, residual_c/o, rank_c/o, hsv (leading 10, in
/// original units: they must not depend on alpha, [H] eq 62), seconds};
/// recommended_alpha = the fewest ADI iterations in all; shift_strategy and
/// adi_tol name the ADI options used.
nlohmann::json run_sweep_job(const SparseDescriptorModel& model, const SweepJob& job, const JobControl* ctl,
                             int max_dense_states = 5000);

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
