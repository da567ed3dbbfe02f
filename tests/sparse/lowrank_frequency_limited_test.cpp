// Frequency-limited balanced truncation on the low-rank path
// (sparse/lowrank_frequency_limited.h): the quadrature rule, the band
// Gramians against the dense closed form of Gawronski and Juang
// (reduction/frequency_limited.h's band_matrix), a lightly damped mode inside
// the band, the reduction against the dense method, and rail_5177.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <vector>

#include "core/errors.h"
#include "jobs/jobs.h"
#include "linalg/lyapunov.h"
#include "reduction/frequency_limited.h"
#include "reduction/frequency_response.h"
#include "sparse/lowrank_frequency_limited.h"
#include "sparse/sparse_model.h"
#include "aeroelastic/sparse_wing.h"
#include "io/json.h"
#include "io/sparse_file.h"
#include "support/random_sparse_model.h"
#include "support/test_data.h"

namespace ase {
namespace {

using ::testing::HasSubstr;
constexpr double kInf = std::numeric_limits<double>::infinity();

double max_sigma(const Eigen::MatrixXcd& M) { return Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues()(0); }

// The dense band Gramians of E x' = A x + B u, y = C x: P_b = S P + P S^T of
// (E^-1 A, E^-1 B) and the descriptor Q_b = E^-T (S^T Q_d + Q_d S) E^-1 with
// Q_d the Gramian of (E^-1 A, C) ([GJ] via band_matrix).
struct DenseBand {
  Eigen::MatrixXd P, Q;
};
DenseBand dense_band_gramians(const SparseDescriptorModel& m, const std::vector<FrequencyBand>& bands) {
  const StateSpace s = to_dense_state_space(m);
  const Eigen::MatrixXd P = solve_lyapunov(s.A, s.B * s.B.transpose(), LyapunovForm::kControllability);
  const Eigen::MatrixXd Qd = solve_lyapunov(s.A, s.C.transpose() * s.C, LyapunovForm::kObservability);
  const Eigen::MatrixXd S = band_matrix(s.A, bands);
  const Eigen::MatrixXd E = test::dense_E(m);
  const Eigen::MatrixXd Einv = E.inverse();
  DenseBand d;
  d.P = S * P + P * S.transpose();
  d.Q = Einv.transpose() * (S.transpose() * Qd + Qd * S) * Einv;
  return d;
}

TEST(GaussKronrod15, IntegratesPolynomialsExactlyToDegree22AndTheGaussRuleTo13) {
  const GaussKronrod15& g = gauss_kronrod15();
  for (int k = 0; k <= 24; ++k) {
    double kr = 0, ga = 0;
    for (int i = 0; i < 15; ++i) {
      kr += g.kronrod[i] * std::pow(g.node[i], k);
      ga += g.gauss[i] * std::pow(g.node[i], k);
    }
    const double exact = k % 2 == 1 ? 0.0 : 2.0 / (k + 1);
    if (k <= 22) {
      EXPECT_NEAR(kr, exact, 2e-15) << "Kronrod, degree " << k;
    }
    if (k <= 13) {
      EXPECT_NEAR(ga, exact, 2e-15) << "Gauss, degree " << k;
    }
    // Not exact beyond: the two rules differ there, which is the estimate.
    if (k == 14) {
      EXPECT_GT(std::abs(ga - exact), 1e-4);
    }
    if (k == 24) {
      EXPECT_GT(std::abs(kr - exact), 1e-9);
    }
  }
  int gauss_nodes = 0;
  for (int i = 0; i < 15; ++i) gauss_nodes += g.gauss[i] > 0;
  EXPECT_EQ(gauss_nodes, 7);
}

TEST(BandGramians, MatchTheDenseClosedFormOfARandomDescriptorModel) {
  const SparseDescriptorModel m = test::random_sparse_model(80, 2, 3, 7);
  for (const std::vector<FrequencyBand>& bands :
       {std::vector<FrequencyBand>{{0, 10}}, std::vector<FrequencyBand>{{3, 12}, {30, kInf}}}) {
    ShiftedSparseSolver solver(m.A, m.E);
    const BandGramianFactors f = band_gramian_factors(solver, m.B, m.C, bands);
    const DenseBand d = dense_band_gramians(m, bands);
    const Eigen::MatrixXd P = f.Zc * f.Zc.transpose(), Q = f.Zo * f.Zo.transpose();
    EXPECT_LT((P - d.P).norm(), 1e-8 * d.P.norm()) << to_string(bands[0]);
    EXPECT_LT((Q - d.Q).norm(), 1e-8 * d.Q.norm()) << to_string(bands[0]);
    EXPECT_LE(f.error_c, 1e-8);
    EXPECT_LE(f.error_o, 1e-8);
    // Every bisection replaces one interval by two.
    EXPECT_EQ(f.nodes, 15 * (f.intervals + f.bisections));
    std::printf("random n = 80, %zu band(s) from %s: %d nodes, %d intervals, %d bisections, rank %d / %d\n",
                bands.size(), to_string(bands[0]).c_str(), f.nodes, f.intervals, f.bisections,
                static_cast<int>(f.Zc.cols()), static_cast<int>(f.Zo.cols()));
  }
  // The whole axis gives the ordinary Gramians back.
  ShiftedSparseSolver solver(m.A, m.E);
  const BandGramianFactors f = band_gramian_factors(solver, m.B, m.C, {{0, kInf}});
  const StateSpace s = to_dense_state_space(m);
  const Eigen::MatrixXd P = solve_lyapunov(s.A, s.B * s.B.transpose(), LyapunovForm::kControllability);
  EXPECT_LT((f.Zc * f.Zc.transpose() - P).norm(), 1e-8 * P.norm());
}

// A mode of damping ratio 1e-3 at 5 rad/s inside the band 0:8: its peak is
// 1e-3 of an interval wide, so the first partition's estimate is large and
// bisection must find it; the result still matches the closed form.
TEST(BandGramians, ALightlyDampedModeInsideTheBandIsResolvedByBisection) {
  const int modes = 12;
  const int n = 2 * modes;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < modes; ++i) {
    // Frequencies 0.3 to 30 rad/s, log-spaced; mode 6 moved to 5 rad/s.
    const double wi = i == 6 ? 5.0 : std::pow(10.0, -0.5 + 2.0 * i / (modes - 1));
    const double zeta = i == 6 ? 1e-3 : 0.05;
    t.emplace_back(2 * i, 2 * i, -zeta * wi);
    t.emplace_back(2 * i, 2 * i + 1, wi);
    t.emplace_back(2 * i + 1, 2 * i, -wi);
    t.emplace_back(2 * i + 1, 2 * i + 1, -zeta * wi);
  }
  SparseDescriptorModel m;
  m.A.resize(n, n);
  m.A.setFromTriplets(t.begin(), t.end());
  m.B = Eigen::MatrixXd::Ones(n, 1);
  m.C = Eigen::MatrixXd::Ones(1, n);
  m.D = Eigen::MatrixXd::Zero(1, 1);
  m.validate();
  ShiftedSparseSolver solver(m.A, m.E);
  const std::vector<FrequencyBand> bands{{0, 8}};
  const BandGramianFactors f = band_gramian_factors(solver, m.B, m.C, bands);
  const DenseBand d = dense_band_gramians(m, bands);
  EXPECT_GT(f.bisections, 0);
  const double true_c = (f.Zc * f.Zc.transpose() - d.P).norm() / d.P.norm();
  EXPECT_LT(true_c, 1e-8);
  EXPECT_LT((f.Zo * f.Zo.transpose() - d.Q).norm(), 1e-8 * d.Q.norm());
  // The estimate bounds the true error (2-norm <= Frobenius norm).
  EXPECT_GE(f.error_c * std::sqrt(static_cast<double>(n)), true_c);
  std::printf("estimated relative error %.3g, true %.3g (Frobenius)\n", f.error_c, true_c);
  // The poles given as hints (as the reduce job gives Ritz values and the
  // reduced model's poles): the partition starts graded around every peak.
  BandQuadratureOptions hinted;
  hinted.hint_damping = 0.3;
  hinted.pole_hints = {{-1.0, 0.1}, {-2e-3, 50.0}};  // neither lies in 0:8 as a light pole
  const Eigen::VectorXcd poles = Eigen::EigenSolver<Eigen::MatrixXd>(Eigen::MatrixXd(m.A)).eigenvalues();
  for (const std::complex<double>& l : poles) hinted.pole_hints.push_back(l);
  ShiftedSparseSolver solver1(m.A, m.E);
  const BandGramianFactors fh = band_gramian_factors(solver1, m.B, m.C, bands, hinted);
  EXPECT_EQ(fh.hints_used, 8);  // the modes below 8 rad/s
  EXPECT_LT(fh.nodes, f.nodes);
  EXPECT_LT(fh.bisections, f.bisections / 3);
  EXPECT_LT((fh.Zc * fh.Zc.transpose() - d.P).norm(), 1e-8 * d.P.norm());
  // Only the light one hinted (the default hint_damping 0.02).
  BandQuadratureOptions light;
  light.pole_hints = hinted.pole_hints;
  ShiftedSparseSolver solver3(m.A, m.E);
  const BandGramianFactors fl = band_gramian_factors(solver3, m.B, m.C, bands, light);
  EXPECT_EQ(fl.hints_used, 1);
  EXPECT_LT(fl.nodes, f.nodes);
  EXPECT_LT((fl.Zc * fl.Zc.transpose() - d.P).norm(), 1e-8 * d.P.norm());
  std::printf("zeta = 1e-3 at 5 rad/s in 0:8: %d nodes, %d bisections; every pole hinted %d nodes, %d bisections; "
              "the light one %d nodes, %d bisections\n",
              f.nodes, f.bisections, fh.nodes, fh.bisections, fl.nodes, fl.bisections);
  // A node budget below what that needs fails by name, with the estimate.
  BandQuadratureOptions few;
  few.max_nodes = 45;
  ShiftedSparseSolver solver2(m.A, m.E);
  EXPECT_THAT([&] { band_gramian_factors(solver2, m.B, m.C, bands, few); },
              ::testing::ThrowsMessage<NumericalError>(
                  HasSubstr("quadrature did not converge: estimated relative error")));
}

SparseWingParameters wing_with(int elements) {
  SparseWingParameters p;
  p.wing.elements = elements;
  return p;
}

// The same reduction as the dense method on the FE wing (309 states): the
// band's singular values and the reduced transfer function agree, and inside
// 0:150 rad/s the frequency-limited model is closer to the full one than
// ordinary balanced truncation of the same order.
TEST(LowRankFrequencyLimited, AgreesWithTheDenseMethodOnTheSparseWing) {
  const SparseWing g = generate_sparse_wing(wing_with(30));
  const std::vector<FrequencyBand> bands{{0, 150}};
  LowRankBalancedTruncationOptions o;
  o.order = 8;
  const LowRankFrequencyLimitedResult lr = lowrank_frequency_limited_truncation(g.model, bands, o);
  const StateSpace dense = to_dense_state_space(g.model);
  BalancedTruncationOptions bo;
  bo.order = 8;
  bo.marginal_tol = 1e-18;  // stiff mesh modes: see sparse_wing_test
  const FrequencyLimitedResult dn = frequency_limited_truncation(dense, bands, bo);
  ASSERT_EQ(lr.order, 8);
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(lr.sigma(i), dn.sigma(i), 1e-6 * dn.sigma(0)) << "sigma " << i;
  }
  EXPECT_LT(lr.projected_E_deviation, 1e-8);
  const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(60, 1, 150);
  const FrequencyResponse G = frequency_response(dense, w), Gl = frequency_response(lr.reduced, w),
                          Gd = frequency_response(dn.reduced, w);
  double apart = 0, err = 0, scale = 0;
  for (int k = 0; k < w.size(); ++k) {
    apart = std::max(apart, max_sigma(Gl.G[k] - Gd.G[k]));
    err = std::max(err, max_sigma(G.G[k] - Gl.G[k]));
    scale = std::max(scale, max_sigma(G.G[k]));
  }
  EXPECT_LT(apart, 1e-5 * scale);
  EXPECT_EQ(lr.reduced_stable, dn.reduced_stable);
  std::printf("FE wing 309 -> 8 in 0:150: %d nodes, rank %d / %d, in-band grid error %.4g (of %.4g), apart %.3g\n",
              lr.factors.nodes, static_cast<int>(lr.factors.Zc.cols()), static_cast<int>(lr.factors.Zo.cols()), err,
              scale, apart);
}

TEST(LowRankFrequencyLimited, RefusesAnErrorBoundRuleAndBadBands) {
  const SparseDescriptorModel m = test::random_sparse_model(20, 1, 1, 3);
  LowRankBalancedTruncationOptions o;
  o.error_bound = 1e-3;
  EXPECT_THAT([&] { lowrank_frequency_limited_truncation(m, {{0, 10}}, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("has no error bound")));
  o = {};
  o.order = 4;
  EXPECT_THAT([&] { lowrank_frequency_limited_truncation(m, {{10, 5}}, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("lowrank_frequency_limited_truncation")));
  EXPECT_THAT([&] { lowrank_frequency_limited_truncation(m, {{0, 10}, {5, 20}}, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("overlap")));
}


// The reduce job on the low-rank path with a band: the frequency-limited
// model is the one returned, its in-band error beside ordinary BT's on the
// same grid, labelled estimates; the quadrature took the reduced model's
// poles and the ADI shifts as hints.
TEST(LowRankFrequencyLimited, TheReduceJobReturnsTheBandModelWithInBandEstimates) {
  const SparseWing g = generate_sparse_wing(wing_with(30));
  ReduceJob job;
  job.options.order = 6;
  job.path = ReducePath::kLowRank;
  job.bands = {FrequencyBand{0, 60}};
  const nlohmann::json doc = run_reduce_job(g.model, job, nullptr).document;
  ASSERT_EQ(doc["path"], "lowrank");
  ASSERT_EQ(doc["reduced_by"], "frequency_limited");
  const nlohmann::json& f = doc["frequency_limited"];
  const nlohmann::json& fl = f["in_band"]["frequency_limited"];
  const nlohmann::json& bt = f["in_band"]["balanced"];
  EXPECT_FALSE(fl["certified"].get<bool>());
  EXPECT_GT(fl["evaluations"].get<int>(), 0);
  EXPECT_EQ(fl["evaluations"], bt["evaluations"]);
  EXPECT_LT(fl["estimate"].get<double>(), bt["estimate"].get<double>());
  EXPECT_LE(fl["omega_peak"].get<double>(), 60.0);
  EXPECT_LE(f["quadrature"]["estimated_error_c"].get<double>(), 1e-8);
  // The model returned is the frequency-limited one.
  LowRankBalancedTruncationOptions o;
  o.order = 6;
  const LowRankFrequencyLimitedResult lr = lowrank_frequency_limited_truncation(g.model, job.bands, o);
  const StateSpace returned = state_space_from_json(doc["reduced"], "test");
  const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(20, 1, 60);
  const FrequencyResponse a = frequency_response(returned, w), b = frequency_response(lr.reduced, w);
  for (int k = 0; k < w.size(); ++k) EXPECT_LT(max_sigma(a.G[k] - b.G[k]), 1e-6 * max_sigma(b.G[k]));
  std::printf("FE wing 309 -> 6, 0:60 rad/s, low-rank job: in-band FL %.4g, BT %.4g; all omega FL %.4g, BT %.4g\n",
              fl["estimate"].get<double>(), bt["estimate"].get<double>(),
              f["all_frequencies"]["frequency_limited"]["estimate"].get<double>(),
              f["all_frequencies"]["balanced"]["estimate"].get<double>());
}


// rail_5177 (NICONET, the Oberwolfach steel-profile cooling model: 5177
// states, 7 inputs, 6 outputs) with the band 0:1e-3 rad/s: the low-rank band
// path runs, and in that band the frequency-limited model's error is below
// ordinary BT's at order 20 (measured 1.26e-4 against 1.48e-3).
TEST(LowRankFrequencyLimited, Rail5177BandJobReportsItsInBandError) {
  ASE_REQUIRE_DATA("niconet/rail_5177.mat");
  const SparseDescriptorModel m = read_sparse_mat(test::data_path("niconet/rail_5177.mat"));
  ReduceJob job;
  job.options.order = 20;
  job.bands = {FrequencyBand{0, 1e-3}};
  const nlohmann::json doc = run_reduce_job(m, job, nullptr).document;
  ASSERT_EQ(doc["path"], "lowrank");
  const nlohmann::json& f = doc["frequency_limited"];
  const double fl = f["in_band"]["frequency_limited"]["estimate"].get<double>();
  const double bt = f["in_band"]["balanced"]["estimate"].get<double>();
  EXPECT_TRUE(f["reduced_stable"].get<bool>());
  EXPECT_LE(f["quadrature"]["estimated_error_c"].get<double>(), 1e-8);
  EXPECT_LE(f["quadrature"]["estimated_error_o"].get<double>(), 1e-8);
  EXPECT_GT(f["in_band"]["frequency_limited"]["evaluations"].get<int>(), 0);
  EXPECT_LT(fl, 0.5 * bt);
  // Ordinary BT's in-band error is within its all-frequency bound.
  EXPECT_LE(bt, doc["error_bound"].get<double>() * (1 + 1e-6));
  std::printf("rail_5177 0:1e-3 order 20: in-band FL %.4g, BT %.4g; %d nodes, ranks %d / %d\n", fl, bt,
              f["quadrature"]["nodes"].get<int>(), f["quadrature"]["rank_c"].get<int>(),
              f["quadrature"]["rank_o"].get<int>());
}

}  // namespace
}  // namespace ase
