#pragma once
// Example ASE models from a physical description: a cantilever wing as an
// Euler-Bernoulli bending + St-Venant torsion beam (finite elements), with
// rigid trailing-edge flaps as extra degrees of freedom, strip-theory
// unsteady aerodynamics (Theodorsen, Sears; aero_strip.h) tabulated at
// reduced frequencies and fitted by Roger's RFA (rfa.h), actuators and a
// Dryden gust (ase_model.h).
//
// The default parameters are the Goland wing (M. Goland, "The flutter of a
// uniform cantilever wing", J. Appl. Mech. 12, 1945; the data as used by
// e.g. Patil, Hodges, Cesnik, J. Aircraft 38(1), 2001): semi-span 6.096 m,
// chord 1.8288 m, elastic axis at 33% and centre of gravity at 43% chord,
// 35.71 kg/m, 8.64 kg m about the elastic axis, EI = 9.77e6 N m^2,
// GJ = 0.987e6 N m^2, sea-level air. Published: natural frequencies 49.6 and
// 97.0 rad/s, flutter at 137.2 m/s and 70.7 rad/s.
#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/rfa.h"

namespace ase {

struct FlapParameters {
  double chord_fraction = 0.2;       ///< flap chord / chord (hinge at 1 - this)
  double span_start = 0.5;           ///< fraction of the semi-span
  double span_end = 0.8;
  double inertia = 0.05;             ///< about the hinge, kg m^2 per m of span
  double actuator_stiffness = 2.0e5; ///< [H] eq 17 k, N m / rad
  double rate_feedback = 0.002;      ///< [H] eq 17 a, s
};

struct SensorPoint {
  std::string name;
  double span_fraction = 1.0;   ///< y / semi-span
  double chord_fraction = 0.75; ///< x / chord from the leading edge
};

struct WingParameters {
  std::string name = "goland";
  double semi_span = 6.096;        ///< m
  double chord = 1.8288;           ///< m
  double elastic_axis = 0.33;      ///< fraction of chord from the leading edge
  double cg = 0.43;                ///< fraction of chord from the leading edge
  double mass_per_length = 35.71;  ///< kg/m
  double inertia_ea = 8.64;        ///< kg m^2 / m about the elastic axis
  double EI = 9.77e6;              ///< N m^2
  double GJ = 0.987e6;             ///< N m^2
  double rho = 1.225;              ///< kg/m^3
  double damping_ratio = 0.0;      ///< modal structural damping (Goland: 0)
  int elements = 20;               ///< beam finite elements
  std::vector<FlapParameters> flaps{FlapParameters{}};
  std::vector<SensorPoint> sensors{SensorPoint{"tip_accelerometer", 1.0, 0.75}};
  // Model options.
  AseForm form = AseForm::kHammerand;
  /// Modal coordinates kept: for the hammerand form this count includes one
  /// rigid rotation mode per flap (the flap is a structural degree of
  /// freedom, eq 18); for the nasa form the flaps are clamped in the modes and
  /// driven as inputs, so all are elastic.
  int modes = 5;
  int lags = 2;
  /// Explicit lags; empty: optimized from default_lags(lags, k_max) (RfaFitOptions::optimize_lags).
  std::vector<double> lag_values;
  std::vector<double> reduced_frequencies{0.0,  0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3,
                                          0.4,  0.5,  0.6,  0.7,  0.8, 1.0,  1.2, 1.5};
  bool gust = false;               ///< Dryden gust input (always on for the nasa form)
  double gust_sigma = 1.0;
  double gust_scale_length = 30.48;
  double velocity = 100.0;         ///< nominal flight condition, m/s
  /// Mach number of the strip aerodynamics: the circulatory terms scaled by
  /// the Prandtl-Glauert factor 1 / sqrt(1 - M^2) (AirfoilSection); 0:
  /// incompressible. Test data for Mach axes, not compressible aerodynamics.
  double mach = 0.0;
  OutputKind output_kind = OutputKind::kAcceleration;
  /// Checks ranges (positive sizes, fractions in (0, 1), flap spans inside the
  /// wing and not overlapping, cg and elastic axis inside the chord, counts).
  void validate() const;
};

/// The preset parameters by name: "goland", "wing40" (8 modes with the flap
/// mode, 3 lags, one flap, one tip sensor: 40 states as [H] Sec. X.B),
/// "s4t120" (30 modes with 3 flap modes, 2 lags, 3 flaps, 8 sensors: 120
/// states, 3 inputs, 8 outputs, the shape of [H] Sec. XI's S4T model).
/// @throws ase::InvalidInput for an unknown name.
WingParameters wing_preset(const std::string& kind);

/// Applies a JSON object of overrides by name (semi_span, chord,
/// elastic_axis, cg, mass_per_length, inertia_ea, EI, GJ, rho,
/// flap_chord_fraction, flap_span [start, end] (all flaps get the chord
/// fraction; flap_span applies to a single flap), flap_inertia,
/// actuator_stiffness, rate_feedback, damping_ratio, elements, velocity,
/// gust_sigma, gust_scale_length, mach).
/// @throws ase::InvalidInput naming an unknown key or a value of the wrong type.
void apply_wing_overrides(WingParameters& p, const nlohmann::json& overrides);
/// The help text for the overrides (for `ase-client generate --help`).
std::string wing_override_help();

/// The finite-element model behind an example wing (exposed for tests).
struct WingStructure {
  Eigen::MatrixXd M, K;        ///< over the free DOFs: (w, dw/dy, alpha) per node, then flaps
  int n_nodes_free = 0;
  int n_flap_dofs = 0;         ///< flaps as DOFs (hammerand form) or 0
};
WingStructure wing_structure(const WingParameters& p, bool flaps_as_dofs);

/// The GAF table of the wing in the given modal basis (Phi over the DOFs of
/// wing_structure(p, flaps_as_dofs)), modes x (modes + controls + gusts),
/// control columns only when !flaps_as_dofs, gust column when `gust`.
GafTable wing_gaf_table(const WingParameters& p, const Eigen::MatrixXd& Phi, bool flaps_as_dofs,
                        bool gust);

struct GeneratedWing {
  AseModel model;
  GafTable table;
  RfaFitReport fit;
  Eigen::VectorXd natural_frequencies;  ///< of the kept modes, rad/s
};

/// Builds the model of p: FE structure -> modes ([H] eqs 2-5) -> GAF table ->
/// Roger fit (eq 8) -> AseModel in the chosen form. The fit errors and
/// natural frequencies are also stored in model.metadata.
GeneratedWing generate_wing(const WingParameters& p);

/// [H] eqs 79-80 as a state space (the three-state example).
StateSpace hammerand_three_state();

}  // namespace ase
