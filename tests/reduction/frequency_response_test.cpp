// Tests for frequency_response.h: the Hessenberg (Laub 1981) evaluator against
// a dense complex solve, analytic first/second-order responses and peaks, the
// SLICOT AB13DD L-infinity norm example, and the failure paths.

#include "reduction/frequency_response.h"
#include "reduction/hinf_norm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/state_space.h"
#include "linalg/lapack.h"

#ifndef ASE_SHARED_DATA_DIR
#define ASE_SHARED_DATA_DIR ""
#endif

namespace ase {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
using cd = std::complex<double>;

StateSpace make(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C,
                Eigen::MatrixXd D = Eigen::MatrixXd()) {
  StateSpace s;
  s.A = std::move(A);
  s.B = std::move(B);
  s.C = std::move(C);
  s.D = D.size() ? std::move(D) : Eigen::MatrixXd::Zero(s.C.rows(), s.B.cols());
  return s;
}

StateSpace scalar(double a, double b = 1.0, double c = 1.0, double d = 0.0) {
  return make(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
              Eigen::MatrixXd::Constant(1, 1, c), Eigen::MatrixXd::Constant(1, 1, d));
}

// A random stable model: A = R/sqrt(n) - 1.5 I has its eigenvalues in a disc
// of radius about 1 centred at -1.5 (circular law), so Re(lambda) < 0.
StateSpace random_stable(int n, int m, int p, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> N01(0.0, 1.0);
  auto rnd = [&](int r, int c) {
    Eigen::MatrixXd M(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) M(i, j) = N01(gen);
    return M;
  };
  Eigen::MatrixXd A = rnd(n, n) / std::sqrt(static_cast<double>(n)) -
                      1.5 * Eigen::MatrixXd::Identity(n, n);
  return make(A, rnd(n, m), rnd(p, n), rnd(p, m));
}

Eigen::MatrixXcd dense_response(const StateSpace& s, double omega) {
  const int n = s.n();
  Eigen::MatrixXcd M = cd(0.0, omega) * Eigen::MatrixXcd::Identity(n, n) - s.A.cast<cd>();
  Eigen::PartialPivLU<Eigen::MatrixXcd> lu(M);
  return s.C.cast<cd>() * lu.solve(s.B.cast<cd>()) + s.D.cast<cd>();
}

// Lightly damped second-order system wn^2 / (s^2 + 2 zeta wn s + wn^2) in
// companion form.
StateSpace second_order(double wn, double zeta) {
  Eigen::MatrixXd A(2, 2);
  A << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn;
  Eigen::MatrixXd B(2, 1);
  B << 0.0, wn * wn;
  Eigen::MatrixXd C(1, 2);
  C << 1.0, 0.0;
  return make(A, B, C);
}

// ---------------------------------------------------------------------------
// Accuracy against a dense solve

void check_against_dense(int n, int m, int p, unsigned seed,
                         EvaluatorForm form = EvaluatorForm::kHessenberg) {
  const StateSpace sys = random_stable(n, m, p, seed);
  const FrequencyResponseEvaluator ev(sys, form);
  const Eigen::VectorXd omega = Eigen::VectorXd::LinSpaced(20, -2.0, 2.0).unaryExpr(
      [](double e) { return std::pow(10.0, e); });
  double worst = 0.0;
  for (int k = 0; k < omega.size(); ++k) {
    const Eigen::MatrixXcd G = ev.evaluate(omega(k));
    const Eigen::MatrixXcd Gd = dense_response(sys, omega(k));
    ASSERT_EQ(G.rows(), p);
    ASSERT_EQ(G.cols(), m);
    const double rel = (G - Gd).norm() / Gd.norm();
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 1e3 * n * kEps) << "omega = " << omega(k);
  }
  std::cout << "[ info ] n=" << n << " m=" << m << " p=" << p
            << ": max relative difference to dense LU over 20 frequencies = " << worst
            << " (bound 1e3*n*eps = " << 1e3 * n * kEps << ")\n";
}

TEST(FrequencyResponse, MatchesDenseSolveRandomStable) { check_against_dense(60, 2, 3, 12345u); }

// m > p takes the left-solve path (C^ (sI - H)^{-1} first).
TEST(FrequencyResponse, MatchesDenseSolveLeftSolvePath) { check_against_dense(60, 3, 2, 777u); }

// The real Schur form's quasi-triangular back substitution, both sides.
TEST(FrequencyResponse, SchurFormMatchesDenseSolve) {
  check_against_dense(60, 2, 3, 12345u, EvaluatorForm::kSchur);
  check_against_dense(60, 3, 2, 777u, EvaluatorForm::kSchur);
}

TEST(FrequencyResponse, QuasiTriangularModelIsEvaluatedAsItIs) {
  // A model already in real Schur form (2x2 blocks for complex pairs) takes
  // the quasi-triangular path without a reduction; it must agree with a
  // dense solve of the original coordinates and with the Hessenberg path.
  const StateSpace sys = random_stable(50, 2, 2, 4242u);
  const lapack::RealSchur schur = lapack::real_schur(sys.A);
  int pairs = 0;
  for (int i = 0; i + 1 < 50; ++i) pairs += schur.T(i + 1, i) != 0.0;
  ASSERT_GT(pairs, 0) << "the test needs complex pairs";
  const StateSpace in_schur = make(schur.T, schur.U.transpose() * sys.B, sys.C * schur.U, sys.D);
  const FrequencyResponseEvaluator ev(in_schur), hess(sys);
  for (const cd s : {cd(0.0, 0.01), cd(0.0, 1.3), cd(0.0, 40.0), cd(0.7, -2.0)}) {
    Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(50, 50) - sys.A.cast<cd>();
    const Eigen::MatrixXcd Gd =
        sys.C.cast<cd>() * Eigen::PartialPivLU<Eigen::MatrixXcd>(M).solve(sys.B.cast<cd>()) + sys.D.cast<cd>();
    EXPECT_LT((ev.evaluate_s(s) - Gd).norm() / Gd.norm(), 1e3 * 50 * kEps) << s;
    EXPECT_LT((hess.evaluate_s(s) - Gd).norm() / Gd.norm(), 1e3 * 50 * kEps) << s;
  }
}

TEST(FrequencyResponse, AxisPairInsideAQuasiTriangularMatrixThrows) {
  // An undamped pair +-3j as the middle 2x2 block of a 5x5 Schur form.
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(5, 5);
  T.triangularView<Eigen::StrictlyUpper>().setConstant(0.5);
  T(0, 0) = -1;
  T.block(1, 1, 2, 2) << 0.0, 3.0, -3.0, 0.0;
  T(3, 3) = -2;
  T(4, 4) = -0.5;
  const StateSpace sys = make(T, Eigen::MatrixXd::Ones(5, 1), Eigen::MatrixXd::Ones(1, 5));
  const FrequencyResponseEvaluator ev(sys);
  EXPECT_THAT([&] { ev.evaluate(3.0); },
              ::testing::ThrowsMessage<NumericalError>(
                  ::testing::AllOf(::testing::HasSubstr("omega = 3"), ::testing::HasSubstr("LU pivot 2 of 5"))));
  EXPECT_TRUE(ev.evaluate(2.9).allFinite());
}

TEST(FrequencyResponse, GeneralPointMatchesDenseSolve) {
  const StateSpace sys = random_stable(40, 2, 2, 99u);
  const FrequencyResponseEvaluator ev(sys);
  for (const cd s : {cd(0.3, 1.7), cd(-0.2, -4.0), cd(5.0, 0.0)}) {
    Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(40, 40) - sys.A.cast<cd>();
    const Eigen::MatrixXcd Gd =
        sys.C.cast<cd>() * Eigen::PartialPivLU<Eigen::MatrixXcd>(M).solve(sys.B.cast<cd>()) +
        sys.D.cast<cd>();
    EXPECT_LT((ev.evaluate_s(s) - Gd).norm() / Gd.norm(), 1e3 * 40 * kEps);
  }
}

TEST(FrequencyResponse, FrequencyResponseMatchesEvaluator) {
  const StateSpace sys = random_stable(10, 1, 2, 5u);
  Eigen::VectorXd w(3);
  w << 0.0, 1.0, -1.0;
  const FrequencyResponse r = frequency_response(sys, w);
  ASSERT_EQ(r.G.size(), 3u);
  EXPECT_EQ(r.omega, w);
  const FrequencyResponseEvaluator ev(sys);
  EXPECT_LT((r.G[1] - ev.evaluate(1.0)).norm(), 1e-14 * r.G[1].norm());
  // Real model: G(-j w) = conj(G(j w)).
  EXPECT_LT((r.G[2] - r.G[1].conjugate()).norm(), 1e3 * 10 * kEps * r.G[1].norm());
  EXPECT_TRUE(r.G[0].imag().isZero(0.0) || r.G[0].imag().norm() < 1e-14 * r.G[0].norm());
}

// ---------------------------------------------------------------------------
// Analytic values

TEST(FrequencyResponse, FirstOrderAnalytic) {
  const double a = 2.5;
  const StateSpace sys = scalar(-a);
  const FrequencyResponseEvaluator ev(sys);
  for (const double w : {0.0, 0.1, 2.5, 1e3}) {
    const cd exact = 1.0 / cd(a, w);
    EXPECT_LT(std::abs(ev.evaluate(w)(0, 0) - exact), 4 * kEps * std::abs(exact)) << w;
  }
  const cd s(1.0, -3.0);
  EXPECT_LT(std::abs(ev.evaluate_s(s)(0, 0) - 1.0 / (s + a)), 4 * kEps / std::abs(s + a));
  // Peak of 1/(s+a) is at DC: 1/a.
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 50));
  EXPECT_NEAR(est.value, 1.0 / a, 4 * kEps / a);
  EXPECT_EQ(est.omega_peak, 0.0);
}

TEST(FrequencyResponse, UnstableFirstOrderIsLInfinity) {
  // 1/(s - a), a > 0: unstable, |G(jw)| = 1/sqrt(w^2 + a^2), L-inf norm 1/a at DC.
  const StateSpace sys = scalar(0.5);
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 20));
  EXPECT_NEAR(est.value, 2.0, 8 * kEps);
  EXPECT_EQ(est.omega_peak, 0.0);
}

TEST(FrequencyResponse, LightlyDampedSecondOrderPeak) {
  for (const double zeta : {0.05, 0.01, 1e-3}) {
    const double wn = 3.0;
    const StateSpace sys = second_order(wn, zeta);
    const double peak = 1.0 / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
    const double w_peak = wn * std::sqrt(1.0 - 2.0 * zeta * zeta);
    const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 100));
    const double rel = std::abs(est.value - peak) / peak;
    std::cout << "[ info ] zeta=" << zeta << ": relative error of the peak gain " << rel
              << ", peak frequency error " << std::abs(est.omega_peak - w_peak) / w_peak
              << " (relative), " << est.evaluations << " evaluations\n";
    EXPECT_LT(rel, 1e-8) << "zeta = " << zeta;
    EXPECT_LE(est.value, peak * (1.0 + 1e-13)) << "the estimate is a lower bound";
    EXPECT_NEAR(est.omega_peak, w_peak, 1e-3 * w_peak);
  }
}

// A modal model as an FE wing gives it: x = (q, q'), A = [0 I; -W^2 -2 zeta W],
// modes from 0.5 to 1e8 rad/s, so the stiffness rows hold 1e16 and the
// damping and identity rows 1. Unbalanced, ||H||_1 ~ 1e16 sets the
// singularity tolerance n eps ||H||_1 ~ 30 and every low frequency is refused
// as "singular"; balanced (DGEBAL, as SLICOT TB05AD does) the response is the
// modal sum sum_i 1 / (w_i^2 - w^2 + 2 j zeta w_i w) to rounding.
TEST(FrequencyResponse, ABadlyScaledModalModelIsEvaluatedAtLowFrequencies) {
  const std::vector<double> w_modes{0.5, 2.0, 10.0, 1e3, 1e5, 1e7, 1e8};
  const double zeta = 0.02;
  const int k = static_cast<int>(w_modes.size()), n = 2 * k;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n), B = Eigen::MatrixXd::Zero(n, 1), C = Eigen::MatrixXd::Zero(1, n);
  for (int i = 0; i < k; ++i) {
    A(i, k + i) = 1.0;
    A(k + i, i) = -w_modes[i] * w_modes[i];
    A(k + i, k + i) = -2.0 * zeta * w_modes[i];
    B(k + i, 0) = 1.0;
    C(0, i) = 1.0;
  }
  const StateSpace sys = make(A, B, C);
  const FrequencyResponseEvaluator ev(sys);
  for (const double w : {0.3, 0.5, 1.7, 50.0, 2e3, 3e7}) {
    cd exact = 0;
    for (double wi : w_modes) exact += 1.0 / cd(wi * wi - w * w, 2.0 * zeta * wi * w);
    const cd g = ev.evaluate(w)(0, 0);
    EXPECT_LT(std::abs(g - exact) / std::abs(exact), 1e-10) << "omega = " << w;
  }
  // The norm: the first mode's peak, near 1 / (2 zeta w_1^2) = 100.
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 200));
  const double at_first = std::abs(ev.evaluate(0.5)(0, 0));
  EXPECT_TRUE(std::isfinite(est.value));
  EXPECT_GE(est.value, at_first * (1 - 1e-12));
  EXPECT_LT(est.value, 1.01 * at_first);
}

TEST(FrequencyResponse, LightlyDampedPeakFoundWithoutPoleHintsOnGrid) {
  // A coarse grid without any point near the resonance: the damped natural
  // frequency candidate must still find the peak.
  const double zeta = 1e-4, wn = 7.0;
  const StateSpace sys = second_order(wn, zeta);
  Eigen::VectorXd grid(3);
  grid << 0.1, 1.0, 100.0;
  const HinfEstimate est = estimate_hinf_norm(sys, grid);
  const double peak = 1.0 / (2.0 * zeta * std::sqrt(1.0 - zeta * zeta));
  EXPECT_LT(std::abs(est.value - peak) / peak, 1e-8);
}

// The local maxima the estimate reports: two resonances a decade apart
// (zeta = 0.02) in parallel; each peak's sample is among them, and each
// reported point is above its neighbours on the evaluated set.
TEST(FrequencyResponse, EstimateReportsEveryLocalMaximumOfTheGrid) {
  const StateSpace a = second_order(1.0, 0.02), b = second_order(10.0, 0.02);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(4, 4);
  A.topLeftCorner(2, 2) = a.A;
  A.bottomRightCorner(2, 2) = b.A;
  Eigen::MatrixXd B(4, 1), C(1, 4);
  B << a.B, b.B;
  C << a.C, b.C;
  const StateSpace sys = make(A, B, C);
  const Eigen::VectorXd grid = Eigen::VectorXd::LinSpaced(301, -1, 2).unaryExpr([](double x) {
    return std::pow(10.0, x);
  });
  const HinfEstimate est = estimate_hinf_norm(sys, grid);
  ASSERT_GE(est.local_maxima.size(), 2u);
  EXPECT_TRUE(std::is_sorted(est.local_maxima.begin(), est.local_maxima.end()));
  auto near = [&](double w0) {
    return std::any_of(est.local_maxima.begin(), est.local_maxima.end(),
                       [&](double w) { return std::abs(w - w0) < 0.03 * w0; });
  };
  EXPECT_TRUE(near(1.0)) << "no local maximum near the first resonance";
  EXPECT_TRUE(near(10.0)) << "no local maximum near the second resonance";
  const FrequencyResponseEvaluator ev(sys);
  auto sigma = [&](double w) { return std::abs(ev.evaluate(w)(0, 0)); };
  for (double w : est.local_maxima) {
    EXPECT_GT(sigma(w), sigma(w * 0.99)) << w;
    EXPECT_GT(sigma(w), sigma(w * 1.01)) << w;
  }
}

TEST(FrequencyResponse, FeedthroughLimitAtInfinity) {
  // G = s/(s+1) = 1 - 1/(s+1): |G| increases to 1 as w -> infinity.
  const StateSpace sys = scalar(-1.0, 1.0, -1.0, 1.0);
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 30));
  EXPECT_EQ(est.value, 1.0);
  EXPECT_TRUE(std::isinf(est.omega_peak));
}

TEST(FrequencyResponse, ErrorEstimate) {
  // 1/(s+1) - 1/(s+2) = 1/((s+1)(s+2)): peak 1/2 at DC.
  const StateSpace g = scalar(-1.0), gr = scalar(-2.0);
  Eigen::VectorXd grid = default_frequency_grid(g, 40);
  HinfEstimate est = estimate_hinf_error(g, gr, grid);
  EXPECT_NEAR(est.value, 0.5, 4 * kEps);
  EXPECT_EQ(est.omega_peak, 0.0);
  // Different state dimensions, same I/O; G - G = 0 up to rounding (G is
  // evaluated through its real Schur form, the Gr side through its
  // Hessenberg form): within 1e3 eps of ||G||inf.
  const StateSpace big = random_stable(12, 2, 3, 3u);
  est = estimate_hinf_error(big, big, grid);
  EXPECT_LE(est.value, 1e3 * kEps * estimate_hinf_norm(big, grid).value);
  // Second-order minus first-order, compared with the dense difference on a fine grid.
  const StateSpace so = second_order(2.0, 0.05);
  const StateSpace fo = scalar(-1.0);
  est = estimate_hinf_error(so, fo, default_frequency_grid(so, 60));
  double fine_max = 0.0;
  for (int k = 0; k <= 20000; ++k) {
    const double w = std::pow(10.0, -2.0 + 4.0 * k / 20000.0);
    fine_max = std::max(fine_max, std::abs(dense_response(so, w)(0, 0) - dense_response(fo, w)(0, 0)));
  }
  EXPECT_GE(est.value, fine_max * (1.0 - 1e-12));
  EXPECT_LT(est.value, fine_max * (1.0 + 1e-4));
}

// One reference for many errors (a study's check): the same candidates and
// evaluations as the free functions, so the same values bit for bit, for
// reduced models of other sizes; the size check names both models.
TEST(FrequencyResponse, OneReferenceGivesTheFreeFunctionsValuesForEveryReducedModel) {
  const StateSpace G = random_stable(40, 2, 3, 77u);
  const Eigen::VectorXd grid = default_frequency_grid(G, 80);
  const HinfReference ref(G, grid);
  const HinfEstimate n1 = ref.norm(), n2 = estimate_hinf_norm(G, grid);
  EXPECT_EQ(n1.value, n2.value);
  EXPECT_EQ(n1.omega_peak, n2.omega_peak);
  EXPECT_EQ(n1.evaluations, n2.evaluations);
  for (int r : {3, 8, 15}) {
    const StateSpace Gr = random_stable(r, 2, 3, 100u + r);
    const HinfEstimate e1 = ref.error(Gr), e2 = estimate_hinf_error(G, Gr, grid);
    EXPECT_EQ(e1.value, e2.value) << r;
    EXPECT_EQ(e1.omega_peak, e2.omega_peak) << r;
    EXPECT_EQ(e1.evaluations, e2.evaluations) << r;
    EXPECT_GT(e1.value, 0);
  }
  EXPECT_THAT([&] { ref.error(random_stable(4, 1, 3, 5u)); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("G has 2 inputs and 3 outputs but Gr has 1")));
}

TEST(FrequencyResponse, DefaultGridCoversModes) {
  const StateSpace sys = second_order(3.0, 0.1);  // |lambda| = 3 (both)
  const Eigen::VectorXd w = default_frequency_grid(sys, 41);
  ASSERT_EQ(w.size(), 41);
  EXPECT_NEAR(w(0), 0.03, 1e-15);
  EXPECT_NEAR(w(40), 300.0, 1e-12);
  for (int i = 1; i < 41; ++i) EXPECT_NEAR(w(i) / w(i - 1), std::pow(1e4, 1.0 / 40), 1e-12);

  // A pole at 0 and a pole at -5: the zero eigenvalue has no scale and is ignored.
  Eigen::MatrixXd A(2, 2);
  A << 0.0, 1.0, 0.0, -5.0;
  const StateSpace integ = make(A, Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Ones(1, 2));
  const Eigen::VectorXd wi = default_frequency_grid(integ, 5);
  EXPECT_NEAR(wi(0), 0.05, 1e-15);
  EXPECT_NEAR(wi(4), 500.0, 1e-12);

  // All eigenvalues zero: A = 0 uses scale 1, a nilpotent A uses ||A||_1.
  const Eigen::VectorXd w0 = default_frequency_grid(scalar(0.0), 3);
  EXPECT_DOUBLE_EQ(w0(0), 0.01);
  EXPECT_DOUBLE_EQ(w0(2), 100.0);
  Eigen::MatrixXd Nil = Eigen::MatrixXd::Zero(2, 2);
  Nil(0, 1) = 4.0;
  const Eigen::VectorXd wn =
      default_frequency_grid(make(Nil, Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Ones(1, 2)), 2);
  EXPECT_DOUBLE_EQ(wn(0), 0.04);
  EXPECT_DOUBLE_EQ(wn(1), 400.0);
}

// ---------------------------------------------------------------------------
// SLICOT AB13DD example (SLICOT-Reference examples/TAB13DD.f, data AB13DD.dat,
// results AB13DD.res).

// Fortran list-directed numbers may use D exponents (0.5D+06).
double fortran_number(std::string t) {
  for (char& c : t)
    if (c == 'D' || c == 'd') c = 'E';
  return std::stod(t);
}

struct PrintedNumber {
  double value = 0;
  double half_ulp = 0;  // half a unit of the last printed digit
};

// Parses a D17.10-style number "0.5000000001D+06": value and the resolution
// of the printed digits.
PrintedNumber printed_number(const std::string& t) {
  PrintedNumber r;
  r.value = fortran_number(t);
  const size_t dot = t.find('.');
  const size_t exp = t.find_first_of("DdEe");
  const int digits = static_cast<int>((exp == std::string::npos ? t.size() : exp) - dot - 1);
  const int e10 = exp == std::string::npos ? 0 : std::stoi(t.substr(exp + 1));
  r.half_ulp = 0.5 * std::pow(10.0, e10 - digits);
  return r;
}

TEST(FrequencyResponse, SlicotAB13DDReference) {
  const std::string dir = std::string(ASE_SHARED_DATA_DIR) + "/slicot/";
  std::ifstream dat(dir + "AB13DD.dat"), res(dir + "AB13DD.res");
  if (std::string(ASE_SHARED_DATA_DIR).empty() || !dat || !res) {
    GTEST_SKIP() << "SLICOT reference files absent: " << dir << "AB13DD.{dat,res}";
  }
  // Layout read by TAB13DD.f: one heading line (the shipped file's heading says
  // "AB13CD", but the parameter line is AB13DD's), then
  //   N M P FPEAK(1) FPEAK(2) TOL DICO JOBE EQUIL JOBD
  // and, row by row, A (N x N), E (N x N, only if JOBE = 'G'), B (N x M),
  // C (P x N), D (P x M, only if JOBD = 'D').
  std::string line;
  std::getline(dat, line);
  int n = 0, m = 0, p = 0;
  std::string tok;
  dat >> n >> m >> p;
  double fpeak0, fpeak1, tol;
  dat >> tok; fpeak0 = fortran_number(tok);
  dat >> tok; fpeak1 = fortran_number(tok);
  dat >> tok; tol = fortran_number(tok);
  (void)fpeak0; (void)fpeak1; (void)tol;
  std::string dico, jobe, equil, jobd;
  dat >> dico >> jobe >> equil >> jobd;
  ASSERT_TRUE(dat) << "cannot read the AB13DD parameter line";
  ASSERT_GT(n, 0);
  if (dico != "C") GTEST_SKIP() << "AB13DD example is discrete-time (DICO = " << dico << ")";
  auto read = [&](int r, int c) {
    Eigen::MatrixXd M(r, c);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < c; ++j) {
        dat >> tok;
        M(i, j) = fortran_number(tok);
      }
    return M;
  };
  Eigen::MatrixXd A = read(n, n);
  Eigen::MatrixXd E = Eigen::MatrixXd::Identity(n, n);
  if (jobe == "G") E = read(n, n);
  Eigen::MatrixXd B = read(n, m);
  Eigen::MatrixXd C = read(p, n);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(p, m);
  if (jobd == "D") D = read(p, m);
  ASSERT_TRUE(dat) << "AB13DD.dat ended early";
  if (jobe == "G") {
    // Descriptor system E x' = A x + B u: with E invertible it is the standard
    // system A := E^{-1} A, B := E^{-1} B (same transfer function).
    Eigen::FullPivLU<Eigen::MatrixXd> lu(E);
    if (!lu.isInvertible()) GTEST_SKIP() << "AB13DD example has a singular E";
    A = lu.solve(A);
    B = lu.solve(B);
  }

  // Results: the number after "L_infty norm" and after "peak frequency".
  std::vector<std::string> lines;
  while (std::getline(res, line)) lines.push_back(line);
  auto number_after = [&](const std::string& key) -> std::string {
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].find(key) == std::string::npos) continue;
      for (size_t j = i + 1; j < lines.size(); ++j) {
        std::istringstream is(lines[j]);
        std::string t;
        if (is >> t) return t;
      }
    }
    return "";
  };
  const std::string norm_text = number_after("L_infty norm");
  const std::string freq_text = number_after("peak frequency");
  ASSERT_FALSE(norm_text.empty()) << "no L_infty norm in AB13DD.res";
  ASSERT_FALSE(freq_text.empty()) << "no peak frequency in AB13DD.res";
  const PrintedNumber ref_norm = printed_number(norm_text);
  const PrintedNumber ref_freq = printed_number(freq_text);

  const StateSpace sys = make(A, B, C, D);
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 200));
  std::cout << std::setprecision(17) << "[ info ] AB13DD: estimate " << est.value << " at omega "
            << est.omega_peak << " (" << est.evaluations << " evaluations); published "
            << norm_text << " at " << freq_text << "\n";
  EXPECT_NEAR(est.value, ref_norm.value, ref_norm.half_ulp);
  EXPECT_NEAR(est.omega_peak, ref_freq.value, ref_freq.half_ulp);
  // The certified interval (reduction/hinf_norm.h, AB13DD's own algorithm)
  // holds the published value to its printed digits.
  const CertifiedHinf c = certified_hinf_norm(sys, 1e-9);
  EXPECT_LE(c.lower, ref_norm.value + ref_norm.half_ulp);
  EXPECT_GE(c.upper, ref_norm.value - ref_norm.half_ulp);
  EXPECT_NEAR(c.omega_peak, ref_freq.value, ref_freq.half_ulp);
}

// ---------------------------------------------------------------------------
// Failure paths

TEST(FrequencyResponse, PoleAtZeroThrowsAtDC) {
  Eigen::MatrixXd A(2, 2);
  A << 0.0, 1.0, 0.0, -3.0;  // poles 0 and -3
  const StateSpace sys = make(A, Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Ones(1, 2));
  const FrequencyResponseEvaluator ev(sys);
  try {
    ev.evaluate(0.0);
    FAIL() << "expected NumericalError";
  } catch (const NumericalError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("FrequencyResponseEvaluator::evaluate", 0), 0u) << msg;
    EXPECT_NE(msg.find("omega = 0"), std::string::npos) << msg;
  }
  EXPECT_NO_THROW(ev.evaluate(1e-3));
  EXPECT_THROW(frequency_response(sys, Eigen::VectorXd::Zero(1)), NumericalError);
  // The estimator reports the axis pole as an infinite norm at that frequency (AB13DD).
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 10));
  EXPECT_TRUE(std::isinf(est.value));
  EXPECT_EQ(est.omega_peak, 0.0);
}

TEST(FrequencyResponse, AxisPoleThrowsNamingFrequency) {
  Eigen::MatrixXd A(2, 2);
  A << 0.0, 1.0, -4.0, 0.0;  // undamped, poles +-2j
  const StateSpace sys = make(A, Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Ones(1, 2));
  const FrequencyResponseEvaluator ev(sys);
  try {
    ev.evaluate(2.0);
    FAIL() << "expected NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("omega = 2"), std::string::npos) << e.what();
  }
  try {
    ev.evaluate_s(cd(0.0, -2.0));
    FAIL() << "expected NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("s = 0 - 2j"), std::string::npos) << e.what();
  }
  const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 10));
  EXPECT_TRUE(std::isinf(est.value));
  EXPECT_NEAR(est.omega_peak, 2.0, 1e-14);
  // Shared axis pole: G - G is skipped there, not infinite.
  EXPECT_EQ(estimate_hinf_error(sys, sys, default_frequency_grid(sys, 10)).value, 0.0);
}

TEST(FrequencyResponse, MismatchedSizesThrow) {
  const StateSpace g = random_stable(5, 2, 3, 1u);
  const StateSpace wrong_m = random_stable(4, 1, 3, 2u);
  const StateSpace wrong_p = random_stable(4, 2, 2, 2u);
  const Eigen::VectorXd grid = default_frequency_grid(g, 10);
  EXPECT_THROW(estimate_hinf_error(g, wrong_m, grid), InvalidInput);
  try {
    estimate_hinf_error(g, wrong_p, grid);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind("estimate_hinf_error", 0), 0u) << e.what();
  }
}

TEST(FrequencyResponse, BadArgumentsThrow) {
  const StateSpace g = scalar(-1.0);
  EXPECT_THROW(default_frequency_grid(g, 1), InvalidInput);
  EXPECT_THROW(default_frequency_grid(g, -3), InvalidInput);
  try {
    default_frequency_grid(g, 0);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind("default_frequency_grid", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("points"), std::string::npos) << e.what();
  }
  EXPECT_THROW(estimate_hinf_norm(g, Eigen::VectorXd()), InvalidInput);
  Eigen::VectorXd bad(2);
  bad << 1.0, -1.0;
  EXPECT_THROW(estimate_hinf_norm(g, bad), InvalidInput);
  bad << 1.0, std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(estimate_hinf_norm(g, bad), InvalidInput);
  EXPECT_THROW(frequency_response(g, bad), InvalidInput);
  EXPECT_THROW(estimate_hinf_norm(g, Eigen::VectorXd::Ones(2), -1), InvalidInput);
  const FrequencyResponseEvaluator ev(g);
  EXPECT_THROW(ev.evaluate(std::numeric_limits<double>::infinity()), InvalidInput);
  StateSpace broken = g;
  broken.B = Eigen::MatrixXd::Ones(2, 1);
  EXPECT_THROW(FrequencyResponseEvaluator{broken}, InvalidInput);
}

}  // namespace
}  // namespace ase
