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

// The relative H-infinity errors at the midpoints printed, and the checks
// every family shares: the reference flutter speed, the family's
// within 0.5 %, each point's truncation within its a-priori bound.
void print_and_check_common(const nlohmann::json& doc) {
  ASSERT_TRUE(doc["flutter"].contains("full"));
  const double vf = doc["flutter"]["full"]["value"];
  ASSERT_TRUE(doc["flutter"].contains("family")) << doc["flutter"].dump();
  std::printf("%s basis: full model flutter %.3f m/s, family %.3f m/s (relative %.2e)\n",
              doc["basis"]["kind"].get<std::string>().c_str(), vf, doc["flutter"]["family"]["value"].get<double>(),
              doc["flutter"]["relative_error"].get<double>());
  for (const auto& m : doc["midpoints"]) {
    std::printf("  V = %6.1f  projection %.2e  linear %.2e  cubic %.2e  mode f %.3f/%.3f zeta %.4f/%.4f\n",
                m["value"].get<double>(), m["projection_error"].get<double>(), m["linear_error"].get<double>(),
                m["cubic_error"].get<double>(), m["full_mode"]["frequency"].get<double>(),
                m["cubic_mode"]["frequency"].get<double>(), m["full_mode"]["damping"].get<double>(),
                m["cubic_mode"]["damping"].get<double>());
  }
  // The reference: the Goland wing's flutter speed, 136.8 m/s, from
  // this project's [H]-form model (docs/numerics.md, analyze); within 0.5 %.
  EXPECT_NEAR(vf, 136.8, 0.5);
  EXPECT_LT(doc["flutter"]["relative_error"].get<double>(), 0.005);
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

StateSpace family_member(const nlohmann::json& doc, size_t k) {
  auto matrix = [&](const char* name) {
    const nlohmann::json& M = doc["family"][name][k];
    Eigen::MatrixXd X(M.size(), M.empty() ? 0 : M[0].size());
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      for (Eigen::Index j = 0; j < X.cols(); ++j) X(i, j) = M[i][j].get<double>();
    return X;
  };
  StateSpace s;
  s.A = matrix("A");
  s.B = matrix("B");
  s.C = matrix("C");
  s.D = matrix("D");
  return s;
}

// The study: the Goland wing ([H] form, 20 states) at 15 speeds
// from 60 to 200 m/s, reduced to 10 states, the family in consistent
// coordinates (the default, --basis aligned). Measured: cubic 0.07-0.18 %
// at the midpoints below 0.9 V_f (linear 0.23-0.50 %); 0.58 % at 125 m/s;
// 40 % at 135 m/s, the midpoint of the interval holding the flutter point,
// where the error is that of the nearly undamped mode (its damping and
// frequency printed); the family's flutter speed 136.29 m/s against 136.76
// (3.4e-3). One global pair at order 10 gives 4.4-28 % (below).
TEST(Study, GolandWingFifteenSpeedsAtOrderTenInConsistentCoordinates) {
  AseModel wing = generate_wing(wing_preset("goland")).model;
  StudyJob job;
  job.values = parse_grid("60:200:15");
  job.reduce.order = 10;
  const nlohmann::json doc = run_study_job(wing, job, nullptr);
  ASSERT_EQ(doc["points"].size(), 15u);
  ASSERT_EQ(doc["family"]["A"].size(), 15u);
  EXPECT_EQ(doc["family"]["A"][0].size(), 10u);
  EXPECT_EQ(doc["basis"]["kind"], "aligned");
  print_and_check_common(doc);
  const double vf = doc["flutter"]["full"]["value"];
  for (const auto& m : doc["midpoints"]) {
    if (m["value"].get<double>() < 0.9 * vf) {
      EXPECT_LT(m["cubic_error"].get<double>(), 0.02) << m.dump();
    }
    EXPECT_EQ(m["cubic_error"], m["aligned_cubic_error"]);
  }
  // Each member of the family IS its point's own order-10 balanced
  // truncation, only in other coordinates: the same transfer function
  // (to 1e-9 of its size) at frequencies across the modes, and so the
  // family's error at a point is the point's own.
  for (size_t k = 0; k < doc["points"].size(); k += 7) {
    const StateSpace full = assemble(wing, sweep_condition(wing, SweepVariable::kVelocity, job.values[k]));
    BalancedTruncationOptions o;
    o.order = 10;
    const BalancedTruncationResult bt = balanced_truncation(full, o);
    const StateSpace own = project(full, bt.V.leftCols(10), bt.W.leftCols(10));
    const FrequencyResponseEvaluator a(own), b(family_member(doc, k));
    for (double w : {1.0, 30.0, 70.0, 300.0, 3000.0}) {
      const Eigen::MatrixXcd ga = a.evaluate(w), gb = b.evaluate(w);
      EXPECT_LT((ga - gb).norm(), 1e-9 * ga.norm()) << "V = " << job.values[k] << ", omega = " << w;
    }
    EXPECT_EQ(doc["points"][k]["error"], doc["points"][k]["local_error"]);
  }
}

// The alternative, one Petrov-Galerkin pair from the summed Gramians
// (--basis global): at order 10 not enough (measured 4.4-28 % below
// 125 m/s), at order 12 at most 0.29 % below 125 m/s and 0.071 % above,
// and the cubic interpolant's error is the projection error to 3 digits.
TEST(Study, GolandWingFifteenSpeedsInOneGlobalBasisAtOrderTwelve) {
  AseModel wing = generate_wing(wing_preset("goland")).model;
  StudyJob job;
  job.values = parse_grid("60:200:15");
  job.reduce.order = 12;
  job.basis = StudyBasis::kGlobal;
  const nlohmann::json doc = run_study_job(wing, job, nullptr);
  ASSERT_EQ(doc["family"]["A"].size(), 15u);
  EXPECT_EQ(doc["family"]["A"][0].size(), 12u);
  EXPECT_EQ(doc["basis"]["kind"], "global");
  print_and_check_common(doc);
  for (const auto& m : doc["midpoints"]) {
    EXPECT_LT(m["cubic_error"].get<double>(), 0.02) << m.dump();
    EXPECT_EQ(m["cubic_error"], m["global_cubic_error"]);
    // The projection error dominates: the cubic interpolant adds little.
    EXPECT_LT(m["cubic_error"].get<double>(), 1.5 * m["projection_error"].get<double>() + 1e-6) << m.dump();
  }
  for (const auto& p : doc["points"]) EXPECT_EQ(p["error"], p["global_error"]);
}

// A reduce study over a Mach axis: the strip-theory wing at Mach 0, 0.5 and
// 0.7 (the Prandtl-Glauert factor on the circulatory terms: a stand-in for
// a doublet-lattice code's GAF tables, not compressible aerodynamics), 15
// speeds each, one family of 45 models. Measured: cubic at most 0.18 %,
// 0.21 %, 0.38 % below 0.9 V_f of each Mach; flutter speeds 136.29 / 124.41
// / 107.83 m/s against the full models' 136.76 / 124.71 / 107.70 (3.4e-3,
// 2.4e-3, 1.2e-3).
TEST(Study, AReduceStudyOverThreeMachNumbersKeepsEachFlutterSpeed) {
  std::vector<AseModel> models;
  for (double mach : {0.0, 0.5, 0.7}) {
    WingParameters spec = wing_preset("goland");
    spec.mach = mach;
    models.push_back(generate_wing(spec).model);
  }
  StudyJob job;
  job.values = parse_grid("60:200:15");
  job.reduce.order = 10;
  job.mach = {0.0, 0.5, 0.7};
  job.mach_models = {models[1], models[2]};
  const nlohmann::json doc = run_study_job(models[0], job, nullptr);
  ASSERT_EQ(doc["points"].size(), 45u);
  ASSERT_EQ(doc["family"]["A"].size(), 45u);
  ASSERT_EQ(doc["midpoints"].size(), 42u);
  ASSERT_EQ(doc["flutter_by_mach"].size(), 3u);
  double previous = 1e300;
  for (size_t k = 0; k < 3; ++k) {
    const nlohmann::json& f = doc["flutter_by_mach"][k];
    ASSERT_TRUE(f.contains("full") && f.contains("family")) << f.dump();
    const double vf = f["full"]["value"];
    std::printf("Mach %.1f: flutter %.3f m/s, family %.3f m/s (%.2e)\n", f["mach"].get<double>(), vf,
                f["family"]["value"].get<double>(), f["relative_error"].get<double>());
    EXPECT_LT(f["relative_error"].get<double>(), 0.005) << f.dump();
    EXPECT_LT(vf, previous) << "the flutter speed falls with Mach (Prandtl-Glauert raises the lift slope)";
    previous = vf;
    for (size_t j = 0; j < 15; ++j) {
      const nlohmann::json& p = doc["points"][k * 15 + j];
      EXPECT_EQ(p["mach"].get<double>(), job.mach[k]);
      EXPECT_EQ(p["value"].get<double>(), job.values[j]);
    }
    for (size_t j = 0; j < 14; ++j) {
      const nlohmann::json& m = doc["midpoints"][k * 14 + j];
      EXPECT_EQ(m["mach"].get<double>(), job.mach[k]);
      if (m["value"].get<double>() < 0.9 * vf) {
      EXPECT_LT(m["cubic_error"].get<double>(), 0.02) << m.dump();
    }
    }
  }
  // The Mach-0.5 model's own flutter sweep (no family) gives what the study calls its full flutter speed.
  FlutterOptions fo;
  fo.from = 60;
  fo.to = 200;
  fo.points = 60;
  const FlutterResult own = analyze_flutter(models[1], fo);
  ASSERT_TRUE(own.flutter);
  EXPECT_NEAR(own.flutter->velocity, doc["flutter_by_mach"][1]["full"]["value"].get<double>(), 1e-4 * own.flutter->velocity);
  // Models of another size on the axis are refused, naming the point.
  StudyJob bad = job;
  WingParameters fewer = wing_preset("goland");
  fewer.mach = 0.7;
  fewer.modes = 4;
  bad.mach_models[1] = generate_wing(fewer).model;
  EXPECT_THAT([&] { run_study_job(models[0], bad, nullptr); },
              ::testing::ThrowsMessage<NumericalError>(HasSubstr("every model of a study has as many states as the first")));
}

// A synthesize study: [N]'s designs at three dynamic pressures above the
// open-loop flutter q of the [N]-form Goland plant (25 states, 5 modes,
// 2 lags, V = 160 m/s: q_f = 1.035e4 Pa), each an ordinary synthesize job.
// Invariants: every point's design is the synthesize job's own at that q;
// no reduced-order law has a lower cost than the full-order LQG law (J_LQG
// is the minimum over all controllers, [N] eq 11); the reoptimized laws'
// schedule stacks one 4 x 4 A per q, the key-state block (eqs 21-23).
TEST(Study, ASynthesizeStudyDesignsAtEveryQAndStacksTheLaws) {
  WingParameters p = wing_preset("goland");
  p.form = AseForm::kNasa;
  p.modes = 5;
  p.lags = 2;
  p.velocity = 160.0;
  const AseModel plant = generate_wing(p).model;
  StudyJob job;
  job.variable = SweepVariable::kDynamicPressure;
  job.values = {1.1 * 10348.9, 1.2 * 10348.9, 1.3 * 10348.9};
  job.synthesize = true;
  job.synthesis.order = 4;
  job.synthesis.Ru = {1e-5};
  job.synthesis.methods = {"lqg", "reoptimized"};
  const nlohmann::json doc = run_study_job(plant, job, nullptr);
  ASSERT_EQ(doc["points"].size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const nlohmann::json& pt = doc["points"][k];
    EXPECT_EQ(pt["design_q"].get<double>(), job.values[k]);
    ASSERT_EQ(pt["designs"].size(), 2u) << pt.dump();
    double j_lqg = 0;
    for (const auto& d : pt["designs"]) {
      EXPECT_TRUE(d["closed_loop_stable"].get<bool>()) << d.dump();
      if (d["method"] == "lqg") j_lqg = d["J"];
      std::printf("q = %.0f Pa: %s J/J_LQG = %.4f\n", job.values[k], d["method"].get<std::string>().c_str(),
                  d["J_over_J_lqg"].get<double>());
      EXPECT_GE(d["J_over_J_lqg"].get<double>(), 1 - 1e-9) << d.dump();
    }
    // The synthesize job at that q, on its own: the same design.
    SynthesizeJob own = job.synthesis;
    own.design_q = job.values[k];
    const nlohmann::json alone = run_synthesize_job(plant, own, nullptr);
    for (const auto& d : alone["designs"]) {
      if (d["method"] == "lqg") {
        EXPECT_NEAR(d["J"].get<double>(), j_lqg, 1e-9 * j_lqg);
      }
    }
  }
  bool found = false;
  for (const auto& sc : doc["schedules"]) {
    if (sc["method"] != "reoptimized") continue;
    found = true;
    EXPECT_EQ(sc["stable_at"], 3);
    ASSERT_EQ(sc["A"].size(), 3u);
    EXPECT_EQ(sc["A"][0].size(), 4u);
    EXPECT_EQ(sc["A"][0][0].size(), 4u);
  }
  EXPECT_TRUE(found) << doc["schedules"].dump();
  // Over V it is refused, naming why.
  StudyJob by_v = job;
  by_v.variable = SweepVariable::kVelocity;
  EXPECT_THAT([&] { run_study_job(plant, by_v, nullptr); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("over the dynamic pressure (--q)")));
}

}  // namespace
}  // namespace ase
