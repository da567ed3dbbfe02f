#pragma once
// An aeroservoelastic (ASE) model from its ingredients and its state space.
//
//   [H] Hammerand, Gariffo, Roughen, "Aeroservoelastic model reduction with
//       time-scale conversion" (2011): modal structure eqs 1-7, Roger RFA
//       eq 8, aerodynamic states eqs 9-16, actuator as a feedback system
//       eqs 17-19, state space eqs 20-28.
//   [N] Mukhopadhyay, Newsom, Abel, NASA TP-1876 (1981), Appendix A:
//       control-surface and gust columns of the aerodynamics (eqs A3-A9), an
//       actuator transfer function (eq 27) and the Dryden gust filter (eq 28)
//       augmented into F, G_u, G_w, H (eqs A10-A19).
//
// Sign convention: the RFA Q(p) of rfa.h is the generalized aerodynamic FORCE
// per unit dynamic pressure ([H]: F_aero / q = Q xi). [N] writes the same
// matrices with the opposite sign (its M~ = M + q (c/2V)^2 A2 of eq A4 is
// [H]'s M^ = M - q D_A^2 of eq 22), so [N]'s A^_n = -A_n here.
//
// The model is parametric in the flight condition (V, q): assemble() at any
// other V or q reuses the structural and aerodynamic data (both papers rely
// on this for root loci and design-point changes).
#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aeroelastic/rfa.h"
#include "core/state_space.h"

namespace ase {

/// Which paper's state-space form assemble() builds.
enum class AseForm {
  /// [H] eqs 20-28: control surfaces are modal degrees of freedom (delta =
  /// r xi, eq 18) driven through the actuator stiffness k and damping a
  /// (eqs 17, 19); aerodynamic states per column z_l' = -(2V/c) beta_l z_l +
  /// xi' (eqs 9, 11-13). Input: delta_cmd (+ gust noise when enabled).
  kHammerand,
  /// [N] Appendix A: surface rotations xi_C are prescribed by an actuator
  /// transfer function (eq 27, eq A10) and enter through the control columns
  /// of Q; aerodynamic states per row x_beta,l (eq A3, carrying q). Input:
  /// actuator commands u, then the gust white noise w (G_u, G_w of eq A17).
  kNasa,
};
std::string to_string(AseForm form);
AseForm parse_ase_form(const std::string& text);

/// A rational transfer function num(s)/den(s), coefficients in descending
/// powers of s; den monic or not, deg num < deg den (strictly proper) unless
/// stated otherwise.
struct TransferFunction {
  std::vector<double> num, den;
};

/// The state space of a SISO filter y = G(s) u together with the outputs y,
/// y', y'' (rows 0, 1, 2 of C and D). y'' exists only when the relative degree
/// is >= 2 (else its row is NaN and has_second_derivative is false).
struct FilterRealization {
  Eigen::MatrixXd A, B, C, D;  ///< C and D have 3 rows: y, y', y''
  bool has_second_derivative = true;
};
/// Controllable canonical form, states scaled so the largest |B| entry and
/// the C entries are O(1) (eq 27's gain 214 * 89450 = 1.9e7 would otherwise
/// enter B unscaled). Derivatives follow from s^j num(s) mod den(s).
/// @throws ase::InvalidInput when den is empty or its leading coefficient is
/// 0, the function is not proper, or a coefficient is not finite.
FilterRealization realize_filter(const TransferFunction& tf, const std::string& context);

/// [N] eq 27's third-order actuator: 214 * 89450 / ((s + 214)(s^2 + 179.45 s
/// + 89450)).
TransferFunction nasa_actuator();
/// [N] eq 28's Dryden gust filter: sigma sqrt(3V/l) (s + V/(l sqrt 3)) /
/// (s + V/l)^2, in m/s per unit white noise.
TransferFunction dryden_filter(double sigma, double scale_length, double velocity);

struct ControlSurface {
  std::string name;
  /// [H] form: the row r of eq 18 (delta = r xi), one entry per mode.
  Eigen::RowVectorXd r;
  /// [H] form: actuator rotational stiffness k (N m / rad) and the rate
  /// feedback time a (s) of eq 17.
  double stiffness = 0.0;
  double rate_feedback = 0.0;
  /// [N] form: the actuator transfer function from command to rotation.
  TransferFunction actuator;
};

struct GustModel {
  bool enabled = false;
  double sigma = 1.0;          ///< rms gust velocity, m/s ([N]: 1)
  double scale_length = 30.48; ///< l, m ([N]: 30.48 m)
};

struct FlightCondition {
  double velocity = 0.0;          ///< V, m/s (> 0)
  double dynamic_pressure = 0.0;  ///< q, Pa (>= 0)
  /// q = rho V^2 / 2.
  static FlightCondition from_density(double velocity, double density);
};

struct AseModel {
  std::string name;
  AseForm form = AseForm::kHammerand;
  /// Modal mass, damping and stiffness (eqs 1-4), n_modes x n_modes.
  Eigen::MatrixXd mass, damping, stiffness;
  std::vector<std::string> mode_names;  ///< optional, one per mode
  /// Sensor mode shapes Phi (eqs 21, 27, 28), one row per output.
  Eigen::MatrixXd sensors;
  std::vector<std::string> sensor_names;  ///< optional
  OutputKind output_kind = OutputKind::kAcceleration;
  RogerRfa aero;
  double reference_chord = 1.0;  ///< c of [H] eqs 11, 15, 16 (k = omega c / 2V)
  std::vector<ControlSurface> controls;
  GustModel gust;
  FlightCondition flight;  ///< nominal condition (assemble(model) uses it)
  double density = 1.225;  ///< air density for velocity sweeps, kg/m^3
  /// Free-form provenance (generator parameters, fit errors, natural frequencies).
  nlohmann::json metadata = nlohmann::json::object();

  int n_modes() const { return static_cast<int>(mass.rows()); }
  int n_inputs() const;
  /// Shapes, symmetric positive definite mass, finite entries, RFA columns
  /// consistent with the form (control columns only in the [N] form, a gust
  /// column exactly when the gust is enabled), stable filters.
  /// @throws ase::InvalidInput naming the problem.
  void validate(const std::string& context = "AseModel") const;
};

/// Reduces finite-element matrices to modal form ([H] eqs 2-5): solves
/// K phi = omega^2 M phi (eq 5) with Eigen's GeneralizedSelfAdjointEigenSolver
/// (M symmetric positive definite, K symmetric), keeps the n_modes lowest,
/// mass-normalized, and returns Phi^T M Phi, Phi^T C Phi, Phi^T K Phi.
struct ModalReduction {
  Eigen::MatrixXd Phi;          ///< n_dof x n_modes
  Eigen::VectorXd omega;        ///< natural frequencies, rad/s, ascending
  Eigen::MatrixXd mass, damping, stiffness;
};
ModalReduction modal_reduction(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C,
                               const Eigen::MatrixXd& K, int n_modes);

/// Options of assemble().
struct AssembleOptions {
  /// Output kind; kUnspecified means the model's output_kind.
  OutputKind output_kind = OutputKind::kUnspecified;
};

/// The state space at a flight condition. States: xi (displacement), xi'
/// (velocity), the aerodynamic lag states (lag), then for the [N] form the
/// actuator states (actuator), then the gust filter states (gust). Inputs:
/// one per control surface, then the gust noise when enabled. Outputs: the
/// sensors' displacement (eq 27), velocity (eq 28) or acceleration (eq 21,
/// with its feedthrough D).
/// @throws ase::InvalidInput for an invalid model or flight condition, or a
/// singular M^ (eq 22) at that condition.
StateSpace assemble(const AseModel& model, const FlightCondition& flight,
                    const AssembleOptions& options = {});
inline StateSpace assemble(const AseModel& model) { return assemble(model, model.flight); }

/// The model at its nominal condition with the lowest-order output among
/// `kinds` (displacement < velocity < acceleration), so that every requested
/// kind follows by differentiation (time_scaling.h with_output_kind), as an
/// alpha sweep over several output kinds needs. Empty kinds: the model's own.
StateSpace assemble_for_outputs(const AseModel& model, const std::vector<OutputKind>& kinds);

}  // namespace ase
