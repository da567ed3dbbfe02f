#pragma once
// The benchmarks' random stable test models (recipe in benchmark_reduction.cpp's
// header comment), shared by ase_benchmark and slicot_compare so that both
// time the same matrices.

#include <Eigen/Dense>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/state_space.h"
#include "support/test_models.h"

namespace ase::bench {

constexpr unsigned kSeed = 20240611u;

using ase::test::gaussian;

inline ase::StateSpace make_random_stable_model(int n) {
  std::mt19937 rng(kSeed + static_cast<unsigned>(n));
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> G(0.0, 1.0);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(n, n);
  std::vector<int> block_start(n, 0);  // first index of the diagonal block of i
  int i = 0;
  while (i < n) {
    const double re = -std::pow(10.0, -1.0 + 3.0 * U(rng));
    if (i + 1 < n && U(rng) < 0.2) {
      const double im = -re * std::pow(10.0, -1.0 + 2.0 * U(rng));
      T(i, i) = re;
      T(i + 1, i + 1) = re;
      T(i, i + 1) = im;
      T(i + 1, i) = -im;
      block_start[i] = block_start[i + 1] = i;
      i += 2;
    } else {
      T(i, i) = re;
      block_start[i] = i;
      i += 1;
    }
  }
  const double s = 0.5 / std::sqrt(static_cast<double>(n));
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < c; ++r)
      if (block_start[r] != block_start[c]) T(r, c) = s * G(rng);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian(n, n, rng));
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd A = Q * T * Q.transpose();
  Eigen::MatrixXd B = gaussian(n, 2, rng);
  Eigen::MatrixXd C = gaussian(2, n, rng);
  ase::StateSpace sys = ase::make_state_space(std::move(A), std::move(B), std::move(C));
  sys.name = "random" + std::to_string(n);
  return sys;
}

}  // namespace ase::bench
