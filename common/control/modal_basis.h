#pragma once
// A real modal basis of the plant and [N]'s key states.

#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "control/synthesis_plant.h"

namespace ase {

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

}  // namespace ase
