#include "reduction/time_scaling.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"

namespace ase {

double output_beta(OutputKind kind, double alpha) {
  switch (kind) {
    case OutputKind::kVelocity: return alpha;
    case OutputKind::kAcceleration: return alpha * alpha;
    default: return 1.0;
  }
}

TimeScale time_scale_factors(const std::vector<StateKind>& kinds, int n, OutputKind output_kind,
                             double alpha, const std::string& fn) {
  if (!(alpha > 0) || !std::isfinite(alpha)) {
    std::ostringstream os;
    os << fn << ": alpha must be a positive finite number, got " << alpha;
    throw InvalidInput(os.str());
  }
  TimeScale ts;
  ts.alpha = alpha;
  ts.beta = output_beta(output_kind, alpha);
  ts.r = Eigen::VectorXd::Ones(n);
  for (int i = 0; i < static_cast<int>(kinds.size()) && i < n; ++i) {
    ts.r(i) = std::pow(alpha, time_derivative_order(kinds[i]));
  }
  ts.used_state_kinds = !kinds.empty();
  return ts;
}

TimeScaledSystem time_scale(const StateSpace& sys, double alpha) {
  sys.validate("time_scale");
  TimeScaledSystem out;
  static_cast<TimeScale&>(out) = time_scale_factors(sys.state_kinds, sys.n(), sys.output_kind, alpha, "time_scale");
  const int n = sys.n();
  if (out.used_state_kinds) {
    out.note = "time scaling with R from the state kinds ([H] eqs 35-38)";
  } else {
    out.note = "no state kinds: plain time scaling A~ = A/alpha, B~ = B/alpha (R = I)";
  }
  if (sys.output_kind == OutputKind::kUnspecified) out.note += "; output kind unspecified: beta = 1";
  const Eigen::VectorXd& r = out.r;
  StateSpace& t = out.sys;
  t = sys;
  // A~ = (1/alpha) R^-1 A R: entry (i,j) times r_j / (alpha r_i).
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) t.A(i, j) = sys.A(i, j) * (r(j) / (alpha * r(i)));
  for (int i = 0; i < n; ++i) t.B.row(i) = sys.B.row(i) / (alpha * r(i));
  for (int j = 0; j < n; ++j) t.C.col(j) = sys.C.col(j) * (r(j) / out.beta);
  t.D = sys.D / out.beta;
  std::ostringstream unit;
  unit << sys.time_unit << "/" << alpha;
  t.time_unit = unit.str();
  return out;
}

StateSpace unscale(const StateSpace& sys_tilde, double alpha, double beta) {
  StateSpace s = sys_tilde;
  s.A *= alpha;
  s.B *= alpha;
  s.C *= beta;
  s.D *= beta;
  return s;
}

StateSpace with_output_kind(const StateSpace& sys, OutputKind kind) {
  if (kind == sys.output_kind) return sys;
  auto order = [](OutputKind k) {
    switch (k) {
      case OutputKind::kDisplacement: return 0;
      case OutputKind::kVelocity: return 1;
      case OutputKind::kAcceleration: return 2;
      default: return -1;
    }
  };
  const int from = order(sys.output_kind), to = order(kind);
  if (from < 0 || to < 0) {
    throw InvalidInput("with_output_kind: the model's output kind is " + to_string(sys.output_kind) +
                       "; cannot derive a " + to_string(kind) + " output from it");
  }
  if (to < from) {
    throw InvalidInput("with_output_kind: cannot integrate a " + to_string(sys.output_kind) +
                       " output into a " + to_string(kind) + " output");
  }
  const double tol = 1e3 * std::numeric_limits<double>::epsilon();
  StateSpace s = sys;
  for (int step = from; step < to; ++step) {
    // d/dt (C x + D u) = C A x + C B u + D u_dot: needs D = 0.
    const double scale = std::max(1.0, s.C.norm() * sys.B.norm());
    if (s.D.norm() > tol * scale) {
      throw InvalidInput("with_output_kind: the " + std::string(step == from ? "D" : "C B") +
                         " term is nonzero, so a " + to_string(kind) +
                         " output would need a derivative of the input");
    }
    s.D = s.C * sys.B;
    s.C = s.C * sys.A;
  }
  s.output_kind = kind;
  return s;
}

}  // namespace ase
