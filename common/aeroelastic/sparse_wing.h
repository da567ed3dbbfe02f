#pragma once
// A large sparse ASE model: the example wing of wing_generator.h kept in
// PHYSICAL finite-element coordinates instead of modes, so its order grows
// linearly with one parameter (the number of beam elements) from 10^2 to
// 10^5 and beyond, with every matrix sparse (banded).
//
// Structure: N shear-deformable (Timoshenko) bending + St-Venant torsion
// elements with linear shape functions, DOFs (w, theta, alpha) per free node
// (theta the section rotation, -> dw/dy as the shear stiffness grows),
// consistent mass, the bending-torsion inertia coupling of the cg offset.
// With the default shear stiffness the Euler-Bernoulli frequencies of
// wing_structure() are reproduced (tested); the element is linear, not
// Hermite, so the mesh's highest frequency grows as N, not N^2 (the Hermite
// element at N = 10^4 puts eigenvalues near -10^17 and makes the shifted
// solves of ADI lose every digit). Damping: stiffness proportional,
// D = (2 zeta / omega_ref) K (Rayleigh), which damps the mesh's
// high-frequency modes heavily, as FE models of this size need.
//
// Aerodynamics: strip theory per node (lumped, trapezoidal strip widths),
// Theodorsen's section loads with a trailing-edge flap and Sears' gust
// (aero_strip.h) fitted ONCE for the section by Roger's RFA ([H] eq 8,
// rfa.h) with common lags; the wing's Q(p) is the sum of the nodes' 2 x 2
// (w, alpha) blocks, so A0, A1, A2 stay block diagonal over the nodes and
// the lag states are per node: z_{l,i} = s / (s + 2 V beta_l / c)
// [w_i; alpha_i] ([H] eqs 9-13 with the DOFs in place of modes).
//
// Control and gust as in [N] Appendix A: the flap rotation delta comes from
// [N] eq 27's actuator (delta, delta', delta'' from its states), the gust
// angle alpha_g = w_g / V from [N] eq 28's Dryden filter; each has one lag
// state per lag (z' = -2 V beta_l / c z + delta', resp. alpha_g').
//
// Descriptor form (nothing is inverted):
//   x = [q; v; z_motion; z_control; z_gust; x_actuator; x_gust],
//   E = blkdiag(I, M - q_d (c/2V)^2 A2, I),
//   v-rows: -(K - q_d A0) q - (D - q_d (c/2V) A1) v + q_d sum_l A_{l+2} z_l
//           + q_d (control and gust columns),
// inputs [actuator command (rad); gust white noise (when enabled)], one
// output: the vertical displacement (or velocity) of the sensor point
// (WingParameters::sensors[0], default tip at 75% chord).
// n = 6 N + 2 N L + L (1 + gust) + 3 + 2 gust.

#include <string>
#include <vector>

#include "aeroelastic/rfa.h"
#include "sparse/sparse_model.h"
#include "aeroelastic/wing_generator.h"

namespace ase {

struct SparseWingParameters {
  /// Geometry, mass, stiffness, flight condition, lags, reduced frequencies,
  /// gust and sensor of the wing (wing_preset("goland") by default); its
  /// `elements` is THE size parameter. The first flap is used (exactly one
  /// is required); form, modes and damping_ratio are ignored.
  WingParameters wing = wing_preset("goland");
  /// Rayleigh damping D = (2 zeta / omega_ref) K: modal damping ratio zeta
  /// at omega_ref, growing in proportion to omega. 0 = undamped structure.
  /// kGA, N: 3e9 makes the shear flexibility parameter 12 EI / (kGA L^2) of
  /// the Goland wing 1e-3 (practically Euler-Bernoulli).
  double shear_stiffness = 3.0e9;
  /// Rotary inertia of the bending rotation, kg m: m (t c)^2 / 12 for a 12%
  /// thick section of the Goland wing.
  double rotary_inertia = 0.143;
  double damping_ratio = 0.02;
  double damping_frequency = 50.0;  ///< omega_ref, rad/s
  bool gust = true;                 ///< Dryden gust input and its states
  /// kDisplacement or kVelocity (an acceleration output would need M^-1).
  OutputKind output_kind = OutputKind::kDisplacement;

  /// @throws ase::InvalidInput naming the parameter (also wing.validate()).
  void validate() const;
};

/// The number of states for N elements and L lags (the formula above).
long sparse_wing_states(int elements, int lags, bool gust);

/// The elements N for which the order is closest to n_states (>= 1).
int sparse_wing_elements_for(long n_states, int lags, bool gust);

struct SparseWing {
  SparseDescriptorModel model;
  /// The section's Roger fit: lags and error report (2 rows: lift, moment;
  /// columns w, alpha, flap, gust).
  RogerRfa section_rfa;
  RfaFitReport fit;
  Eigen::SparseMatrix<double> M, K;  ///< the structural matrices (3 N DOFs)
  int elements = 0;
  double dynamic_pressure = 0.0;  ///< rho V^2 / 2, Pa
};

/// Builds the model at the wing's velocity and density.
/// @throws ase::InvalidInput for invalid parameters; what fit_roger throws.
/// Cost: O(N L) time and memory (the section fit is O(1)).
SparseWing generate_sparse_wing(const SparseWingParameters& p);

}  // namespace ase
