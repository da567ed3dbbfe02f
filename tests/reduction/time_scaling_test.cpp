#include "reduction/time_scaling.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "reduction/balanced_truncation.h"
#include "core/errors.h"
#include "reduction/frequency_response.h"
#include "reduction/gramians.h"
#include "support/test_models.h"

namespace ase {
namespace {

using test::eps;

TEST(TimeScaling, ReproducesPaperExampleRecastMatrices) {
  const TimeScaledSystem t = time_scale(test::hammerand3(), 1000.0);
  // [H] eq 81 and eq 82 (alpha = 1000 ms/s).
  Eigen::MatrixXd A81(3, 3);
  A81 << 0, 1, 0, -59.409, -13.2332, -1.1526, 0, 1, -6.82176;
  EXPECT_LT((t.sys.A - A81).norm(), 1e-12 * A81.norm());
  EXPECT_NEAR(t.sys.B(1, 0), -1493.9, 1e-9);
  EXPECT_EQ(t.sys.B(0, 0), 0.0);
  EXPECT_EQ(t.sys.B(2, 0), 0.0);
  // eq 83: C~ = C for displacement output (beta = 1).
  EXPECT_EQ(t.sys.C, test::hammerand3().C);
  EXPECT_TRUE(t.used_state_kinds);
  EXPECT_EQ(t.beta, 1.0);
  EXPECT_EQ(t.r, Eigen::Vector3d(1, 1000, 1));
}

// A two-mode, two-lag ASE model written in the explicit form of [H] eqs 20-21,
// recast with the explicit forms of eqs 42-45, against the compact forms.
struct AseParts {
  Eigen::MatrixXd MinvK, MinvC, MinvCA, MinvB, BA, AA, Phi;
  double q = 3.0;
};

AseParts make_parts() {
  std::mt19937 rng(42);
  AseParts p;
  p.MinvK = Eigen::MatrixXd(2, 2);
  p.MinvK << 4e6, 1e5, 2e5, 9e6;
  p.MinvC = Eigen::MatrixXd(2, 2);
  p.MinvC << 300, 10, 20, 500;
  p.MinvCA = test::gaussian(2, 2, rng) * 1e4;  // M^-1 C_A (2 modes x 2 lags)
  p.MinvB = test::gaussian(2, 1, rng) * 1e6;   // M^-1 r^T k
  p.BA = Eigen::MatrixXd::Ones(2, 2);          // B_A^1 (2 lags x 2 modes)
  p.AA = Eigen::MatrixXd::Zero(2, 2);
  p.AA.diagonal() << -800, -2500;              // (2V/c) diag(-beta^l), eq 11
  p.Phi = test::gaussian(3, 2, rng);           // 3 sensor points
  return p;
}

StateSpace explicit_model(const AseParts& p, OutputKind out) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(6, 6), B = Eigen::MatrixXd::Zero(6, 1);
  A.block(0, 2, 2, 2).setIdentity();
  A.block(2, 0, 2, 2) = -p.MinvK;
  A.block(2, 2, 2, 2) = -p.MinvC;
  A.block(2, 4, 2, 2) = p.q * p.MinvCA;
  A.block(4, 2, 2, 2) = p.BA;
  A.block(4, 4, 2, 2) = p.AA;
  B.block(2, 0, 2, 1) = p.MinvB;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(3, 6), D = Eigen::MatrixXd::Zero(3, 1);
  if (out == OutputKind::kDisplacement) C.leftCols(2) = p.Phi;          // eq 27
  if (out == OutputKind::kVelocity) C.middleCols(2, 2) = p.Phi;         // eq 28
  if (out == OutputKind::kAcceleration) {                               // eq 21
    C = p.Phi * A.middleRows(2, 2);
    D = p.Phi * p.MinvB;
  }
  using K = StateKind;
  return make_state_space(A, B, C, D,
                          {K::kDisplacement, K::kDisplacement, K::kVelocity, K::kVelocity, K::kLag, K::kLag},
                          out);
}

TEST(TimeScaling, CompactFormsAgreeWithExplicitEquations42To45) {
  const AseParts p = make_parts();
  const double a = 250.0;
  for (OutputKind out : {OutputKind::kDisplacement, OutputKind::kVelocity, OutputKind::kAcceleration}) {
    const TimeScaledSystem t = time_scale(explicit_model(p, out), a);
    // eq 42.
    Eigen::MatrixXd A42 = Eigen::MatrixXd::Zero(6, 6), B42 = Eigen::MatrixXd::Zero(6, 1);
    A42.block(0, 2, 2, 2).setIdentity();
    A42.block(2, 0, 2, 2) = -p.MinvK / (a * a);
    A42.block(2, 2, 2, 2) = -p.MinvC / a;
    A42.block(2, 4, 2, 2) = p.q * p.MinvCA / (a * a);
    A42.block(4, 2, 2, 2) = p.BA;
    A42.block(4, 4, 2, 2) = p.AA / a;
    B42.block(2, 0, 2, 1) = p.MinvB / (a * a);
    EXPECT_LT((t.sys.A - A42).norm(), 1e-14 * A42.norm());
    EXPECT_LT((t.sys.B - B42).norm(), 1e-14 * B42.norm());
    Eigen::MatrixXd C_ex = Eigen::MatrixXd::Zero(3, 6), D_ex = Eigen::MatrixXd::Zero(3, 1);
    if (out == OutputKind::kDisplacement) C_ex.leftCols(2) = p.Phi;   // eq 44
    if (out == OutputKind::kVelocity) C_ex.middleCols(2, 2) = p.Phi;  // eq 45
    if (out == OutputKind::kAcceleration) {                           // eq 43
      C_ex.leftCols(2) = -p.Phi * p.MinvK / (a * a);
      C_ex.middleCols(2, 2) = -p.Phi * p.MinvC / a;
      C_ex.rightCols(2) = p.q * p.Phi * p.MinvCA / (a * a);
      D_ex = p.Phi * p.MinvB / (a * a);
    }
    EXPECT_LT((t.sys.C - C_ex).norm(), 1e-14 * C_ex.norm()) << to_string(out);
    EXPECT_LT((t.sys.D - D_ex).norm(), 1e-14 * std::max(1.0, D_ex.norm())) << to_string(out);
    EXPECT_EQ(t.beta, out == OutputKind::kDisplacement ? 1.0 : out == OutputKind::kVelocity ? a : a * a);
  }
}

TEST(TimeScaling, GramiansObeyEquations57And58) {
  const AseParts p = make_parts();
  for (OutputKind out : {OutputKind::kDisplacement, OutputKind::kAcceleration}) {
    const StateSpace s = explicit_model(p, out);
    const double a = 1000.0;
    const TimeScaledSystem t = time_scale(s, a);
    const GramianResult g = compute_gramians(lapack::real_schur(s.A), s.A, s.B, s.C);
    const GramianResult gt = compute_gramians(lapack::real_schur(t.sys.A), t.sys.A, t.sys.B, t.sys.C);
    const Eigen::MatrixXd Ri = t.r.cwiseInverse().asDiagonal(), R = t.r.asDiagonal();
    const Eigen::MatrixXd Wc57 = Ri * g.W_c * Ri / a;                  // eq 57
    const Eigen::MatrixXd Wo58 = (a / (t.beta * t.beta)) * R * g.W_o * R;  // eq 58
    EXPECT_LT((gt.W_c - Wc57).norm(), 1e-8 * Wc57.norm());
    EXPECT_LT((gt.W_o - Wo58).norm(), 1e-8 * Wo58.norm());
    // eq 62: sigma~ = sigma / beta.
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(gt.hsv(i) * t.beta / g.hsv(i), 1.0, 1e-8) << i;
  }
}

TEST(TimeScaling, BalancingTransformationMapsBackByR_Equation63) {
  // T = R T~: balancing the recast model and transforming the ORIGINAL model
  // with R T~ gives a realization with W_c = alpha sigma~ and W_o =
  // (beta^2/alpha) sigma~ (diagonal, the paper's eqs 59-64); our c scaling
  // makes both equal to sigma. Check on the eig method's full projection.
  const StateSpace s = explicit_model(make_parts(), OutputKind::kDisplacement);
  BalancedTruncationOptions o;
  o.method = BalanceMethod::kEig;
  o.alpha = 300;
  o.order = 6;
  const BalancedTruncationResult r = balanced_truncation(s, o);
  const GramianResult g =
      compute_gramians(lapack::real_schur(r.reduced.A), r.reduced.A, r.reduced.B, r.reduced.C);
  const Eigen::MatrixXd S = r.hsv.asDiagonal();
  EXPECT_LT((g.W_c - S).norm(), 1e-6 * S.norm());
  EXPECT_LT((g.W_o - S).norm(), 1e-6 * S.norm());
  // W^T V = I and the projection reproduces A (full order, eq 65).
  EXPECT_LT((r.W.transpose() * r.V - Eigen::MatrixXd::Identity(6, 6)).norm(), 1e-8);
}

TEST(TimeScaling, ReducedModelDoesNotDependOnAlpha) {
  const StateSpace s = explicit_model(make_parts(), OutputKind::kAcceleration);
  BalancedTruncationOptions o;
  o.order = 4;
  o.alpha = 1;
  const BalancedTruncationResult r1 = balanced_truncation(s, o);
  o.alpha = 1000;
  const BalancedTruncationResult r2 = balanced_truncation(s, o);
  for (int i = 0; i < r1.hsv.size(); ++i) EXPECT_NEAR(r2.hsv(i) / r1.hsv(i), 1.0, 1e-7) << i;
  const FrequencyResponseEvaluator e1(r1.reduced), e2(r2.reduced);
  for (double w : {1.0, 100.0, 1000.0, 3000.0}) {
    EXPECT_LT((e1.evaluate(w) - e2.evaluate(w)).norm(), 1e-7 * e1.evaluate(w).norm()) << w;
  }
}

TEST(TimeScaling, WithoutStateKindsFallsBackToPlainScaling) {
  StateSpace s = test::random_stable_system(5, 1, 1, 3);
  const TimeScaledSystem t = time_scale(s, 10.0);
  EXPECT_FALSE(t.used_state_kinds);
  EXPECT_THAT(t.note, ::testing::HasSubstr("no state kinds"));
  EXPECT_LT((t.sys.A - s.A / 10.0).norm(), eps() * s.A.norm());
  EXPECT_LT((t.sys.B - s.B / 10.0).norm(), eps() * s.B.norm());
  EXPECT_EQ(t.sys.C, s.C);
}

TEST(TimeScaling, RejectsNonPositiveAlpha) {
  for (double a : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_THAT([&] { time_scale(test::hammerand3(), a); },
                ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("alpha must be a positive")));
  }
}

TEST(TimeScaling, DerivedOutputKindsMatchExplicitOutputEquations) {
  const AseParts p = make_parts();
  const StateSpace disp = explicit_model(p, OutputKind::kDisplacement);
  const StateSpace vel = with_output_kind(disp, OutputKind::kVelocity);
  const StateSpace acc = with_output_kind(disp, OutputKind::kAcceleration);
  const StateSpace vel_ex = explicit_model(p, OutputKind::kVelocity);
  const StateSpace acc_ex = explicit_model(p, OutputKind::kAcceleration);
  EXPECT_LT((vel.C - vel_ex.C).norm(), 1e-12 * vel_ex.C.norm());
  EXPECT_LT(vel.D.norm(), 1e-12);
  EXPECT_LT((acc.C - acc_ex.C).norm(), 1e-12 * acc_ex.C.norm());
  EXPECT_LT((acc.D - acc_ex.D).norm(), 1e-12 * acc_ex.D.norm());
  EXPECT_THAT([&] { with_output_kind(acc_ex, OutputKind::kDisplacement); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("cannot integrate")));
  EXPECT_THAT([&] { with_output_kind(vel_ex, OutputKind::kAcceleration); }, ::testing::Not(::testing::Throws<InvalidInput>()));
  StateSpace with_d = disp;
  with_d.D.setOnes();
  EXPECT_THAT([&] { with_output_kind(with_d, OutputKind::kVelocity); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("derivative of the input")));
}

}  // namespace
}  // namespace ase
