#pragma once
// The reduced-order controller problem of [N] (J and its gradients, eqs 10-26) and
// its optimizer (BFGS / CG with Newton refinement).

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "control/synthesis_plant.h"
#include "core/job_control.h"
#include "core/termination.h"

namespace ase {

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
  /// The controller k (order() states, D = 0) in eq 24's structure: (B, C) =
  /// (T B_k, C_k T^-1) with A(B, C) = T A_k T^-1, the same transfer function.
  /// T solves the nonsymmetric algebraic Riccati equation
  ///   T A_k - P T + T Q T - S = 0,  P = R F R^T, Q = B_k H R^T, S = R G_u C_k,
  /// which is eq 24 multiplied by T; its solutions are T = U2 U1^-1 for the
  /// M-dimensional invariant subspaces [U1; U2] of [-A_k, -Q; -S, -P]
  /// (Bini, Iannazzo, Meini, "Numerical solution of algebraic Riccati
  /// equations", SIAM 2012, ch. 2), spanned by real bases of eigenvectors.
  /// Every conjugate-closed choice of M of the 2M eigenvalues is tried (up to
  /// 20000 choices) and the T of smallest condition number is kept. Used to
  /// start the reoptimization from a balanced controller (control/closed_loop.h).
  struct Realization {
    bool found = false;
    double cond_T = 0;          ///< 2-norm condition number of the T kept
    double residual = 0;        ///< ||A(B, C) - T A_k T^-1||_F / ||A_k||_F
    int subspaces = 0;          ///< invariant subspaces tried
    std::string why;            ///< when not found
  };
  Realization realize(const Controller& k, Eigen::MatrixXd* B, Eigen::MatrixXd* C) const;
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
/// "bfgs", "cg".
std::string to_string(OptimizerMethod m);
/// "bfgs" or "cg". @throws InvalidInput naming the text.
OptimizerMethod parse_optimizer_method(const std::string& text);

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

}  // namespace ase
