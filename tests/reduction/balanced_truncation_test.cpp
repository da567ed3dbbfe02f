#include "reduction/balanced_truncation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "core/blas_threads.h"
#include "core/errors.h"
#include "core/job_control.h"
#include "reduction/frequency_response.h"
#include "reduction/gramians.h"
#include "support/test_data.h"
#include "support/test_models.h"

namespace ase {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

constexpr BalanceMethod kAllMethods[] = {BalanceMethod::kEig, BalanceMethod::kSqrt,
                                         BalanceMethod::kBfSqrt, BalanceMethod::kSpa};

double hinf_error(const StateSpace& G, const StateSpace& Gr) {
  return estimate_hinf_error(G, Gr, default_frequency_grid(G, 300)).value;
}

TEST(BalancedTruncation, ErrorStaysBelowTwiceTheTailForEveryMethod) {
  const StateSpace s = test::random_stable_system(40, 2, 3, 2024);
  for (BalanceMethod m : kAllMethods) {
    for (int r : {4, 10, 20}) {
      BalancedTruncationOptions o;
      o.method = m;
      o.order = r;
      const BalancedTruncationResult res = balanced_truncation(s, o);
      ASSERT_EQ(res.order, r);
      EXPECT_DOUBLE_EQ(res.error_bound, 2 * res.hsv.tail(40 - r).sum());
      const double err = hinf_error(s, res.reduced);
      EXPECT_LE(err, res.error_bound * (1 + 1e-8)) << to_string(m) << " r=" << r;
      // and the bound is not vacuous: the error is at least the first truncated HSV.
      EXPECT_GE(err, res.hsv(r) * (1 - 1e-6)) << to_string(m) << " r=" << r;
    }
  }
}

// Issue 31: the same request gives the same reduced model whatever the BLAS
// thread count (the SVD's singular-vector signs followed it: 21 of 40 kept
// states flipped at n = 160 between 1 and 2 OpenBLAS threads) and whatever
// the signs of the full model's states, by the rule of canonicalize_signs:
// every row of B_r has its largest-magnitude entry positive.
TEST(BalancedTruncation, SameReducedModelForAnyBlasThreadCountAndStateSigns) {
  const int saved = lapack::blas_threads();
  // Orders whose smallest kept HSV is above 1e-6 sigma_1: a balanced state's
  // coordinates are determined to about eps sigma_1 / sigma_i only (at
  // n = 60, r = 40, sigma_40 = 1.2e-8 sigma_1, A differed by 1.9e-10).
  for (const auto& [n, order] : {std::pair<int, int>{60, 20}, {160, 40}}) {
    const StateSpace g = test::random_stable_system(n, 2, 3, 100 + n);
    BalancedTruncationOptions o;
    o.order = order;
    lapack::set_blas_threads(1);
    const BalancedTruncationResult one = balanced_truncation(g, o);
    lapack::set_blas_threads(2);
    const BalancedTruncationResult two = balanced_truncation(g, o);
    // The full model with some states' signs flipped: the same transfer
    // function, other Lyapunov factors and singular vectors.
    Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
    for (int i = 0; i < n; i += 3) d(i) = -1;
    StateSpace flipped = g;
    flipped.A = d.asDiagonal() * g.A * d.asDiagonal();
    flipped.B = d.asDiagonal() * g.B;
    flipped.C = g.C * d.asDiagonal();
    const BalancedTruncationResult other = balanced_truncation(flipped, o);
    for (const BalancedTruncationResult* r : {&two, &other}) {
      // 1e-10 relative (measured 2e-13 at n = 160).
      EXPECT_LT((r->reduced.A - one.reduced.A).norm(), 1e-10 * one.reduced.A.norm()) << n;
      EXPECT_LT((r->reduced.B - one.reduced.B).norm(), 1e-10 * one.reduced.B.norm()) << n;
      EXPECT_LT((r->reduced.C - one.reduced.C).norm(), 1e-10 * one.reduced.C.norm()) << n;
    }
    ASSERT_GT(one.hsv(order - 1), 1e-6 * one.hsv(0)) << n;
    for (int i = 0; i < one.reduced.n(); ++i) {
      Eigen::Index j;
      one.reduced.B.row(i).cwiseAbs().maxCoeff(&j);
      EXPECT_GT(one.reduced.B(i, j), 0.0) << "row " << i;
    }
  }
  lapack::set_blas_threads(saved);
}

TEST(BalancedTruncation, SqrtReducedModelIsBalancedWithLeadingHankelValues) {
  const StateSpace s = test::random_stable_system(30, 1, 2, 99);
  BalancedTruncationOptions o;
  o.order = 8;
  const BalancedTruncationResult r = balanced_truncation(s, o);
  const GramianResult g =
      compute_gramians(lapack::real_schur(r.reduced.A), r.reduced.A, r.reduced.B, r.reduced.C);
  const Eigen::MatrixXd S = r.hsv.head(8).asDiagonal();
  EXPECT_LT((g.W_c - S).norm(), 1e-8 * S.norm());
  EXPECT_LT((g.W_o - S).norm(), 1e-8 * S.norm());
}

TEST(BalancedTruncation, SpaKeepsTheDcGain) {
  const StateSpace s = test::random_stable_system(25, 2, 2, 5);
  BalancedTruncationOptions o;
  o.method = BalanceMethod::kSpa;
  o.order = 6;
  const BalancedTruncationResult r = balanced_truncation(s, o);
  const Eigen::MatrixXd G0 = s.D - s.C * s.A.partialPivLu().solve(s.B);
  const Eigen::MatrixXd Gr0 = r.reduced.D - r.reduced.C * r.reduced.A.partialPivLu().solve(r.reduced.B);
  EXPECT_LT((G0 - Gr0).norm(), 1e-9 * G0.norm());
}

TEST(BalancedTruncation, UnstablePartIsKeptExactly) {
  // A stable 20-state system plus two unstable modes (a flutter pair) and one
  // pole at the origin (marginal).
  StateSpace s = test::random_stable_system(20, 1, 2, 77);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(23, 23);
  A.topLeftCorner(20, 20) = s.A;
  A(20, 20) = 0.3;
  A(20, 21) = 5;
  A(21, 20) = -5;
  A(21, 21) = 0.3;
  A(22, 22) = 0.0;
  std::mt19937 rng(1);
  A.topRightCorner(20, 3) = 0.1 * test::gaussian(20, 3, rng);  // couple them
  const StateSpace u = make_state_space(A, test::gaussian(23, 1, rng), test::gaussian(2, 23, rng));
  BalancedTruncationOptions o;
  o.order = 9;
  const BalancedTruncationResult r = balanced_truncation(u, o);
  EXPECT_EQ(r.unstable_states, 3);
  EXPECT_EQ(r.stable_states, 20);
  EXPECT_EQ(r.stable_kept, 6);
  EXPECT_EQ(r.order, 9);
  // The three unstable/marginal eigenvalues appear unchanged in the reduced model.
  const Eigen::VectorXcd ev = r.reduced.A.eigenvalues();
  for (std::complex<double> target : {std::complex<double>(0.3, 5), std::complex<double>(0.3, -5),
                                      std::complex<double>(0, 0)}) {
    double best = 1e300;
    for (int i = 0; i < ev.size(); ++i) best = std::min(best, std::abs(ev(i) - target));
    EXPECT_LT(best, 1e-10 * A.norm()) << target;
  }
  // G - G_r equals the error of the stable part, bounded by 2 * tail.
  const double err = hinf_error(r.stable_part, r.reduced_stable_part);
  EXPECT_LE(err, r.error_bound * (1 + 1e-8));
  EXPECT_LT(r.diagnostics.sylvester_residual, 1e-12);
  // Transfer function check at a point away from the poles: G - G_r small.
  const FrequencyResponseEvaluator eg(u), er(r.reduced);
  const std::complex<double> s0(1.0, 2.0);
  EXPECT_LE((eg.evaluate_s(s0) - er.evaluate_s(s0)).norm(), 2 * r.error_bound);
}

// Lightly damped modes in badly scaled coordinates (a displacement and a
// velocity-like state 1e8 apart, as an FE wing's mass and stiffness rows):
// ||A||_F reaches 1e14 while the eigenvalues stay at |lambda| <= 1e3 and
// Re = -zeta w in [-2, -0.02]. Every one is stable whatever the scaling: the
// margin of the split is relative to the balanced norm (stable_split.h), not
// to ||A||_F, which put all 40 modes in the unstable part (and, in the
// generated 999-state FE wing, 423 of its stable modes). The unstable part's
// own test is UnstablePartIsKeptExactly.
TEST(BalancedTruncation, ABadlyScaledStableModelIsStable) {
  const int modes = 20, n = 2 * modes;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  const double zeta = 0.002, s = 1e8;
  for (int k = 0; k < modes; ++k) {
    const double w = 10 * std::pow(100.0, k / double(modes - 1));  // 10 .. 1000 rad/s
    // D [0 1; -w^2 -2 zeta w] D^-1 with D = diag(1, s).
    A(2 * k, 2 * k + 1) = 1 / s;
    A(2 * k + 1, 2 * k) = -w * w * s;
    A(2 * k + 1, 2 * k + 1) = -2 * zeta * w;
  }
  std::mt19937 rng(3);
  Eigen::MatrixXd B = test::gaussian(n, 1, rng), C = test::gaussian(1, n, rng);
  for (int k = 0; k < modes; ++k) {
    B(2 * k + 1, 0) *= s;
    C(0, 2 * k + 1) /= s;
  }
  const StateSpace sys = make_state_space(A, B, C);
  ASSERT_GT(A.norm(), 1e13);
  BalancedTruncationOptions o;
  o.order = 10;
  const BalancedTruncationResult r = balanced_truncation(sys, o);
  EXPECT_EQ(r.unstable_states, 0);
  EXPECT_EQ(r.stable_states, n);
  EXPECT_EQ(r.order, 10);
  EXPECT_LT(r.reduced.A.eigenvalues().real().maxCoeff(), 0);
  // Balanced truncation's bound holds on it, at points off the modes'
  // resonances. G is evaluated in the unscaled coordinates (the same
  // transfer function): the evaluator's singularity test is relative to
  // ||s I - A|| and refuses the scaled s I - A as singular (noticed, not
  // changed here).
  Eigen::MatrixXd A0 = A, B0 = B, C0 = C;
  for (int k = 0; k < modes; ++k) {
    A0(2 * k, 2 * k + 1) *= s;
    A0(2 * k + 1, 2 * k) /= s;
    B0(2 * k + 1, 0) /= s;
    C0(0, 2 * k + 1) *= s;
  }
  const FrequencyResponseEvaluator eg(make_state_space(A0, B0, C0)), er(r.reduced);
  for (const std::complex<double> s0 : {std::complex<double>(0.5, 3), std::complex<double>(0.5, 30),
                                        std::complex<double>(0.5, 300), std::complex<double>(0, 0)}) {
    EXPECT_LE((eg.evaluate_s(s0) - er.evaluate_s(s0)).norm(), r.error_bound * (1 + 1e-6)) << s0;
  }
}

TEST(BalancedTruncation, ErrorRealizationIsBalancedAndMatchesTheStablePart) {
  // balanced_stable, of order balanced_order, is the stable part balanced
  // (Gramians diag(sigma_1..sigma_q)) and truncated where the tail bound is
  // below 1e-6 sigma_{r+1}: its response is the stable part's within that
  // bound. A stable model at two alphas, and one with an unstable part.
  StateSpace unstable = test::random_stable_system(40, 2, 2, 31);
  unstable.A.row(0) *= 0.1;
  unstable.A(0, 0) = 3.0;  // one unstable real pole, coupled to the rest
  for (const auto& [model, alpha] : std::vector<std::pair<StateSpace, double>>{
           {test::random_stable_system(80, 2, 2, 29), 1.0},
           {test::random_stable_system(80, 2, 2, 29), 30.0},
           {unstable, 1.0}}) {
    BalancedTruncationOptions o;
    o.order = 5;
    o.alpha = alpha;
    const BalancedTruncationResult r = balanced_truncation(model, o);
    const int q = r.balanced_order;
    SCOPED_TRACE("alpha " + std::to_string(alpha) + ", unstable states " + std::to_string(r.unstable_states));
    if (model.n() == unstable.n()) {
      EXPECT_GT(r.unstable_states, 0);
    }
    ASSERT_EQ(r.balanced_stable.n(), q);
    EXPECT_LE(q, r.minimal_order);
    EXPECT_GT(q, r.stable_kept);
    EXPECT_LE(r.balanced_tail_bound, 1e-6 * r.hsv(r.stable_kept));
    const GramianResult g = compute_gramians(lapack::real_schur(r.balanced_stable.A), r.balanced_stable.A,
                                             r.balanced_stable.B, r.balanced_stable.C);
    const Eigen::MatrixXd S = r.hsv.head(q).asDiagonal();
    EXPECT_LT((g.W_c - S).norm(), 1e-8 * r.hsv(0));
    EXPECT_LT((g.W_o - S).norm(), 1e-8 * r.hsv(0));
    const Eigen::VectorXd w = default_frequency_grid(r.stable_part, 40);
    const FrequencyResponse gs = frequency_response(r.stable_part, w), gb = frequency_response(r.balanced_stable, w);
    for (Eigen::Index k = 0; k < w.size(); ++k) {
      EXPECT_LE((gs.G[k] - gb.G[k]).norm(), r.balanced_tail_bound + 1e-10 * r.hsv(0)) << "omega " << w(k);
    }
  }
}

TEST(BalancedTruncation, StablePartIsTheModelInSchurFormWithTheSameResponse) {
  // The reduce job evaluates a stable model's plot samples on stable_part,
  // whose A is the Schur form (upper Hessenberg: no O(n^3) reduction), so it
  // must be the same transfer function as the model, at any alpha.
  const StateSpace s = test::random_stable_system(60, 2, 3, 4242);
  Eigen::VectorXd w(5);
  w << 0.0, 0.01, 0.7, 3.0, 250.0;
  for (double alpha : {1.0, 40.0}) {
    BalancedTruncationOptions o;
    o.order = 6;
    o.alpha = alpha;
    const BalancedTruncationResult r = balanced_truncation(s, o);
    ASSERT_EQ(r.unstable_states, 0);
    ASSERT_EQ(r.stable_part.n(), s.n());
    for (Eigen::Index j = 0; j < s.n(); ++j)
      for (Eigen::Index i = j + 2; i < s.n(); ++i) ASSERT_EQ(r.stable_part.A(i, j), 0.0);
    const FrequencyResponse g = frequency_response(s, w), gs = frequency_response(r.stable_part, w);
    for (Eigen::Index k = 0; k < w.size(); ++k) {
      EXPECT_LT((g.G[k] - gs.G[k]).norm(), 1e-10 * g.G[k].norm()) << "alpha " << alpha << " omega " << w(k);
    }
  }
}

TEST(BalancedTruncation, TimesEveryStageOnceWithinTheWallTime) {
  const StateSpace s = test::random_stable_system(120, 2, 2, 31);
  BalancedTruncationOptions o;
  o.order = 10;
  StageTimings timings;
  JobControl ctl;
  ctl.timings = &timings;
  const auto start = std::chrono::steady_clock::now();
  balanced_truncation(s, o, &ctl);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<std::string> names;
  double sum = 0;
  for (const StageTimings::Entry& e : timings.entries()) {
    names.push_back(e.stage);
    EXPECT_EQ(e.count, 1) << e.stage;
    EXPECT_GE(e.seconds, 0.0) << e.stage;
    sum += e.seconds;
  }
  EXPECT_THAT(names, ::testing::ElementsAre("time scaling", "Schur form and stable split", "cond(A~) (SVD)",
                                            "controllability Gramian", "observability Gramian",
                                            "Hankel singular values (SVD)", "Lyapunov residuals ([H] eqs 76-77)",
                                            "Hankel singular vectors (leading)", "projection"));
  // The stages of one call do not overlap: their sum is at most the call's.
  EXPECT_LE(sum, wall);
  // Without a timings sink nothing is recorded and nothing fails.
  JobControl quiet;
  EXPECT_NO_THROW(balanced_truncation(s, o, &quiet));
  EXPECT_EQ(timings.entries().size(), names.size());
}

TEST(BalancedTruncation, OrderRules) {
  const StateSpace s = test::random_stable_system(20, 1, 1, 8);
  BalancedTruncationOptions o;
  o.hsv_tol = 1e-3;
  const BalancedTruncationResult a = balanced_truncation(s, o);
  EXPECT_EQ(a.order, (a.hsv.array() > 1e-3).count());
  BalancedTruncationOptions e;
  e.error_bound = 1e-2;
  const BalancedTruncationResult b = balanced_truncation(s, e);
  EXPECT_LE(b.error_bound, 1e-2);
  ASSERT_GT(b.order, 0);
  EXPECT_GT(2 * b.hsv.tail(20 - b.order + 1).sum(), 1e-2);  // one fewer would break it
}

TEST(BalancedTruncation, NonMinimalModelIsCutAtItsMinimalOrder) {
  // Duplicate the states of a 6-state system: the 12-state model has 6 zero HSVs.
  const StateSpace s = test::random_stable_system(6, 1, 1, 4);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(12, 12);
  A.topLeftCorner(6, 6) = s.A;
  A.bottomRightCorner(6, 6) = s.A;
  Eigen::MatrixXd B(12, 1), C(1, 12);
  B << s.B, s.B;
  C << 0.5 * s.C, 0.5 * s.C;
  BalancedTruncationOptions o;
  o.order = 10;
  const BalancedTruncationResult r = balanced_truncation(make_state_space(A, B, C), o);
  EXPECT_EQ(r.minimal_order, 6);
  EXPECT_EQ(r.order, 6);
  EXPECT_THAT(r.notes, HasSubstr("below n*eps*sigma_1"));
}

TEST(BalancedTruncation, RejectsBadOptionsNamingTheField) {
  const StateSpace s = test::random_stable_system(5, 1, 1, 1);
  BalancedTruncationOptions o;
  EXPECT_THAT([&] { balanced_truncation(s, o); },
              ThrowsMessage<InvalidInput>(HasSubstr("no order rule")));
  o.order = 2;
  o.alpha = -1;
  EXPECT_THAT([&] { balanced_truncation(s, o); },
              ThrowsMessage<InvalidInput>(HasSubstr("options.alpha")));
  StateSpace bad = s;
  bad.A(1, 1) = std::nan("");
  o.alpha = 1;
  EXPECT_THAT([&] { balanced_truncation(bad, o); },
              ThrowsMessage<InvalidInput>(HasSubstr("A(1,1) is NaN")));
}

TEST(BalancedTruncation, OrderBelowUnstableCountIsRejected) {
  Eigen::MatrixXd A(2, 2);
  A << 1, 0, 0, -1;
  BalancedTruncationOptions o;
  o.order = 0;
  EXPECT_THAT([&] { balanced_truncation(make_state_space(A, Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Ones(1, 2)), o); },
              ThrowsMessage<InvalidInput>(HasSubstr("below the number of unstable states (1)")));
}

// --- SLICOT reference examples ------------------------------------------------

struct SlicotCase {
  const char* name;
  BalanceMethod method;
};

class SlicotReduction : public ::testing::TestWithParam<SlicotCase> {};

TEST_P(SlicotReduction, OrderHankelValuesAndTransferFunctionMatchResFile) {
  const std::string name = GetParam().name;
  ASE_REQUIRE_DATA("slicot/" + name + ".dat");
  const auto ex = test::read_slicot_reduction_example(test::data_path("slicot/" + name + ".dat"));
  const auto ref = test::read_slicot_reduction_result(test::data_path("slicot/" + name + ".res"));
  BalancedTruncationOptions o;
  o.method = GetParam().method;
  if (ex.ordsel == 'A') o.hsv_tol = ex.tol1;
  else o.order = ex.nr;
  if (ex.alpha) o.stability_boundary = *ex.alpha;
  const BalancedTruncationResult r = balanced_truncation(ex.sys, o);
  EXPECT_EQ(r.order, ref.order);
  ASSERT_EQ(r.hsv.size(), ref.hsv.size());
  for (int i = 0; i < r.hsv.size(); ++i) EXPECT_NEAR(r.hsv(i), ref.hsv(i), 5e-5) << i;  // 4 decimals
  // Transfer functions agree (the realizations need not): the .res matrices
  // are printed to 4 decimals, so compare to a relative 1e-3.
  StateSpace g_ref = make_state_space(ref.Ar, ref.Br, ref.Cr, ref.Dr.value_or(Eigen::MatrixXd()));
  const FrequencyResponseEvaluator e(r.reduced), eref(g_ref);
  for (double w : {0.0, 0.3, 1.0, 2.0, 3.0, 10.0, 100.0}) {
    const Eigen::MatrixXcd G = e.evaluate(w), Gref = eref.evaluate(w);
    EXPECT_LT((G - Gref).norm(), 1e-3 * std::max(1.0, Gref.norm())) << name << " at w=" << w;
  }
}

INSTANTIATE_TEST_SUITE_P(Slicot, SlicotReduction,
                         ::testing::Values(SlicotCase{"AB09AD", BalanceMethod::kBfSqrt},
                                           SlicotCase{"AB09BD", BalanceMethod::kSpa},
                                           SlicotCase{"AB09MD", BalanceMethod::kBfSqrt},
                                           SlicotCase{"AB09ND", BalanceMethod::kSpa}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(BalancedTruncation, SlicotExampleGivesTheSameTransferFunctionWithEveryMethod) {
  ASE_REQUIRE_DATA("slicot/AB09AD.dat");
  const auto ex = test::read_slicot_reduction_example(test::data_path("slicot/AB09AD.dat"));
  BalancedTruncationOptions o;
  o.hsv_tol = ex.tol1;
  o.method = BalanceMethod::kSqrt;
  const BalancedTruncationResult base = balanced_truncation(ex.sys, o);
  const FrequencyResponseEvaluator eb(base.reduced);
  for (BalanceMethod m : {BalanceMethod::kEig, BalanceMethod::kBfSqrt}) {
    o.method = m;
    const BalancedTruncationResult r = balanced_truncation(ex.sys, o);
    const FrequencyResponseEvaluator e(r.reduced);
    for (double w : {0.0, 1.0, 5.0})
      EXPECT_LT((e.evaluate(w) - eb.evaluate(w)).norm(), 1e-9 * eb.evaluate(w).norm()) << to_string(m);
  }
}

}  // namespace
}  // namespace ase
