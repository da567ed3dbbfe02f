#pragma once
// A family of reduced models over a parameter (a flight envelope) in ONE
// state basis, and its interpolation.
//
// Local balanced truncations at grid points p_1 < ... < p_N give bases in
// unrelated coordinates (each point's balanced coordinates, with arbitrary
// signs and orderings): their matrices cannot be interpolated. Here ONE
// Petrov-Galerkin pair (V, W), W^T V = I, serves every point: balanced
// truncation with respect to the sums of the points' Gramians, P = sum_i P_i,
// Q = sum_i Q_i, from their factors P_i = L_c,i L_c,i^T, Q_i = L_o,i L_o,i^T
// (Baur & Benner, "Modellreduktion fuer parametrisierte Systeme durch
// balanciertes Abschneiden und Interpolation", at - Automatisierungstechnik
// 57(8), 2009; the "global basis" of Benner, Gugercin & Willcox, SIAM Review
// 57(4), 2015, sec. 4.1): the square-root method on X_c = [L_c,1 ... L_c,N],
// X_o = [L_o,1 ... L_o,N], SVD X_o^T X_c = U S Z^T, V = X_c Z_r S_r^{-1/2},
// W = X_o U_r S_r^{-1/2}. A point's factors come from its own balanced
// truncation: in balanced coordinates P_i = V_i Sigma_i V_i^T, so
// L_c,i = V_i Sigma_i^{1/2}, L_o,i = W_i Sigma_i^{1/2} (the leading columns:
// a truncated Gramian). Each point's full model is projected on the pair,
// A_r(p) = W^T A(p) V, B_r(p) = W^T B(p), C_r(p) = C(p) V, D_r = D: an ASE
// model's A(p) is a polynomial in the flight condition ([H] eqs 9-28: q and
// V enter linearly and quadratically), and so is A_r(p), which is why
// elementwise interpolation of the family is meaningful.
//
// Measured on the Goland wing ([H] form, 20 states, 15 speeds from 60 to
// 200 m/s, tests/reduction/parametric_test.cpp), relative H-infinity error of
// the cubic interpolant at the 14 midpoints:
//  - pairing the concatenated local bases by their leading singular vectors
//    (first tried): nearly oblique spans, cond(U_W^T U_V) = 4.5e3, errors
//    1.2 to 10 at order 10;
//  - this pair, order 10: 0.044-0.28 below 125 m/s, 0.024-0.077 above;
//    order 12: at most 2.9e-3 below 125 m/s and 7.1e-4 above (the cubic
//    interpolant's error equals the projection error to 3 digits);
//  - each point's own balanced truncation in consistent coordinates
//    (jobs/study_job.cpp), order 10: with Panzer, Mohring, Eid & Lohmann's
//    alignment (2010; M_i = R^T V_i, R from the SVD of [V_1 ... V_N])
//    0.010-0.57, the matrices M_i reaching cond 1.9e5 near flutter; with
//    orthogonal Procrustes rotations onto the neighbour's basis (Amsallem &
//    Farhat 2011) 7e-4 to 1.8e-3 below 0.9 V_f, 0.40 at the midpoint of the
//    interval holding the flutter point, 0.024-0.10 above it; order 12: at
//    most 1.7e-3 below 125 m/s.
// So a study's default family is the aligned local truncations (--basis
// aligned): at the order a single point needs, it is as good as that point's
// own truncation; this pair (--basis global) needs 2 more states here (the
// order at which the summed Gramians' Hankel singular values GlobalBasis::
// sigma fall), but its family is exactly W^T A(p) V at every p, a
// low-degree polynomial in p, so it interpolates past the flutter point
// without the local bases turning there.

#include <Eigen/Dense>
#include <vector>

#include "core/state_space.h"

namespace ase {

struct GlobalBasis {
  Eigen::MatrixXd V, W;   ///< n x r, W^T V = I
  /// The singular values of X_o^T X_c over N: the Hankel singular values of
  /// the averaged Gramians (P / N, Q / N), descending.
  Eigen::VectorXd sigma;
};

/// The pair from the points' Gramian factors L_c,i, L_o,i (each n x k_i).
/// @pre the same number of each, every one with n rows; 1 <= r <= n.
/// @throws InvalidInput naming the mismatch; NumericalError when the summed
/// Gramians have fewer than r nonzero Hankel singular values (r too large
/// for the factors given). Cost: an n x K x K product and one K x K SVD
/// (K = sum k_i; Eigen's BDCSVD).
GlobalBasis global_basis(const std::vector<Eigen::MatrixXd>& Lc, const std::vector<Eigen::MatrixXd>& Lo, int r);

/// (W^T A V, W^T B, C V, D): the model on the pair (V, W), W^T V = I.
/// @throws InvalidInput when the shapes do not fit. Cost: O(n^2 r).
StateSpace project(const StateSpace& sys, const Eigen::MatrixXd& V, const Eigen::MatrixXd& W);

enum class Interpolation { kLinear, kCubic };

/// Elementwise interpolation of a family of models of one size at p, on an
/// ascending grid: piecewise linear, or the natural cubic spline (second
/// derivative 0 at both ends; de Boor, "A Practical Guide to Splines", ch. IV),
/// every entry of A, B, C, D with the same tridiagonal solve.
/// @pre grid.size() == family.size() >= 2 (>= 3 for kCubic), strictly
/// ascending, p in [grid.front(), grid.back()]. @throws InvalidInput otherwise.
StateSpace interpolate(const std::vector<double>& grid, const std::vector<StateSpace>& family, double p,
                       Interpolation method);

}  // namespace ase
