#pragma once
// Additive decomposition G = G_s + G_u of a system into its stable part and its
// unstable (or marginally stable) part, as SLICOT AB09MD/AB09ND do before
// reducing: an ordered real Schur form puts the eigenvalues with
// Re(lambda) < boundary first, and the Sylvester equation
//   T11 X - X T22 + T12 = 0    (DTRSYL)
// block-diagonalizes it:  [I -X; 0 I] U^T A U [I X; 0 I] = diag(T11, T22).

#include <Eigen/Dense>

#include <string>

#include "linalg/lapack.h"

namespace ase {

struct StableSplit {
  int n_stable = 0, n_unstable = 0;
  double boundary = 0;  ///< eigenvalues with Re < boundary count as stable
  /// Stable part in Schur coordinates: x_s' = T_s x_s + B_s u, y_s = C_s x_s.
  Eigen::MatrixXd T_s, B_s, C_s;
  /// Unstable part: x_u' = A_u x_u + B_u u, y_u = C_u x_u.
  Eigen::MatrixXd A_u, B_u, C_u;
  /// Maps between the original coordinates x and the parts:
  ///   x = V_s x_s + V_u x_u,  x_s = W_s^T x,  x_u = W_u^T x,  W^T V = I.
  /// V_s = U(:, 1:ns) has orthonormal columns.
  Eigen::MatrixXd V_s, W_s, V_u, W_u;
  /// The real Schur form of T_s (which is already quasi-triangular): T = T_s, U = I.
  lapack::RealSchur schur_s;
  Eigen::VectorXcd eigenvalues_unstable;
  double sylvester_residual = 0;  ///< ||T11 X - X T22 + T12||_F / (||T||_F ||X||_F + ||T12||_F)
};

/// Splits (A, B, C) at Re(lambda) = boundary. Eigenvalues with
/// Re(lambda) >= boundary - marginal_tol * ||D^-1 A D||_F are put in the
/// unstable part (so poles on the imaginary axis, e.g. rigid-body modes, are
/// kept exactly); D is DGEBAL's diagonal scaling (balanced_frobenius_norm),
/// so the margin does not grow with a model's units or row scaling.
/// @throws NumericalError when the reordering or the Sylvester equation fails
///         (the two spectra overlap numerically).
/// Cost: O(n^3).
StableSplit stable_split(const Eigen::Ref<const Eigen::MatrixXd>& A,
                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& C, double boundary = 0.0,
                         double marginal_tol = 1e-10);

}  // namespace ase
