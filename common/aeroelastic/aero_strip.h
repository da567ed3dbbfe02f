#pragma once
// Two-dimensional unsteady thin-airfoil aerodynamics for strip theory:
// Theodorsen's function, Sears' function, and Theodorsen's loads on a typical
// section with a trailing-edge flap.
//
// References:
//  [T]  T. Theodorsen, "General theory of aerodynamic instability and the
//       mechanism of flutter", NACA Report 496, 1935 (lift P, moment M_alpha,
//       hinge moment M_beta and the T-functions T1..T14).
//  [BAH] Bisplinghoff, Ashley, Halfman, "Aeroelasticity", 1955, ch. 5 (the
//       same loads; Sears' function for a sinusoidal gust, eq 5-339).
//
// Conventions (all SI, per unit span; our signs, not Theodorsen's):
//  * w     vertical displacement of the elastic axis, positive UP (Theodorsen's
//          h = -w is positive down);
//  * alpha pitch about the elastic axis, positive nose up;
//  * beta  flap rotation about the hinge relative to the chord, positive
//          trailing edge down;
//  * lift L positive up, moment M_alpha about the elastic axis positive nose
//    up, hinge moment M_beta positive trailing edge down;
//  * b = semi-chord, a = elastic-axis position aft of mid-chord in
//    semi-chords (a = 2 x_ea - 1 for x_ea a fraction of chord), c_h = hinge
//    position aft of mid-chord in semi-chords;
//  * motion ~ exp(i omega t), reduced frequency k = omega b / V = omega c /
//    (2V) (the k of [H] nomenclature), p = i k.
// Loads are divided by the dynamic pressure q = rho V^2 / 2, so the section
// matrix is the per-unit-span contribution to [H] eq 8's Q(p).
#include <Eigen/Dense>
#include <complex>

namespace ase {

using cdouble = std::complex<double>;

/// Theodorsen's function C(k) = H1(k) / (H1(k) + i H0(k)), H_n = Hankel
/// functions of the second kind ([T] eq (VII)). C(0) = 1; k must be >= 0.
/// Bessel functions from the C++17 special math library.
cdouble theodorsen_function(double k);

/// Sears' function referred to the mid-chord,
/// S(k) = (J0(k) - i J1(k)) C(k) + i J1(k) ([BAH] eq 5-339). S(0) = 1.
cdouble sears_function(double k);

/// Theodorsen's geometric flap functions T1..T14 of [T] for hinge position
/// c_h and elastic-axis position a (semi-chords aft of mid-chord). Index 0 is
/// unused so that t[1] is T1.
struct FlapFunctions {
  double t[15];
  double operator[](int i) const { return t[i]; }
};
FlapFunctions flap_functions(double c_h, double a);

/// The section at one spanwise station.
struct AirfoilSection {
  double semi_chord = 1.0;  ///< b (m)
  double a = 0.0;           ///< elastic axis aft of mid-chord, semi-chords
  double hinge = 1.0;       ///< flap hinge aft of mid-chord, semi-chords (1: no flap)
  /// Factor on the circulatory terms (the lift slope 2 pi and its moments,
  /// with C(k) and S(k)): 1 / sqrt(1 - M^2) for the Prandtl-Glauert rule at
  /// Mach M (prandtl_glauert_factor), 1 incompressible. A strip-theory
  /// stand-in for test data, not a compressible unsteady aerodynamics code:
  /// the apparent-mass terms and the reduced-frequency dependence stay those
  /// of incompressible flow.
  double circulation_factor = 1.0;
};

/// 1 / sqrt(1 - M^2): the Prandtl-Glauert factor on a lift slope at Mach M.
/// @throws ase::InvalidInput unless 0 <= M < 0.95 (the rule fails near M = 1).
double prandtl_glauert_factor(double mach);

/// The 3 x 4 complex matrix S with [L; M_alpha; M_beta] / q = S [w; alpha;
/// beta; alpha_g] at reduced frequency k, where alpha_g = w_g / V is the
/// angle of a vertical sinusoidal gust of velocity w_g (positive up) referred
/// to the LEADING EDGE (the gust front arrives there b/V before the
/// mid-chord: S(k) exp(-i k)). Columns 0-2 follow [T]'s lift, moment and
/// hinge-moment formulas with C(k); column 3 uses Sears' function with the
/// lift at the quarter chord. With hinge = 1 (no flap) the beta column and row vanish.
Eigen::Matrix<cdouble, 3, 4> section_loads(const AirfoilSection& section, double k);

}  // namespace ase
