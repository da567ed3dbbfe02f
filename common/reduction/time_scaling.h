#pragma once
// Time-scale conversion of [H] Hammerand, Gariffo, Roughen (2011), sec. III.
//
// Convention used throughout this project (derived from eqs 30-35):
//   tau = alpha t                                               (eq 30)
//   x = R x~,  R = diag(alpha^{d_i}),  d_i = time-derivative order of state i
//   (d = 0 displacement / lag / actuator / gust / other, d = 1 velocity,
//   d = 2 acceleration; for the ASE state [xi; xi_dot; z], R = diag(I, alpha I, I),
//   the R of eq 35, which is also the D of the issue text).
// Substituting dx/dt = alpha R dx~/dtau into x_dot = A x + B u, y = C x + D u:
//   A~ = (1/alpha) R^{-1} A R                                    (eq 36)
//   B~ = (1/alpha) R^{-1} B                                      (eq 36)
//   C~ = (1/beta) C R,   D~ = (1/beta) D                         (eq 38; eq 38
//        prints D without 1/beta, but eq 43 divides it by alpha^2 = beta)
//   beta = 1, alpha, alpha^2 for displacement, velocity, acceleration output (eq 41)
// These compact forms agree with the explicit ones (eqs 42-45) and with the
// paper's example (eqs 81-82: B~ = [0, -1493.9, 0] at alpha = 1000).
// Transfer functions: G~(s) = G(alpha s) / beta, so the Hankel singular values
// obey sigma~ = sigma / beta (eq 62). Gramians (derived like eqs 55-58):
//   W~c = (1/alpha) R^{-1} W_c R^{-1}                            (eq 57)
//   W~o = (alpha/beta^2) R W_o R                                 (eq 58)
// and a balancing transformation of the recast system maps back as T = R T~
// (eq 63). A reduced model computed in tau maps back to t units by
//   A_r = alpha A~_r, B_r = alpha B~_r, C_r = beta C~_r, D_r = beta D~_r.
//
// Without state kinds, R = I (plain scaling A~ = A/alpha, B~ = B/alpha) and
// beta follows the output kind (1 when unspecified); `used_state_kinds` is false.

#include <Eigen/Dense>

#include <string>
#include <vector>

#include "core/state_space.h"

namespace ase {

/// beta of [H] eq 41 for an output kind (1 for kUnspecified).
double output_beta(OutputKind kind, double alpha);

/// The factors of the recast tau = alpha t that a dense and a sparse model
/// share: R = diag(r) with r_i = alpha^order for each state kind ([H] eq 35;
/// ones when there are no kinds) and beta for the output kind ([H] eq 41).
struct TimeScale {
  double alpha = 1;
  double beta = 1;
  Eigen::VectorXd r;  ///< diagonal of R (eq 35)
  bool used_state_kinds = false;
};
/// @throws ase::InvalidInput "<fn>: alpha must be a positive finite number,
/// got ..." for a bad alpha.
TimeScale time_scale_factors(const std::vector<StateKind>& kinds, int n, OutputKind output_kind,
                             double alpha, const std::string& fn);

struct TimeScaledSystem : TimeScale {
  StateSpace sys;            ///< A~, B~, C~, D~ (time unit tau = alpha t)
  std::string note;          ///< what was done, for diagnostics
};

/// Recasts `sys` in the time scale tau = alpha t ([H] eqs 30-45).
/// @throws InvalidInput when alpha is not a positive finite number, or sys is invalid.
/// Cost: O(n^2).
TimeScaledSystem time_scale(const StateSpace& sys, double alpha);

/// Maps a model whose time unit is tau = alpha t back to t (see the header
/// comment). States keep their kinds only if `kinds` are supplied.
StateSpace unscale(const StateSpace& sys_tilde, double alpha, double beta);

/// The same plant with another output kind, by differentiating the output:
/// y_dot = C A x + C B u, y_ddot = C A^2 x + C A B u. Allowed from
/// displacement to velocity/acceleration and from velocity to acceleration,
/// when D = 0 (and, for two derivatives, C B = 0 to working precision), so the
/// derived output needs no derivative of u. Returns sys unchanged for the same kind.
/// @throws InvalidInput when the output kind is unspecified or the derivation
///         would need a derivative of the input.
StateSpace with_output_kind(const StateSpace& sys, OutputKind kind);

}  // namespace ase
