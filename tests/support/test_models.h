#pragma once
// Seeded random test models (deterministic: a local std::mt19937 per call).

#include <Eigen/Dense>

#include <functional>
#include <random>
#include <string>

#include "core/state_space.h"
#include "aeroelastic/wing_generator.h"

namespace ase::test {

/// Random matrix with i.i.d. N(0,1) entries.
inline Eigen::MatrixXd gaussian(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::MatrixXd M(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) M(i, j) = N(rng);
  return M;
}

/// Stable A = Q (Lambda + N) Q^T: real eigenvalues and 2x2 rotation blocks
/// (complex pairs) with real parts spread over `decades` decades, a small
/// strictly upper triangular coupling N, and a random orthogonal Q.
inline Eigen::MatrixXd random_stable(int n, std::mt19937& rng, double decades = 2.0) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(n, n);
  int i = 0;
  while (i < n) {
    const double re = -std::pow(10.0, decades * U(rng));
    if (i + 1 < n && U(rng) < 0.5) {
      const double im = std::pow(10.0, decades * U(rng));
      T(i, i) = re;
      T(i + 1, i + 1) = re;
      T(i, i + 1) = im;
      T(i + 1, i) = -im;
      i += 2;
    } else {
      T(i, i) = re;
      i += 1;
    }
  }
  for (int r = 0; r < n; ++r)
    for (int c = r + 2; c < n; ++c) T(r, c) = 0.1 * (U(rng) - 0.5);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian(n, n, rng));
  const Eigen::MatrixXd Q = qr.householderQ();
  return Q * T * Q.transpose();
}

inline StateSpace random_stable_system(int n, int m, int p, unsigned seed, double decades = 2.0) {
  std::mt19937 rng(seed);
  Eigen::MatrixXd A = random_stable(n, rng, decades);
  Eigen::MatrixXd B = gaussian(n, m, rng);
  Eigen::MatrixXd C = gaussian(p, n, rng);
  return make_state_space(A, B, C);
}

/// The three-state example of [H] eqs 79-84 (displacement output).
// [H] eqs 79-80, 83: the three-state wing (displacement output).
inline StateSpace hammerand3() { return hammerand_three_state(); }

inline double eps() { return std::numeric_limits<double>::epsilon(); }

/// The message of what f throws, or "(no exception)": for asserting that bad
/// input is named (EXPECT_THAT(error_of(...), HasSubstr("...")).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

}  // namespace ase::test
