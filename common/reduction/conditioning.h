#pragma once
// Conditioning diagnostics of the (recast) Lyapunov equations, [H] sec. VIII.

#include <Eigen/Dense>

#include <vector>

#include "core/state_space.h"

namespace ase {

/// 2-norm condition number sigma_max / sigma_min (DGESDD); +inf when A is
/// singular to working precision. O(n^3).
double cond2(const Eigen::Ref<const Eigen::MatrixXd>& A);

/// Estimate of cond2 of a matrix from its real Schur form T (orthogonally
/// similar, so the same singular values): the Lanczos process on T^T T for
/// sigma_max and on (T^T T)^-1 for 1 / sigma_min, each step two GEMVs or two
/// quasi-triangular substitutions, until the largest Ritz value's residual
/// bound is < 1e-6 of it or after 60 steps. A lower bound that converges to
/// cond2. O(n^2) per step. +inf when a diagonal block of T is singular.
double cond2_from_schur(const Eigen::Ref<const Eigen::MatrixXd>& T);

/// 2-norm (largest singular value). O(n^3).
double norm2(const Eigen::Ref<const Eigen::MatrixXd>& A);

/// The sensitivity bound of [H] eqs 69-72 (Hewer & Kenney 1988, SIAM J.
/// Control Optim. 26(2)) for the controllability equation
///   A~ W~c + W~c A~^T + Q~ = 0,  Q~ = B~ B~^T,
/// under the perturbation A~ -> A~ + dA~, B~ -> B~ + dB~ (eqs 85-86).
///   H~  solves  A~ H~ + H~ A~^T + I = 0  (eq 71, unperturbed A~)
///   rel_A = ||dA~||_2 / ||A~ + dA~||_2,   rel_Q = ||dQ~||_2 / ||Q~ + dQ~||_2,
///   dQ~ = (B~+dB~)(B~+dB~)^T - Q~
///   RHS = 2 ||A~ + dA~||_2 ||H~||_2 (rel_A + rel_Q)
///   LHS = ||dW~c||_2 / ||W~c + dW~c||_2, measured by solving both equations
///         with Hammarling's method.
/// RHS is Hewer & Kenney's bound, the factor multiplying BOTH relative
/// perturbations. Eq 72 as typeset puts the bracket around rel_A only
/// (`rhs_as_printed` = 2 ||A~+dA~|| ||H~|| rel_A + rel_Q); the paper's Table 1
/// values (7.907e9 at alpha = 1, 8.7303 at alpha = 1000) are reproduced by
/// the first reading, so that is `rhs`.
struct SensitivityBound {
  double lhs = 0, rhs = 0;
  double norm_H = 0;            ///< ||H~||_2
  double rel_A = 0, rel_Q = 0;
  double rhs_as_printed = 0;
};
/// @pre A~ and A~ + dA~ Hurwitz. @throws InvalidInput otherwise. O(n^3).
SensitivityBound lyapunov_sensitivity(const Eigen::Ref<const Eigen::MatrixXd>& A_tilde,
                                      const Eigen::Ref<const Eigen::MatrixXd>& B_tilde,
                                      const Eigen::Ref<const Eigen::MatrixXd>& dA_tilde,
                                      const Eigen::Ref<const Eigen::MatrixXd>& dB_tilde);

/// The perturbation of the paper's Table 1: every nonzero entry of A and B is
/// changed by `relative` (dA_ij = relative * A_ij), except the kinematic
/// identity entries (A_ij == 1 in a row of a displacement state: xi_dot =
/// xi_dot). Without state kinds every entry equal to 1 is left unchanged.
struct Perturbation {
  Eigen::MatrixXd dA, dB;
};
Perturbation table1_perturbation(const StateSpace& sys, double relative = 0.01);

}  // namespace ase
