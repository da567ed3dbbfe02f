#pragma once
// The [N] plant (eqs 4-6), the weights of J (eqs 14-15) and a controller (eqs 7-8).

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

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

}  // namespace ase
