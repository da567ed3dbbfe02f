#include "reduction/conditioning.h"

#include <gtest/gtest.h>

#include "reduction/alpha_sweep.h"
#include "reduction/gramians.h"
#include "support/test_models.h"
#include "reduction/time_scaling.h"

namespace ase {
namespace {

// [H] Table 1: the three-state system at alpha = 1 and alpha = 1000.
struct Table1Row {
  double alpha, lhs, rhs, cond;
};
constexpr Table1Row kTable1[] = {{1.0, 0.0099, 7.907e9, 5.9420e7}, {1000.0, 0.0099, 8.7303, 63.0554}};

TEST(Conditioning, ReproducesPaperTable1) {
  const StateSpace s = test::hammerand3();
  for (const Table1Row& row : kTable1) {
    const TimeScaledSystem t = time_scale(s, row.alpha);
    // cond(A~), 4 significant digits as printed.
    EXPECT_NEAR(cond2(t.sys.A) / row.cond, 1.0, 1e-4) << "alpha " << row.alpha;
    // Sensitivity bound under the Table 1 perturbation, mapped by eqs 85-86.
    const Perturbation d = table1_perturbation(s, 0.01);
    const Eigen::MatrixXd Ri = t.r.cwiseInverse().asDiagonal(), R = t.r.asDiagonal();
    const SensitivityBound b =
        lyapunov_sensitivity(t.sys.A, t.sys.B, Ri * d.dA * R / row.alpha, Ri * d.dB / row.alpha);
    EXPECT_NEAR(b.lhs, row.lhs, 5e-5) << "alpha " << row.alpha;  // printed 0.0099
    EXPECT_GE(b.rhs, b.lhs);  // the bound holds
    EXPECT_NEAR(b.rhs / row.rhs, 1.0, 2e-3) << "alpha " << row.alpha << " rhs " << b.rhs;
  }
}

TEST(Conditioning, PaperTable1ErrorsAndHankelValuesAtBothAlphas) {
  const StateSpace s = test::hammerand3();
  AlphaSweepOptions o;
  o.alphas = {1.0, 1000.0};
  o.sensitivity = false;
  const AlphaSweepResult r = alpha_sweep(s, o);
  ASSERT_EQ(r.points.size(), 2u);
  const AlphaPoint& p1000 = r.points[1];
  // Paper: eps_c = 2.4872e-11, eps_o = 3.0492e-17 at alpha = 1000.
  EXPECT_LT(p1000.eps_c, 1e-10);
  EXPECT_LT(p1000.outputs[0].eps_o, 1e-15);
  // Identical Hankel singular values at both alphas (displacement output, beta = 1).
  const Eigen::VectorXd& h1 = r.points[0].outputs[0].hsv;
  const Eigen::VectorXd& h2 = p1000.outputs[0].hsv;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(h2(i) / h1(i), 1.0, 1e-9) << i;
}

TEST(Conditioning, Cond2OfSingularMatrixIsInfinite) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
  A(0, 0) = 1;
  EXPECT_TRUE(std::isinf(cond2(A)));
  EXPECT_NEAR(cond2(Eigen::Matrix2d::Identity() * 3), 1.0, 1e-15);
}

TEST(Conditioning, EstimateOnTheSchurFormMatchesTheSvd) {
  // The reduce job's cond(A~) above 500 states: Lanczos on the real
  // Schur form (2x2 blocks included) against DGESDD on A itself, and on the
  // paper's 3-state system at alpha = 1 ([H] Table 1: 5.9420e7).
  for (int n : {3, 40, 300}) {
    const StateSpace s = n == 3 ? test::hammerand3() : test::random_stable_system(n, 2, 2, 500 + n);
    const auto schur = lapack::real_schur(s.A);
    int pairs = 0;
    for (int i = 0; i + 1 < n; ++i) pairs += schur.T(i + 1, i) != 0.0;
    if (n > 3) {
      EXPECT_GT(pairs, 0) << "n = " << n;
    }
    const double exact = cond2(s.A), est = cond2_from_schur(schur.T);
    // Lanczos stops on a residual bound of 1e-6 relative for each of the
    // two extreme eigenvalues of T^T T: cond2 to about 1e-6.
    EXPECT_NEAR(est / exact, 1.0, 1e-5) << "n = " << n;
    EXPECT_LE(est, exact * (1 + 1e-9)) << "a Ritz-value estimate is a lower bound";
  }
  Eigen::MatrixXd T = Eigen::MatrixXd::Identity(3, 3);
  T(1, 1) = 0;
  T(0, 2) = 5;
  EXPECT_TRUE(std::isinf(cond2_from_schur(T)));
}

TEST(Conditioning, PerturbationLeavesKinematicIdentityEntriesUnchanged) {
  const Perturbation d = table1_perturbation(test::hammerand3(), 0.01);
  EXPECT_EQ(d.dA(0, 1), 0.0);                       // xi_dot = xi_dot
  EXPECT_NEAR(d.dA(1, 0), -5.9409e5, 1e-6);          // 1% of A(1,0)
  EXPECT_NEAR(d.dA(2, 1), 0.01, 1e-15);              // lag row: B_A^1 entry is perturbed
  EXPECT_NEAR(d.dB(1, 0), -1.4939e7, 1e-3);
}

}  // namespace
}  // namespace ase
