#pragma once
// Comparison controllers (truncated, residualized LQG) and the closed-loop analysis:
// rms responses, margins, the controller's transfer function.

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "control/synthesis_plant.h"

namespace ase {

/// Comparison methods: the full-order controller in the modal basis of the
/// plant, truncated to the key states, or residualized (singular
/// perturbation: the other states set to steady state, giving a D term).
Controller truncate_controller(const Controller& full, const std::vector<int>& keys);
Controller residualize_controller(const Controller& full, const std::vector<int>& keys);

/// The full-order controller reduced by closed-loop frequency-weighted
/// balanced truncation (Enns 1984; the two-sided closed-loop weights of
/// SLICOT SB16AD's family, Liu and Anderson 1986): the order-`order`
/// truncation of the balanced realization of the weighted Gramians
///   P_K = [P_cl]_cc,  A_cl P_cl + P_cl A_cl^T + B_r B_r^T = 0,  B_r = [G_u D; B],
///   Q_K = [Q_cl]_cc,  A_cl^T Q_cl + Q_cl A_cl + C_u^T C_u = 0,  C_u = [D H, C],
/// the controller-state blocks of the closed loop's Gramians with a signal
/// injected at the controller's input (sensor side) and observed at its
/// output (the control). They equal the Gramians of K V and of W K with
/// V = (I - G K)^-1 and W = (I - K G)^-1 (the cascade's controller states
/// follow the closed loop's exactly), so the truncation weighs
/// (I - K G)^-1 (K - K_r) (I - G K)^-1, the first-order change of the
/// closed-loop map K (I - G K)^-1 from sensor noise to control. K itself
/// need not be stable; the closed loop must be.
/// `sigma`: the weighted Hankel singular values (descending), when non-null.
/// @throws InvalidInput when the closed loop is unstable, order is not in
///   [1, full order], or the weighted Gramians have rank below order.
Controller balanced_controller(const SynthesisPlant& plant, const Controller& full, int order,
                               Eigen::VectorXd* sigma = nullptr);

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
