#pragma once
// ase::SparseDescriptorModel: a large sparse descriptor model
//   E x' = A x + B u,   y = C x + D u      (E nonsingular; empty E = identity)
// with its readers (NICONET-style .mat files, JSON triplets), the first-order
// form of a second-order model, its frequency response by sparse solves, and
// the time-scale conversion of [H] Hammerand, Gariffo, Roughen (2011) sec. III
// carried over to the descriptor form.
//
// Time scaling (derived from [H] eqs 30-36 as in time_scaling.h): with
// tau = alpha t and x = R x~, dx/dt = alpha R dx~/dtau, so
//   alpha E R x~' = A R x~ + B u.
// Premultiplying by R^{-1} / alpha keeps a descriptor form whose dense
// equivalent (E~^{-1} A~, E~^{-1} B~) is exactly time_scale(E^{-1} A, E^{-1} B):
//   E~ = R^{-1} E R,  A~ = (1/alpha) R^{-1} A R,  B~ = (1/alpha) R^{-1} B,
//   C~ = (1/beta) C R,  D~ = (1/beta) D,
// beta from the output kind ([H] eq 41). R is diagonal, so the sparsity
// patterns do not change.

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <complex>
#include <string>
#include <vector>

#include "core/state_space.h"
#include "reduction/time_scaling.h"

namespace ase {

struct SparseDescriptorModel {
  Eigen::SparseMatrix<double> E;  ///< n x n, or 0 x 0 for the identity
  Eigen::SparseMatrix<double> A;  ///< n x n
  Eigen::MatrixXd B, C, D;        ///< n x m, p x n, p x m
  /// Empty, or one kind per state (drives R of [H] eq 35).
  std::vector<StateKind> state_kinds;
  OutputKind output_kind = OutputKind::kUnspecified;
  std::string name;

  int n() const { return static_cast<int>(A.rows()); }
  int m() const { return static_cast<int>(B.cols()); }
  int p() const { return static_cast<int>(C.rows()); }
  bool identity_E() const { return E.rows() == 0; }

  /// Checks: A square and non-empty, E empty or the size of A, B n x m,
  /// C p x n, D p x m (an empty D is allowed and means zero: use
  /// feedthrough()), m, p > 0, kinds empty or n, every entry finite.
  /// Nonsingularity of E is not checked here (the solvers report it).
  /// @throws ase::InvalidInput "<context>: <matrix> ..." naming the matrix and
  /// the problem ("B has 3 rows, A has 4", "A(2,1) is NaN").
  void validate(const std::string& context = "SparseDescriptorModel") const;
  /// D, or a p x m zero matrix when D is empty.
  Eigen::MatrixXd feedthrough() const;
};

/// First-order form of the second-order model
///   M q'' + Dmp q' + K q = B_in u,   y = C_pos q + C_vel q'
/// with x = [q; q']:  E = blkdiag(I, M),  A = [0, I; -K, -Dmp],  B = [0; B_in],
/// C = [C_pos, C_vel], D = 0; kinds displacement (q) and velocity (q'). M^{-1}
/// is never formed. Dmp may be empty (no damping); one of C_pos, C_vel may be
/// empty (zero), not both.
/// @throws InvalidInput naming the matrix whose shape does not fit M (n_q x n_q).
/// Cost: O(nnz).
SparseDescriptorModel from_second_order(const Eigen::SparseMatrix<double>& M,
                                        const Eigen::SparseMatrix<double>& Dmp,
                                        const Eigen::SparseMatrix<double>& K,
                                        const Eigen::Ref<const Eigen::MatrixXd>& B_in,
                                        const Eigen::Ref<const Eigen::MatrixXd>& C_pos,
                                        const Eigen::Ref<const Eigen::MatrixXd>& C_vel);

/// A rows x cols sparse matrix from 0-based triplets (duplicates summed, as
/// MATLAB's sparse(i, j, s)), the one triplet check of every reader (JSON,
/// the wire): sequences of one length, every index inside the shape, every
/// value finite.
/// @throws InvalidInput "<context>: row, col and value have a, b and c
///   entries", "<context>: entry k at (i,j) is outside r x c", or
///   "<context>(i,j) is NaN|infinite". Cost O(nnz log nnz).
Eigen::SparseMatrix<double> sparse_from_triplets(long long rows, long long cols, const std::vector<long long>& row,
                                                 const std::vector<long long>& col, const std::vector<double>& value,
                                                 const std::string& context);

/// The dense state-space model (E^{-1} A, E^{-1} B, C, D) with the same
/// transfer function, for small n (tests, comparisons with the dense path).
/// @throws InvalidInput when invalid, NumericalError when E is singular.
/// Cost: O(n^3) dense.
StateSpace to_dense_state_space(const SparseDescriptorModel& model);

/// G(j omega_k) = C (j omega_k E - A)^{-1} B + D for every omega_k, by one
/// sparse complex LU (UMFPACK) per frequency.
/// @throws InvalidInput on an invalid model or non-finite omega; NumericalError
/// when j omega_k E - A is singular (a pole on the imaginary axis).
std::vector<Eigen::MatrixXcd> sparse_frequency_response(const SparseDescriptorModel& model,
                                                        const Eigen::VectorXd& omega);

/// The model recast in tau = alpha t (see the header comment).
struct SparseTimeScaledModel : TimeScale {
  SparseDescriptorModel model;  ///< E~, A~, B~, C~, D~
};
/// @throws InvalidInput when alpha is not positive and finite or the model is invalid.
/// Cost: O(nnz).
SparseTimeScaledModel time_scale(const SparseDescriptorModel& model, double alpha);

}  // namespace ase
