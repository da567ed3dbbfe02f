#pragma once
// Dense continuous-time algebraic Riccati equations (CARE).
//
//   Hamiltonian form:   A^T X + X A - X G X + Q = 0,
//                       G = G^T >= 0 (usually B R^-1 B^T),  Q = Q^T >= 0;
//   LQR form with a cross term (SLICOT SB02OD, JOBL = 'N'):
//                       A^T X + X A - (X B + S) R^-1 (B^T X + S^T) + Q = 0,
//                       R = R^T > 0.
//
// The stabilizing solution X (A - G X Hurwitz) is computed by Laub's Schur
// method [Laub 1979, "A Schur method for solving algebraic Riccati
// equations", IEEE TAC 24(6)] as SLICOT SB02MD does (DICO = 'C',
// HINV = 'D', SORT = 'S'):
//   1. the Hamiltonian  H = [[A, -G], [-Q, -A^T]]  (2n x 2n), optionally with
//      SB02MD's scaling SCAL = 'G': s = sqrt(||Q||_1) / sqrt(||G||_1), applied
//      only when ||Q||_1 > ||G||_1 > 0, G_s = s G, Q_s = Q / s, X = s X_s;
//   2. the ordered real Schur form H = U T U^T with the n eigenvalues of
//      negative real part leading (DGEES, SORT = 'S');
//   3. X = U21 U11^-1 from an LU factorization of U11 (DGETRF/DGETRS) with its
//      1-norm reciprocal condition number (DGECON), then X = (X + X^T) / 2.
// Cost: O(n^3) - one 2n x 2n real Schur form (about 25 (2n)^3 flops).
//
// Accuracy. The method is backward stable as an eigenvalue computation, not
// as a Riccati solver: the relative residual
//   ||A^T X + X A - X G X + Q||_F / (||A^T X||_F + ||X A||_F + ||X G X||_F + ||Q||_F)
// grows, as a rule of thumb, no faster than n * eps / rcond(U11) (X = U21
// U11^-1 amplifies the errors of the computed invariant subspace by
// cond(U11); cf. Laub 1979 and the CAREX report). Measured in tests/linalg/riccati_test.cpp
// (OpenBLAS LAPACK, x86-64):
//   SLICOT SB02MD / SB02OD examples (n = 2):  ~3e-16, X exact to ~15 digits;
//   CAREX 1.3 (n = 4) 9e-16, 1.4 (n = 8) 1e-14, 1.5 (n = 9) 3e-14 (rcond ~0.1);
//   CAREX 1.6 (n = 30, J-100 jet engine, rcond(U11) ~7e-5, ||X||_F ~3.6e3): 3e-12;
//   CAREX 1.2 (n = 2): X exact to 4e-15 relative;
//   CAREX 2.3 (n = 2, ill conditioned as EPS grows), EPS = 1 / 1e3 / 1e6:
//     residual 2e-16 / 4e-15 / 6e-13, X entrywise exact to 4e-16 / 2e-14 / 4e-11;
//   random stabilizable problems n = 5 / 30 / 100: 7e-16 / 3e-14 / 2e-13.
// Badly conditioned problems (rcond(U11) small, or Hamiltonian eigenvalues
// near the imaginary axis) lose accuracy in proportion; the status flag
// reports a residual above residual_factor * n * eps. A Newton refinement
// step (Kleinman) and balancing of H (SB02MD does not balance either) are not
// implemented.

#include <Eigen/Dense>

#include <optional>
#include <string>

namespace ase {

struct RiccatiOptions {
  /// SB02MD SCAL = 'G' (true) or 'N' (false): scale G and Q by
  /// s = sqrt(||Q||_1 / ||G||_1) when ||Q||_1 > ||G||_1 > 0. Default true.
  bool scale = true;
  /// An eigenvalue lambda of H counts as on the imaginary axis when
  ///   |Re lambda| <= imag_axis_rtol * ||H||_1  (H after scaling).
  /// Default 100 * eps. Must be >= 0.
  double imag_axis_rtol = 100 * Eigen::NumTraits<double>::epsilon();
  /// U11 counts as singular when rcond(U11) < rcond_factor * n * eps.
  /// Default 1 (the threshold n * eps). Must be >= 0.
  double rcond_factor = 1;
  /// status is kInaccurate when the relative residual exceeds
  ///   residual_factor * n * eps.  Default 1e4. Must be > 0.
  double residual_factor = 1e4;
};

enum class RiccatiStatus {
  kSuccess,     ///< residual <= residual_factor * n * eps
  kInaccurate,  ///< X was computed but its relative residual is larger (see message)
};

struct RiccatiSolution {
  Eigen::MatrixXd X;  ///< the stabilizing solution, symmetrized
  /// Eigenvalues of the closed loop A - G X: the n selected (stable)
  /// eigenvalues of H, in the order of the ordered Schur form.
  Eigen::VectorXcd closed_loop_eigenvalues;
  double rcond = 0;     ///< reciprocal 1-norm condition number of U11 (DGECON)
  /// Relative residual (riccati_residual()) of the Hamiltonian-form equation
  /// actually solved: for the LQR form, of (A_r, G, Q_r) below.
  double residual = 0;
  double scaling = 1;   ///< s of the SB02MD scaling (1 when not applied)
  RiccatiStatus status = RiccatiStatus::kSuccess;
  std::string message;  ///< empty on kSuccess, else what is wrong and by how much
};

/// Stabilizing solution of A^T X + X A - X G X + Q = 0 (Laub's Schur method,
/// SLICOT SB02MD with DICO = 'C', HINV = 'D', SORT = 'S').
/// @pre G, Q symmetric positive semidefinite; (A, G) stabilizable and (Q, A)
///      detectable (then the stabilizing solution exists, is unique and PSD).
/// @throws InvalidInput when A, G or Q is not square n x n, holds NaN/Inf, or
///         G or Q is not symmetric (||M - M^T||_F > 1e-12 ||M||_F); or when
///         an option is out of range.
/// @throws NumericalError when H has eigenvalues on or too near the imaginary
///         axis (no stabilizing solution: the pair is not stabilizable /
///         detectable on the axis), when DGEES does not select exactly n
///         stable eigenvalues, or when U11 is singular (rcond(U11) <
///         rcond_factor * n * eps: typically an uncontrollable unstable mode
///         of (A, G), i.e. (A, B) not stabilizable).
/// Cost: O(n^3).
RiccatiSolution solve_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& G,
                           const Eigen::Ref<const Eigen::MatrixXd>& Q,
                           const RiccatiOptions& options = {});

/// Stabilizing solution of the LQR form
///   A^T X + X A - (X B + S) R^-1 (B^T X + S^T) + Q = 0
/// (SLICOT SB02OD, DICO = 'C', JOBB = 'B', JOBL = 'Z' or 'N'), reduced to the
/// Hamiltonian form with R = L L^T (Cholesky), B~ = B L^-T, S~ = S L^-T:
///   A_r = A - B~ S~^T,  G = B~ B~^T,  Q_r = Q - S~ S~^T.
/// (SB02OD itself works on the extended pencil, avoiding R^-1; for a badly
/// conditioned R this reduction loses accuracy in proportion to cond(R).)
/// @pre Q - S R^-1 S^T positive semidefinite, (A, B) stabilizable.
/// @throws InvalidInput for wrong shapes (B n x m, Q n x n, R m x m, S n x m),
///         NaN/Inf, non-symmetric Q or R, or R not positive definite
///         (its Cholesky factorization fails); and what the Hamiltonian form
///         throws.
/// Cost: O(n^3 + n^2 m + m^3).
RiccatiSolution solve_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B,
                           const Eigen::Ref<const Eigen::MatrixXd>& Q,
                           const Eigen::Ref<const Eigen::MatrixXd>& R,
                           const std::optional<Eigen::MatrixXd>& S,
                           const RiccatiOptions& options = {});

/// Relative residual of a candidate X for A^T X + X A - X G X + Q = 0:
///   ||A^T X + X A - X G X + Q||_F / (||A^T X||_F + ||X A||_F + ||X G X||_F + ||Q||_F)
/// (0 when the denominator is 0). Plain double arithmetic. O(n^3).
/// @throws InvalidInput on mismatched shapes.
double riccati_residual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                        const Eigen::Ref<const Eigen::MatrixXd>& G,
                        const Eigen::Ref<const Eigen::MatrixXd>& Q,
                        const Eigen::Ref<const Eigen::MatrixXd>& X);

/// LQR state-feedback gain. Sign convention: u = -K x, so the closed loop is
///   x' = (A - B K) x,   K = R^-1 (B^T X + S^T)   (m x n),
/// with X the stabilizing solution of the LQR-form CARE above; minimizes
///   J = int_0^oo (x^T Q x + 2 x^T S u + u^T R u) dt.
/// A - B K is Hurwitz. Throws what solve_care (LQR form) throws; a result with
/// status kInaccurate is returned as a gain anyway (check with solve_care when
/// that matters). Cost: O(n^3).
Eigen::MatrixXd lqr_gain(const Eigen::Ref<const Eigen::MatrixXd>& A,
                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                         const Eigen::Ref<const Eigen::MatrixXd>& R,
                         const std::optional<Eigen::MatrixXd>& S = std::nullopt,
                         const RiccatiOptions& options = {});

/// Steady-state Kalman-Bucy filter gain, by duality with the LQR form. For
///   x' = A x + B u + G_w w,   y = H x + v,   E[w w^T] = R_w delta,
///   E[v v^T] = R_v delta  (w, v uncorrelated),
/// P is the stabilizing solution of the filter Riccati equation
///   A P + P A^T - P H^T R_v^-1 H P + G_w R_w G_w^T = 0
/// (solve_care(A^T, H^T R_v^-1 H, G_w R_w G_w^T)), and the gain is
///   L = P H^T R_v^-1   (n x p),
/// with the estimator x^' = A x^ + B u + L (y - H x^); A - L H is Hurwitz.
/// These are the forms the project brief attributes to NASA TP-1876 eqs
/// C22-C23 (not re-derived here from the report).
/// @pre R_w symmetric PSD, R_v symmetric PD, (A, G_w R_w^1/2) stabilizable,
///      (H, A) detectable.
/// @throws InvalidInput on wrong shapes (H p x n, G_w n x q, R_w q x q, R_v
///         p x p), NaN/Inf, non-symmetric R_w or R_v, R_v not positive
///         definite; and what solve_care throws. Cost: O(n^3).
Eigen::MatrixXd kalman_gain(const Eigen::Ref<const Eigen::MatrixXd>& A,
                            const Eigen::Ref<const Eigen::MatrixXd>& H,
                            const Eigen::Ref<const Eigen::MatrixXd>& G_w,
                            const Eigen::Ref<const Eigen::MatrixXd>& R_w,
                            const Eigen::Ref<const Eigen::MatrixXd>& R_v,
                            const RiccatiOptions& options = {});

}  // namespace ase
