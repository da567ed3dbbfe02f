// A family of reduced models in one basis (reduction/parametric.h) and the
// envelope study built on it (jobs/study_job.h): the Petrov-Galerkin pair,
// the interpolants' exactness where they must be exact, and the Goland wing
// study of 15 speeds ([H] form, 20 states -> 10).

#include "reduction/parametric.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "aeroelastic/wing_generator.h"
#include "core/errors.h"
#include "jobs/study_job.h"
#include "reduction/balanced_truncation.h"
#include "reduction/frequency_response.h"
#include "support/test_models.h"

namespace ase {
namespace {

using ::testing::HasSubstr;

double hinf_rel(const StateSpace& G, const StateSpace& Gr) {
  const Eigen::VectorXd grid = default_frequency_grid(G, 200);
  return estimate_hinf_error(G, Gr, grid).value / estimate_hinf_norm(G, grid).value;
}

TEST(GlobalBasis, IsAPetrovGalerkinPairAndOnOnePointSpansItsBalancedTruncation) {
  const StateSpace sys = test::random_stable_system(30, 2, 2, 7);
  BalancedTruncationOptions o;
  o.order = 8;
  const BalancedTruncationResult bt = balanced_truncation(sys, o);
  const GlobalBasis g = global_basis({bt.V}, {bt.W}, 8);
  EXPECT_LT((g.W.transpose() * g.V - Eigen::MatrixXd::Identity(8, 8)).norm(), 1e-10);
  // Same spans as the point's own V and W: the same transfer function.
  EXPECT_LT(hinf_rel(bt.reduced, project(sys, g.V, g.W)), 1e-8);
  EXPECT_THAT([&] { global_basis({bt.V}, {bt.W.topRows(29)}, 8); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("Lo[0] has 29 rows, expected 30")));
  EXPECT_THROW(global_basis({bt.V}, {bt.W}, 31), InvalidInput);
}

// Many points of a small model (more factor columns than states): the
// factors are compressed to n x n ones of the same Gramians first. The
// Hankel singular values and the oblique projector V W^T (unique when
// sigma_r > sigma_r+1) equal those of the uncompressed square-root method,
// computed here from its definition.
TEST(GlobalBasis, ManyMoreColumnsThanStatesGiveTheSamePairAsTheUncompressedFactors) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  const int n = 9, r = 4;
  std::vector<Eigen::MatrixXd> Lc, Lo;
  for (int i = 0; i < 12; ++i) {  // 12 points x 5 columns = 60 > 9
    Lc.push_back(Eigen::MatrixXd::NullaryExpr(n, 5, [&] { return normal(rng); }));
    Lo.push_back(Eigen::MatrixXd::NullaryExpr(n, 5, [&] { return normal(rng); }));
  }
  const GlobalBasis g = global_basis(Lc, Lo, r);
  Eigen::MatrixXd Xc(n, 60), Xo(n, 60);
  for (int i = 0; i < 12; ++i) {
    Xc.middleCols(5 * i, 5) = Lc[i];
    Xo.middleCols(5 * i, 5) = Lo[i];
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Xo.transpose() * Xc, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd S = svd.singularValues();
  ASSERT_GT(S(r - 1), 1.01 * S(r));
  for (int i = 0; i < n; ++i) EXPECT_NEAR(g.sigma(i) * 12, S(i), 1e-10 * S(0)) << i;
  const Eigen::VectorXd s = S.head(r).array().rsqrt();
  const Eigen::MatrixXd V = Xc * svd.matrixV().leftCols(r) * s.asDiagonal();
  const Eigen::MatrixXd W = Xo * svd.matrixU().leftCols(r) * s.asDiagonal();
  EXPECT_LT((g.W.transpose() * g.V - Eigen::MatrixXd::Identity(r, r)).norm(), 1e-10);
  EXPECT_LT((g.V * g.W.transpose() - V * W.transpose()).norm(), 1e-9 * (V * W.transpose()).norm());
}

TEST(Interpolate, LinearFamiliesAreReproducedExactlyByBothAndCubicBeatsLinearOnAQuadraticOne) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  const auto random = [&](int r, int c) { return Eigen::MatrixXd(Eigen::MatrixXd::NullaryExpr(r, c, [&] { return g(rng); })); };
  const Eigen::MatrixXd A0 = random(4, 4), A1 = random(4, 4), A2 = random(4, 4), B = random(4, 1), C = random(1, 4);
  const std::vector<double> grid = {1.0, 1.5, 2.5, 3.0, 4.0, 5.5};
  auto model = [&](double p, bool quadratic) {
    StateSpace s;
    s.A = A0 + p * A1;
    if (quadratic) s.A += p * p * A2;
    s.B = B;
    s.C = C;
    s.D = Eigen::MatrixXd::Zero(1, 1);
    return s;
  };
  for (bool quadratic : {false, true}) {
    std::vector<StateSpace> fam;
    for (double p : grid) fam.push_back(model(p, quadratic));
    const double p = 3.4;
    const double lin = (interpolate(grid, fam, p, Interpolation::kLinear).A - model(p, quadratic).A).norm();
    const double cub = (interpolate(grid, fam, p, Interpolation::kCubic).A - model(p, quadratic).A).norm();
    const double scale = model(p, quadratic).A.norm();
    if (!quadratic) {
      EXPECT_LT(lin, 1e-13 * scale);
      EXPECT_LT(cub, 1e-13 * scale);
    } else {
      EXPECT_LT(cub, 0.2 * lin) << "the spline follows the curvature";
    }
    // At a grid point both return the model itself.
    EXPECT_LT((interpolate(grid, fam, 2.5, Interpolation::kCubic).A - fam[2].A).norm(), 1e-13 * scale);
  }
  std::vector<StateSpace> two(2, model(1, false));
  EXPECT_THAT([&] { interpolate({1, 2}, two, 1.5, Interpolation::kCubic); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("at least 3")));
  std::vector<StateSpace> six(6, model(1, false));
  EXPECT_THAT([&] { interpolate(grid, six, 6.0, Interpolation::kLinear); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("outside the grid")));
}

// The Goland wing ([H] form, 20 states) at 15 speeds from 60 to 200 m/s,
// reduced to 12 states in one basis. What is measured (and printed): at each
// midpoint the relative ||G - G_interp||_inf of the cubic and linear
// interpolants against the full model assembled there, and the family's
// flutter speed against the full model's. At order 10 one basis for the
// whole envelope is not enough (0.044-0.28 below 125 m/s; the other method
// measured, aligned local models, 0.010-0.57: reduction/parametric.h).
TEST(Study, GolandWingFifteenSpeedsInOneBasisInterpolateAndKeepTheFlutterSpeed) {
  AseModel wing = generate_wing(wing_preset("goland")).model;
  StudyJob job;
  job.values = parse_grid("60:200:15");
  job.reduce.order = 12;
  const nlohmann::json doc = run_study_job(wing, job, nullptr);
  ASSERT_EQ(doc["points"].size(), 15u);
  ASSERT_EQ(doc["family"]["A"].size(), 15u);
  EXPECT_EQ(doc["family"]["A"][0].size(), 12u);
  ASSERT_TRUE(doc["flutter"].contains("full"));
  const double vf = doc["flutter"]["full"]["value"];
  ASSERT_TRUE(doc["flutter"].contains("family")) << doc["flutter"].dump();
  std::printf("full model flutter %.3f m/s, family %.3f m/s (relative %.2e); cond(V) = %.3g\n", vf,
              doc["flutter"]["family"]["value"].get<double>(), doc["flutter"]["relative_error"].get<double>(),
              doc["basis"]["cond_V"].get<double>());
  for (const auto& m : doc["midpoints"]) {
    std::printf("  V = %6.1f  projection %.2e  linear %.2e  cubic %.2e  mode f %.3f/%.3f zeta %.4f/%.4f\n",
                m["value"].get<double>(), m["projection_error"].get<double>(), m["linear_error"].get<double>(),
                m["cubic_error"].get<double>(), m["full_mode"]["frequency"].get<double>(),
                m["cubic_mode"]["frequency"].get<double>(), m["full_mode"]["damping"].get<double>(),
                m["cubic_mode"]["damping"].get<double>());
  }
  for (const auto& p : doc["points"]) {
    std::printf("  point V = %6.1f  family error %.2e  local BT error %.2e (bound %.2e)\n", p["value"].get<double>(),
                p["error"].get<double>(), p["local_error"].get<double>(), p["local_bound"].get<double>());
  }
  // The reference: the Goland wing's flutter speed, 136.8 m/s, from
  // this project's [H]-form model (docs/numerics.md, analyze); within 0.5 %.
  EXPECT_NEAR(vf, 136.8, 0.5);
  EXPECT_LT(doc["flutter"]["relative_error"].get<double>(), 0.005);
  for (const auto& m : doc["midpoints"]) {
    // Below 0.9 V_f within 2 % (measured: at most 2.9e-3); everywhere
    // within 2 % too (measured: at most 7.1e-4 above 125 m/s).
    EXPECT_LT(m["cubic_error"].get<double>(), 0.02) << m.dump();
    // The projection error dominates: the cubic interpolant adds little.
    EXPECT_LT(m["cubic_error"].get<double>(), 1.5 * m["projection_error"].get<double>() + 1e-6) << m.dump();
  }
  for (const auto& p : doc["points"]) {
    // Each point's own truncation within its a-priori bound, relative to
    // ||G||inf there (the measured error is a lower bound of the true one).
    // Here the bound is attained to 8 digits, and G - G_r evaluated in
    // floating point carries about 1e4 eps of ||G||: 1e-12 of slack.
    EXPECT_GT(p["norm"].get<double>(), 0) << p.dump();
    EXPECT_NEAR(p["relative_bound"].get<double>(), p["local_bound"].get<double>() / p["norm"].get<double>(),
                1e-12 * p["relative_bound"].get<double>());
    EXPECT_LE(p["local_error"].get<double>(), p["relative_bound"].get<double>() + 1e-12) << p.dump();
  }
}

}  // namespace
}  // namespace ase
