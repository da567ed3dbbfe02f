#include "core/state_space.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "core/checks.h"

namespace ase {

std::string to_string(StateKind kind) {
  switch (kind) {
    case StateKind::kDisplacement: return "displacement";
    case StateKind::kVelocity: return "velocity";
    case StateKind::kAcceleration: return "acceleration";
    case StateKind::kLag: return "lag";
    case StateKind::kActuator: return "actuator";
    case StateKind::kGust: return "gust";
    case StateKind::kOther: return "other";
  }
  return "other";
}

std::string to_string(OutputKind kind) {
  switch (kind) {
    case OutputKind::kDisplacement: return "displacement";
    case OutputKind::kVelocity: return "velocity";
    case OutputKind::kAcceleration: return "acceleration";
    case OutputKind::kUnspecified: return "unspecified";
  }
  return "unspecified";
}

StateKind parse_state_kind(const std::string& t) {
  if (t == "displacement") return StateKind::kDisplacement;
  if (t == "velocity") return StateKind::kVelocity;
  if (t == "acceleration") return StateKind::kAcceleration;
  if (t == "lag" || t == "aerodynamic_lag") return StateKind::kLag;
  if (t == "actuator") return StateKind::kActuator;
  if (t == "gust") return StateKind::kGust;
  if (t == "other") return StateKind::kOther;
  throw InvalidInput("parse_state_kind: unknown state kind '" + t +
                     "' (expected displacement, velocity, acceleration, lag, actuator, gust or other)");
}

OutputKind parse_output_kind(const std::string& t) {
  if (t == "displacement") return OutputKind::kDisplacement;
  if (t == "velocity") return OutputKind::kVelocity;
  if (t == "acceleration") return OutputKind::kAcceleration;
  if (t == "unspecified" || t.empty()) return OutputKind::kUnspecified;
  throw InvalidInput("parse_output_kind: unknown output kind '" + t +
                     "' (expected displacement, velocity or acceleration)");
}

int time_derivative_order(StateKind kind) {
  switch (kind) {
    case StateKind::kVelocity: return 1;
    case StateKind::kAcceleration: return 2;
    default: return 0;
  }
}

void StateSpace::validate(const std::string& context) const {
  std::ostringstream os;
  if (A.rows() == 0) throw InvalidInput(context + ": the model is empty (A has no rows)");
  if (A.rows() != A.cols()) {
    os << context << ": A must be square, it is " << A.rows() << " x " << A.cols();
    throw InvalidInput(os.str());
  }
  if (B.rows() != A.rows()) {
    os << context << ": B has " << B.rows() << " rows, A has " << A.rows();
    throw InvalidInput(os.str());
  }
  if (B.cols() == 0) throw InvalidInput(context + ": B has no columns (no inputs)");
  if (C.cols() != A.rows()) {
    os << context << ": C has " << C.cols() << " columns, A has " << A.rows() << " rows";
    throw InvalidInput(os.str());
  }
  if (C.rows() == 0) throw InvalidInput(context + ": C has no rows (no outputs)");
  if (D.rows() != C.rows() || D.cols() != B.cols()) {
    os << context << ": D is " << D.rows() << " x " << D.cols() << ", expected " << C.rows()
       << " x " << B.cols() << " (outputs x inputs)";
    throw InvalidInput(os.str());
  }
  if (!state_kinds.empty() && static_cast<Eigen::Index>(state_kinds.size()) != A.rows()) {
    os << context << ": " << state_kinds.size() << " state kinds given for " << A.rows()
       << " states";
    throw InvalidInput(os.str());
  }
  require_finite(context, "A", A);
  require_finite(context, "B", B);
  require_finite(context, "C", C);
  require_finite(context, "D", D);
}

StateSpace make_state_space(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C,
                            Eigen::MatrixXd D, std::vector<StateKind> kinds,
                            OutputKind output_kind) {
  StateSpace sys;
  if (D.size() == 0) D = Eigen::MatrixXd::Zero(C.rows(), B.cols());
  sys.A = std::move(A);
  sys.B = std::move(B);
  sys.C = std::move(C);
  sys.D = std::move(D);
  sys.state_kinds = std::move(kinds);
  sys.output_kind = output_kind;
  sys.validate("make_state_space");
  return sys;
}

}  // namespace ase
