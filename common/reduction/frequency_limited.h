#pragma once
// Frequency-limited balanced truncation: balance the Gramians of a band of
// frequencies instead of all of them, so that the reduced model matches the
// full one where it is used (an ASE model: rigid body to a few tens of Hz)
// and spends no states on structural modes far above it.
//
// [GJ] W. Gawronski and J.-N. Juang, "Model reduction in limited time and
// frequency intervals", Int. J. Systems Science 21(2):349-376, 1990. For a
// stable A with Gramians P (A P + P A^T + B B^T = 0) and Q (A^T Q + Q A +
// C^T C = 0), the Gramians of the band |omega| <= w,
//   P(w) = 1/(2 pi) int_{-w}^{w} (j v I - A)^-1 B B^T (j v I - A)^-H dv,
// are P(w) = S(w) P + P S(w)^T and Q(w) = S(w)^T Q + Q S(w) with
//   S(w) = 1/(2 pi) int_{-w}^{w} (j v I - A)^-1 dv
//        = -j/(2 pi) log((A - j w I)(A + j w I)^-1)    (principal logarithm),
// a real matrix ([GJ] eqs. for the frequency-limited Gramians). A band
// w1 <= |omega| <= w2 takes S(w2) - S(w1); several bands add their S. S(inf)
// = I/2 gives P and Q back (ordinary balanced truncation). Both band Gramians
// are positive semidefinite (integrals of semidefinite matrices); they are
// factored (psd_factor) and truncated by the square-root formulas (SLICOT
// AB09AD's), with sigma_i the singular values of L_o^T L_c.
//
// What is known of the error (state it, do not invent a bound): unlike
// ordinary balanced truncation there is no a-priori bound and the reduced
// model need not be stable ([GJ]; Gugercin and Antoulas 2004 give a bound
// only for a modified method). The reduce job therefore certifies the
// in-band and the full-band errors (reduction/hinf_norm.h) of both methods.
//
// Time scaling ([H] sec. III): the Gramians are computed for the recast
// model A~ = (1/alpha) R^-1 A R, whose frequencies are omega / alpha; S is
// the same matrix function of A~ at w / alpha (S is invariant under the
// recast), so the band is divided by alpha and the result maps back as for
// ordinary balanced truncation.

#include <Eigen/Dense>

#include <string>
#include <vector>

#include "core/job_control.h"
#include "core/state_space.h"
#include "reduction/balanced_truncation.h"
#include "reduction/hinf_norm.h"

namespace ase {

/// Parses "W1:W2" (W2 may be "inf"). @throws InvalidInput naming the text
/// when it is not two numbers with 0 <= W1 < W2.
FrequencyBand parse_frequency_band(const std::string& text);

/// S = sum over bands of S(high) - S(low) for a stable A (see the header
/// comment), by the principal matrix logarithm of the complex matrix
/// (A + j w I)^-1 (A - j w I) (Eigen's MatrixFunctions: complex Schur form,
/// Schur-Parlett with inverse scaling and squaring on the blocks).
/// @pre A is Hurwitz (no eigenvalue of the matrix is then on the negative real
/// axis, and the principal branch is the integral's).
/// Cost: O(n^3) per finite band edge (w = 0 and w = inf cost nothing).
Eigen::MatrixXd band_matrix(const Eigen::MatrixXd& A, const std::vector<FrequencyBand>& bands);

struct FrequencyLimitedResult {
  StateSpace reduced;      ///< original time units
  Eigen::VectorXd sigma;   ///< singular values of L_o(band)^T L_c(band), descending (original units)
  int order = 0;
  double alpha = 1, beta = 1;
  /// Largest real part of the reduced model's eigenvalues (original units):
  /// the method does not guarantee stability.
  double reduced_max_real = 0;
  bool reduced_stable = false;
  /// Relative residuals ||A P_b + P_b A^T + S B B^T + B B^T S^T||_F /
  /// (2 ||A||_F ||P_b||_F + 2 ||S B B^T||_F) of the band Gramians
  /// (the Lyapunov equations they satisfy, [GJ]), and the observability one.
  double rel_residual_c = 0, rel_residual_o = 0;
  /// x ~ V x_r, x_r = W^T x in original coordinates (W^T V = I).
  Eigen::MatrixXd V, W;
  std::string notes;
};

/// Frequency-limited balanced truncation of a stable model to the order that
/// options.order gives (or options.hsv_tol on sigma; options.error_bound is
/// refused: the method has no error bound). options.alpha and
/// options.method = kSqrt (the only balancing offered here) apply.
/// @throws InvalidInput naming the problem: bad bands, no order rule or an
///   error_bound rule, an order above the numerical rank of the band Gramians,
///   an unstable model ("needs a stable model: k eigenvalues have Re >= 0;
///   reduce it without a band, whose stable/unstable split keeps them").
FrequencyLimitedResult frequency_limited_truncation(const StateSpace& sys,
                                                    const std::vector<FrequencyBand>& bands,
                                                    const BalancedTruncationOptions& options,
                                                    const JobControl* ctl = nullptr);

}  // namespace ase
