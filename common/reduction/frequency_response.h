#pragma once
// Frequency response G(s) = C (sI - A)^{-1} B + D of an ase::StateSpace, and
// grid-plus-refinement estimates of its H-infinity / L-infinity norm.
//
// Method: [L] A. J. Laub, "Efficient multivariable frequency response
// computations", IEEE Trans. Automatic Control 26(2):407-408, 1981. A is
// reduced once to upper Hessenberg form H = Q^T A Q (O(n^3)); then for every
// frequency (sI - H) is factored by Gaussian elimination with partial pivoting
// between adjacent rows (the only rows with a nonzero in the pivot column), which
// costs O(n^2) instead of the O(n^3) of a dense solve, and the triangular solves
// cost O(n^2 min(m, p)).
//
// Unstable models (e.g. flutter models) are allowed everywhere: the response is
// then evaluated on the imaginary axis all the same, and the "norm" estimated by
// estimate_hinf_norm is the L-infinity norm sup_omega sigma_max(G(j omega)),
// which equals the H-infinity norm only when A is stable.

#include <Eigen/Dense>

#include <complex>
#include <optional>
#include <unordered_map>
#include <vector>

#include "core/state_space.h"

namespace ase {

/// The form FrequencyResponseEvaluator reduces A to once.
enum class EvaluatorForm {
  kHessenberg,  ///< [L]: 10/3 n^3 once, an O(n^2) Hessenberg LU per point
  kSchur,       ///< real Schur form (LAPACK DGEES, about 25 n^3 once): each
                ///< point is a quasi-triangular back substitution, no LU
                ///< and no copy of the matrix (about 4x faster per point
                ///< at n = 2000); pays off above roughly 100 points
};

/// Evaluates G(s) = C (sI - A)^{-1} B + D at many points after a one-time
/// Hessenberg reduction of A ([L]). Immutable after construction; evaluate()
/// and evaluate_s() are const and may be called from several threads at once.
/// When A is already upper quasi-triangular (a real Schur form, e.g. the
/// stable part of a split) it is used as it is, with the quasi-triangular
/// solve of EvaluatorForm::kSchur.
class FrequencyResponseEvaluator {
 public:
  /// Balances A by a diagonal similarity (LAPACK DGEBAL, JOB = 'S': powers
  /// of 2, exact; A~ = D^-1 A D, B~ = D^-1 B, C~ = C D), reduces A~ to upper
  /// Hessenberg form H = Q^T A~ Q with Eigen::HessenbergDecomposition
  /// (Householder reflections, the LAPACK dgehrd algorithm) and stores
  /// B^ = Q^T B~, C^ = C~ Q, D and ||H||_1. The balancing keeps ||H||_1 of
  /// the size of the spectrum for badly scaled models (a modal model's
  /// stiffness rows), and with it the singularity tolerance of evaluate().
  /// Preconditions: sys passes StateSpace::validate(); A may be unstable.
  /// @throws ase::InvalidInput (message starting
  /// "FrequencyResponseEvaluator") when sys fails validate().
  /// Cost: O(n^3) once (10/3 n^3 for H, Q), plus O(n^2 (m + p)) for B^, C^.
  explicit FrequencyResponseEvaluator(const StateSpace& sys,
                                      EvaluatorForm form = EvaluatorForm::kHessenberg);

  /// G(j omega) = C^ (j omega I - H)^{-1} B^ + D, a p x m complex matrix.
  /// Preconditions: omega finite (negative omega gives conj(G(j|omega|))).
  /// @throws ase::InvalidInput when omega is not finite.
  /// @throws ase::NumericalError naming omega when (j omega I - H) is singular
  /// to working precision: a pivot of its LU factorisation has modulus
  /// <= n * eps * (||H||_1 + |omega|) (an upper bound of n*eps*||j omega I - H||_1),
  /// i.e. A has an eigenvalue on the imaginary axis at +-j omega to working
  /// precision and the response is infinite; also when the result overflows.
  /// Cost: O(n^2 (min(m, p) + 1) + n m p) per call: O(n^2) for the Hessenberg
  /// LU with adjacent-row partial pivoting, O(n^2) per right-hand side for the
  /// triangular solves (with B^ when m <= p, with C^ from the left otherwise).
  /// Source: [L]; the Hessenberg LU is Golub & Van Loan, "Matrix
  /// Computations", 4th ed., sec. 4.3.4 (growth factor at most n).
  Eigen::MatrixXcd evaluate(double omega) const;

  /// G(s) at a general complex point s, same algorithm as evaluate().
  /// Preconditions: s has finite real and imaginary parts.
  /// @throws ase::InvalidInput when s is not finite.
  /// @throws ase::NumericalError naming s when (sI - H) is singular to working
  /// precision (a pivot <= n * eps * (||H||_1 + |s|)), i.e. s is an eigenvalue
  /// of A to working precision; also when the result overflows.
  /// Cost: O(n^2 (min(m, p) + 1) + n m p). Source: [L].
  Eigen::MatrixXcd evaluate_s(std::complex<double> s) const;

  int n() const { return static_cast<int>(H_.rows()); }
  int m() const { return static_cast<int>(B_.cols()); }
  int p() const { return static_cast<int>(C_.rows()); }
  /// The upper Hessenberg H = Q^T D^-1 A D Q (entries below the subdiagonal
  /// are 0): similar to A.
  const Eigen::MatrixXd& hessenberg() const { return H_; }
  const Eigen::MatrixXd& D() const { return D_; }

 private:
  Eigen::MatrixXcd evaluate_impl(std::complex<double> s, const char* function,
                                 bool on_axis) const;
  // (sI - H)^{-1} applied by blocks of the quasi-triangular H (quasi_).
  Eigen::MatrixXcd evaluate_quasi_triangular(std::complex<double> s, const char* function,
                                             bool on_axis) const;
  void use_as_is(const StateSpace& sys);

  using RowMajorMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  Eigen::MatrixXd H_;       // Q^T A Q, upper Hessenberg
  RowMajorMatrixXd H_row_;  // the same, row-major (the LU works on rows)
  Eigen::MatrixXd B_;       // Q^T B
  Eigen::MatrixXd C_;       // C Q
  Eigen::MatrixXd D_;
  double norm1_H_ = 0;      // ||H||_1, the scale of the singularity test
  bool quasi_ = false;      // H upper quasi-triangular (then H_row_ is empty)
  std::vector<Eigen::Index> block_;  // quasi_: first row of each diagonal block
};

/// The response on a frequency grid: G[k] = G(j omega(k)).
struct FrequencyResponse {
  Eigen::VectorXd omega;
  std::vector<Eigen::MatrixXcd> G;
};

/// G(j omega_k) for every entry of omega (rad per sys.time_unit), in order.
/// Preconditions: sys passes validate(); every omega_k finite (omega may be
/// empty: the result is then empty).
/// @throws ase::InvalidInput (message starting "frequency_response") when sys
/// fails validate() or omega(k) is not finite (naming k).
/// @throws ase::NumericalError naming the frequency when (j omega_k I - A) is
/// singular to working precision (see FrequencyResponseEvaluator::evaluate).
/// Cost: O(n^3) once + O(n^2 (min(m, p) + 1) + n m p) per frequency.
/// Source: [L] via FrequencyResponseEvaluator.
FrequencyResponse frequency_response(const StateSpace& sys, const Eigen::VectorXd& omega);

/// A log-spaced grid of `points` frequencies from omega_lo to omega_hi with
/// omega_lo = (smallest nonzero |eigenvalue of A|) / 100 and
/// omega_hi = (largest |eigenvalue of A|) * 100, so every mode's natural
/// frequency lies two decades inside the grid. An eigenvalue counts as zero
/// when |lambda| <= n * eps * ||A||_1 (poles at the origin have no frequency
/// scale). When every eigenvalue is zero (A = 0 or nilpotent: integrators
/// only), the scale is taken as ||A||_1 if it is nonzero and 1 rad per time
/// unit otherwise, and the grid runs from scale/100 to scale*100.
/// Preconditions: sys passes validate(); points >= 2.
/// @throws ase::InvalidInput (message starting "default_frequency_grid") when
/// points < 2 or sys fails validate().
/// @throws ase::NumericalError when the eigenvalue iteration does not converge.
/// Cost: O(n^3) (eigenvalues of A by Eigen::EigenSolver, Francis QR as in
/// LAPACK dhseqr) + O(points).
Eigen::VectorXd default_frequency_grid(const StateSpace& sys, int points);

/// Result of estimate_hinf_norm / estimate_hinf_error.
struct HinfEstimate {
  /// max sigma_max(G(j omega)) over every frequency evaluated: a LOWER bound
  /// of the true H-infinity (L-infinity, for unstable models) norm, up to
  /// rounding. +infinity when the response is singular at an evaluated
  /// frequency (a pole on the imaginary axis; see the functions).
  double value = 0;
  /// The frequency (rad per time unit) where `value` was attained; 0 for DC,
  /// +infinity when the largest value is the limit sigma_max(D) at omega -> inf.
  double omega_peak = 0;
  /// Number of finite frequencies at which the response was evaluated (for
  /// estimate_hinf_error each frequency counts once although both models are
  /// evaluated there). The omega = infinity check (sigma_max(D)) is not counted.
  int evaluations = 0;
  /// The frequencies (sorted, finite, > 0) of the evaluated set where the
  /// sampled value exceeds both neighbours': the curve's local maxima as the
  /// grid sees them, for plots that thin the grid (every one is kept).
  std::vector<double> local_maxima;
};

/// Estimates ||G||_inf = sup_omega sigma_max(G(j omega)) of sys: the maximum
/// of sigma_max(G(j omega)) over the candidate set
///   omega_grid  U  {0 (DC)}  U  {Im lambda_i > 0 : lambda_i eigenvalue of A}
///   U  {infinity, where G = D},
/// then a golden-section search for a maximum in log(omega) inside the
/// bracket formed by the best candidate's two neighbours in the sorted set
/// (at an end of the set, the bracket is mirrored in log(omega); no refinement
/// when the best is DC or infinity). The damped natural frequencies Im lambda_i
/// are added so that the peaks of lightly damped modes (relative width ~ the
/// damping ratio, far narrower than any practical grid spacing) are found.
///
/// The result is a LOWER bound of the norm (every value is attained at an
/// evaluated frequency); it equals the norm only when the global peak lies in
/// the refined bracket. For an unstable A (flutter models) the quantity is the
/// L-infinity norm on the imaginary axis, not an H-infinity norm.
///
/// If (j omega I - A) is singular to working precision at an evaluated
/// frequency (a pole on the imaginary axis, e.g. a rigid-body mode at
/// omega = 0), returns value = +infinity with omega_peak at that frequency,
/// the convention of SLICOT AB13DD. This is done even if the axis pole is
/// uncontrollable or unobservable (minimality is not checked).
///
/// Preconditions: sys passes validate(); omega_grid non-empty, entries finite
/// and >= 0 (any order, duplicates allowed); refine_iterations >= 0 (each
/// iteration is one evaluation and shrinks the bracket by about 0.618).
/// @throws ase::InvalidInput (message starting "estimate_hinf_norm") when sys
/// fails validate(), omega_grid is empty or has a negative or non-finite entry
/// (naming it), or refine_iterations < 0.
/// @throws ase::NumericalError when the eigenvalue iteration does not converge.
/// Cost: O(n^3) once (Hessenberg form and eigenvalues) + O(n^2 (min(m,p)+1) +
/// n m p + m p min(m,p)) per evaluation, with at most
/// size(omega_grid) + n/2 + 1 + refine_iterations + 2 evaluations.
/// Source: grid search with refinement; frequency response by [L];
/// golden-section bracket search (Kiefer 1953; Press et al., "Numerical
/// Recipes", 3rd ed., sec. 10.2). For a certified value use the
/// Bruinsma-Steinbuch / Boyd-Balakrishnan level-set method (SLICOT AB13DD).
HinfEstimate estimate_hinf_norm(const StateSpace& sys, const Eigen::VectorXd& omega_grid,
                                int refine_iterations = 40);

/// Estimates ||G - Gr||_inf (L-infinity when either model is unstable) as
/// estimate_hinf_norm does, with sigma_max(G(j omega) - Gr(j omega)), each model
/// evaluated by its own FrequencyResponseEvaluator (no n + r sized difference
/// realisation is formed). Candidates: omega_grid, DC, Im of the eigenvalues
/// of both G.A and Gr.A, and infinity (D - Dr). The result is a LOWER bound
/// of the true norm. Singular evaluations: if exactly one model is singular at
/// an evaluated frequency, returns value = +infinity there; if both are (a
/// shared axis pole, e.g. a rigid-body mode kept in Gr), that frequency is
/// skipped, since the separate evaluations cannot give the limit of the
/// difference (skipping keeps the lower-bound property).
/// Preconditions: G and Gr pass validate() and have the same numbers of
/// inputs and outputs (state dimensions may differ); omega_grid and
/// refine_iterations as in estimate_hinf_norm.
/// @throws ase::InvalidInput (message starting "estimate_hinf_error") when a
/// model fails validate(), G.m() != Gr.m() or G.p() != Gr.p() (naming both),
/// or omega_grid / refine_iterations are invalid.
/// @throws ase::NumericalError when an eigenvalue iteration does not converge.
/// Cost: O(n^3 + r^3) once + O((n^2 + r^2)(min(m,p)+1) + (n + r) m p) per
/// evaluation; evaluation count as in estimate_hinf_norm with n/2 + r/2 pole
/// frequencies. Source: as estimate_hinf_norm.
HinfEstimate estimate_hinf_error(const StateSpace& G, const StateSpace& Gr,
                                 const Eigen::VectorXd& omega_grid, int refine_iterations = 40);

/// G's evaluator (its real Schur form), its pole frequencies and G(j omega)
/// at the shared candidates (omega_grid, DC, G's pole frequencies) made once,
/// for the norm of G and many errors against it: norm() is
/// estimate_hinf_norm(G, omega_grid) and error(Gr) is estimate_hinf_error(G,
/// Gr, omega_grid), the same candidates, evaluations and results, without
/// G's O(n^3) setup and its O(n^2) evaluations at the shared candidates
/// again for every Gr (a study's check measures five reduced models against
/// one full model). Immutable after construction; thread-safe.
/// @throws as the two functions (messages starting "hinf_reference").
class HinfReference {
 public:
  HinfReference(const StateSpace& G, const Eigen::VectorXd& omega_grid);
  HinfEstimate norm(int refine_iterations = 40) const;
  HinfEstimate error(const StateSpace& Gr, int refine_iterations = 40) const;

 private:
  /// G(j omega), from the table at the shared candidates (nullopt: singular there).
  std::optional<Eigen::MatrixXcd> response(double omega) const;
  const StateSpace& G_;
  FrequencyResponseEvaluator ev_;
  std::vector<double> candidates_;  ///< omega_grid and G's pole frequencies
  std::unordered_map<double, std::optional<Eigen::MatrixXcd>> table_;
};

}  // namespace ase

namespace ase {

/// ||G - G_r||_inf for a balanced truncation, evaluated without subtracting
/// two large responses. `balanced` = (A, B, C, D) of order k, partitioned at r
/// (A11 = A(1:r,1:r), ...); G_r = (A11, B1, C1, D) is its truncation. Then
///   G(s) - G_r(s) = H2(s) F(s),  F(s) = A21 (sI - A11)^{-1} B1 + B2,
///   H2(s) = C (sI - A)^{-1} [0; I_{k-r}],
/// (change of variables z = x - [I; 0] x_r in the error system), so the error
/// is computed with the relative accuracy of its own size even where |G| is
/// 1e10 times larger (lightly damped resonances). Same grid/refinement as
/// estimate_hinf_norm; a lower bound of the true norm.
/// @throws InvalidInput when r is not in [0, k] or the grid is invalid.
HinfEstimate estimate_truncation_error(const StateSpace& balanced, int r,
                                       const Eigen::VectorXd& omega_grid,
                                       int refine_iterations = 40);

}  // namespace ase
