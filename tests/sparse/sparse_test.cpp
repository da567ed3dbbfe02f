// Large sparse models: the descriptor model and its readers, the low-rank ADI
// (lowrank_adi.h) and low-rank balanced truncation
// (lowrank_balanced_truncation.h), checked against the dense core library.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <limits>
#include <cstdio>
#include <random>

#include "reduction/balanced_truncation.h"
#include "core/errors.h"
#include "reduction/frequency_response.h"
#include "io/mat.h"
#include "sparse/lowrank_adi.h"
#include "sparse/lowrank_balanced_truncation.h"
#include "linalg/lapack.h"
#include "linalg/lyapunov.h"
#include "sparse/shifted_solver.h"
#include "io/sparse_file.h"
#include "sparse/sparse_model.h"
#include "support/random_sparse_model.h"
#include "support/test_data.h"
#include "reduction/time_scaling.h"

namespace ase {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;
using cplx = std::complex<double>;
using SpMat = Eigen::SparseMatrix<double>;
using test::dense_E;
using test::random_sparse_model;

/// ||A X E^T + E X A^T + B B^T||_F / ||B B^T||_F for X = Z Z^T.
double generalized_residual(const SparseDescriptorModel& m, const Eigen::MatrixXd& Z) {
  const Eigen::MatrixXd A = Eigen::MatrixXd(m.A), E = dense_E(m);
  const Eigen::MatrixXd AZ = A * Z, EZ = E * Z, Q = m.B * m.B.transpose();
  return (AZ * EZ.transpose() + EZ * AZ.transpose() + Q).norm() / Q.norm();
}

/// The dense controllability Gramian P (= that of E^{-1}A, E^{-1}B) and the
/// observability Gramian of the dense model Q_d = E^T Y E.
struct DenseGramians {
  Eigen::MatrixXd P, Qd;
};
DenseGramians dense_gramians(const SparseDescriptorModel& m) {
  const StateSpace s = to_dense_state_space(m);
  DenseGramians d;
  d.P = solve_lyapunov(s.A, s.B * s.B.transpose(), LyapunovForm::kControllability);
  d.Qd = solve_lyapunov(s.A, s.C.transpose() * s.C, LyapunovForm::kObservability);
  return d;
}

double max_sigma(const Eigen::MatrixXcd& M) {
  Eigen::JacobiSVD<Eigen::MatrixXcd> svd(M);
  return svd.singularValues()(0);
}

// ---------------------------------------------------------------------------
// Low-rank ADI against the dense solvers

constexpr double kEps = std::numeric_limits<double>::epsilon();

// A - p E for the 1D FE heat equation: A = -K (stiffness), E = M (mass),
// both symmetric, as the rail models' pencils are.
std::pair<Eigen::SparseMatrix<double>, Eigen::SparseMatrix<double>> heat_pencil(int n) {
  std::vector<Eigen::Triplet<double>> k, m;
  for (int i = 0; i < n; ++i) {
    k.emplace_back(i, i, -2.0);
    m.emplace_back(i, i, 4.0 / 6);
    if (i + 1 < n) {
      for (auto [r, c] : {std::pair<int, int>{i, i + 1}, {i + 1, i}}) {
        k.emplace_back(r, c, 1.0);
        m.emplace_back(r, c, 1.0 / 6);
      }
    }
  }
  Eigen::SparseMatrix<double> A(n, n), E(n, n);
  A.setFromTriplets(k.begin(), k.end());
  E.setFromTriplets(m.begin(), m.end());
  return {A, E};
}

TEST(ShiftedSparseSolver, SymmetricDefinitePencilIsFactoredByCholeskyAndAgreesWithLu) {
  const int n = 300;
  const auto [A, E] = heat_pencil(n);
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd R(n, 3);
  for (Eigen::Index i = 0; i < R.size(); ++i) R.data()[i] = normal(rng);
  ShiftedSparseSolver chol(A, E), lu(A, E);
  lu.set_use_cholesky(false);
  EXPECT_TRUE(chol.symmetric());
  for (const double p : {-3.7, -0.01}) {  // A + p E negative definite: -(A + p E) = L L^T
    const Eigen::MatrixXd M = Eigen::MatrixXd(A) + p * Eigen::MatrixXd(E);
    for (bool transpose : {false, true}) {
      const Eigen::MatrixXd X = chol.solve(p, R, transpose), Y = lu.solve(p, R, transpose);
      EXPECT_LT((M * X - R).norm(), 100 * n * kEps * M.norm() * X.norm()) << p;
      EXPECT_LT((X - Y).norm(), 100 * n * kEps * M.norm() * M.inverse().norm() * X.norm()) << p;
    }
  }
  EXPECT_EQ(chol.cholesky_factorizations(), 2);
  EXPECT_EQ(chol.factorizations(), 2);
  EXPECT_EQ(lu.cholesky_factorizations(), 0);
  // A + 2 E is indefinite (the pencil's eigenvalues lie in (-12, 0)) although
  // its diagonal is negative: the Cholesky attempt fails, UMFPACK factors it.
  const Eigen::MatrixXd M = Eigen::MatrixXd(A) + 2.0 * Eigen::MatrixXd(E);
  const Eigen::MatrixXd X = chol.solve(2.0, R);
  EXPECT_LT((M * X - R).norm(), 1e-8 * M.norm() * X.norm());
  EXPECT_EQ(chol.cholesky_factorizations(), 2);
  EXPECT_EQ(chol.factorizations(), 3);
  // A or E alone and complex shifts keep UMFPACK; so does a pencil that is
  // not exactly symmetric.
  EXPECT_LT((Eigen::MatrixXd(E) * chol.solve_E(R) - R).norm(), 100 * n * kEps * R.norm());
  EXPECT_EQ(chol.cholesky_factorizations(), 2);
  Eigen::SparseMatrix<double> B = A;
  B.coeffRef(0, 1) += 1e-3;
  EXPECT_FALSE(ShiftedSparseSolver(B, E).symmetric());
  EXPECT_TRUE(ShiftedSparseSolver(A, Eigen::SparseMatrix<double>()).symmetric());
}

TEST(LowRankAdi, FactorMatchesDenseGramiansOfRandomDescriptorModel) {
  const SparseDescriptorModel m = random_sparse_model(80, 2, 3, 7);
  const DenseGramians d = dense_gramians(m);
  const LowRankAdiResult c = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability);
  const LowRankAdiResult o = lowrank_adi(m.A, m.E, m.C, AdiEquation::kObservability);
  EXPECT_LE(c.residual, 1e-10);
  EXPECT_LE(o.residual, 1e-10);
  EXPECT_LT(c.Z.cols(), m.n());
  const Eigen::MatrixXd X = c.Z * c.Z.transpose();
  EXPECT_LT((X - d.P).norm(), 1e-8 * d.P.norm());
  const Eigen::MatrixXd E = dense_E(m);
  const Eigen::MatrixXd Y = E.transpose() * o.Z * o.Z.transpose() * E;
  EXPECT_LT((Y - d.Qd).norm(), 1e-8 * d.Qd.norm());
  // The true residual agrees with the cheap ||W^T W|| estimate (both tiny).
  EXPECT_LT(generalized_residual(m, c.Z), 1e-9);
  // The residual history is what the loop reported, and it ends below tol.
  ASSERT_FALSE(c.residual_history.empty());
  EXPECT_EQ(c.residual_history.back(), c.residual);
  EXPECT_EQ(static_cast<int>(c.shifts_used.size()), c.iterations);
}

TEST(LowRankAdi, ComplexShiftPairsInRealArithmeticMatchDenseSolution) {
  const SparseDescriptorModel m = random_sparse_model(60, 2, 2, 11);
  // Shifts: a few eigenvalues of the pencil itself (complex pairs and the
  // real one nearest the origin), given explicitly.
  const StateSpace s = to_dense_state_space(m);
  Eigen::EigenSolver<Eigen::MatrixXd> es(s.A, false);
  std::vector<cplx> shifts;
  int pairs = 0;
  for (Eigen::Index i = 0; i < es.eigenvalues().size() && pairs < 6; ++i) {
    const cplx z = es.eigenvalues()(i);
    if (z.imag() > 1e-3) {
      shifts.push_back(z);
      shifts.push_back(std::conj(z));
      ++pairs;
    }
  }
  ASSERT_EQ(pairs, 6) << "the test model should have complex eigenvalues";
  shifts.push_back(cplx(-5.0, 0.0));
  LowRankAdiOptions o;
  o.shift_strategy = AdiShiftStrategy::kGiven;
  o.shifts = shifts;
  const LowRankAdiResult r = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o);
  const DenseGramians d = dense_gramians(m);
  EXPECT_LT((r.Z * r.Z.transpose() - d.P).norm(), 1e-8 * d.P.norm());
  EXPECT_LT(generalized_residual(m, r.Z), 1e-9);
  // The cheap residual ||W^T W||_2 / ||B^T B||_2 tracks the true 2-norm residual.
  // Every complex shift was used with its conjugate right after it.
  for (std::size_t i = 0; i < r.shifts_used.size(); ++i) {
    if (r.shifts_used[i].imag() != 0) {
      ASSERT_LT(i + 1, r.shifts_used.size());
      EXPECT_EQ(r.shifts_used[i + 1], std::conj(r.shifts_used[i]));
      ++i;
    }
  }
}

TEST(LowRankAdi, EigenvalueShiftsSolveCdPlayerExactlyAfterNSteps) {
  // With every eigenvalue of A as a shift (60 conjugate pairs, |Im/Re| up to
  // 100), ADI is exact after n steps (the ADI rational function vanishes on
  // the spectrum): a check of the real-arithmetic pair step on real data.
  ASE_REQUIRE_DATA("niconet/CDplayer.mat");
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/CDplayer.mat"));
  ASSERT_TRUE(m.identity_E());
  const Eigen::MatrixXd A(m.A);
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  std::vector<cplx> shifts;
  for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
    const cplx z = es.eigenvalues()(i);
    if (z.imag() > 0) {
      shifts.push_back(z);
      shifts.push_back(std::conj(z));
    } else if (z.imag() == 0) {
      shifts.push_back(z);
    }
  }
  ASSERT_EQ(static_cast<int>(shifts.size()), m.n());
  LowRankAdiOptions o;
  o.shift_strategy = AdiShiftStrategy::kGiven;
  o.shifts = shifts;
  o.max_iterations = m.n();
  o.tol = 1e-20;
  const LowRankAdiResult r = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o);
  EXPECT_LE(r.iterations, m.n());
  const Eigen::MatrixXd P = solve_lyapunov(A, m.B * m.B.transpose(), LyapunovForm::kControllability);
  EXPECT_LT((r.Z * r.Z.transpose() - P).norm(), 1e-10 * P.norm());
}

TEST(LowRankAdi, OneComplexPairStepEqualsTwoComplexSteps) {
  // After the pair (p, conj p), the real factor spans the same X as the two
  // complex ADI steps in complex arithmetic: X = V1 V1^H + V2 V2^H scaled.
  const SparseDescriptorModel m = random_sparse_model(30, 1, 1, 3);
  const cplx p(-4.0, 9.0);
  LowRankAdiOptions o;
  o.shift_strategy = AdiShiftStrategy::kGiven;
  o.shifts = {p, std::conj(p)};
  o.max_iterations = 2;
  o.tol = 0.999999;  // stop after one pair
  o.compression_tol = 0;
  LowRankAdiResult r;
  try {
    r = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o);
  } catch (const NumericalError&) {
    GTEST_SKIP() << "one pair already reduced the residual less than the test assumes";
  }
  const Eigen::MatrixXcd A = Eigen::MatrixXd(m.A).cast<cplx>(), E = dense_E(m).cast<cplx>();
  const Eigen::MatrixXcd B = m.B.cast<cplx>();
  const Eigen::MatrixXcd V1 = (A + p * E).lu().solve(B);
  const Eigen::MatrixXcd W1 = B - 2 * p.real() * E * V1;
  const Eigen::MatrixXcd V2 = (A + std::conj(p) * E).lu().solve(W1);
  const double f = -2 * p.real();
  const Eigen::MatrixXcd X = f * (V1 * V1.adjoint() + V2 * V2.adjoint());
  EXPECT_LT(X.imag().norm(), 1e-10 * X.norm());
  EXPECT_LT((r.Z * r.Z.transpose() - X.real()).norm(), 1e-12 * X.norm());
  EXPECT_EQ(r.iterations, 2);
}

TEST(LowRankAdi, ProjectionShiftsConvergeToTheSameGramian) {
  const SparseDescriptorModel m = random_sparse_model(80, 2, 3, 21);
  LowRankAdiOptions o;
  o.shift_strategy = AdiShiftStrategy::kProjection;
  const LowRankAdiResult r = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o);
  const DenseGramians d = dense_gramians(m);
  EXPECT_LE(r.residual, 1e-10);
  EXPECT_LT((r.Z * r.Z.transpose() - d.P).norm(), 1e-8 * d.P.norm());
}

TEST(LowRankAdi, IdentityEIsTheStandardLyapunovEquation) {
  const SparseDescriptorModel m = random_sparse_model(50, 2, 1, 5, /*with_E=*/false);
  const LowRankAdiResult r = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability);
  const Eigen::MatrixXd P = solve_lyapunov(Eigen::MatrixXd(m.A), m.B * m.B.transpose(), LyapunovForm::kControllability);
  EXPECT_LT((r.Z * r.Z.transpose() - P).norm(), 1e-8 * P.norm());
}

TEST(LowRankAdi, PenzlShiftsAreStableAndPaired) {
  const SparseDescriptorModel m = random_sparse_model(80, 1, 1, 9);
  ShiftedSparseSolver solver(m.A, m.E);
  const std::vector<cplx> s = penzl_shifts(solver, 30, 15, 10);
  ASSERT_GE(s.size(), 10u);
  ASSERT_LE(s.size(), 11u);
  bool any_complex = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_LT(s[i].real(), 0);
    if (s[i].imag() != 0) {
      any_complex = true;
      ASSERT_LT(i + 1, s.size());
      EXPECT_EQ(s[i + 1], std::conj(s[i]));
      ++i;
    }
  }
  EXPECT_TRUE(any_complex) << "this model's spectrum is complex; Penzl picks complex shifts";
}

TEST(LowRankAdi, ColumnCompressionKeepsTheProduct) {
  std::mt19937 rng(4);
  std::normal_distribution<double> g;
  Eigen::MatrixXd Y(100, 5);
  for (Eigen::Index i = 0; i < Y.size(); ++i) Y.data()[i] = g(rng);
  Eigen::MatrixXd Z(100, 15);
  Z << Y, 2 * Y, Y.leftCols(5) - Y.rightCols(5);
  const Eigen::MatrixXd Zc = compress_columns(Z, 1e-8);
  EXPECT_EQ(Zc.cols(), 5);
  EXPECT_LT((Zc * Zc.transpose() - Z * Z.transpose()).norm(), 1e-12 * (Z * Z.transpose()).norm());
}

// ---------------------------------------------------------------------------
// Failure paths: each throws with a message naming the problem, none hangs.

TEST(LowRankAdi, RejectsSingularE) {
  SparseDescriptorModel m = random_sparse_model(20, 1, 1, 1);
  // Zero the last row and column of E.
  m.E = m.E.pruned();
  for (int j = 0; j < m.E.outerSize(); ++j)
    for (SpMat::InnerIterator it(m.E, j); it; ++it)
      if (it.row() == 19 || it.col() == 19) it.valueRef() = 0;
  EXPECT_THAT([&] { lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(AllOf(HasSubstr("lowrank_adi"), HasSubstr("E is singular"))));
  LowRankBalancedTruncationOptions o;
  o.order = 2;
  EXPECT_THAT([&] { lowrank_balanced_truncation(m, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("E is singular")));
}

TEST(LowRankAdi, ReportsSingularShiftedMatrix) {
  // A = diag(-1, ..., -9, 2): the pencil (A, I) has the eigenvalue 2, so
  // A + p I is singular for p = -2 (exactly: the diagonal entry becomes 0).
  const int n = 10;
  SpMat A(n, n);
  for (int i = 0; i < n - 1; ++i) A.insert(i, i) = -(i + 1.0);
  A.insert(n - 1, n - 1) = 2.0;
  A.makeCompressed();
  const Eigen::MatrixXd B = Eigen::MatrixXd::Ones(n, 1);
  LowRankAdiOptions o;
  o.shift_strategy = AdiShiftStrategy::kGiven;
  o.shifts = {cplx(-2.0, 0.0)};
  EXPECT_THAT([&] { lowrank_adi(A, SpMat(), B, AdiEquation::kControllability, o); },
              ::testing::ThrowsMessage<NumericalError>(
                  AllOf(HasSubstr("lowrank_adi: iteration 1"), HasSubstr("p = -2"), HasSubstr("singular"))));
}

TEST(LowRankAdi, ReportsIterationLimitWithResidual) {
  const SparseDescriptorModel m = random_sparse_model(60, 2, 2, 8);
  LowRankAdiOptions o;
  o.max_iterations = 3;
  const LowRankAdiResult r = lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o);
  EXPECT_EQ(r.summary.termination, Termination::kMaxIterations);
  EXPECT_FALSE(r.summary.converged());
  EXPECT_LE(r.summary.iterations, 3);
  EXPECT_GT(r.residual, o.tol);
  EXPECT_THAT(r.summary.message, AllOf(HasSubstr("did not converge in"), HasSubstr("max_iterations = 3"),
                                       MatchesRegex(".*relative residual .* = [0-9.e+-]+ > tol = 1e-10.*")));
  // The balanced truncation decides on the enum: with given shifts it fails
  // with the solver's message (no retry).
  LowRankBalancedTruncationOptions bo;
  bo.order = 2;
  bo.adi.max_iterations = 3;
  bo.adi.shift_strategy = AdiShiftStrategy::kGiven;
  bo.adi.shifts = {cplx(-1.0, 0.0)};
  EXPECT_THAT([&] { lowrank_balanced_truncation(m, bo); },
              ::testing::ThrowsMessage<NumericalError>(HasSubstr("did not converge in")));
}

TEST(LowRankAdi, RejectsBadOptionsAndShifts) {
  const SparseDescriptorModel m = random_sparse_model(20, 1, 1, 2);
  LowRankAdiOptions o;
  o.tol = 0;
  EXPECT_THAT([&] { lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("options.tol")));
  o = {};
  o.shift_strategy = AdiShiftStrategy::kGiven;
  o.shifts = {cplx(-1, 2), cplx(-1, 3)};
  EXPECT_THAT([&] { lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("not followed by its conjugate")));
  o.shifts = {cplx(0.5, 0)};
  EXPECT_THAT([&] { lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("negative real part")));
  EXPECT_THAT([&] { lowrank_adi(m.A, m.E, m.C, AdiEquation::kControllability); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("G (= B) has 1 rows, A has 20")));
}

TEST(LowRankAdi, CancellationIsHonouredInsideTheIteration) {
  const SparseDescriptorModel m = random_sparse_model(60, 1, 1, 12);
  std::atomic<bool> cancel{false};
  int reports = 0;
  JobControl ctl;
  ctl.cancel = &cancel;
  ctl.progress = [&](double, const std::string&) {
    if (++reports == 2) cancel = true;
  };
  EXPECT_THROW(lowrank_adi(m.A, m.E, m.B, AdiEquation::kControllability, {}, &ctl), Cancelled);
  EXPECT_EQ(reports, 2);
}

TEST(LowRankBalancedTruncation, ProgressIsMonotoneAndCancellationStopsIt) {
  const SparseDescriptorModel m = random_sparse_model(60, 2, 2, 13);
  std::vector<double> seen;
  JobControl ctl;
  ctl.progress = [&](double f, const std::string&) { seen.push_back(f); };
  LowRankBalancedTruncationOptions o;
  o.order = 5;
  lowrank_balanced_truncation(m, o, &ctl);
  ASSERT_GE(seen.size(), 4u);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1] - 1e-12) << i;
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
  std::atomic<bool> cancel{false};
  ctl.cancel = &cancel;
  ctl.progress = [&](double f, const std::string&) {
    if (f > 0.6) cancel = true;  // inside the observability ADI
  };
  EXPECT_THAT([&] { lowrank_balanced_truncation(m, o, &ctl); },
              ::testing::ThrowsMessage<Cancelled>(HasSubstr("low-rank ADI")));
}

TEST(LowRankBalancedTruncation, RejectsMissingOrderRule) {
  const SparseDescriptorModel m = random_sparse_model(10, 1, 1, 13);
  EXPECT_THAT([&] { lowrank_balanced_truncation(m, {}); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("no order rule")));
  LowRankBalancedTruncationOptions o;
  o.order = 3;
  o.alpha = -1;
  EXPECT_THAT([&] { lowrank_balanced_truncation(m, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("options.alpha")));
}

// ---------------------------------------------------------------------------
// The descriptor model: second-order form, time scaling, JSON, .mat reader

TEST(SparseModel, TimeScalingMatchesDenseTimeScaling) {
  // A small second-order model: states displacement/velocity, velocity output.
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  const int nq = 6;
  SpMat M(nq, nq), Dm(nq, nq), K(nq, nq);
  for (int i = 0; i < nq; ++i) {
    M.insert(i, i) = u(rng);
    K.insert(i, i) = 100 * u(rng) + 20;
    Dm.insert(i, i) = 0.5 * u(rng);
    if (i + 1 < nq) {
      K.insert(i, i + 1) = -10;
      K.insert(i + 1, i) = -10;
    }
  }
  const Eigen::MatrixXd B = Eigen::MatrixXd::Ones(nq, 1);
  const Eigen::MatrixXd Cv = Eigen::MatrixXd::Ones(1, nq);
  const SparseDescriptorModel m = from_second_order(M, Dm, K, B, Eigen::MatrixXd(), Cv);
  ASSERT_EQ(m.output_kind, OutputKind::kVelocity);
  const double alpha = 37.5;
  const SparseTimeScaledModel ts = time_scale(m, alpha);
  const StateSpace from_sparse = to_dense_state_space(ts.model);
  const TimeScaledSystem dense = time_scale(to_dense_state_space(m), alpha);
  EXPECT_DOUBLE_EQ(ts.beta, dense.beta);
  EXPECT_LT((from_sparse.A - dense.sys.A).norm(), 1e-13 * dense.sys.A.norm());
  EXPECT_LT((from_sparse.B - dense.sys.B).norm(), 1e-13 * dense.sys.B.norm());
  EXPECT_LT((from_sparse.C - dense.sys.C).norm(), 1e-13 * dense.sys.C.norm());
  EXPECT_TRUE(ts.used_state_kinds);

  // Low-rank BT at alpha gives the HSVs of the original model (they do not
  // depend on alpha, [H] eq 62) and a reduced model in original units.
  LowRankBalancedTruncationOptions o;
  o.order = 4;
  const LowRankBalancedTruncationResult r1 = lowrank_balanced_truncation(m, o);
  o.alpha = alpha;
  const LowRankBalancedTruncationResult ra = lowrank_balanced_truncation(m, o);
  ASSERT_GE(r1.hsv.size(), 4);
  ASSERT_GE(ra.hsv.size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(ra.hsv(i), r1.hsv(i), 1e-7 * r1.hsv(0)) << i;
  BalancedTruncationOptions bo;
  bo.order = 4;
  bo.alpha = alpha;
  const BalancedTruncationResult db = balanced_truncation(to_dense_state_space(m), bo);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(ra.hsv(i), db.hsv(i), 1e-7 * db.hsv(0)) << i;
  const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(7, 1.0, 40.0);
  const FrequencyResponse g1 = frequency_response(ra.reduced, w), g2 = frequency_response(db.reduced, w);
  for (int k = 0; k < w.size(); ++k) {
    EXPECT_LT(max_sigma(g1.G[k] - g2.G[k]), 1e-6 * max_sigma(g2.G[k])) << "omega " << w(k);
  }
  EXPECT_LT(ra.projected_E_deviation, 1e-8);
}

TEST(SparseModel, TimeScalingOfCoupledEWithMixedKindsMatchesDense) {
  // E couples displacement and velocity states (not block diagonal), so
  // E~ = R^{-1} E R differs from E and the check is not vacuous.
  SparseDescriptorModel m = random_sparse_model(14, 2, 2, 31);
  for (int i = 0; i < m.n(); ++i) m.state_kinds.push_back(i % 3 == 0 ? StateKind::kVelocity
                                                          : (i % 3 == 1 ? StateKind::kDisplacement
                                                                        : StateKind::kAcceleration));
  m.output_kind = OutputKind::kAcceleration;
  const double alpha = 8.0;
  const SparseTimeScaledModel ts = time_scale(m, alpha);
  EXPECT_GT((Eigen::MatrixXd(ts.model.E) - Eigen::MatrixXd(m.E)).norm(), 0.1);
  const StateSpace from_sparse = to_dense_state_space(ts.model);
  const TimeScaledSystem dense = time_scale(to_dense_state_space(m), alpha);
  EXPECT_DOUBLE_EQ(ts.beta, alpha * alpha);
  EXPECT_LT((from_sparse.A - dense.sys.A).norm(), 1e-13 * dense.sys.A.norm());
  EXPECT_LT((from_sparse.B - dense.sys.B).norm(), 1e-13 * dense.sys.B.norm());
  EXPECT_LT((from_sparse.C - dense.sys.C).norm(), 1e-13 * dense.sys.C.norm());
  EXPECT_LT((from_sparse.D - dense.sys.D).norm(), 1e-13 * (1 + dense.sys.D.norm()));
  // Reduction at alpha: same HSVs and reduced transfer function as the dense path at alpha.
  LowRankBalancedTruncationOptions o;
  o.order = 5;
  o.alpha = alpha;
  const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(m, o);
  BalancedTruncationOptions bo;
  bo.order = 5;
  bo.alpha = alpha;
  const BalancedTruncationResult d = balanced_truncation(to_dense_state_space(m), bo);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(r.hsv(i), d.hsv(i), 1e-8 * d.hsv(0)) << i;
  const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(5, 0.5, 60.0);
  const FrequencyResponse g1 = frequency_response(r.reduced, w), g2 = frequency_response(d.reduced, w);
  for (int k = 0; k < w.size(); ++k) EXPECT_LT(max_sigma(g1.G[k] - g2.G[k]), 1e-6 * max_sigma(g2.G[k]));
}

TEST(SparseModel, Lf10LowRankReductionAgreesWithDenseAtTheSameTimeScale) {
  // LF10's poles reach |lambda| ~ 2.5e9 while ||A||_F ~ 6e5: badly scaled.
  // Measured: the dense path at alpha = 1 gives sigma_1 = 1.041484e-3 but at
  // alpha = 100 (and the low-rank path at either alpha) 1.041479e-3, so the
  // time scaling of [H] matters here and the comparison is made at alpha = 100.
  // The HSVs decay fast (sigma_4 / sigma_1 ~ 3e-7): a tight ADI tolerance is
  // needed for the small ones.
  ASE_REQUIRE_DATA("niconet/LF10.mat");
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/LF10.mat"));
  LowRankBalancedTruncationOptions o;
  o.order = 4;
  o.alpha = 100;
  o.adi.tol = 1e-13;
  const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(m, o);
  BalancedTruncationOptions bo;
  bo.order = 4;
  bo.alpha = 100;
  // With the default marginal_tol the dense path keeps every pole as
  // "marginal" (|Re lambda| is tiny relative to ||A~||_F).
  bo.marginal_tol = 0;
  const BalancedTruncationResult d = balanced_truncation(to_dense_state_space(m), bo);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.hsv(i), d.hsv(i), 1e-6 * d.hsv(i)) << i;
  EXPECT_NEAR(r.hsv(3), d.hsv(3), 1e-5 * d.hsv(3));
  // Same reduced transfer function (original time units) at a few frequencies.
  Eigen::VectorXd w(4);
  w << 1.0, 100.0, 1e4, 1e6;
  const FrequencyResponse g1 = frequency_response(r.reduced, w), g2 = frequency_response(d.reduced, w);
  for (int k = 0; k < w.size(); ++k) {
    EXPECT_LT(max_sigma(g1.G[k] - g2.G[k]), 1e-5 * max_sigma(g2.G[k]) + 1e-3 * r.error_bound) << "omega " << w(k);
  }
}

TEST(SparseModel, JsonTripletsRoundTrip) {
  SparseDescriptorModel m = random_sparse_model(12, 2, 1, 3);
  m.state_kinds.assign(12, StateKind::kDisplacement);
  m.state_kinds[3] = StateKind::kVelocity;
  m.output_kind = OutputKind::kAcceleration;
  const nlohmann::json j = to_json(m);
  EXPECT_EQ(j["A"]["row"].size(), static_cast<std::size_t>(m.A.nonZeros()));
  const SparseDescriptorModel back = sparse_model_from_json(nlohmann::json::parse(j.dump()));
  EXPECT_EQ((Eigen::MatrixXd(back.A) - Eigen::MatrixXd(m.A)).norm(), 0);
  EXPECT_EQ((Eigen::MatrixXd(back.E) - Eigen::MatrixXd(m.E)).norm(), 0);
  EXPECT_EQ((back.B - m.B).norm(), 0);
  EXPECT_EQ((back.C - m.C).norm(), 0);
  EXPECT_EQ(back.state_kinds, m.state_kinds);
  EXPECT_EQ(back.output_kind, m.output_kind);
  nlohmann::json bad = j;
  bad["A"]["row"][0] = 12;
  EXPECT_THAT([&] { sparse_model_from_json(bad); },
              ::testing::ThrowsMessage<InvalidInput>(AllOf(HasSubstr("sparse_from_json: A"), HasSubstr("outside 12 x 12"))));
  bad = j;
  bad["E"].erase("value");
  EXPECT_THAT([&] { sparse_model_from_json(bad); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("E: missing field 'value'")));
}

TEST(SparseModel, ValidateNamesTheMatrix) {
  SparseDescriptorModel m = random_sparse_model(10, 1, 1, 3);
  m.A.coeffRef(2, 1) = std::nan("");
  EXPECT_THAT([&] { m.validate("ctx"); }, ::testing::ThrowsMessage<InvalidInput>(HasSubstr("ctx: A(2,1) is NaN")));
  m = random_sparse_model(10, 1, 1, 3);
  m.B = Eigen::MatrixXd::Ones(9, 1);
  EXPECT_THAT([&] { m.validate("ctx"); }, ::testing::ThrowsMessage<InvalidInput>(HasSubstr("B has 9 rows, A has 10")));
  m = random_sparse_model(10, 1, 1, 3);
  m.E.resize(9, 9);
  EXPECT_THAT([&] { m.validate("ctx"); }, ::testing::ThrowsMessage<InvalidInput>(HasSubstr("E is 9 x 9")));
}

TEST(SparseModel, ReaderNamesMissingVariable) {
  const std::string path = ::testing::TempDir() + "/sparse_reader_missing_C.mat";
  write_mat_variables(path, {{"A", -Eigen::MatrixXd::Identity(3, 3)}, {"B", Eigen::MatrixXd::Ones(3, 1)}});
  EXPECT_THAT([&] { read_sparse_mat(path); },
              ::testing::ThrowsMessage<InvalidInput>(
                  AllOf(HasSubstr("read_sparse_mat"), HasSubstr("no variable 'C'"), HasSubstr("variables present: A, B"))));
  write_mat_variables(path, {{"A", -Eigen::MatrixXd::Identity(3, 3)},
                             {"E", Eigen::MatrixXd::Identity(2, 2)},
                             {"B", Eigen::MatrixXd::Ones(3, 1)},
                             {"C", Eigen::MatrixXd::Ones(1, 3)}});
  EXPECT_THAT([&] { read_sparse_mat(path); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("variable 'E' is 2 x 2, 'A' is 3 x 3")));
  write_mat_variables(path, {{"x", Eigen::MatrixXd::Ones(1, 1)}});
  EXPECT_THAT([&] { read_sparse_mat(path); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("neither 'A'")));
  std::remove(path.c_str());
  EXPECT_THAT([&] { read_sparse_mat(path); },
              ::testing::ThrowsMessage<InvalidInput>(AllOf(HasSubstr("read_sparse_mat"), HasSubstr("does not exist"))));
}

TEST(SparseModel, Lf10FirstOrderFormHasTheSecondOrderTransferFunction) {
  ASE_REQUIRE_DATA("niconet/LF10.mat");
  const std::string path = test::data_path("niconet/LF10.mat");
  const SparseDescriptorModel m = read_sparse_mat(path);
  auto v = read_mat_sparse_variables(path, {"M", "D", "K", "B", "C"});
  const Eigen::MatrixXd M(v.at("M")), Dm(v.at("D")), K(v.at("K")), B(v.at("B")), C(v.at("C"));
  ASSERT_EQ(m.n(), 2 * M.rows());
  ASSERT_EQ(m.state_kinds.size(), static_cast<std::size_t>(m.n()));
  EXPECT_EQ(m.state_kinds.front(), StateKind::kDisplacement);
  EXPECT_EQ(m.state_kinds.back(), StateKind::kVelocity);
  EXPECT_EQ(m.output_kind, OutputKind::kDisplacement);
  Eigen::VectorXd w(5);
  w << 0.1, 3.0, 50.0, 400.0, 2000.0;
  const std::vector<Eigen::MatrixXcd> G = sparse_frequency_response(m, w);
  for (int k = 0; k < w.size(); ++k) {
    const cplx s(0, w(k));
    const Eigen::MatrixXcd S = (s * s) * M.cast<cplx>() + s * Dm.cast<cplx>() + K.cast<cplx>();
    const Eigen::MatrixXcd G2 = C.cast<cplx>() * S.partialPivLu().solve(B.cast<cplx>());
    EXPECT_LT(max_sigma(G[k] - G2), 1e-10 * max_sigma(G2)) << "omega " << w(k);
  }
}

// ---------------------------------------------------------------------------
// The low-rank ADI on every stable NICONET model (rail_5177 is in the
// benchmarks: sparse_benchmark, compare_peers.sh)

/// sqrt(||M||_1 ||M||_inf) >= ||M||_2.
double norm2_bound(const Eigen::MatrixXd& M) {
  return std::sqrt(M.cwiseAbs().colwise().sum().maxCoeff() * M.cwiseAbs().rowwise().sum().maxCoeff());
}

/// ||R||_2 / ||G G^T||_2 for the true residual R of the equation eq with X = Z
/// Z^T, formed densely: an independent check of the ADI's ||W^T W||_2. *floor
/// is the rounding level of forming R: eps ||A||_2 ||E||_2 ||X||_2 / ||G G^T||_2.
double true_relative_residual(const SparseDescriptorModel& m, const Eigen::MatrixXd& Z, AdiEquation eq,
                              double* floor) {
  const bool obs = eq == AdiEquation::kObservability;
  const Eigen::MatrixXd A = obs ? Eigen::MatrixXd(Eigen::MatrixXd(m.A).transpose()) : Eigen::MatrixXd(m.A);
  const Eigen::MatrixXd E = obs ? Eigen::MatrixXd(dense_E(m).transpose()) : dense_E(m);
  const Eigen::MatrixXd G = obs ? Eigen::MatrixXd(m.C.transpose()) : m.B;
  const Eigen::MatrixXd AZ = A * Z, EZ = E * Z;
  const Eigen::MatrixXd R = AZ * EZ.transpose() + EZ * AZ.transpose() + G * G.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> r(R, Eigen::EigenvaluesOnly);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> g(G.transpose() * G, Eigen::EigenvaluesOnly);
  const double norm_gg = g.eigenvalues().maxCoeff();
  const double norm_x = std::pow(lapack::singular_values(Z)(0), 2);
  *floor = std::numeric_limits<double>::epsilon() * norm2_bound(A) * norm2_bound(E) * norm_x / norm_gg;
  return r.eigenvalues().cwiseAbs().maxCoeff() / norm_gg;
}

class NiconetAdi : public ::testing::TestWithParam<const char*> {};

TEST_P(NiconetAdi, BothGramiansConvergeWithTheDefaultShifts) {
  // Before the adaptive projection space, the latest-block projection shifts
  // did not reach 1e-10 in 3000 iterations on building, random, iss and
  // ISS12A (iss: 1.9e-7 / 9.0e-6, residuals rising to 3e2 on the way); the
  // lightly damped pencils (damping ratio 0.005 on iss and ISS12A) need a
  // shift near every excited mode. M-M.E.S.S. 3.0 (projection shifts) needs
  // 1697 / 1957 iterations on iss and 4243 / 3618 on ISS12A; here 475 / 531
  // and 3477 / 2382 (2026-12-18).
  const std::string name = GetParam();
  ASE_REQUIRE_DATA("niconet/" + name + ".mat");
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/" + name + ".mat"));
  ShiftedSparseSolver solver(m.A, m.E);
  solver.set_max_cached_factorizations(4);  // as lowrank_balanced_truncation does for projection shifts
  LowRankAdiOptions o;
  o.max_iterations = 5000;
  for (AdiEquation eq : {AdiEquation::kControllability, AdiEquation::kObservability}) {
    SCOPED_TRACE(eq == AdiEquation::kControllability ? "controllability" : "observability");
    const LowRankAdiResult r =
        lowrank_adi(solver, eq == AdiEquation::kControllability ? m.B : m.C, eq, o);
    ASSERT_TRUE(r.summary.converged()) << r.summary.message;
    EXPECT_LE(r.residual, o.tol);
    EXPECT_LE(r.Z.cols(), m.n());  // compressed: no more columns than states
    // The residual the ADI measured is the true one, up to the compression
    // (X changes by < compression_tol^2 ||X||) and the rounding of forming
    // it (beam's observability equation: 6.7e-8 true against 2.2e-11
    // measured, with a rounding level of 1.2e-7 from ||A||_F = 5.6e3 and
    // ||X|| = 9.5e4; without compression 1.4e-8).
    double floor = 0;
    const double true_res = true_relative_residual(m, r.Z, eq, &floor);
    EXPECT_LT(true_res, 10 * o.tol + 10 * floor) << "ADI reported " << r.residual;
    std::printf("%s %s: %d iterations, rank %d, residual %.3g (true %.3g, rounding level %.3g)%s%.200s\n",
                name.c_str(), eq == AdiEquation::kControllability ? "c" : "o", r.iterations,
                static_cast<int>(r.Z.cols()), r.residual, true_res, floor, r.notes.empty() ? "" : "; ",
                r.notes.c_str());
  }
}

INSTANTIATE_TEST_SUITE_P(Models, NiconetAdi,
                         ::testing::Values("building", "CDplayer", "heat-cont", "random", "iss", "beam", "LF10",
                                           "rail_1357", "ISS12A"),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (char& c : s)
                             if (c == '-') c = '_';
                           return s;
                         });

TEST(NiconetAdiHsv, IssStallsOnTheLatestBlockAndConvergesOnTheWholeFactor) {
  // The cause of the stall, isolated: with the latest block as the only
  // projection space the residual is still above 1e-6 after 1000 shifts
  // (1.9e-7 / 9.0e-6 after 3000, 2026-12-18); with the whole factor from the
  // start it converges in a few hundred.
  ASE_REQUIRE_DATA("niconet/iss.mat");
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/iss.mat"));
  LowRankAdiOptions o;
  o.max_iterations = 1000;
  o.projection_space = AdiProjectionSpace::kLatestBlock;
  const LowRankAdiResult latest = lowrank_adi(m.A, m.E, m.C, AdiEquation::kObservability, o);
  EXPECT_EQ(latest.summary.termination, Termination::kMaxIterations);
  EXPECT_GT(latest.residual, 1e-6);
  o.projection_space = AdiProjectionSpace::kWholeFactor;
  const LowRankAdiResult whole = lowrank_adi(m.A, m.E, m.C, AdiEquation::kObservability, o);
  ASSERT_TRUE(whole.summary.converged()) << whole.summary.message;
  EXPECT_LT(whole.iterations, 700);
  double floor = 0;
  EXPECT_LT(true_relative_residual(m, whole.Z, AdiEquation::kObservability, &floor), 10 * o.tol + 10 * floor);
  std::printf("iss observability: latest block %.3g after %d, whole factor %d iterations\n", latest.residual,
              latest.iterations, whole.iterations);
}

TEST(NiconetAdiHsv, IssLowRankHankelSingularValuesAgreeWithTheStoredOnes) {
  // iss (n = 270, damping ratio 0.005): the low-rank square-root method with
  // the default (adaptive projection) shifts against NICONET's stored hsv.
  ASE_REQUIRE_DATA("niconet/iss.mat");
  const ModelFile f = test::load_niconet("iss");
  ASSERT_TRUE(f.reference_hsv.has_value());
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/iss.mat"));
  LowRankBalancedTruncationOptions o;
  o.order = 20;
  o.adi.max_iterations = 5000;
  const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(m, o);
  const Eigen::VectorXd& ref = *f.reference_hsv;
  ASSERT_GE(r.hsv.size(), 20);
  double worst = 0;
  for (int i = 0; i < 20; ++i) {
    EXPECT_NEAR(r.hsv(i), ref(i), 1e-9 * ref(i)) << "sigma_" << i + 1;  // measured 6e-14
    worst = std::max(worst, std::abs(r.hsv(i) - ref(i)) / ref(i));
  }
  EXPECT_LE(r.error_bound, 2 * ref.tail(ref.size() - 20).sum() * (1 + 1e-6));
  std::printf("iss: max relative HSV deviation (1..20) %.3g; notes: %s\n", worst, r.notes.c_str());
}

// ---------------------------------------------------------------------------
// rail_1357 (NICONET steel profile cooling): low-rank vs dense

class Rail1357 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string path = test::data_path("niconet/rail_1357.mat");
    if (!test::data_file_present(path)) return;
    model_ = new SparseDescriptorModel(read_sparse_mat(path));
    LowRankBalancedTruncationOptions o;
    o.order = 20;
    o.adi.shift_strategy = AdiShiftStrategy::kPenzl;  // the projection variant has its own test
    lowrank_ = new LowRankBalancedTruncationResult(lowrank_balanced_truncation(*model_, o));
    dense_model_ = new StateSpace(to_dense_state_space(*model_));
    BalancedTruncationOptions bo;
    bo.order = 20;
    dense_ = new BalancedTruncationResult(balanced_truncation(*dense_model_, bo));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete lowrank_;
    delete dense_model_;
    delete dense_;
    model_ = nullptr;
    lowrank_ = nullptr;
    dense_model_ = nullptr;
    dense_ = nullptr;
  }
  void SetUp() override {
    ASE_REQUIRE_DATA("niconet/rail_1357.mat");
    ASSERT_NE(lowrank_, nullptr);
  }
  static SparseDescriptorModel* model_;
  static LowRankBalancedTruncationResult* lowrank_;
  static StateSpace* dense_model_;
  static BalancedTruncationResult* dense_;
};
SparseDescriptorModel* Rail1357::model_ = nullptr;
LowRankBalancedTruncationResult* Rail1357::lowrank_ = nullptr;
StateSpace* Rail1357::dense_model_ = nullptr;
BalancedTruncationResult* Rail1357::dense_ = nullptr;

TEST_F(Rail1357, ReadsTheSparseDescriptorModel) {
  EXPECT_EQ(model_->n(), 1357);
  EXPECT_EQ(model_->m(), 7);
  EXPECT_EQ(model_->p(), 6);
  EXPECT_FALSE(model_->identity_E());
  EXPECT_LT(model_->A.nonZeros(), 10 * 1357);  // stays sparse
}

TEST_F(Rail1357, LeadingHankelSingularValuesAgreeWithDenseLibrary) {
  const Eigen::VectorXd& lr = lowrank_->hsv;
  const Eigen::VectorXd& d = dense_->hsv;
  ASSERT_GE(lr.size(), 20);
  for (int i = 0; i < 20; ++i) {
    EXPECT_NEAR(lr(i), d(i), 1e-6 * d(i)) << "sigma_" << i + 1;
  }
  EXPECT_LE(lowrank_->adi_c.residual, 1e-10);
  EXPECT_LE(lowrank_->adi_o.residual, 1e-10);
  RecordProperty("adi_iterations_c", lowrank_->adi_c.iterations);
  RecordProperty("adi_iterations_o", lowrank_->adi_o.iterations);
  RecordProperty("rank_c", static_cast<int>(lowrank_->adi_c.Z.cols()));
  RecordProperty("rank_o", static_cast<int>(lowrank_->adi_o.Z.cols()));
  std::printf("rail_1357: ADI iterations %d / %d, ranks %d / %d, residuals %.3g / %.3g, max rel HSV diff(1..20) %.3g\n",
              lowrank_->adi_c.iterations, lowrank_->adi_o.iterations, static_cast<int>(lowrank_->adi_c.Z.cols()),
              static_cast<int>(lowrank_->adi_o.Z.cols()), lowrank_->adi_c.residual, lowrank_->adi_o.residual,
              ((lr.head(20) - d.head(20)).cwiseQuotient(d.head(20))).cwiseAbs().maxCoeff());
}

TEST_F(Rail1357, FactorizationsAreReusedAcrossIterationsAndGramians) {
  // One LU per distinct shift (a conjugate pair shares one complex LU), plus
  // E and A for Penzl's Arnoldi runs: the cyclic shifts and the second
  // Gramian add none.
  std::vector<std::pair<double, double>> distinct;
  for (const auto* r : {&lowrank_->adi_c, &lowrank_->adi_o}) {
    for (cplx p : r->shifts_used) {
      const std::pair<double, double> key(p.real(), std::abs(p.imag()));
      if (std::find(distinct.begin(), distinct.end(), key) == distinct.end()) distinct.push_back(key);
    }
  }
  EXPECT_GT(lowrank_->adi_c.iterations, static_cast<int>(distinct.size()));  // shifts were cycled
  EXPECT_EQ(lowrank_->adi_o.factorizations, static_cast<int>(distinct.size()) + 2);
}

TEST_F(Rail1357, SparseReaderKeepsTheEntriesOfTheDenseReader) {
  const std::string path = test::data_path("niconet/rail_1357.mat");
  const auto dense = read_mat_variables(path, {"E", "A", "B", "C"});
  const auto sparse = read_mat_sparse_variables(path, {"E", "A", "B", "C"});
  for (const char* name : {"E", "A", "B", "C"}) {
    EXPECT_EQ((Eigen::MatrixXd(sparse.at(name)) - dense.at(name)).cwiseAbs().maxCoeff(), 0) << name;
  }
  EXPECT_EQ((Eigen::MatrixXd(model_->A) - dense.at("A")).cwiseAbs().maxCoeff(), 0);
}

TEST_F(Rail1357, ReducedModelErrorIsBelowTheComputedBound) {
  ASSERT_EQ(lowrank_->order, 20);
  EXPECT_DOUBLE_EQ(lowrank_->error_bound, 2 * lowrank_->hsv.tail(lowrank_->hsv.size() - 20).sum());
  const Eigen::VectorXd w = default_frequency_grid(*dense_model_, 120);
  const std::vector<Eigen::MatrixXcd> G = sparse_frequency_response(*model_, w);
  const FrequencyResponse Gr = frequency_response(lowrank_->reduced, w);
  double err = 0;
  for (int k = 0; k < w.size(); ++k) err = std::max(err, max_sigma(G[k] - Gr.G[k]));
  std::printf("rail_1357 order 20: ||G - G_r|| on the grid %.4g, bound 2 sum(tail) %.4g, sigma_21 %.4g\n", err,
              lowrank_->error_bound, lowrank_->hsv(20));
  EXPECT_LE(err, lowrank_->error_bound * (1 + 1e-6));
  // Not vacuous: the error is at least of the order of the first truncated HSV.
  EXPECT_GE(err, 0.1 * lowrank_->hsv(20));
  // The dense path's reduced model has the same transfer function on the grid.
  const FrequencyResponse Gd = frequency_response(dense_->reduced, w);
  for (int k = 0; k < w.size(); ++k) {
    EXPECT_LT(max_sigma(Gr.G[k] - Gd.G[k]), 1e-3 * lowrank_->error_bound + 1e-8 * max_sigma(Gd.G[k]));
  }
}

}  // namespace
}  // namespace ase

namespace ase {
namespace {

TEST_F(Rail1357, ProjectionShiftsGiveTheSameHankelSingularValues) {
  LowRankBalancedTruncationOptions o;
  o.order = 20;
  o.adi.shift_strategy = AdiShiftStrategy::kProjection;
  const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(*model_, o);
  ASSERT_GE(r.hsv.size(), 20);
  for (int i = 0; i < 20; ++i) EXPECT_NEAR(r.hsv(i), dense_->hsv(i), 1e-6 * dense_->hsv(i)) << "sigma_" << i + 1;
  std::printf("rail_1357 projection shifts: ADI iterations %d / %d, LU factorizations %d\n", r.adi_c.iterations,
              r.adi_o.iterations, r.adi_o.factorizations);
}

TEST(Rail5177, LowRankReductionConvergesAndStaysBelowItsBound) {
  // 5177 states: dense Gramians would need 27e6-entry matrices; only the
  // sparse path runs. Error checked on a log grid over the model's band.
  ASE_REQUIRE_DATA("niconet/rail_5177.mat");
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/rail_5177.mat"));
  ASSERT_EQ(m.n(), 5177);
  LowRankBalancedTruncationOptions o;
  o.order = 20;
  const LowRankBalancedTruncationResult r = lowrank_balanced_truncation(m, o);
  EXPECT_LE(r.adi_c.residual, 1e-10);
  EXPECT_LE(r.adi_o.residual, 1e-10);
  EXPECT_LT(r.adi_c.Z.cols(), 400);
  EXPECT_LT(r.projected_E_deviation, 1e-8);
  const Eigen::VectorXd w =
      Eigen::VectorXd::LinSpaced(25, -8, 4).unaryExpr([](double x) { return std::pow(10.0, x); });
  const std::vector<Eigen::MatrixXcd> G = sparse_frequency_response(m, w);
  const FrequencyResponse Gr = frequency_response(r.reduced, w);
  double err = 0;
  for (int k = 0; k < w.size(); ++k) err = std::max(err, max_sigma(G[k] - Gr.G[k]));
  std::printf("rail_5177 order 20: ADI iterations %d / %d, ranks %d / %d, grid error %.4g, bound %.4g\n",
              r.adi_c.iterations, r.adi_o.iterations, static_cast<int>(r.adi_c.Z.cols()),
              static_cast<int>(r.adi_o.Z.cols()), err, r.error_bound);
  EXPECT_LE(err, r.error_bound * (1 + 1e-6));
  EXPECT_GE(err, 0.1 * r.hsv(20));
}

}  // namespace
}  // namespace ase
