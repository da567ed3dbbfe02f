#pragma once
// A certified H-infinity norm: an interval [lower, upper] that contains
// ||G||_inf = sup_omega sigma_max(G(j omega)), not an estimate from a grid.
//
// Method: [BS] N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute
// the H-infinity-norm of a transfer function matrix", Systems & Control
// Letters 14:287-293, 1990 (the algorithm of SLICOT AB13DD); the level-set
// idea is [BB] S. Boyd and V. Balakrishnan, Systems & Control Letters
// 15:1-7, 1990. For gamma > sigma_max(D), gamma is a singular value of
// G(j omega) exactly when j omega is an eigenvalue of the Hamiltonian
//   H(gamma) = [ A - B R^-1 D^T C          -gamma B R^-1 B^T         ]
//              [ gamma C^T S^-1 C          -(A - B R^-1 D^T C)^T     ]
// with R = D^T D - gamma^2 I, S = D D^T - gamma^2 I ([BS] eq. 3). From a
// lower bound gamma_lb (attained at a frequency; started, as AB13DD does,
// from DC and every pole's resonant frequency), gamma = (1 + 2 tol) gamma_lb
// is tested: no imaginary eigenvalue means ||G||_inf < gamma, the upper end;
// otherwise sigma_max at the midpoints of the imaginary eigenvalues'
// intervals raises gamma_lb ([BS] step 3), which converges quadratically.
// Which computed eigenvalues count as imaginary decides whether the upper
// end holds: see imaginary_eigenvalues() in hinf_norm.cpp (AB13DD's test, or
// an eigenvalue with no Hamiltonian partner -conj(lambda) nearer than itself).
// Checked against AB13DD on NICONET and [H]-form wings in
// tests/reduction/slicot_hinf_test.cpp.

#include <string>
#include <vector>

#include "core/state_space.h"

namespace ase {

/// A band low <= |omega| <= high in rad per time unit; high may be +infinity.
struct FrequencyBand {
  double low = 0;
  double high = 0;
};

/// "W1:W2" with %g (W2 "inf").
std::string to_string(const FrequencyBand& band);
/// @throws InvalidInput "<fn>: ..." when there is no band, when a band is not
/// 0 <= low < high, or when two bands overlap (frequency_limited.h's S would
/// count the overlap twice).
void validate_bands(const std::vector<FrequencyBand>& bands, const std::string& fn);

/// A certified interval for an H-infinity (L-infinity) norm.
struct CertifiedHinf {
  double lower = 0;       ///< sigma_max(G(j omega_peak)), attained
  double upper = 0;       ///< no singular value of G(j omega) reaches it at any omega
  double omega_peak = 0;  ///< rad per time unit; +inf when the peak is sigma_max(D)
  double tolerance = 0;   ///< relative: upper = (1 + 2 tolerance) lower
  int iterations = 0;     ///< Hamiltonian eigenvalue problems solved
  std::string method;
};

/// ||G||_inf certified by [BS]: lower <= ||G||_inf <= upper, with
/// upper = (1 + 2 tol) lower.
/// Preconditions: sys passes validate(); A has no eigenvalue on the
/// imaginary axis (for a stable A the result is the H-infinity norm, else
/// the L-infinity norm); 1e-9 <= tol < 1e-2. (Below 1e-9 the level set is
/// finer than the Hamiltonian's eigenvalues resolve near a peak, where the
/// two crossings merge: at tol = 1e-10 the upper end on NICONET building's
/// error at order 20 came out 6e-10 below a value attained at AB13DD's
/// frequency.) `start_omegas`: frequencies where
/// the peak may be (e.g. a grid estimate's), added to [BS]'s start.
/// @throws ase::InvalidInput naming the problem (bad tol, a non-finite
///   model, an eigenvalue of A on the imaginary axis).
/// @throws ase::NumericalError when 30 iterations do not certify it.
/// Cost: O((2n)^3) per iteration (a real nonsymmetric eigenvalue problem of
/// order 2n, LAPACK DGEEV: 0.57 s at 2n = 1200 here), usually 1 to 5 iterations.
CertifiedHinf certified_hinf_norm(const StateSpace& sys, double tol = 1e-7,
                                  const std::vector<double>& start_omegas = {});

/// max over omega in the bands of sigma_max(G(j omega)), certified as
/// certified_hinf_norm is: the band edges start the lower bound and bound
/// the level set's intervals (hinf_norm.cpp). omega_peak is in a band.
/// Bands may be given in any order; sigma_max(D) counts only when a band
/// reaches infinity. @throws as certified_hinf_norm, and InvalidInput for
/// bands validate_bands refuses; NumericalError when a level is a singular
/// value of D.
CertifiedHinf certified_band_norm(const StateSpace& sys, const std::vector<FrequencyBand>& bands,
                                  double tol = 1e-7, const std::vector<double>& start_omegas = {});

/// The error system G - Gr as one realization: [A 0; 0 Ar], [B; Br],
/// [C -Cr], D - Dr (n + r states). Preconditions: equal inputs and outputs.
StateSpace error_system(const StateSpace& g, const StateSpace& gr);

}  // namespace ase
