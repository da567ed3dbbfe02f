#pragma once
// The `synthesize` job: reduced-order flutter-suppression controllers for an
// [N]-form ASE plant (ase_model.h, AseForm::kNasa), after NASA TP-1876:
// open-loop flutter q -> design q -> for each R_u: full-order LQG, the
// reoptimized order-M controller (with a start that stabilizes, by the
// paper's remedies or a continuation in q), the truncated and residualized
// LQG controllers, the LQG controller reduced by closed-loop weighted
// balanced truncation (control/closed_loop.h), and a closed-loop analysis
// of each (rms by covariance, gain and phase margins, closed-loop flutter q,
// command-pulse response, transfer function).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "aeroelastic/ase_model.h"
#include "control/controller_synthesis.h"
#include "core/job_control.h"

namespace ase {

struct SynthesizeJob {
  int order = 4;
  std::optional<double> design_q;  ///< Pa; else design_q_factor x open-loop flutter q
  double design_q_factor = 1.3;
  /// Weights in the plant's units (u in rad, y in m/s^2): [N]'s Q1 = 1e-4,
  /// Q2 = 5e4 (per deg^2, so 5e4 (180/pi)^2 per rad^2), R_w = R_v = 1.
  double Q1 = 1e-4;
  double Q2 = 5e4 * (180.0 / 3.14159265358979323846) * (180.0 / 3.14159265358979323846);
  double Rw = 1.0, Rv = 1.0;
  /// rad^2 s: no effect, little effect, and margins of at least -5/+12 dB
  /// and +/-45 deg for the 4th-order reoptimized controller on the 25-state
  /// Goland plant at 1.3 q_f (measured -5.11/+16.5 dB, -47.3/+48.3 deg, J
  /// 9.44% above LQG; 3e-4 gives -5.07 dB, -46.7 deg, +9.0%: less slack on
  /// the tightest figure, the -5 dB; see docs/numerics.md). [N]'s 0, 1e-5, 1e-4 are in
  /// its own units (deg, its sensor).
  std::vector<double> Ru{0.0, 1e-5, 4e-4};
  std::vector<int> key_states;              ///< columns of the modal basis; empty = [N]'s choice
  std::vector<std::string> methods{"lqg", "reoptimized", "truncated", "residualized", "balanced"};
  OptimizeOptions optimizer;
  int continuation_steps = 8;
  /// Also start the reoptimization from the closed-loop balanced controller
  /// (control/closed_loop.h) put in eq 24's structure
  /// (ReducedOrderProblem::realize) when that stabilizes the plant, beside
  /// [N]'s start (eqs 21-23, else the continuation in q and Q2); the design
  /// is the lower J of the two runs, and the document gives both
  /// (designs[].starts). False: [N]'s start only.
  bool reoptimize_from_balanced = true;
};

/// @throws ase::InvalidInput for a model that is not of the nasa form, bad
/// options, or no open-loop flutter crossing below 10x the nominal q when a
/// design factor is used.
nlohmann::json run_synthesize_job(const AseModel& model, const SynthesizeJob& job, const JobControl* ctl);

}  // namespace ase
