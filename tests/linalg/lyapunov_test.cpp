#include "linalg/lyapunov.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/blas_threads.h"
#include "core/errors.h"
#include "core/job_control.h"
#include "reduction/gramians.h"
#include "support/test_data.h"
#include "support/test_models.h"

namespace ase {
namespace {

using test::eps;

double rel(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) { return (X - Y).norm() / Y.norm(); }

TEST(Lyapunov, BartelsStewartResidualIsAtRoundoffLevel) {
  for (int n : {5, 40, 120}) {
    const StateSpace s = test::random_stable_system(n, 2, 3, 100 + n);
    const auto schur = lapack::real_schur(s.A);
    const Eigen::MatrixXd Q = s.B * s.B.transpose();
    const Eigen::MatrixXd X = solve_lyapunov(schur, Q, LyapunovForm::kControllability);
    const LyapunovResidual r = lyapunov_residual(s.A, X, Q, LyapunovForm::kControllability);
    EXPECT_LT(r.relative, 10 * n * eps()) << "n = " << n;
    EXPECT_LT((X - X.transpose()).norm(), n * eps() * X.norm());
    const Eigen::MatrixXd Qo = s.C.transpose() * s.C;
    const Eigen::MatrixXd Y = solve_lyapunov(schur, Qo, LyapunovForm::kObservability);
    EXPECT_LT(lyapunov_residual(s.A, Y, Qo, LyapunovForm::kObservability).relative, 10 * n * eps());
    // Gramians of a stable system are positive semidefinite.
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(X).eigenvalues().minCoeff(),
              -n * eps() * X.norm());
  }
}

TEST(Lyapunov, HammarlingFactorReproducesBartelsStewart) {
  for (int n : {1, 2, 7, 60}) {
    for (int m : {1, 3}) {
      const StateSpace s = test::random_stable_system(n, m, m, 7 * n + m);
      const auto schur = lapack::real_schur(s.A);
      const Eigen::MatrixXd Lc = lyapunov_factor(schur, s.B, LyapunovForm::kControllability);
      const Eigen::MatrixXd Xc =
          solve_lyapunov(schur, s.B * s.B.transpose(), LyapunovForm::kControllability);
      EXPECT_LT(rel(Lc * Lc.transpose(), Xc), 1e3 * n * eps()) << "n=" << n << " m=" << m;
      const Eigen::MatrixXd Lo = lyapunov_factor(schur, s.C, LyapunovForm::kObservability);
      const Eigen::MatrixXd Xo =
          solve_lyapunov(schur, s.C.transpose() * s.C, LyapunovForm::kObservability);
      EXPECT_LT(rel(Lo * Lo.transpose(), Xo), 1e3 * n * eps()) << "n=" << n << " m=" << m;
      const LyapunovResidual r = lyapunov_residual(s.A, Lc * Lc.transpose(), s.B * s.B.transpose(),
                                                   LyapunovForm::kControllability);
      EXPECT_LT(r.relative, 10 * std::max(n, 2) * eps());
    }
  }
}

TEST(Lyapunov, HammarlingKernelHandlesOneAndTwoByTwoBlocksAndRankDeficiency) {
  // T upper quasi-triangular with a 2x2 block first, then a 1x1, then a 2x2.
  Eigen::MatrixXd T(5, 5);
  T << -1, 2, 0.3, 0.1, -0.2,  //
      -3, -1, 0.5, 0.2, 0.4,   //
      0, 0, -0.5, 0.7, 0.1,    //
      0, 0, 0, -2, 4,          //
      0, 0, 0, -1, -2;
  // Standardize the last block to Schur canonical form by running DGEES.
  const auto schur = lapack::real_schur(T);
  for (int k : {1, 2, 5, 8}) {
    std::mt19937 rng(k);
    const Eigen::MatrixXd R0 = test::gaussian(k, 5, rng);
    const Eigen::MatrixXd U = hammarling_upper(schur.T, R0);
    EXPECT_TRUE(U.isUpperTriangular());
    const Eigen::MatrixXd Y = U.transpose() * U;
    const Eigen::MatrixXd res =
        schur.T.transpose() * Y + Y * schur.T + R0.transpose() * R0;
    EXPECT_LT(res.norm(), 100 * eps() * (2 * schur.T.norm() * Y.norm() + R0.squaredNorm()))
        << "k = " << k;
  }
}

TEST(Lyapunov, HammarlingKeepsTinyGramianEigenvaluesThatBartelsStewartLoses) {
  // A diagonal with a wide spread: W_c has eigenvalues from ~1 down to ~1e-30.
  const int n = 12;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXd B(n, 1);
  for (int i = 0; i < n; ++i) {
    A(i, i) = -std::pow(10.0, i * 0.5);
    B(i, 0) = std::pow(10.0, -2.0 * i);
  }
  const auto schur = lapack::real_schur(A);
  const Eigen::MatrixXd L = lyapunov_factor(schur, B, LyapunovForm::kControllability);
  // Exact: W_ij = b_i b_j / (-(a_i + a_j)).
  Eigen::MatrixXd W(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) W(i, j) = B(i, 0) * B(j, 0) / (-(A(i, i) + A(j, j)));
  const Eigen::MatrixXd Wh = L * L.transpose();
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(Wh(i, i) / W(i, i), 1.0, 1e3 * eps()) << "diagonal entry " << i;
  }
}

TEST(Lyapunov, BlockedHammarlingAgreesWithTheUnblockedMethodAcrossBlockBoundaries) {
  // Block sizes that split the 150 columns into blocks of 1 (the unblocked
  // method), 2, 5 and 64 (the default, three blocks) and one block of all;
  // k = 1, 3 and 9 right-hand-side rows (9 > the block of 5: the trailing
  // right-hand side keeps more rows than a block has columns).
  const int n = 150;
  for (int k : {1, 3, 9}) {
    const StateSpace s = test::random_stable_system(n, k, k, 900 + k);
    const auto schur = lapack::real_schur(s.A);
    int pairs = 0;
    for (int i = 0; i + 1 < n; ++i) pairs += schur.T(i + 1, i) != 0.0;
    ASSERT_GT(pairs, 5) << "the test needs 2x2 blocks";
    const Eigen::MatrixXd R0 = s.C * schur.U;
    const Eigen::MatrixXd F1 = hammarling_factor(schur.T, R0, nullptr, 1);
    const Eigen::MatrixXd Y1 = F1 * F1.transpose();
    const Eigen::VectorXd sv1 = lapack::singular_values(F1);
    for (int nb : {2, 5, 64, 0, 200}) {
      const Eigen::MatrixXd F = hammarling_factor(schur.T, R0, nullptr, nb);
      EXPECT_TRUE(F.isLowerTriangular()) << "k=" << k << " nb=" << nb;
      const Eigen::MatrixXd Y = F * F.transpose();
      const Eigen::MatrixXd res = schur.T.transpose() * Y + Y * schur.T + R0.transpose() * R0;
      EXPECT_LT(res.norm() / (2 * schur.T.norm() * Y.norm() + R0.squaredNorm()), 10 * n * eps())
          << "k=" << k << " nb=" << nb;
      EXPECT_LT(rel(Y, Y1), 100 * n * eps()) << "k=" << k << " nb=" << nb;
      // The factor's singular values (square roots of the Gramian's
      // eigenvalues) agree to the SVD's own accuracy, n eps sigma_max.
      const Eigen::VectorXd sv = lapack::singular_values(F);
      EXPECT_LT((sv - sv1).cwiseAbs().maxCoeff(), 10 * n * eps() * sv1(0))
          << "k=" << k << " nb=" << nb;
    }
  }
}

TEST(Lyapunov, BlockedHammarlingKeepsTinyGramianEntriesAcrossBlocks) {
  // As HammarlingKeepsTinyGramianEigenvaluesThatBartelsStewartLoses, with the
  // diagonal entries spread over several blocks: b_i = 10^(-2 i) down to
  // 1e-38, W_ii = b_i^2 / (2 |a_i|) down to ~1e-86.
  const int n = 20;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXd C(1, n);
  for (int i = 0; i < n; ++i) {
    A(i, i) = -std::pow(10.0, i * 0.25);
    C(0, i) = std::pow(10.0, -2.0 * i);
  }
  for (int nb : {1, 3, 8, 0}) {
    const Eigen::MatrixXd F = hammarling_factor(A, C, nullptr, nb);
    const Eigen::MatrixXd Wh = F * F.transpose();
    for (int i = 0; i < n; ++i) {
      const double exact = C(0, i) * C(0, i) / (-2 * A(i, i));
      EXPECT_NEAR(Wh(i, i) / exact, 1.0, 1e3 * eps()) << "nb=" << nb << " entry " << i;
    }
  }
}

TEST(Lyapunov, HammarlingSurvivesARightHandSideThatDecaysIntoSubnormals) {
  // 170 clustered fast modes (as the FE wing's E^-1 A has, -7.5e7 within
  // 1%), then 30 slow ones, T diagonal: each fast step multiplies the next
  // fast column's right-hand side by (l_c - l_j) / (l_c + l_j) ~ 3e-6, so it
  // reaches subnormal numbers after ~55 steps, while the slow columns keep
  // |factor| ~ 1. The coefficient a = r / u must keep |a| = sqrt(-2 Re l)
  // there (and the rotations their unitarity), or the slow block of the
  // Gramian, which carries the large Hankel singular values, is scaled
  // wrongly. Exact: Y_ij = c_i c_j / -(l_i + l_j). (The 609-state FE wing of
  // dds_service_test lost 1.5% of its largest HSV to this.)
  const int fast = 170, slow = 30, n = fast + slow;
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < fast; ++i) T(i, i) = -1e8 * (1 + 1e-3 * i / fast);
  for (int i = 0; i < slow; ++i) T(fast + i, fast + i) = -(1.0 + i);
  const Eigen::MatrixXd C = Eigen::MatrixXd::Ones(1, n);
  for (int nb : {1, 2, 7, 0}) {
    const Eigen::MatrixXd F = hammarling_factor(T, C, nullptr, nb);
    const Eigen::MatrixXd Y = F * F.transpose();
    double worst = 0;
    for (int i = fast; i < n; ++i)
      for (int j = fast; j < n; ++j) {
        const double exact = 1.0 / -(T(i, i) + T(j, j));
        worst = std::max(worst, std::abs(Y(i, j) - exact) / exact);
      }
    EXPECT_LT(worst, 1e3 * eps()) << "nb=" << nb;
  }
}

TEST(Lyapunov, HammarlingStaysAccurateForNearlyRealNonNormalComplexPairs) {
  // 2x2 Schur blocks [a b; c a] with |b| >> |c| and a tiny imaginary part
  // sqrt(-bc): the real 2x2 step (Y11 and its Cholesky factor) loses many
  // digits here; the complex formulation keeps the residual at round-off.
  const int blocks = 30;
  const int n = 2 * blocks + 1;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  for (int k = 0; k < blocks; ++k) {
    const double a = -std::pow(10.0, 2 * U01(rng)), b = std::pow(10.0, 3 * U01(rng)),
                 c = -std::pow(10.0, -6 * U01(rng));
    A(2 * k, 2 * k) = a;
    A(2 * k + 1, 2 * k + 1) = a;
    A(2 * k, 2 * k + 1) = b;
    A(2 * k + 1, 2 * k) = c;
  }
  A(n - 1, n - 1) = -3;
  for (int i = 0; i < n; ++i)
    for (int j = i + 2; j < n; ++j) A(i, j) = 0.3 * (U01(rng) - 0.5);
  const Eigen::MatrixXd B = test::gaussian(n, 1, rng);
  const auto schur = lapack::real_schur(A);
  const Eigen::MatrixXd L = lyapunov_factor(schur, B, LyapunovForm::kControllability);
  const Eigen::MatrixXd X = L * L.transpose();
  const LyapunovResidual r =
      lyapunov_residual(A, X, B * B.transpose(), LyapunovForm::kControllability);
  EXPECT_LT(r.relative, 100 * n * eps());
  const Eigen::MatrixXd Xbs = solve_lyapunov(schur, B * B.transpose(), LyapunovForm::kControllability);
  EXPECT_LT(rel(X, Xbs), 1e-10);
  const Eigen::MatrixXd Lo = lyapunov_factor(schur, B.transpose(), LyapunovForm::kObservability);
  EXPECT_LT(lyapunov_residual(A, Lo * Lo.transpose(), B * B.transpose(), LyapunovForm::kObservability).relative,
            100 * n * eps());
}

TEST(Lyapunov, MatchesSlicotSB03ODExample) {
  ASE_REQUIRE_DATA("slicot/SB03OD.dat");
  // SB03OD with DICO = 'C', TRANS = 'N' solves A^T X + X A = -B^T B, X = U^T U.
  const auto ex = test::read_slicot_sb03od_example(test::data_path("slicot/SB03OD.dat"));
  const auto ref = test::read_slicot_lyapunov_result(test::data_path("slicot/SB03OD.res"));
  ASSERT_TRUE(ref.X.has_value());
  const auto schur = lapack::real_schur(ex.A);
  const Eigen::MatrixXd L = lyapunov_factor(schur, ex.B, LyapunovForm::kObservability);
  const Eigen::MatrixXd X = L * L.transpose();
  // SB03OD.res prints X to 4 decimals.
  EXPECT_LT((X - *ref.X).cwiseAbs().maxCoeff(), 5e-5);
  const Eigen::MatrixXd Xbs =
      solve_lyapunov(ex.A, ex.B.transpose() * ex.B, LyapunovForm::kObservability);
  EXPECT_LT((Xbs - *ref.X).cwiseAbs().maxCoeff(), 5e-5);
  // The factor itself (up to the signs of its rows, which are not unique).
  ASSERT_TRUE(ref.U.has_value());
  const Eigen::MatrixXd Uh = hammarling_upper(schur.T, ex.B * schur.U);
  const Eigen::MatrixXd Uref_in_schur = *ref.U * schur.U;  // X = U^T U => U Q is a factor of Q^T X Q
  EXPECT_LT(((Uh.transpose() * Uh) - Uref_in_schur.transpose() * Uref_in_schur).norm(),
            1e-3 * X.norm());
}

TEST(Lyapunov, RejectsUnstableMatrixForFactor) {
  Eigen::MatrixXd A(2, 2);
  A << 0.5, 1, 0, -1;
  const auto schur = lapack::real_schur(A);
  EXPECT_THAT([&] { lyapunov_factor(schur, Eigen::MatrixXd::Ones(2, 1), LyapunovForm::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::ContainsRegex("not Hurwitz.*0\\.5")));
}

TEST(Lyapunov, RejectsWrongShapes) {
  const StateSpace s = test::random_stable_system(4, 1, 1, 3);
  const auto schur = lapack::real_schur(s.A);
  EXPECT_THAT([&] { solve_lyapunov(schur, Eigen::MatrixXd::Identity(3, 3), LyapunovForm::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("Q is 3 x 3, A is 4 x 4")));
  EXPECT_THAT([&] { lyapunov_factor(schur, Eigen::MatrixXd::Ones(3, 1), LyapunovForm::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("B has 3 rows, A has 4")));
}

TEST(Lyapunov, SingularEquationIsReported) {
  // Eigenvalues 1 and -1: lambda_i + lambda_j = 0, the equation is singular.
  Eigen::MatrixXd A(2, 2);
  A << 1, 0, 0, -1;
  EXPECT_THROW(solve_lyapunov(A, Eigen::MatrixXd::Identity(2, 2), LyapunovForm::kControllability),
               NumericalError);
}

TEST(Gramians, SharedSchurGivesHankelSingularValuesInvariantUnderStateTransformation) {
  const StateSpace s = test::random_stable_system(30, 2, 2, 11);
  std::mt19937 rng(5);
  const Eigen::MatrixXd S = Eigen::MatrixXd::Identity(30, 30) + 0.3 * test::gaussian(30, 30, rng);
  const Eigen::MatrixXd Si = S.inverse();
  const Eigen::MatrixXd A2 = Si * s.A * S, B2 = Si * s.B, C2 = s.C * S;
  const GramianResult g1 = compute_gramians(lapack::real_schur(s.A), s.A, s.B, s.C);
  const GramianResult g2 = compute_gramians(lapack::real_schur(A2), A2, B2, C2);
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(g2.hsv(i) / g1.hsv(i), 1.0, 1e-9) << i;
  // hsv^2 are the eigenvalues of W_c W_o.
  Eigen::VectorXcd ev = (g1.W_c * g1.W_o).eigenvalues();
  std::vector<double> evr;
  for (int i = 0; i < ev.size(); ++i) evr.push_back(ev(i).real());
  std::sort(evr.rbegin(), evr.rend());
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(std::sqrt(evr[i]) / g1.hsv(i), 1.0, 1e-9);
}

}  // namespace
}  // namespace ase

namespace ase {
namespace {

TEST(Gramians, FactorsOnTwoThreadsEqualTheSequentialOnesAndRestoreTheBlasThreads) {
  // At kConcurrentGramianOrder states and more, with two BLAS threads and no
  // residuals, the two factors run at once on a single-threaded BLAS; with
  // one BLAS thread, one after the other. Same Gramians and HSVs (the
  // factors of a numerically rank-deficient Gramian are not unique in their
  // trailing part, so L L^T is compared), one stage, and the process's BLAS
  // thread count is back afterwards, also when a factor fails.
  const int n = kConcurrentGramianOrder + 50;
  const StateSpace s = test::random_stable_system(n, 2, 3, 17);
  const auto schur = lapack::real_schur(s.A);
  lapack::set_blas_threads(1);
  const GramianResult seq = compute_gramians(schur, s.A, s.B, s.C, LyapunovMethod::kHammarling, nullptr,
                                             /*residuals=*/false, /*all_singular_vectors=*/false);
  lapack::set_blas_threads(2);
  StageTimings timings;
  JobControl ctl;
  ctl.timings = &timings;
  const GramianResult par = compute_gramians(schur, s.A, s.B, s.C, LyapunovMethod::kHammarling, &ctl,
                                             /*residuals=*/false, /*all_singular_vectors=*/false);
  EXPECT_EQ(lapack::blas_threads(), 2);
  ASSERT_FALSE(timings.entries().empty());
  EXPECT_EQ(timings.entries().front().stage, kConcurrentGramiansStage);
  for (const auto& e : timings.entries()) EXPECT_EQ(e.stage.find("controllability"), std::string::npos) << e.stage;
  const Eigen::MatrixXd Wc = seq.L_c * seq.L_c.transpose(), Wo = seq.L_o * seq.L_o.transpose();
  EXPECT_LT((par.L_c * par.L_c.transpose() - Wc).norm(), 1e-12 * Wc.norm());
  EXPECT_LT((par.L_o * par.L_o.transpose() - Wo).norm(), 1e-12 * Wo.norm());
  ASSERT_EQ(par.hsv.size(), n);
  EXPECT_LT((par.hsv - seq.hsv).cwiseAbs().maxCoeff(), 1e-12 * seq.hsv(0));
  // An unstable matrix: both threads fail; the error names it, and BLAS has
  // its two threads again.
  const Eigen::MatrixXd A_unstable = s.A + 100.0 * Eigen::MatrixXd::Identity(n, n);
  const auto schur_u = lapack::real_schur(A_unstable);
  EXPECT_THAT([&] { compute_gramians(schur_u, A_unstable, s.B, s.C, LyapunovMethod::kHammarling, nullptr, false,
                                     false); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("not Hurwitz")));
  EXPECT_EQ(lapack::blas_threads(), 2);
}

TEST(Gramians, ResidualInOriginalCoordinatesEqualsTheFormedGramiansResidual) {
  // residual_in_original_coordinates never forms W = (U L)(U L)^T (one DSYR2K
  // and one DSYRK instead); it must give what lyapunov_residual gives on the
  // formed W, for both forms, for a factor of the Schur form's equation.
  const StateSpace s = test::random_stable_system(70, 3, 2, 41);
  const lapack::RealSchur schur = lapack::real_schur(s.A);
  lapack::RealSchur in_schur_coordinates = schur;  // the stable split's form: T with U = I
  in_schur_coordinates.U = Eigen::MatrixXd::Identity(70, 70);
  for (LyapunovForm form : {LyapunovForm::kControllability, LyapunovForm::kObservability}) {
    const bool ctrl = form == LyapunovForm::kControllability;
    const Eigen::MatrixXd G = ctrl ? s.B : s.C;
    const Eigen::MatrixXd Gs = ctrl ? Eigen::MatrixXd(schur.U.transpose() * G) : Eigen::MatrixXd(G * schur.U);
    const Eigen::MatrixXd L = lyapunov_factor(in_schur_coordinates, Gs, form);
    const Eigen::MatrixXd Y = schur.U * L;
    const Eigen::MatrixXd Q = ctrl ? Eigen::MatrixXd(G * G.transpose()) : Eigen::MatrixXd(G.transpose() * G);
    const LyapunovResidual want = lyapunov_residual(s.A, Y * Y.transpose(), Q, form);
    const LyapunovResidual got = residual_in_original_coordinates(s.A, schur.U, L, G, form);
    // The residual is a difference of O(||A|| ||W||) terms: both agree to
    // rounding of those, which is the residual's own size here.
    EXPECT_NEAR(got.eps, want.eps, 0.5 * want.eps + 100 * test::eps());
    EXPECT_NEAR(got.relative, want.relative, 0.5 * want.relative + 1e-15);
    EXPECT_LT(got.relative, 1e-13);
    // A wrong Gramian shows: the residual of 2 W is of the size of Q.
    const LyapunovResidual wrong = residual_in_original_coordinates(s.A, schur.U, std::sqrt(2.0) * L, G, form);
    EXPECT_GT(wrong.relative, 1e-3);
  }
}

TEST(Gramians, ResidualEstimateAgreesWithTheExactResidual) {
  // Above kExactResidualLimit states kAuto estimates ||R||_F and ||W||_F
  // from Gaussian probes (gramians.h): within a factor 2 of the exact
  // measures (the squared estimate's relative standard deviation is at most
  // 0.25 for 32 probes; for this full-rank rounding residual far less).
  const int n = kExactResidualLimit + 100;
  const StateSpace s = test::random_stable_system(n, 2, 2, 43);
  const lapack::RealSchur schur = lapack::real_schur(s.A);
  lapack::RealSchur in_schur_coordinates = schur;
  in_schur_coordinates.U = Eigen::MatrixXd::Identity(n, n);
  for (LyapunovForm form : {LyapunovForm::kControllability, LyapunovForm::kObservability}) {
    const bool ctrl = form == LyapunovForm::kControllability;
    const Eigen::MatrixXd G = ctrl ? s.B : s.C;
    const Eigen::MatrixXd Gs = ctrl ? Eigen::MatrixXd(schur.U.transpose() * G) : Eigen::MatrixXd(G * schur.U);
    const Eigen::MatrixXd L = lyapunov_factor(in_schur_coordinates, Gs, form);
    const LyapunovResidual exact =
        residual_in_original_coordinates(s.A, schur.U, L, G, form, ResidualEvaluation::kExact);
    const LyapunovResidual got = residual_in_original_coordinates(s.A, schur.U, L, G, form);
    EXPECT_EQ(exact.probes, 0);
    EXPECT_EQ(got.probes, kResidualProbes);
    EXPECT_GT(got.eps, 0.5 * exact.eps);
    EXPECT_LT(got.eps, 2.0 * exact.eps);
    EXPECT_GT(got.relative, 0.5 * exact.relative);
    EXPECT_LT(got.relative, 2.0 * exact.relative);
    EXPECT_LT(got.relative, 1e-13);
    // The same input gives the same estimate (fixed seed).
    EXPECT_EQ(residual_in_original_coordinates(s.A, schur.U, L, G, form).eps, got.eps);
    // A wrong Gramian (2 W) shows in the estimate as in the exact value.
    const LyapunovResidual wrong = residual_in_original_coordinates(s.A, schur.U, std::sqrt(2.0) * L, G, form);
    const LyapunovResidual wrong_exact = residual_in_original_coordinates(
        s.A, schur.U, std::sqrt(2.0) * L, G, form, ResidualEvaluation::kExact);
    EXPECT_GT(wrong.relative, 1e-3);
    EXPECT_GT(wrong.relative, 0.5 * wrong_exact.relative);
    EXPECT_LT(wrong.relative, 2.0 * wrong_exact.relative);
  }
}

TEST(Gramians, ResidualEstimateHoldsForARankOneResidual) {
  // The estimator's worst case is a rank-one R (chi^2_k / k): solve for
  // [B, d b] and measure against B alone, so that R = -d^2 b b^T exactly up
  // to rounding, ||R||_F = d^2 ||b||^2.
  const int n = 150;
  const StateSpace s = test::random_stable_system(n, 2, 2, 47);
  const lapack::RealSchur schur = lapack::real_schur(s.A);
  lapack::RealSchur in_schur_coordinates = schur;
  in_schur_coordinates.U = Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  const double d = 1e-3 * s.B.norm() / b.norm();
  Eigen::MatrixXd B_plus(n, 3);
  B_plus << s.B, d * b;
  const Eigen::MatrixXd L = lyapunov_factor(in_schur_coordinates, schur.U.transpose() * B_plus,
                                            LyapunovForm::kControllability);
  const double r = d * d * b.squaredNorm();
  const double a = s.A.norm();
  const LyapunovResidual exact = residual_in_original_coordinates(
      s.A, schur.U, L, s.B, LyapunovForm::kControllability, ResidualEvaluation::kExact);
  EXPECT_NEAR(exact.eps, r / a, 1e-6 * r / a);
  const LyapunovResidual got = residual_in_original_coordinates(
      s.A, schur.U, L, s.B, LyapunovForm::kControllability, ResidualEvaluation::kEstimate);
  EXPECT_EQ(got.probes, kResidualProbes);
  EXPECT_GT(got.eps, 0.5 * r / a);
  EXPECT_LT(got.eps, 2.0 * r / a);
}

TEST(Gramians, ResidualRejectsMismatchedShapes) {
  const StateSpace s = test::random_stable_system(8, 2, 2, 3);
  const Eigen::MatrixXd U = Eigen::MatrixXd::Identity(8, 8), L = Eigen::MatrixXd::Identity(8, 8);
  EXPECT_THAT([&] { residual_in_original_coordinates(s.A, U, L, s.C, LyapunovForm::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("B 2x8")));
  EXPECT_THAT([&] { residual_in_original_coordinates(s.A, U.topRows(5), L, s.B, LyapunovForm::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("U 5x8")));
}

}  // namespace
}  // namespace ase
