#pragma once
// ase::StateSpace: a continuous-time LTI model  x' = A x + B u,  y = C x + D u,
// with a physical kind for every state and a kind for the output.
//
// The state kinds drive the time-scale conversion of [H] Hammerand, Gariffo,
// Roughen (2011), eqs 30-45: a velocity state is rescaled by alpha, a
// displacement or aerodynamic-lag state is not (see time_scaling.h).

#include <Eigen/Dense>

#include <optional>
#include <string>
#include <vector>

namespace ase {

/// Physical meaning of one state. The time-derivative order (0 for
/// displacement, 1 for velocity, 2 for acceleration) sets how the state scales
/// under the change of time scale tau = alpha t ([H] eqs 31-35).
enum class StateKind { kDisplacement, kVelocity, kAcceleration, kLag, kActuator, kGust, kOther };

/// What the output rows of C measure ([H] eqs 21, 27, 28); sets beta of [H] eq 41.
enum class OutputKind { kDisplacement, kVelocity, kAcceleration, kUnspecified };

std::string to_string(StateKind kind);
std::string to_string(OutputKind kind);
/// @throws ase::InvalidInput naming the text when it is not a known kind.
/// Accepts "displacement", "velocity", "acceleration", "lag" (or
/// "aerodynamic_lag"), "actuator", "gust", "other".
StateKind parse_state_kind(const std::string& text);
/// Accepts "displacement", "velocity", "acceleration", "unspecified".
OutputKind parse_output_kind(const std::string& text);

/// Order of the time derivative a state kind represents: 1 for velocity, 2 for
/// acceleration, 0 for every other kind (displacement, lag, actuator, gust,
/// other). Used to build R of [H] eq 35.
int time_derivative_order(StateKind kind);

struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  /// Empty, or one kind per state.
  std::vector<StateKind> state_kinds;
  OutputKind output_kind = OutputKind::kUnspecified;
  std::string name;
  std::string time_unit = "s";

  int n() const { return static_cast<int>(A.rows()); }
  int m() const { return static_cast<int>(B.cols()); }
  int p() const { return static_cast<int>(C.rows()); }
  bool has_state_kinds() const { return !state_kinds.empty(); }

  /// Checks shapes (A n x n, B n x m, C p x n, D p x m, kinds empty or n),
  /// that n, m, p > 0, and that every entry is finite.
  /// @throws ase::InvalidInput whose message starts with `context` and names
  /// the matrix and the problem (e.g. "B has 3 rows, A has 4", "A(2,1) is NaN").
  void validate(const std::string& context = "StateSpace") const;
};

/// Builds a StateSpace with D = 0 when D is empty, and validates it.
StateSpace make_state_space(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C,
                            Eigen::MatrixXd D = Eigen::MatrixXd(),
                            std::vector<StateKind> kinds = {},
                            OutputKind output_kind = OutputKind::kUnspecified);

}  // namespace ase
