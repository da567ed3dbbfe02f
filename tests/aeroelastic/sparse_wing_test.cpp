// The large sparse ASE wing in physical FE coordinates (sparse_wing.h):
// structure equal to the dense FE model, the state count formula, flutter of
// the Goland wing from the physical-coordinate model, and low-rank balanced
// truncation against the dense path.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>

#include "reduction/balanced_truncation.h"
#include "reduction/frequency_response.h"
#include "io/json.h"
#include "core/errors.h"
#include "jobs/jobs.h"
#include "sparse/lowrank_balanced_truncation.h"
#include "sparse/sparse_model.h"
#include "aeroelastic/sparse_wing.h"
#include "aeroelastic/wing_generator.h"

namespace ase {
namespace {

using ::testing::HasSubstr;

SparseWingParameters wing_with(int elements) {
  SparseWingParameters p;
  p.wing.elements = elements;
  return p;
}

TEST(SparseWing, NaturalFrequenciesMatchTheHermiteBeamModel) {
  // Two element families converging to the same beam: the Timoshenko
  // elements here (nearly rigid in shear) against wing_structure's
  // Euler-Bernoulli Hermite elements (48.15 and 95.86 rad/s, docs/numerics.md; Goland's
  // published 49.6 and 97.0).
  const SparseWingParameters p = wing_with(120);
  const SparseWing g = generate_sparse_wing(p);
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> fe(Eigen::MatrixXd(g.K), Eigen::MatrixXd(g.M));
  WingParameters dense = p.wing;
  dense.elements = 20;
  const WingStructure s = wing_structure(dense, /*flaps_as_dofs=*/false);
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ref(s.K, s.M);
  for (int i = 0; i < 3; ++i) {
    const double w = std::sqrt(fe.eigenvalues()(i)), w_ref = std::sqrt(ref.eigenvalues()(i));
    EXPECT_NEAR(w, w_ref, 5e-3 * w_ref) << "mode " << i;
  }
  // Symmetric positive definite mass, symmetric stiffness.
  EXPECT_LE((Eigen::MatrixXd(g.M) - Eigen::MatrixXd(g.M).transpose()).norm(), 1e-14 * Eigen::MatrixXd(g.M).norm());
  EXPECT_GT(fe.eigenvalues()(0), 0.0);
}

TEST(SparseWing, OrderGrowsLinearlyWithElementsAndKindsAreSet) {
  for (int N : {5, 50}) {
    const SparseWing g = generate_sparse_wing(wing_with(N));
    const int L = 2;
    EXPECT_EQ(g.model.n(), sparse_wing_states(N, L, true));
    EXPECT_EQ(g.model.n(), 6 * N + 2 * N * L + 2 * L + 5);
    EXPECT_EQ(g.model.m(), 2);
    EXPECT_EQ(g.model.p(), 1);
    EXPECT_EQ(std::count(g.model.state_kinds.begin(), g.model.state_kinds.end(), StateKind::kDisplacement), 3 * N);
    EXPECT_EQ(std::count(g.model.state_kinds.begin(), g.model.state_kinds.end(), StateKind::kActuator), 3);
    EXPECT_EQ(std::count(g.model.state_kinds.begin(), g.model.state_kinds.end(), StateKind::kGust), 2);
    // Banded: a bounded number of entries per state, independent of N.
    EXPECT_LE(g.model.A.nonZeros(), 14L * g.model.n());  // banded, plus a few input columns
    EXPECT_LE(g.model.E.nonZeros(), 4L * g.model.n());
  }
  EXPECT_EQ(sparse_wing_elements_for(100009, 2, true), 10000);
  EXPECT_EQ(sparse_wing_states(10000, 2, true), 100009);
}

// The largest real part of the eigenvalues at V (dense, small N only).
double max_real_part(SparseWingParameters p, double V) {
  p.wing.velocity = V;
  const StateSpace d = to_dense_state_space(generate_sparse_wing(p).model);
  const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(d.A, false).eigenvalues();
  // Below 1000 rad/s: the undamped mesh modes far above carry rounding-level
  // real parts (|lambda| eps) of either sign.
  double mx = -1e300;
  for (const auto& e : ev)
    if (std::abs(e) < 1000.0) mx = std::max(mx, e.real());
  return mx;
}

TEST(SparseWing, GolandFlutterFromPhysicalCoordinates) {
  // Undamped structure, as Goland: flutter where the largest real part
  // crosses zero. Published 137.2 m/s (Goland 1945; Patil, Hodges, Cesnik
  // 2001); the modal models of wing_generator give 136.6-137.4 (docs/user-guide.md).
  SparseWingParameters p = wing_with(40);
  p.damping_ratio = 0.0;
  p.gust = false;
  double lo = 110, hi = 160;
  ASSERT_LT(max_real_part(p, lo), 0.0);
  ASSERT_GT(max_real_part(p, hi), 0.0);
  while (hi - lo > 0.05) {
    const double mid = 0.5 * (lo + hi);
    (max_real_part(p, mid) > 0.0 ? hi : lo) = mid;
  }
  const double vf = 0.5 * (lo + hi);
  std::printf("sparse wing N = 40: flutter at %.2f m/s\n", vf);
  EXPECT_NEAR(vf, 137.2, 0.03 * 137.2);
}

TEST(SparseWing, StableBelowFlutterWithRayleighDamping) {
  const SparseWingParameters p = wing_with(30);  // V = 100 m/s, zeta = 0.02 at 50 rad/s
  EXPECT_LT(max_real_part(p, p.wing.velocity), 0.0);
}

TEST(SparseWing, LowRankBalancedTruncationAgreesWithDensePath) {
  // This stiff pencil (|lambda| from 3 to 1e8 at N = 20) needs a much smaller
  // ADI residual than the rail models for the same HSV accuracy: at tol 1e-10
  // the leading HSVs are 2e-5 low, at 1e-13 within 1e-6..5e-5 (measured;
  // the residual bounds the Gramian error only through ||L^-1||, large here).
  const SparseWingParameters p = wing_with(20);
  const SparseWing g = generate_sparse_wing(p);
  LowRankBalancedTruncationOptions o;
  o.order = 5;
  o.adi.tol = 1e-13;
  const LowRankBalancedTruncationResult lr = lowrank_balanced_truncation(g.model, o);
  BalancedTruncationOptions bo;
  bo.order = 5;
  // ||A||_F of E^-1 A is ~1e9 here (stiff mesh modes): the default marginal
  // band 1e-10 ||A||_F would call the lightly damped modes marginal.
  bo.marginal_tol = 1e-18;
  const BalancedTruncationResult dn = balanced_truncation(to_dense_state_space(g.model), bo);
  ASSERT_GE(lr.hsv.size(), 5);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(lr.hsv(i), dn.hsv(i), 1e-4 * dn.hsv(i)) << "HSV " << i;
  }
  EXPECT_LT(lr.adi_c.residual, 1e-13);
  EXPECT_LT(lr.adi_o.residual, 1e-13);
  EXPECT_EQ(lr.reduced.n(), 5);
  EXPECT_LT(dn.diagnostics.rel_residual_c, 1e-12);
}

// The low-rank reduce job's error (issue 30): labelled an estimate and not
// certified, sampled also at the resonances of the lightly damped poles (the
// reduced model's and the ADI shifts'), below the computed HSVs' bound.
TEST(SparseWing, LowRankJobLabelsItsErrorAnEstimateAndSamplesTheResonances) {
  const SparseWing g = generate_sparse_wing(wing_with(30));
  ReduceJob job;
  job.options.order = 6;
  job.path = ReducePath::kLowRank;
  const nlohmann::json doc = run_reduce_job(g.model, job, nullptr).document;
  ASSERT_EQ(doc["path"], "lowrank");
  EXPECT_FALSE(doc["hinf_error"]["certified"].get<bool>());
  EXPECT_THAT(doc["hinf_error_method"].get<std::string>(), HasSubstr("estimate (a lower bound, not certified)"));
  EXPECT_LE(doc["hinf_error_estimate"].get<double>(), doc["error_bound"].get<double>() * (1 + 1e-6));
  // Few sparse solves (issue 32), chosen at the peaks of the rank-K
  // reference G_K - G_r: the estimate is at least what sparse solves at
  // every frequency of the old grid (200 log-spaced and the resonances the
  // reference model's grid holds) give, and G_K is G to 1e-6 there
  // (measured 3.6e-8 at the chosen frequencies: the ADI tolerance 1e-10 on
  // the residuals, K = 26).
  const int checked = doc["hinf_error_evaluations"].get<int>();
  EXPECT_LT(checked, 40);
  const nlohmann::json& ref = doc["hinf_error_reference"];
  EXPECT_LT(ref["relative_difference_from_full"].get<double>(), 1e-6);
  ASSERT_TRUE(ref["certified"]["certified"].get<bool>());
  EXPECT_LE(ref["certified"]["lower"].get<double>(), ref["certified"]["upper"].get<double>());
  const nlohmann::json& fr = doc["frequency_response"];
  Eigen::VectorXd w(fr["omega"].size());
  for (Eigen::Index k = 0; k < w.size(); ++k) w(k) = fr["omega"][k].get<double>();
  const std::vector<Eigen::MatrixXcd> G = sparse_frequency_response(g.model, w);
  const StateSpace red = state_space_from_json(doc["reduced"], "test");
  const FrequencyResponse Gr = frequency_response(red, w);
  double everywhere = 0, curve = 0, peak = 0;
  for (Eigen::Index k = 0; k < w.size(); ++k) {
    everywhere = std::max(everywhere, Eigen::JacobiSVD<Eigen::MatrixXcd>(G[k] - Gr.G[k]).singularValues()(0));
    // The figure's full-model curve is G_K: G to 1e-6 of its peak here too.
    const double s = Eigen::JacobiSVD<Eigen::MatrixXcd>(G[k]).singularValues()(0);
    curve = std::max(curve, std::abs(fr["sigma_max_full"][k].get<double>() - s));
    peak = std::max(peak, s);
  }
  EXPECT_LT(curve, 1e-6 * peak);
  EXPECT_GE(doc["hinf_error_estimate"].get<double>(), everywhere * (1 - 1e-9))
      << "sparse solves at " << w.size() << " frequencies found a larger error than the " << checked << " chosen";
  std::printf("FE wing 309 -> 6, low rank: estimate %.6g from %d sparse solves; %.6g from %d; reference [%.6g, %.6g]; "
              "curve %.3g of %.3g\n",
              doc["hinf_error_estimate"].get<double>(), checked, everywhere, static_cast<int>(w.size()),
              ref["certified"]["lower"].get<double>(), ref["certified"]["upper"].get<double>(), curve, peak);
}

TEST(SparseWing, RejectsParametersItCannotBuild) {
  SparseWingParameters p = wing_with(10);
  p.wing.flaps.clear();
  EXPECT_THAT([&] { generate_sparse_wing(p); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("exactly one flap")));
  p = wing_with(10);
  p.output_kind = OutputKind::kAcceleration;
  EXPECT_THAT([&] { generate_sparse_wing(p); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("acceleration")));
  p = wing_with(0);
  EXPECT_THROW(generate_sparse_wing(p), InvalidInput);
}

}  // namespace
}  // namespace ase
