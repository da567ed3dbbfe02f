#pragma once
// How an iterative solver ended: one channel for every iterative method of
// the project (low-rank ADI, the Riccati solver's Newton refinement, the
// controller optimizer, the flutter bisection), after Ceres' TerminationType
// and SLICOT's INFO / IWARN. Callers branch on `termination`; `message` is
// for people (reports, documents) and is never parsed.

#include <string>

namespace ase {

enum class Termination {
  kConverged,      ///< the method's tolerance was met
  kMaxIterations,  ///< the iteration (or step) limit was reached first
  kStalled,        ///< no further progress possible (no descent, a step left the feasible set)
  kDiverged,       ///< the iterates grew without bound or became non-finite
  kCancelled,      ///< a cooperative cancel was honoured
};

/// "converged", "max_iterations", "stalled", "diverged", "cancelled".
inline const char* to_string(Termination t) {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kMaxIterations: return "max_iterations";
    case Termination::kStalled: return "stalled";
    case Termination::kDiverged: return "diverged";
    case Termination::kCancelled: return "cancelled";
  }
  return "unknown";
}

/// What an iterative solver reports about its own end.
struct SolverSummary {
  Termination termination = Termination::kConverged;
  int iterations = 0;
  std::string message;  ///< which test ended it, with the numbers
  bool converged() const { return termination == Termination::kConverged; }
};

}  // namespace ase
