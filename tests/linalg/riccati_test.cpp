#include "linalg/riccati.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <functional>
#include <random>
#include <vector>

#include "core/errors.h"
#include "support/test_data.h"
#include "support/test_models.h"

namespace ase {
namespace {

using test::eps;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

/// Largest real part of the eigenvalues of M.
double abscissa(const Eigen::MatrixXd& M) {
  return Eigen::EigenSolver<Eigen::MatrixXd>(M, false).eigenvalues().real().maxCoeff();
}

double min_eigenvalue(const Eigen::MatrixXd& X) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(X, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
}

/// Sorted (by real, then imaginary part) copy of a complex vector.
std::vector<std::complex<double>> sorted(const Eigen::VectorXcd& v) {
  std::vector<std::complex<double>> out(v.data(), v.data() + v.size());
  std::sort(out.begin(), out.end(), [](auto a, auto b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return out;
}

/// Properties every stabilizing solution has, independent of any reference:
/// small relative residual (recomputed here), A - G X Hurwitz, X symmetric
/// PSD, and the reported closed-loop eigenvalues equal eig(A - G X).
void expect_stabilizing(const Eigen::MatrixXd& A, const Eigen::MatrixXd& G, const Eigen::MatrixXd& Q,
                        const RiccatiSolution& sol, double residual_tol, const std::string& what) {
  const Eigen::Index n = A.rows();
  ASSERT_EQ(sol.X.rows(), n) << what;
  ASSERT_EQ(sol.X.cols(), n) << what;
  const double res = riccati_residual(A, G, Q, sol.X);
  EXPECT_LT(res, residual_tol) << what;
  // The reported residual is of the equation as solved (for the LQR form,
  // with G formed through the Cholesky factor of R): the same to roundoff.
  EXPECT_LE(sol.residual, 2 * residual_tol) << what;
  EXPECT_EQ(sol.status, RiccatiStatus::kSuccess) << what << ": " << sol.message;
  EXPECT_LE((sol.X - sol.X.transpose()).norm(), n * eps() * sol.X.norm()) << what;
  // X is PSD when Q is (CAREX 1.4 has an indefinite Q: no such claim there).
  if (min_eigenvalue(Q) >= -n * eps() * Q.norm()) {
    EXPECT_GE(min_eigenvalue(sol.X), -10 * n * eps() * sol.X.norm()) << what;
  }
  const Eigen::MatrixXd Acl = A - G * sol.X;
  EXPECT_LT(abscissa(Acl), 0) << what;
  // The selected eigenvalues of H are those of A - G X (Laub 1979, Theorem 3).
  const auto reported = sorted(sol.closed_loop_eigenvalues);
  const auto direct = sorted(Eigen::EigenSolver<Eigen::MatrixXd>(Acl, false).eigenvalues());
  ASSERT_EQ(reported.size(), direct.size()) << what;
  const double scale = std::max(1.0, Acl.norm());
  for (std::size_t i = 0; i < reported.size(); ++i) {
    EXPECT_LT(reported[i].real(), 0) << what;
    EXPECT_LT(std::abs(reported[i] - direct[i]), 1e-6 * scale) << what << ": eigenvalue " << i;
  }
}

/// Number of decimals to which two matrices agree: -log10 max |X - Y|.
double matching_decimals(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) {
  const double d = (X - Y).cwiseAbs().maxCoeff();
  return d == 0 ? 17.0 : -std::log10(d);
}

// ---------------------------------------------------------------------------
// SLICOT reference examples

// SLICOT-Reference examples/TSB02MD.f data and results (slicot/SB02MD.dat, .res;
// commit a6abd01): A = [0 1; 0 0], Q = diag(1, 2), G = [0 0; 0 1]. This is
// also CAREX 1.1 (Laub 1979, Ex. 1), whose exact solution is X = [2 1; 1 2]
// (BB01AD sets it with DLASET('A', N, N, ONE, TWO, X, LDX)).
TEST(Riccati, SB02MDExampleMatchesPublishedSolution) {
  ASE_REQUIRE_DATA("slicot/SB02MD.dat");
  ASE_REQUIRE_DATA("slicot/SB02MD.res");
  const auto ex = test::read_slicot_sb02md_example(test::data_path("slicot/SB02MD.dat"));
  const auto ref = test::read_slicot_riccati_result(test::data_path("slicot/SB02MD.res"));
  ASSERT_EQ(ex.n, 2);
  ASSERT_EQ(ex.dico, 'C');
  ASSERT_EQ(ex.sort, 'S');
  RiccatiOptions opt;
  opt.scale = ex.scal == 'G';
  const RiccatiSolution sol = solve_care(ex.A, ex.G, ex.Q, opt);
  expect_stabilizing(ex.A, ex.G, ex.Q, sol, 10 * ex.n * eps(), "SB02MD");
  // The .res prints X with 4 decimals (F8.4): agree to half a unit of the last one.
  ASSERT_EQ(ref.X.rows(), 2);
  EXPECT_LE((sol.X - ref.X).cwiseAbs().maxCoeff(), 0.5e-4);
  // The exact solution (CAREX 1.1).
  Eigen::MatrixXd X_exact(2, 2);
  X_exact << 2, 1, 1, 2;
  EXPECT_LT((sol.X - X_exact).norm(), 10 * eps() * X_exact.norm());
  // The .res prints RCOND = 0.31 (2 decimals): the 1-norm rcond of U11 (DGECON).
  ASSERT_TRUE(ref.rcond.has_value());
  EXPECT_NEAR(sol.rcond, *ref.rcond, 0.005);
  std::cout << "[SB02MD] residual " << sol.residual << ", decimals vs exact "
            << matching_decimals(sol.X, X_exact) << ", rcond " << sol.rcond << "\n";
}

// SLICOT-Reference examples/TSB02OD.f data and results (slicot/SB02OD.dat,
// .res): FACT = 'B' gives Q = C'C = I (C = [I; 0], 3 x 2) and R = D'D = 1
// (D = [0; 0; 1]); JOBL = 'Z' (no cross term). For the double integrator
// with Q = I, R = 1 the exact solution is X = [sqrt(3) 1; 1 sqrt(3)]
// (X12^2 = 1, X22^2 = 1 + 2 X12, X11 = X12 X22).
TEST(Riccati, SB02ODExampleMatchesPublishedSolution) {
  ASE_REQUIRE_DATA("slicot/SB02OD.dat");
  ASE_REQUIRE_DATA("slicot/SB02OD.res");
  const auto ex = test::read_slicot_sb02od_example(test::data_path("slicot/SB02OD.dat"));
  const auto ref = test::read_slicot_riccati_result(test::data_path("slicot/SB02OD.res"));
  ASSERT_EQ(ex.n, 2);
  ASSERT_EQ(ex.m, 1);
  ASSERT_EQ(ex.fact, 'B');
  ASSERT_FALSE(ex.L.has_value());
  const RiccatiSolution sol = solve_care(ex.A, ex.B, ex.Q, ex.R, std::nullopt);
  const Eigen::MatrixXd G = ex.B * ex.R.llt().solve(ex.B.transpose());
  expect_stabilizing(ex.A, G, ex.Q, sol, 10 * ex.n * eps(), "SB02OD");
  EXPECT_LE((sol.X - ref.X).cwiseAbs().maxCoeff(), 0.5e-4);
  Eigen::MatrixXd X_exact(2, 2);
  X_exact << std::sqrt(3.0), 1, 1, std::sqrt(3.0);
  EXPECT_LT((sol.X - X_exact).norm(), 10 * eps() * X_exact.norm());
  std::cout << "[SB02OD] residual " << sol.residual << ", decimals vs exact "
            << matching_decimals(sol.X, X_exact) << ", vs .res " << matching_decimals(sol.X, ref.X)
            << "\n";
}

// ---------------------------------------------------------------------------
// CAREX (Abels & Benner, SLICOT Working Note 1999-14), examples 1.3-1.6 from
// the data files of SLICOT BB01AD (slicot/benchmark_data/BB0110{3,4,5,6}.dat).
// No exact solutions are known for these: the checks are the residual,
// closed-loop stability, symmetry and definiteness, and agreement of the
// scaled (SB02MD SCAL = 'G') and unscaled solutions.

class CarexTest : public ::testing::TestWithParam<int> {};

TEST_P(CarexTest, SolutionIsStabilizingWithRoundoffResidual) {
  const int k = GetParam();
  ASE_REQUIRE_DATA("slicot/benchmark_data/BB0110" + std::to_string(k) + ".dat");
  const test::CarexExample ex = test::read_carex_example(k);
  const Eigen::Index n = ex.A.rows();
  RiccatiOptions scaled, unscaled;
  scaled.scale = true;
  unscaled.scale = false;
  const RiccatiSolution a = solve_care(ex.A, ex.G, ex.Q, scaled);
  const RiccatiSolution b = solve_care(ex.A, ex.G, ex.Q, unscaled);
  // 1e3 * n * eps: 6.7e-12 for the 30-state jet engine (rcond(U11) ~ 7e-5).
  expect_stabilizing(ex.A, ex.G, ex.Q, a, 1e3 * n * eps(), ex.name + " scaled");
  expect_stabilizing(ex.A, ex.G, ex.Q, b, 1e3 * n * eps(), ex.name + " unscaled");
  // SB02MD's scaling rule on these data.
  const double qn = std::sqrt(ex.Q.cwiseAbs().colwise().sum().maxCoeff());
  const double gn = std::sqrt(ex.G.cwiseAbs().colwise().sum().maxCoeff());
  EXPECT_NEAR(a.scaling, qn > gn ? qn / gn : 1.0, 10 * eps() * a.scaling) << ex.name;
  EXPECT_EQ(b.scaling, 1.0);
  // Two realizations of the same Schur method agree to the conditioning of X:
  // a loose bound in rcond(U11), independent of the scaling chosen.
  const double rcond = std::min(a.rcond, b.rcond);
  EXPECT_LT((a.X - b.X).norm(), 1e3 * n * eps() / rcond * a.X.norm()) << ex.name;
  // The LQR form with R = I gives the same equation.
  const RiccatiSolution c = solve_care(ex.A, ex.B, ex.Q, Eigen::MatrixXd::Identity(ex.B.cols(), ex.B.cols()),
                                       std::nullopt, scaled);
  EXPECT_LT((c.X - a.X).norm(), 1e3 * n * eps() / rcond * a.X.norm()) << ex.name;
  std::cout << "[" << ex.name << "] n = " << n << ", residual scaled " << a.residual << " (s = " << a.scaling
            << ", rcond " << a.rcond << "), unscaled " << b.residual << " (rcond " << b.rcond
            << "), ||X||_F = " << a.X.norm() << ", min eig Q = " << min_eigenvalue(ex.Q) << ", ||X_s - X_u||/||X|| = " << (a.X - b.X).norm() / a.X.norm()
            << "\n";
}

INSTANTIATE_TEST_SUITE_P(Carex, CarexTest, ::testing::Values(3, 4, 5, 6),
                         [](const auto& info) { return "Example1_" + std::to_string(info.param); });

// CAREX examples that BB01AD builds in code, with their exact solutions as
// BB01AD sets them (SLICOT-Reference src/BB01AD.f; Abels & Benner 1999).

// CAREX 1.2 (Laub 1979, Ex. 2: uncontrollable-unobservable data):
// A = [4 3; -4.5 -3.5], B = [1; -1], R = 1, Q = [9 6; 6 4],
// X = (1 + sqrt(2)) [9 6; 6 4].
TEST(Riccati, Carex12MatchesExactSolution) {
  Eigen::MatrixXd A(2, 2), B(2, 1), Q(2, 2);
  A << 4, 3, -4.5, -3.5;
  B << 1, -1;
  Q << 9, 6, 6, 4;
  const RiccatiSolution sol = solve_care(A, B, Q, Eigen::MatrixXd::Identity(1, 1), std::nullopt);
  const Eigen::MatrixXd X_exact = (1 + std::sqrt(2.0)) * Q;
  const double err = (sol.X - X_exact).norm() / X_exact.norm();
  EXPECT_LT(err, 1e3 * eps());
  expect_stabilizing(A, B * B.transpose(), Q, sol, 100 * eps(), "CAREX 1.2");
  std::cout << "[CAREX 1.2] relative error " << err << ", residual " << sol.residual << "\n";
}

// CAREX 2.3 (Kenney/Laub/Wette 1989, Ex. 2: ill conditioned as EPS -> oo):
// A = [0 EPS; 0 0], B = [0; 1], R = 1, Q = I,
// X = [sqrt(1 + 2 EPS) / EPS, 1; 1, sqrt(1 + 2 EPS)]. Default EPS = 1e6.
TEST(Riccati, Carex23MatchesExactSolutionAsConditioningWorsens) {
  for (double e : {1.0, 1e3, 1e6}) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2), B(2, 1);
    A(0, 1) = e;
    B << 0, 1;
    const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2);
    const RiccatiSolution sol = solve_care(A, B, Q, Eigen::MatrixXd::Identity(1, 1), std::nullopt);
    const double t = std::sqrt(1 + 2 * e);
    Eigen::MatrixXd X_exact(2, 2);
    X_exact << t / e, 1, 1, t;
    // Entrywise relative error: X(0,0) ~ 1e-3 is tiny beside X(1,1) ~ 1.4e3 at EPS = 1e6.
    const double err = ((sol.X - X_exact).array() / X_exact.array()).abs().maxCoeff();
    // The CARE condition number grows like EPS (CAREX report): allow eps * EPS * 1e3.
    EXPECT_LT(err, 1e3 * eps() * std::max(1.0, e)) << "EPS = " << e;
    // The Schur method is not backward stable for ill-conditioned problems:
    // the residual grows too (measured 6e-13 at EPS = 1e6).
    expect_stabilizing(A, B * B.transpose(), Q, sol, 100 * eps() * std::max(1.0, e), "CAREX 2.3");
    std::cout << "[CAREX 2.3, EPS = " << e << "] max entrywise relative error " << err << ", residual "
              << sol.residual << ", rcond " << sol.rcond << "\n";
  }
}

TEST(Riccati, ResidualHelperMeasuresPerturbations) {
  // CAREX 1.1 / SB02MD: X = [2 1; 1 2] solves it exactly (residual 0 in
  // exact arithmetic; these small integers are exact in double too).
  Eigen::MatrixXd A(2, 2), G(2, 2), Q(2, 2), X(2, 2);
  A << 0, 1, 0, 0;
  G << 0, 0, 0, 1;
  Q << 1, 0, 0, 2;
  X << 2, 1, 1, 2;
  EXPECT_EQ(riccati_residual(A, G, Q, X), 0.0);
  // A perturbation of X by d gives a residual of order d.
  Eigen::MatrixXd Xp = X;
  Xp(1, 1) += 1e-6;
  const double r = riccati_residual(A, G, Q, Xp);
  EXPECT_GT(r, 1e-8);
  EXPECT_LT(r, 1e-5);
  EXPECT_THROW(riccati_residual(A, G, Q, Eigen::MatrixXd::Zero(3, 3)), InvalidInput);
}

// ---------------------------------------------------------------------------
// Random stabilizable problems (seeded)

struct RandomLqr {
  Eigen::MatrixXd A, B, Q, R, C;
};

/// A = M - c I with M Gaussian / sqrt(n) (eigenvalues in about the unit
/// disk) and c chosen so that min(3, max(1, n / 10)) distinct real parts are
/// unstable; B, C Gaussian (controllable and observable with probability 1);
/// R SPD. Few unstable modes keep the problem well conditioned for small m
/// (with half the modes unstable and m = 3, n = 100 is numerically
/// unstabilizable: rcond(U11) ~ 1e-17; with 10 unstable, rcond ~ 1e-7).
RandomLqr random_lqr(int n, int m, int p, unsigned seed) {
  std::mt19937 rng(seed);
  RandomLqr r;
  const Eigen::MatrixXd M = test::gaussian(n, n, rng) / std::sqrt(static_cast<double>(n));
  Eigen::VectorXd re = Eigen::EigenSolver<Eigen::MatrixXd>(M, false).eigenvalues().real();
  std::sort(re.data(), re.data() + n, std::greater<double>());
  // Distinct real parts (a complex pair shares one), descending.
  std::vector<double> distinct;
  for (int i = 0; i < n; ++i) {
    if (distinct.empty() || distinct.back() - re(i) > 1e-9) distinct.push_back(re(i));
  }
  const std::size_t k = std::min(distinct.size() - 1, static_cast<std::size_t>(std::clamp(n / 10, 1, 3)));
  const double c = k == 0 ? distinct[0] - 0.1 : 0.5 * (distinct[k - 1] + distinct[k]);
  r.A = M - c * Eigen::MatrixXd::Identity(n, n);
  r.B = test::gaussian(n, m, rng);
  r.C = test::gaussian(p, n, rng);
  r.Q = r.C.transpose() * r.C;
  const Eigen::MatrixXd F = test::gaussian(m, m, rng);
  r.R = F * F.transpose() + Eigen::MatrixXd::Identity(m, m);
  return r;
}

TEST(Riccati, RandomStabilizableProblemsHaveRoundoffResidual) {
  for (int n : {5, 30, 100}) {
    const RandomLqr p = random_lqr(n, 3, 4, 1000 + n);
    ASSERT_GT(abscissa(p.A), 0) << "the test wants an unstable A, n = " << n;
    const RiccatiSolution sol = solve_care(p.A, p.B, p.Q, p.R, std::nullopt);
    const Eigen::MatrixXd G = p.B * p.R.llt().solve(p.B.transpose());
    // The brief's bound: 1e-12 relative; roundoff level is n * eps / rcond.
    expect_stabilizing(p.A, G, p.Q, sol, 1e-12, "random n = " + std::to_string(n));
    std::cout << "[random n = " << n << "] residual " << sol.residual << ", rcond " << sol.rcond << "\n";
  }
}

TEST(Riccati, CrossTermSolvesTheLqrFormAndGainStabilizes) {
  for (int n : {4, 40}) {
    const RandomLqr p = random_lqr(n, 2, n, 77 + n);
    std::mt19937 rng(5 + n);
    // S small enough that Q - S R^-1 S^T stays PSD: Q = C'C with C n x n.
    const Eigen::MatrixXd S = 0.1 * test::gaussian(n, 2, rng);
    const Eigen::MatrixXd Q = p.Q + S * p.R.llt().solve(S.transpose());
    const RiccatiSolution sol = solve_care(p.A, p.B, Q, p.R, S);
    const Eigen::MatrixXd& X = sol.X;
    // Residual of the LQR form itself, from the original data (SB02OD, JOBL = 'N').
    const Eigen::MatrixXd XBS = X * p.B + S;
    const Eigen::MatrixXd Rinv_term = XBS * p.R.llt().solve(XBS.transpose());
    const Eigen::MatrixXd res = p.A.transpose() * X + X * p.A - Rinv_term + Q;
    const double denom = 2 * (p.A.transpose() * X).norm() + Rinv_term.norm() + Q.norm();
    EXPECT_LT(res.norm() / denom, 100 * n * eps()) << "n = " << n;
    const Eigen::MatrixXd K = lqr_gain(p.A, p.B, Q, p.R, S);
    ASSERT_EQ(K.rows(), 2);
    ASSERT_EQ(K.cols(), n);
    EXPECT_LT((p.R * K - (p.B.transpose() * X + S.transpose())).norm(), 100 * n * eps() * (p.R * K).norm());
    EXPECT_LT(abscissa(p.A - p.B * K), 0) << "n = " << n;
    EXPECT_GE(min_eigenvalue(X), -10 * n * eps() * X.norm());
  }
}

TEST(Riccati, KalmanGainSolvesTheFilterEquationByDuality) {
  const int n = 12, p = 3, q = 2;
  std::mt19937 rng(2024);
  const Eigen::MatrixXd A = test::gaussian(n, n, rng) / std::sqrt(double(n)) + 0.3 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd H = test::gaussian(p, n, rng);
  const Eigen::MatrixXd G_w = test::gaussian(n, q, rng);
  const Eigen::MatrixXd R_w = Eigen::Vector2d(2.0, 0.5).asDiagonal();
  Eigen::MatrixXd R_v = test::gaussian(p, p, rng);
  R_v = R_v * R_v.transpose() + 0.1 * Eigen::MatrixXd::Identity(p, p);
  const Eigen::MatrixXd L = kalman_gain(A, H, G_w, R_w, R_v);
  ASSERT_EQ(L.rows(), n);
  ASSERT_EQ(L.cols(), p);
  EXPECT_LT(abscissa(A - L * H), 0);
  // The filter equation A P + P A^T - P H^T R_v^-1 H P + G_w R_w G_w^T = 0,
  // with P from the dual solve, and L = P H^T R_v^-1.
  const Eigen::MatrixXd Gd = H.transpose() * R_v.llt().solve(H);
  const Eigen::MatrixXd W = G_w * R_w * G_w.transpose();
  const RiccatiSolution dual = solve_care(A.transpose(), Gd, 0.5 * (W + W.transpose()));
  const Eigen::MatrixXd& P = dual.X;
  const Eigen::MatrixXd filter = A * P + P * A.transpose() - P * Gd * P + W;
  EXPECT_LT(filter.norm() / (2 * (A * P).norm() + (P * Gd * P).norm() + W.norm()), 100 * n * eps());
  EXPECT_LT((L - P * H.transpose() * R_v.inverse()).norm(), 1e3 * n * eps() * L.norm());
}

// ---------------------------------------------------------------------------
// Failure paths

TEST(Riccati, UncontrollableUnstableModeIsReportedAsNotStabilizable) {
  // x1' = x1 (unstable, no input), x2' = -x2 + u: (A, B) is not stabilizable,
  // so the stable invariant subspace of H has a singular U11.
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 1, 0, 0, -1;
  B << 0, 1;
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2);
  const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(1, 1);
  try {
    solve_care(A, B, Q, R, std::nullopt);
    FAIL() << "expected NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_THAT(e.what(), MatchesRegex("solve_care: U11 .*singular.*no stabilizing solution.*stabilizable.*"));
  }
  // The same in a rotated basis (no exact zeros for DGEES to keep).
  std::mt19937 rng(3);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(test::gaussian(2, 2, rng));
  const Eigen::MatrixXd V = qr.householderQ();
  try {
    const RiccatiSolution sol = solve_care(V * A * V.transpose(), V * B, Q, R, std::nullopt);
    FAIL() << "expected NumericalError, got rcond " << sol.rcond << ", residual " << sol.residual;
  } catch (const NumericalError& e) {
    EXPECT_THAT(e.what(), MatchesRegex("solve_care: U11 .*singular.*no stabilizing solution.*stabilizable.*"));
    std::cout << "[uncontrollable, rotated] " << e.what() << "\n";
  }
}

TEST(Riccati, LargeResidualIsReportedAsInaccurateStatus) {
  // Not an error: the solution is returned with status kInaccurate and a
  // message giving the residual and the threshold (here forced by a tiny
  // residual_factor on a random 6-state problem, whose residual is > 0).
  const RandomLqr p = random_lqr(6, 2, 2, 31);
  const Eigen::MatrixXd A = p.A, G = p.B * p.B.transpose(), Q = p.Q;
  RiccatiOptions opt;
  opt.residual_factor = 1e-300;
  const RiccatiSolution sol = solve_care(A, G, Q, opt);
  ASSERT_GT(sol.residual, 0);
  EXPECT_EQ(sol.status, RiccatiStatus::kInaccurate);
  EXPECT_THAT(sol.message, MatchesRegex("solve_care: relative residual .* > residual_factor \\* n \\* eps = .*"));
  const RiccatiSolution ok = solve_care(A, G, Q);
  EXPECT_EQ(ok.status, RiccatiStatus::kSuccess);
  EXPECT_TRUE(ok.message.empty());
}

TEST(Riccati, ScalingFollowsSB02MDRule) {
  // SB02MD SCAL = 'G': s = sqrt(||Q||_1) / sqrt(||G||_1), only when ||Q||_1 > ||G||_1 > 0.
  Eigen::MatrixXd A(2, 2), G(2, 2);
  A << 0, 1, 0, 0;
  G << 0, 0, 0, 1e-4;
  const Eigen::MatrixXd Q = 1e4 * Eigen::MatrixXd::Identity(2, 2);
  const RiccatiSolution scaled = solve_care(A, G, Q);
  EXPECT_NEAR(scaled.scaling, 1e4, 1e4 * 10 * eps());
  RiccatiOptions off;
  off.scale = false;
  const RiccatiSolution unscaled = solve_care(A, G, Q, off);
  EXPECT_EQ(unscaled.scaling, 1.0);
  // Both solve the same equation: X = [sqrt(3) 1; 1 sqrt(3)] * 1e4 (the SB02OD
  // double integrator with Q = 1e4 I, R = 1e4).
  Eigen::MatrixXd X_exact(2, 2);
  X_exact << std::sqrt(3.0), 1, 1, std::sqrt(3.0);
  X_exact *= 1e4;
  // ||H||_1 ~ 1e4 from Q against G ~ 1e-4: without scaling the Schur vectors
  // carry absolute errors ~ eps ||H||, and X loses about 6 digits (measured
  // 4e-10 relative); with it, X is exact to roundoff.
  const double err_scaled = (scaled.X - X_exact).norm() / X_exact.norm();
  const double err_unscaled = (unscaled.X - X_exact).norm() / X_exact.norm();
  EXPECT_LT(err_scaled, 100 * eps());
  EXPECT_LT(err_unscaled, 1e-6);
  std::cout << "[scaling] relative error of X scaled " << err_scaled << ", unscaled " << err_unscaled << "\n";
  // ||Q|| <= ||G||: no scaling.
  EXPECT_EQ(solve_care(A, 1e8 * G, Q).scaling, 1.0);
}

TEST(Riccati, UndampedUnobservableModeHasImaginaryHamiltonianEigenvalues) {
  // An undamped oscillator that is neither controlled nor weighted: H has
  // eigenvalues +-i and no stabilizing solution exists.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3);
  A(0, 1) = 1;
  A(1, 0) = -1;
  A(2, 2) = -1;
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(3, 3), Q = Eigen::MatrixXd::Zero(3, 3);
  G(2, 2) = 1;
  Q(2, 2) = 1;
  try {
    solve_care(A, G, Q);
    FAIL() << "expected NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_THAT(e.what(), HasSubstr("the Hamiltonian has eigenvalues on the imaginary axis (the pair is "
                                    "not stabilizable/detectable)"));
  }
}

TEST(Riccati, RejectsNaNAndNamesTheMatrix) {
  const RandomLqr p = random_lqr(4, 1, 2, 9);
  const Eigen::MatrixXd G = p.B * p.B.transpose();
  Eigen::MatrixXd Qn = p.Q;
  Qn(1, 2) = std::numeric_limits<double>::quiet_NaN();
  try {
    solve_care(p.A, G, Qn);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("solve_care: Q(1,2) is NaN"));
  }
  Eigen::MatrixXd An = p.A;
  An(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(
      {
        try {
          solve_care(An, p.B, p.Q, p.R, std::nullopt);
        } catch (const InvalidInput& e) {
          EXPECT_THAT(e.what(), HasSubstr("solve_care: A(0,0) is infinite"));
          throw;
        }
      },
      InvalidInput);
}

TEST(Riccati, RejectsBadShapesAsymmetryAndIndefiniteR) {
  const RandomLqr p = random_lqr(4, 2, 2, 11);
  const Eigen::MatrixXd G = p.B * p.B.transpose();
  auto message = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const InvalidInput& e) {
      return e.what();
    }
    return "no InvalidInput";
  };
  EXPECT_THAT(message([&] { solve_care(p.A, G.topRows(3), p.Q); }),
              HasSubstr("solve_care: G is 3 x 4, expected 4 x 4"));
  EXPECT_THAT(message([&] { solve_care(p.A.leftCols(3), G, p.Q); }), HasSubstr("solve_care: A is 4 x 3"));
  Eigen::MatrixXd Qa = p.Q;
  Qa(0, 1) += 1e-6 * p.Q.norm();
  EXPECT_THAT(message([&] { solve_care(p.A, G, Qa); }), HasSubstr("solve_care: Q is not symmetric"));
  Eigen::MatrixXd Ga = G;
  Ga(3, 0) -= 1e-3;
  EXPECT_THAT(message([&] { solve_care(p.A, Ga, p.Q); }), HasSubstr("solve_care: G is not symmetric"));
  Eigen::MatrixXd Rind(2, 2);
  Rind << 1, 2, 2, 1;  // eigenvalues 3, -1
  EXPECT_THAT(message([&] { solve_care(p.A, p.B, p.Q, Rind, std::nullopt); }),
              HasSubstr("solve_care: R is not positive definite (its Cholesky factorization fails)"));
  EXPECT_THAT(message([&] { solve_care(p.A, p.B, p.Q, p.R, Eigen::MatrixXd::Zero(4, 3)); }),
              HasSubstr("solve_care: S is 4 x 3, expected 4 x 2"));
  EXPECT_THAT(message([&] { kalman_gain(p.A, p.C, p.B, p.R, -Eigen::MatrixXd::Identity(2, 2)); }),
              HasSubstr("kalman_gain: R_v is not positive definite"));
  RiccatiOptions bad;
  bad.residual_factor = 0;
  EXPECT_THAT(message([&] { solve_care(p.A, G, p.Q, bad); }), HasSubstr("options.residual_factor"));
}

}  // namespace
}  // namespace ase
