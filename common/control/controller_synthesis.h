#pragma once
// Reduced-order controller synthesis by optimization, after
//   [N] V. Mukhopadhyay, J. R. Newsom, I. Abel, "A method for obtaining
//       reduced-order control laws for high-order systems using optimization
//       techniques", NASA TP-1876, 1981.
//
// Plant ([N] eqs 4-6): x' = F x + G_u u + G_w w,  y = H x + v,  y_D = H_D x,
// w, v white with intensities R_w, R_v. Controller (eqs 7-8):
// x_c' = A x_c + B y,  u = C x_c (+ D y for the residualized comparison).
// Cost (eqs 14-15): J = E[y_D^T Q1 y_D + u^T Q2 u] = tr(Q_a X_a), X_a from the
// closed-loop Lyapunov equation (11) with F_a of eq 10; gradients from the
// dual equation (20) by eqs 16-18 and, with A tied to B and C by eq 24, the
// total gradients of eq 26. Robustness recovery: a fictitious input noise of
// intensity R_u adds G_u R_u G_u^T to the plant noise (the text after eq 26).
#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "core/termination.h"
#include "core/job_control.h"
#include "core/state_space.h"

namespace ase {

struct SynthesisPlant {
  Eigen::MatrixXd F, Gu, Gw, H, HD;
  std::vector<StateKind> kinds;  ///< optional, one per state
  int n() const { return static_cast<int>(F.rows()); }
  void validate(const std::string& context = "SynthesisPlant") const;
};

/// The plant of an assembled [N]-form state space: inputs [controls | noise],
/// y = C x (D dropped: [N] eq 5 has no feedthrough; the Dryden filter's
/// relative degree one gives the accelerometer a direct gust term, which is
/// neglected as in [N]), H_D = H.
SynthesisPlant plant_from_state_space(const StateSpace& sys, int n_controls);

struct SynthesisWeights {
  Eigen::MatrixXd Q1, Q2, Rw, Rv;  ///< N_D x N_D, N_c x N_c, N_w x N_w, N_o x N_o
};

struct Controller {
  Eigen::MatrixXd A, B, C, D;  ///< D is N_c x N_o (zero except for residualization)
  int order() const { return static_cast<int>(A.rows()); }
};

/// Full-order LQG ([N] Appendix C): S from the control Riccati equation, P
/// from the filter Riccati equation with plant noise G_w R_w G_w^T + G_u R_u
/// G_u^T, B_0 = P H^T R_v^-1 (eq C22), C_0 = -Q2^-1 G_u^T S (eq C23),
/// A = F - B_0 H + G_u C_0 (eq C1). J_lqg = tr(S W) + tr(P C_0^T Q2 C_0)
/// (eq C25 in its two equivalent forms; both are returned for checking).
struct LqgDesign {
  Eigen::MatrixXd S, P, B0, C0;
  Controller controller;
  double J = 0.0;        ///< tr(S W) + tr(P C0^T Q2 C0)
  double J_alt = 0.0;    ///< tr(Q P) + tr(S B0 R_v B0^T)
};
LqgDesign design_lqg(const SynthesisPlant& plant, const SynthesisWeights& w, const Eigen::MatrixXd& Ru);

/// J and its gradients for one controller ([N] eqs 10-20).
struct CostEvaluation {
  bool stable = false;       ///< F_a Hurwitz; J and gradients are set only then
  double J = 0.0;
  double spectral_abscissa = 0.0;
  Eigen::MatrixXd dJdA, dJdB, dJdC;  ///< partial gradients, eqs 16-18
  Eigen::MatrixXd Xa, Lambda;
};
CostEvaluation evaluate_cost(const SynthesisPlant& plant, const SynthesisWeights& w,
                             const Eigen::MatrixXd& Ru, const Controller& k);

/// The reduced-order problem with A tied to B and C by eq 24,
/// A = R F R^T - B H R^T + R G_u C, R selecting the key states `keys`.
class ReducedOrderProblem {
 public:
  ReducedOrderProblem(SynthesisPlant plant, SynthesisWeights w, Eigen::MatrixXd Ru,
                      std::vector<int> keys);
  int order() const { return static_cast<int>(keys_.size()); }
  const std::vector<int>& keys() const { return keys_; }
  const SynthesisPlant& plant() const { return plant_; }
  /// Eq 24.
  Controller controller(const Eigen::MatrixXd& B, const Eigen::MatrixXd& C) const;
  /// Eqs 21-23 from the full-order gains: B = R B0, C = C0 R^T.
  void initial(const LqgDesign& lqg, Eigen::MatrixXd* B, Eigen::MatrixXd* C) const;
  /// J and the total gradients dJ/dB, dJ/dC of eq 26 (partials by eqs 16-18
  /// combined by eq 25).
  struct Value {
    bool stable = false;
    double J = 0.0;
    Eigen::MatrixXd dJdB, dJdC;
  };
  Value evaluate(const Eigen::MatrixXd& B, const Eigen::MatrixXd& C) const;

 private:
  SynthesisPlant plant_;
  SynthesisWeights w_;
  Eigen::MatrixXd Ru_;
  std::vector<int> keys_;
  Eigen::MatrixXd RFRt_, RGu_, HRt_;
};

enum class OptimizerMethod { kBfgs, kConjugateGradient };

struct OptimizeOptions {
  OptimizerMethod method = OptimizerMethod::kBfgs;
  int max_iterations = 400;  ///< BFGS / CG iterations (Newton steps not counted); >= 1
  /// [N]'s rule: stop when |J_k - J_{k-1}| < tolerance * J_0 for three
  /// successive iterations (the paper used 1e-3; default stricter). >= 0.
  double tolerance = 1e-5;
  /// After BFGS / CG, Newton steps on a central-difference Hessian of the
  /// analytic gradient (eq 26; 2 n_v gradient evaluations per step, n_v =
  /// size of B and C), eigenvalues replaced by max(|lambda|, 1e-10 max
  /// |lambda|) so a saddle is left downhill, with backtracking that never
  /// leaves the stabilizing set. [N]'s rule stops BFGS and CG where J still
  /// falls slowly along a flat valley (on the Goland plant up to 1.7% of J
  /// above the minimum, at a point that depends on rounding); the Newton
  /// steps end at a certified local minimum.
  /// The variables are rescaled by the magnitudes BFGS / CG reached first.
  /// Near a minimum that is flat to fourth order along one direction (seen
  /// on the Goland plant) Newton converges linearly, J by ~0.4 per step.
  bool newton_refinement = true;
  int newton_max_steps = 50;  ///< >= 0
  /// Newton stops (converged) when the predicted decrease g^T H^-1 g / 2 <
  /// newton_tolerance * |J| and H is positive definite. > 0.
  double newton_tolerance = 1e-9;
};

struct OptimizeResult {
  Eigen::MatrixXd B, C;
  double J = 0.0;
  std::vector<double> J_history;  ///< J_0, J_1, ... (BFGS / CG iterations, then Newton steps)
  int iterations = 0;             ///< BFGS / CG iterations plus Newton steps
  int newton_steps = 0;
  int evaluations = 0;            ///< J + gradient evaluations (eqs 11, 20, 26), line searches and Hessians included
  bool converged = false;
  /// kConverged as `converged`; kMaxIterations: the iteration or Newton step
  /// limit; kStalled: no descent (line search) or a difference step that left
  /// the stabilizing set.
  Termination termination = Termination::kMaxIterations;
  /// Without Newton refinement: [N]'s rule met, or no descent to working
  /// precision with a gradient below 1e-10 |J|. With it: a local minimum
  /// (predicted decrease below newton_tolerance |J|, Hessian positive definite).
  /// The optimizer's reason, then "; Newton refinement: ..." when refined.
  std::string stop_reason;
  double min_hessian_eigenvalue = 0.0;  ///< of the last Newton step's Hessian (scaled variables); 0 without
};

/// Minimizes J over (B, C) from a stabilizing start, never leaving the set
/// of stabilizing controllers: a trial step that makes F_a unstable counts as
/// +infinity and the line search backs off (as [N]'s algorithm, step 8).
/// BFGS (Nocedal & Wright, Alg. 6.1, Armijo backtracking) or Polak-Ribiere
/// conjugate gradients with restarts, on variables scaled by their initial
/// magnitudes; the line search enforces the strong Wolfe conditions. Then,
/// by default, Newton refinement (OptimizeOptions::newton_refinement).
/// Progress and cancellation per iteration through `ctl`.
/// @throws ase::InvalidInput when the start does not stabilize the plant or
///         an option is out of range (naming the field).
OptimizeResult optimize_controller(const ReducedOrderProblem& problem, const Eigen::MatrixXd& B0,
                                   const Eigen::MatrixXd& C0, const OptimizeOptions& options = {},
                                   const JobControl* ctl = nullptr);

/// A real block-diagonal (modal) basis of F: x = T z, with each real
/// eigenvalue a 1x1 block and each complex pair a 2x2 block (columns Re v,
/// Im v, each of unit norm before the balancing below). Eigenvalues whose eigenvectors are (nearly)
/// parallel, 1 - |v_i^H v_j| / (|v_i| |v_j|) < 1e-6, form one cluster - a
/// (nearly) defective eigenvalue such as the double pole at -V/L of [N]'s
/// Dryden filter (eq 28), whose eigenvectors make no basis - and the cluster
/// gets an orthonormal basis of its invariant subspace instead: the leading
/// Schur vectors of a real Schur form ordered to put the cluster first
/// (DGEES, SORT = 'S'), a dense k x k block. Columns are ordered by |lambda|
/// (a cluster at its first member). Then each block's columns are scaled by
/// a power of 2 (exact) so that its input rows T^-1 [G_u G_w] and output
/// columns [H; H_D] T have about equal norms: the physical states of an ASE
/// plant differ in scale by orders of magnitude (||F||_1 ~ 4e7 on the Goland
/// plants), and unbalanced modal coordinates made the filter Riccati
/// equation of the 200-state plant ill-conditioned (relative residual 2e-4;
/// balanced 5e-12). [N]'s algorithm, step 2.
/// @throws NumericalError when the eigenvalue iteration fails, a cluster
///         cannot be isolated in the ordered Schur form, or T is singular.
/// Cost: O(n^3) (one eigendecomposition, one more Schur form per cluster).
struct ModalBasis {
  Eigen::MatrixXd T, Tinv;
  std::vector<std::complex<double>> eigenvalue;  ///< per column (a cluster's eigenvalues in its columns)
  /// Share of the participation factors |w_ik v_ki| of the column's
  /// eigenvalue (for a cluster: |P_kk| of its spectral projector P = T_c
  /// Tinv_c) in the displacement and velocity states (1 when the plant has no
  /// state kinds). Computed from T and Tinv, so invariant to the scaling of
  /// the eigenvectors.
  std::vector<double> structural_share;
  std::vector<int> block_start;  ///< first column of each block (1x1, 2x2 or cluster)
};
ModalBasis modal_basis(const SynthesisPlant& plant);
/// The plant in the basis: T^-1 F T, T^-1 G_u, T^-1 G_w, H T, H_D T.
SynthesisPlant transform(const SynthesisPlant& plant, const ModalBasis& basis);
/// [N]'s choice of key states: the lowest-frequency structural modes (both
/// columns of their 2x2 blocks: the mode and its rate), M/2 of them; an odd M
/// adds the slowest real structural pole. Indices are columns of the basis.
std::vector<int> default_key_states(const ModalBasis& basis, int order);

/// Comparison methods: the full-order controller in the modal basis of the
/// plant, truncated to the key states, or residualized (singular
/// perturbation: the other states set to steady state, giving a D term).
Controller truncate_controller(const Controller& full, const std::vector<int>& keys);
Controller residualize_controller(const Controller& full, const std::vector<int>& keys);

/// Closed-loop matrix with u = C x_c + D y: [[F + G_u D H, G_u C], [B H, A]].
Eigen::MatrixXd closed_loop(const SynthesisPlant& plant, const Controller& k);

struct Margin {
  double value = 0.0;      ///< dB or degrees
  double frequency = 0.0;  ///< rad/s
};
/// Loop broken at the (single) plant input: L(s) = -K(s) P(s), P = H (sI -
/// F)^-1 G_u, K = C (sI - A)^-1 B + D. Gain margins at the crossings of the
/// negative real axis (20 log10(1 / |L|)); phase margins at |L| = 1
/// (arg L + 180 deg, in (-180, 180]). Both signs are kept: an open-loop
/// unstable plant has a negative and a positive gain margin ([N] Tables).
struct LoopAnalysis {
  std::vector<Margin> gain_margins_db, phase_margins_deg;
  Eigen::VectorXd omega;
  Eigen::VectorXcd loop;  ///< L(i omega), the Nyquist / Bode data
};
LoopAnalysis loop_analysis(const SynthesisPlant& plant, const Controller& k, double omega_min = 0.1,
                           double omega_max = 1e4, int points = 2000);

/// Steady-state rms by covariance with the physical noise (R_w, R_v; no R_u).
struct RmsValues {
  double u = 0.0, delta = 0.0, delta_rate = 0.0, sensor = 0.0;
};
/// delta_row and delta_rate_row express the surface deflection and rate as
/// rows over the plant's states (empty: reported as 0), so a plant in a
/// transformed basis (x = T z) passes the rows of T.
RmsValues closed_loop_rms(const SynthesisPlant& plant, const SynthesisWeights& w, const Controller& k,
                          const Eigen::RowVectorXd& delta_row, const Eigen::RowVectorXd& delta_rate_row);

/// The controller as a SISO transfer function gain * prod(s - z) / prod(s - p).
struct TransferFunctionForm {
  double gain = 0.0;
  std::vector<std::complex<double>> zeros, poles;
};
TransferFunctionForm controller_transfer_function(const Controller& k);

}  // namespace ase
