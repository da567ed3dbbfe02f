#pragma once
// An envelope study: an ASE model reduced at every flight condition of a
// grid, the reduced models brought into ONE state basis (reduction/
// parametric.h), and the family's interpolation checked at the midpoints
// against the full model assembled there.

#include <nlohmann/json.hpp>

#include <vector>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/flutter.h"
#include "core/job_control.h"
#include "reduction/balanced_truncation.h"

namespace ase {

struct StudyJob {
  SweepVariable variable = SweepVariable::kVelocity;
  std::vector<double> values;        ///< the grid, strictly ascending, >= 3 points
  BalancedTruncationOptions reduce;  ///< each point's local balanced truncation (order required)
  int frequency_points = 200;        ///< grid of every ||G - G_r||_inf estimate (with refinement)
  bool flutter = true;               ///< compare the family's flutter point with the full model's
};

/// The study (see above). Document: job "study", variable, grid, order;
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
nlohmann::json run_study_job(const AseModel& model, const StudyJob& job, const JobControl* ctl);

/// "60:200:15" (first:last:count, evenly spaced) or "60,80,100": the grid.
/// @throws InvalidInput naming the text.
std::vector<double> parse_grid(const std::string& text);

}  // namespace ase
