#pragma once
// What every balanced-truncation reductor shares once it has Gramian factors
// W_c = L_c L_c^T and W_o = L_o L_o^T, dense (reduction/balanced_truncation.h,
// n x n Cholesky factors from one Schur form) or low rank
// (sparse/lowrank_balanced_truncation.h, n x k factors from LR-ADI). As in
// pyMOR's GenericBTReductor, only the Gramians and the model's projection
// differ between the two; the rest is here:
//  - the order rule (a fixed order, an HSV threshold or an error bound),
//    capped at the numerical rank;
//  - the a-priori bound 2 sum_{i > r} sigma_i (Glover 1984; Enns 1984);
//  - the square-root bases (Laub, Heath, Paige, Ward 1987; SLICOT AB09AX):
//      L_o^T E L_c = U S V^T,  T_r = L_c V_r S_r^{-1/2},  T_l = L_o U_r S_r^{-1/2},
//    so that T_l^T E T_r = I and both Gramians of the projected model are S_r.

#include <Eigen/Dense>

#include <optional>
#include <string>

namespace ase {

/// Exactly one rule is used, in this priority:
/// order: total order of the reduced model, including `fixed_states` kept
///        exactly (the unstable part, as SLICOT AB09MD's NR);
/// hsv_tol: keep the states with sigma_i > hsv_tol;
/// error_bound: the smallest r with 2 sum_{i > r} sigma_i <= error_bound.
struct OrderRule {
  std::optional<int> order;
  std::optional<double> hsv_tol;
  std::optional<double> error_bound;
  bool empty() const { return !order && !hsv_tol && !error_bound; }
};

/// Number of sigma_i > size * eps * sigma_1 (sigma descending): the order of a
/// minimal realization as far as the factors resolve it.
int numerical_rank(const Eigen::VectorXd& sigma);

/// The number of states (beyond `fixed_states`) to keep under `rule`, capped
/// at `rank` with a note appended to `notes` when a cap applies.
/// @throws InvalidInput when rule.order < fixed_states, naming both.
int select_order(const Eigen::VectorXd& sigma, const OrderRule& rule, int fixed_states, int rank,
                 std::string* notes);

/// 2 sum_{i > r} sigma_i.
double truncation_bound(const Eigen::VectorXd& sigma, int r);

/// Thin SVD L_o^T E L_c = U diag(s) V^T, s descending.
struct SquareRootSvd {
  Eigen::VectorXd s;
  Eigen::MatrixXd U, V;
};

/// The leading k columns of the square-root bases:
/// T_r = L_c V_k S_k^{-1/2}, T_l = L_o U_k S_k^{-1/2} (T_l^T E T_r = I_k).
/// @pre 0 <= k <= s.size() and s_1..s_k > 0.
struct SquareRootBases {
  Eigen::MatrixXd T_r, T_l;
};
/// The canonical signs of a reduced model's states (issue 31: the SVD's
/// singular-vector signs depend on the BLAS thread count, and a server and
/// an --embedded run gave kept states of opposite sign). Flips the column
/// pairs (V_i, W_i) so that row i of W^T B has its largest-magnitude entry
/// positive; entries within 1e-8 (relative) of the largest count as tied and
/// the first of them decides; a row of W^T B below 1e-12 of the largest row
/// norm defers to column i of C V, by the same rule. The flip is a diagonal
/// +-1 similarity: the transfer function is unchanged. Returns the signs.
Eigen::VectorXd canonicalize_signs(Eigen::MatrixXd& V, Eigen::MatrixXd& W, const Eigen::Ref<const Eigen::MatrixXd>& B,
                                   const Eigen::Ref<const Eigen::MatrixXd>& C);

SquareRootBases square_root_bases(const Eigen::Ref<const Eigen::MatrixXd>& L_c,
                                  const Eigen::Ref<const Eigen::MatrixXd>& L_o,
                                  const Eigen::Ref<const Eigen::MatrixXd>& U,
                                  const Eigen::Ref<const Eigen::MatrixXd>& V,
                                  const Eigen::Ref<const Eigen::VectorXd>& s, int k);

}  // namespace ase
