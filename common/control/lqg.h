#pragma once
// Full-order LQG for the [N] plant ([N] Appendix C).

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "control/synthesis_plant.h"

namespace ase {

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

}  // namespace ase
