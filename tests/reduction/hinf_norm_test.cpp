// Certified H-infinity norms (reduction/hinf_norm.h): intervals that hold
// known peaks, that a grid misses, agree with the grid-plus-refinement
// estimate (an independent lower bound) and with SLICOT AB13DD's published
// example (in frequency_response_test), and the bad inputs named.

#include "reduction/hinf_norm.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "jobs/jobs.h"
#include "reduction/balanced_truncation.h"
#include "reduction/frequency_response.h"
#include "support/test_data.h"
#include "support/test_models.h"

namespace ase {
namespace {

using ::testing::HasSubstr;

// omega0^2 / (s^2 + 2 zeta omega0 s + omega0^2) in companion form.
StateSpace second_order(double zeta, double omega0) {
  StateSpace s;
  s.A.resize(2, 2);
  s.A << 0, 1, -omega0 * omega0, -2 * zeta * omega0;
  s.B.resize(2, 1);
  s.B << 0, omega0 * omega0;
  s.C.resize(1, 2);
  s.C << 1, 0;
  s.D = Eigen::MatrixXd::Zero(1, 1);
  return s;
}

// A mode with zeta = 1e-4 beside a well damped one: its peak,
// 1 / (2 zeta sqrt(1 - zeta^2)) at omega0 sqrt(1 - 2 zeta^2) (the resonant
// peak of a second-order system), lies between the points of a 400-point
// logarithmic grid, which sees a fraction of it; the certified interval
// holds it, 2e-7 wide.
TEST(CertifiedHinf, FindsALightlyDampedPeakThatA400PointGridMisses) {
  const double zeta = 1e-4, w0 = 7.3;
  const StateSpace light = second_order(zeta, w0), heavy = second_order(0.5, 0.8);
  StateSpace sys;  // light + heavy in parallel
  sys.A = Eigen::MatrixXd::Zero(4, 4);
  sys.A.topLeftCorner(2, 2) = light.A;
  sys.A.bottomRightCorner(2, 2) = heavy.A;
  sys.B.resize(4, 1);
  sys.B << light.B, heavy.B;
  sys.C.resize(1, 4);
  sys.C << light.C, heavy.C;
  sys.D = Eigen::MatrixXd::Zero(1, 1);
  const double peak_light = 1.0 / (2 * zeta * std::sqrt(1 - zeta * zeta));
  const Eigen::VectorXd grid = Eigen::VectorXd::LinSpaced(400, -2, 2).unaryExpr([](double x) {
    return std::pow(10.0, x);
  });
  const FrequencyResponseEvaluator ev(sys);
  double on_grid = 0;
  for (Eigen::Index k = 0; k < grid.size(); ++k)
    on_grid = std::max(on_grid, Eigen::JacobiSVD<Eigen::MatrixXcd>(ev.evaluate(grid(k))).singularValues()(0));
  EXPECT_LT(on_grid, 0.2 * peak_light) << "the grid was meant to miss the peak";
  const CertifiedHinf c = certified_hinf_norm(sys, 1e-7);
  // The second mode adds |G_heavy(j w0)| ~ 0.013 at w0, with some phase:
  // the norm is within 0.02 of the light mode's peak.
  EXPECT_NEAR(c.lower, peak_light, 0.02);
  EXPECT_LE(c.lower, c.upper);
  EXPECT_LE(c.upper - c.lower, 2.0000001e-7 * c.lower);
  EXPECT_NEAR(c.omega_peak, w0 * std::sqrt(1 - 2 * zeta * zeta), 1e-3);
  // The single mode alone: the formula's value inside the interval.
  const CertifiedHinf one = certified_hinf_norm(light, 1e-7);
  EXPECT_LE(one.lower, peak_light * (1 + 1e-12));
  EXPECT_GE(one.upper, peak_light * (1 - 1e-12));
  EXPECT_GE(one.iterations, 1);
}

// MIMO with a feedthrough: the grid-plus-refinement estimate (a lower bound
// found another way) lies in the interval, at its lower end.
TEST(CertifiedHinf, HoldsTheRefinedGridEstimateOfAMimoModelWithFeedthrough) {
  for (unsigned seed : {3u, 11u, 29u}) {
    StateSpace sys = test::random_stable_system(30, 3, 2, seed, 3.0);
    sys.D = Eigen::MatrixXd::Random(2, 3) * 0.3;
    const HinfEstimate est = estimate_hinf_norm(sys, default_frequency_grid(sys, 400));
    const CertifiedHinf c = certified_hinf_norm(sys, 1e-7, {est.omega_peak});
    EXPECT_LE(est.value, c.upper * (1 + 1e-12)) << "seed " << seed;
    EXPECT_GE(c.lower, est.value * (1 - 1e-9)) << "seed " << seed;
    EXPECT_LE(c.upper, c.lower * (1 + 2.0000001e-7)) << "seed " << seed;
  }
}

// NICONET CDplayer, 120 -> 12 states by balanced truncation: the error's
// certified interval holds the refined estimate (issue 30: 6.3748 at
// 580.8 rad/s, agreed to 1e-9 by an independent search) and lies below the
// a-priori bound 2 sum(tail HSV).
TEST(CertifiedHinf, CdPlayerErrorAtOrder12HoldsTheRefinedEstimateAndIsBelowTheBound) {
  ASE_REQUIRE_DATA("niconet/CDplayer.mat");
  const StateSpace g = test::load_niconet("CDplayer").sys;
  BalancedTruncationOptions o;
  o.order = 12;
  const BalancedTruncationResult bt = balanced_truncation(g, o);
  const StateSpace e = error_system(g, bt.reduced);
  ASSERT_EQ(e.n(), 132);
  const HinfEstimate est = estimate_hinf_error(g, bt.reduced, default_frequency_grid(g, 400));
  const CertifiedHinf c = certified_hinf_norm(e, 1e-7, {est.omega_peak});
  std::printf("CDplayer 120 -> 12: certified [%.10g, %.10g] at %.6g rad/s in %d iterations; estimate %.10g at %.6g; "
              "bound %.6g\n",
              c.lower, c.upper, c.omega_peak, c.iterations, est.value, est.omega_peak, bt.error_bound);
  EXPECT_NEAR(c.lower, 6.3748, 1e-4);
  EXPECT_LE(est.value, c.upper * (1 + 1e-12));
  EXPECT_GE(c.lower, est.value * (1 - 1e-9));
  EXPECT_LE(c.upper, bt.error_bound);
}

// CDplayer 120 -> 24: the peak, 0.2039841530 at 48.4746 rad/s (SLICOT
// AB13DD: 0.2039841483 at 48.4756; sigma_max there and at our frequency
// re-evaluated in long double, tests/reduction/slicot_hinf_test.cpp), lies
// where the Hamiltonian's crossings come out with real parts 3e-6 (||H||_1 =
// 2e7): a relative 1e-8 test on them "certified" 0.1530 at 11163 rad/s, and
// a start from the most lightly damped pole alone missed the peak.
TEST(CertifiedHinf, CdPlayerErrorAtOrder24FindsThePeakBehindInexactCrossings) {
  ASE_REQUIRE_DATA("niconet/CDplayer.mat");
  const StateSpace g = test::load_niconet("CDplayer").sys;
  BalancedTruncationOptions o;
  o.order = 24;
  const StateSpace e = error_system(g, balanced_truncation(g, o).reduced);
  const CertifiedHinf c = certified_hinf_norm(e, 1e-7);
  EXPECT_GE(c.upper, 0.2039841530);
  EXPECT_LE(c.lower, 0.2039841531);
  EXPECT_NEAR(c.omega_peak, 48.4746, 0.01);
}

// The reduce job's document: the certificate on the balanced error
// realization holds the grid estimate and the a-priori bound holds it.
TEST(CertifiedHinf, AReduceJobsDocumentCarriesTheCertifiedInterval) {
  ASE_REQUIRE_DATA("niconet/CDplayer.mat");
  ReduceJob job;
  job.options.order = 12;
  const nlohmann::json doc = run_reduce_job(test::load_niconet("CDplayer").sys, job, nullptr, nullptr).document;
  const nlohmann::json& c = doc["hinf_error"];
  ASSERT_TRUE(c["certified"].get<bool>()) << c.dump();
  EXPECT_LE(doc["hinf_error_estimate"].get<double>(), c["upper"].get<double>() * (1 + 1e-12));
  // Both ends are widened by the realization's neglected tail (the estimate
  // is on the same realization): lower = attained - tail.
  const double tail = c["tail_added"].get<double>();
  EXPECT_GE(c["lower"].get<double>(), doc["hinf_error_estimate"].get<double>() * (1 - 1e-9) - tail);
  EXPECT_LE(c["lower"].get<double>(), doc["hinf_error_estimate"].get<double>() * (1 + 2e-7) - tail * (1 - 1e-9));
  EXPECT_LE(c["upper"].get<double>(), doc["error_bound"].get<double>());
  EXPECT_NEAR(c["lower"].get<double>(), 6.3748, 1e-4);
  EXPECT_LE(c["realization_states"].get<int>(), 132);
  // The figure's samples (issue 30): every third grid point alone peaked at
  // 3.01. Now the certified peak frequency is a sample and the plotted
  // |G - G_r| reaches the certified lower end (the plot evaluates G - G_r
  // from the two models, the certificate the balanced error realization: they
  // differ by rounding and by at most the neglected tail of the realization).
  const nlohmann::json& fr = doc["frequency_response"];
  const std::vector<double> w = fr["omega"].get<std::vector<double>>();
  const std::vector<double> err = fr["sigma_max_error"].get<std::vector<double>>();
  ASSERT_EQ(w.size(), err.size());
  const double w_peak = c["omega_peak"].get<double>();
  EXPECT_NE(std::find(w.begin(), w.end(), w_peak), w.end()) << "omega_peak " << w_peak << " is not a sample";
  const double plotted_peak = *std::max_element(err.begin(), err.end());
  EXPECT_NEAR(plotted_peak, c["lower"].get<double>(), 1e-6 * c["lower"].get<double>() + c["tail_added"].get<double>());
  EXPECT_TRUE(std::is_sorted(w.begin(), w.end()));
  // Every local maximum of the error that the 400-point grid saw is plotted:
  // between two samples the curve never hides a grid maximum.
  // (The job's estimate, recomputed as the job does it.)
  const BalancedTruncationResult bt = balanced_truncation(test::load_niconet("CDplayer").sys, job.options);
  const HinfEstimate est = estimate_truncation_error(bt.balanced_stable, bt.stable_kept,
                                                     default_frequency_grid(bt.stable_part, job.frequency_points));
  ASSERT_GE(est.local_maxima.size(), 3u);
  for (double m : est.local_maxima) {
    EXPECT_NE(std::find(w.begin(), w.end(), m), w.end()) << "the grid's local maximum at " << m << " is not plotted";
  }
  std::printf("plot samples %zu (grid 400, plot_frequency_points %d, %zu local maxima); plotted peak %.6g, "
              "certified [%.6g, %.6g]\n",
              w.size(), job.plot_frequency_points, est.local_maxima.size(), plotted_peak, c["lower"].get<double>(),
              c["upper"].get<double>());
}

TEST(CertifiedHinf, NamesAPoleOnTheImaginaryAxisAndABadTolerance) {
  const StateSpace undamped = second_order(0.0, 2.0);
  EXPECT_THAT([&] { certified_hinf_norm(undamped); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("on the imaginary axis: the norm is infinite")));
  EXPECT_THAT([&] { certified_hinf_norm(second_order(0.1, 2.0), 0.5); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("tolerance 0.5")));
  EXPECT_THAT([&] { certified_hinf_norm(second_order(0.1, 2.0), 1e-10); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("not in [1e-9, 1e-2)")));
  StateSpace a = second_order(0.1, 1.0), b = test::random_stable_system(3, 2, 1, 1);
  EXPECT_THAT([&] { error_system(a, b); }, ::testing::ThrowsMessage<InvalidInput>(HasSubstr("error_system")));
}

}  // namespace
}  // namespace ase
