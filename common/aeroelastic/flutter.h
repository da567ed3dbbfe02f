#pragma once
// Flutter and root-locus analysis from the eigenvalues of the assembled ASE
// state space (ase_model.h) over a sweep of the velocity V (at the model's
// density) or of the dynamic pressure q (at the model's velocity, as [N]'s
// dynamic-pressure root loci at constant Mach). The flutter point is the first
// crossing of an eigenvalue into the right half plane, refined by bisection
// on max Re(lambda); modes are tracked from point to point by nearest-neighbour
// matching so a root locus can be plotted.
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "aeroelastic/ase_model.h"
#include "core/termination.h"
#include "core/job_control.h"

namespace ase {

class ThreadPool;

enum class SweepVariable { kVelocity, kDynamicPressure };
std::string to_string(SweepVariable v);
SweepVariable parse_sweep_variable(const std::string& text);  ///< "V" or "q"

struct FlutterOptions {
  SweepVariable variable = SweepVariable::kVelocity;
  double from = 0.0, to = 0.0;  ///< sweep range (m/s or Pa), from < to
  int points = 50;              ///< >= 2
  /// Relative width of the bisection bracket at which the crossing is accepted.
  double tolerance = 1e-7;
  /// An eigenvalue counts as unstable when Re(lambda) > threshold * max(1, |lambda|).
  double threshold = 1e-9;
};

struct TrackedMode {
  std::complex<double> eigenvalue;  ///< with Im >= 0
  double frequency = 0.0;           ///< |Im lambda|, rad/s
  double damping = 0.0;             ///< zeta = -Re lambda / |lambda|
};

struct RootLocusPoint {
  double value = 0.0;  ///< the sweep variable
  double velocity = 0.0, dynamic_pressure = 0.0;
  Eigen::VectorXcd eigenvalues;     ///< all, in tracking order
  std::vector<TrackedMode> modes;   ///< one per tracked branch with Im >= 0 at the start
  double max_real = 0.0;
};

struct FlutterPoint {
  double velocity = 0.0, dynamic_pressure = 0.0;
  double frequency = 0.0;  ///< rad/s; 0 for a divergence (real crossing)
  bool divergence = false;
  int branch = -1;         ///< index into RootLocusPoint::eigenvalues
};

struct FlutterResult {
  SweepVariable variable = SweepVariable::kVelocity;
  std::vector<RootLocusPoint> points;
  std::optional<FlutterPoint> flutter;
  /// True when the model is already unstable at the start of the sweep (no
  /// crossing can be located then).
  bool unstable_at_start = false;
  int bisection_steps = 0;
  /// How the bisection on the crossing ended: kConverged when the bracket
  /// met tolerance * max(1, |hi|), kMaxIterations after 200 halvings (the
  /// point is then the bracket's midpoint). Default when there is no crossing.
  SolverSummary bisection;
};

/// The flight condition at sweep value x: V = x at the model's density
/// (q = rho x^2 / 2), or q = x at the model's nominal speed.
FlightCondition sweep_condition(const AseModel& model, SweepVariable variable, double x);

/// Runs the sweep (points evaluated in parallel on `pool` when non-null).
/// @throws ase::InvalidInput for a bad range, a model that fails validate,
/// or an assembly failure (the message names the sweep value).
FlutterResult analyze_flutter(const AseModel& model, const FlutterOptions& options,
                              ThreadPool* pool = nullptr, const JobControl* control = nullptr);

}  // namespace ase
