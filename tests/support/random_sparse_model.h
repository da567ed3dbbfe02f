#pragma once
// Small sparse test models shared by the sparse-path tests.

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <random>
#include <vector>

#include "sparse/sparse_model.h"

namespace ase::test {

/// A stable sparse descriptor model: A = S + K with S symmetric negative
/// definite (diagonal -d_i, d_i in [1, 50], diagonally dominant couplings at
/// distance 2) and K skew-symmetric on the first off-diagonal (so the pencil
/// has complex eigenvalues), E symmetric positive definite (diagonally
/// dominant). Then Re(lambda) = v*Av / v*Ev < 0 for every eigenpair.
inline SparseDescriptorModel random_sparse_model(int n, int m, int p, unsigned seed, bool with_E = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Triplet<double>> a, e;
  for (int i = 0; i < n; ++i) {
    a.emplace_back(i, i, -(1 + 49 * u(rng)));
    if (i + 1 < n) {
      const double k = 20 * (2 * u(rng) - 1);
      a.emplace_back(i, i + 1, k);
      a.emplace_back(i + 1, i, -k);
    }
    if (i + 2 < n) {
      const double s = 0.25 * (2 * u(rng) - 1);
      a.emplace_back(i, i + 2, s);
      a.emplace_back(i + 2, i, s);
    }
    e.emplace_back(i, i, 1 + u(rng));
    if (i + 1 < n) {
      const double s = 0.2 * u(rng);
      e.emplace_back(i, i + 1, s);
      e.emplace_back(i + 1, i, s);
    }
  }
  SparseDescriptorModel model;
  model.A.resize(n, n);
  model.A.setFromTriplets(a.begin(), a.end());
  if (with_E) {
    model.E.resize(n, n);
    model.E.setFromTriplets(e.begin(), e.end());
  }
  model.B = Eigen::MatrixXd(n, m);
  model.C = Eigen::MatrixXd(p, n);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) model.B(i, j) = g(rng);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < p; ++i) model.C(i, j) = g(rng);
  model.D = Eigen::MatrixXd::Zero(p, m);
  model.name = "random";
  model.validate();
  return model;
}

inline Eigen::MatrixXd dense_E(const SparseDescriptorModel& m) {
  return m.identity_E() ? Eigen::MatrixXd(Eigen::MatrixXd::Identity(m.n(), m.n())) : Eigen::MatrixXd(m.E);
}

}  // namespace ase::test
