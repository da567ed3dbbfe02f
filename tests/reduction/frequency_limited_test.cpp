// Frequency-limited balanced truncation (reduction/frequency_limited.h) and
// the certified norm over bands (reduction/hinf_norm.h): the band matrix S
// and the band Gramians against quadrature of their defining integrals
// ([GJ]), the whole axis giving ordinary balanced truncation back, time
// scaling leaving the result unchanged, the Goland wing and the 40-state
// wing of [H] Sec. X.B reduced for 0 <= omega <= 150 rad/s with a smaller
// in-band certified error than ordinary balanced truncation at the same
// order (issue 30), and the bad inputs named.

#include "reduction/frequency_limited.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/wing_generator.h"
#include "core/errors.h"
#include "jobs/jobs.h"
#include "reduction/frequency_response.h"
#include "reduction/gramians.h"
#include "reduction/hinf_norm.h"
#include "linalg/lyapunov.h"
#include "support/test_models.h"

namespace ase {
namespace {

using ::testing::HasSubstr;
constexpr double kInf = std::numeric_limits<double>::infinity();

// 1/(2 pi) int_{-w}^{w} f(v) dv by composite Gauss-Legendre (5 nodes on
// each of `panels` panels), for a matrix-valued f.
template <typename F>
Eigen::MatrixXd quadrature(F f, double w, int panels) {
  const double x[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640};
  const double c[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                       0.2369268850561891};
  Eigen::MatrixXd sum;
  const double h = 2 * w / panels;
  for (int k = 0; k < panels; ++k) {
    const double mid = -w + (k + 0.5) * h;
    for (int i = 0; i < 5; ++i) {
      const Eigen::MatrixXd v = f(mid + 0.5 * h * x[i]) * (0.5 * h * c[i]);
      if (sum.size() == 0) {
        sum = v;
      } else {
        sum += v;
      }
    }
  }
  return sum / (2 * M_PI);
}

TEST(FrequencyLimited, BandMatrixAndGramianMatchTheirIntegrals) {
  const StateSpace s = test::random_stable_system(8, 2, 2, 31, 1.0);
  const int n = s.n();
  const Eigen::MatrixXcd Ac = s.A.cast<std::complex<double>>();
  auto resolvent = [&](double v) {
    Eigen::MatrixXcd Z = -Ac;
    Z.diagonal().array() += std::complex<double>(0, v);
    return Eigen::MatrixXcd(Z.inverse());
  };
  for (double w : {0.7, 3.0, 25.0}) {
    const Eigen::MatrixXd S = band_matrix(s.A, {FrequencyBand{0, w}});
    const Eigen::MatrixXd S_quad = quadrature([&](double v) { return Eigen::MatrixXd(resolvent(v).real()); }, w, 4000);
    EXPECT_LT((S - S_quad).norm(), 1e-9 * S_quad.norm()) << "w = " << w;
    // The imaginary part of the integrand is odd in v: the integral is real.
    const Eigen::MatrixXd P_quad = quadrature(
        [&](double v) {
          const Eigen::MatrixXcd X = resolvent(v) * s.B.cast<std::complex<double>>();
          return Eigen::MatrixXd((X * X.adjoint()).real());
        },
        w, 4000);
    const Eigen::MatrixXd P = solve_lyapunov(s.A, s.B * s.B.transpose(), LyapunovForm::kControllability);
    const Eigen::MatrixXd Pw = S * P + P * S.transpose();
    EXPECT_LT((Pw - P_quad).norm(), 1e-9 * P_quad.norm()) << "w = " << w;
  }
  // A band w1..w2 is the difference; infinity gives S = I/2.
  const Eigen::MatrixXd S12 = band_matrix(s.A, {FrequencyBand{0.7, 3.0}});
  EXPECT_LT((S12 - band_matrix(s.A, {FrequencyBand{0, 3.0}}) + band_matrix(s.A, {FrequencyBand{0, 0.7}})).norm(), 1e-13);
  EXPECT_LT((band_matrix(s.A, {FrequencyBand{0, kInf}}) - 0.5 * Eigen::MatrixXd::Identity(n, n)).norm(), 1e-15);
}

TEST(FrequencyLimited, TheWholeAxisIsOrdinaryBalancedTruncation) {
  const StateSpace s = test::random_stable_system(12, 2, 3, 7);
  BalancedTruncationOptions o;
  o.order = 5;
  const FrequencyLimitedResult fl = frequency_limited_truncation(s, {FrequencyBand{0, kInf}}, o);
  const BalancedTruncationResult bt = balanced_truncation(s, o);
  ASSERT_EQ(fl.sigma.size(), bt.hsv.size());
  EXPECT_LT((fl.sigma - bt.hsv).norm(), 1e-10 * bt.hsv(0));
  const FrequencyResponseEvaluator a(fl.reduced), b(bt.reduced);
  for (double w : {0.0, 0.3, 2.0, 40.0}) EXPECT_LT((a.evaluate(w) - b.evaluate(w)).norm(), 1e-9) << w;
  EXPECT_LT(fl.rel_residual_c, 1e-13);
  EXPECT_LT(fl.rel_residual_o, 1e-13);
  EXPECT_TRUE(fl.reduced_stable);
}

TEST(FrequencyLimited, TimeScalingLeavesTheReducedModelUnchanged) {
  const StateSpace s = test::random_stable_system(10, 1, 2, 3);
  BalancedTruncationOptions o;
  o.order = 4;
  const std::vector<FrequencyBand> band{{0.5, 8.0}};
  const FrequencyLimitedResult one = frequency_limited_truncation(s, band, o);
  o.alpha = 100;
  const FrequencyLimitedResult scaled = frequency_limited_truncation(s, band, o);
  EXPECT_LT((one.sigma - scaled.sigma).norm(), 1e-9 * one.sigma(0));
  const FrequencyResponseEvaluator a(one.reduced), b(scaled.reduced);
  for (double w : {0.0, 1.0, 5.0}) EXPECT_LT((a.evaluate(w) - b.evaluate(w)).norm(), 1e-8 * a.evaluate(w).norm()) << w;
}

// Issue 30's done-when on the ASE wings: for 0 <= omega <= 150 rad/s the
// frequency-limited model's certified in-band error is below ordinary
// balanced truncation's at the same order. Both errors, in the band and
// over all frequencies, are printed.
TEST(FrequencyLimited, AseWingsHaveASmallerInBandErrorThanOrdinaryTruncation) {
  const std::vector<FrequencyBand> band{{0, 150}};
  const FrequencyBand all{0, kInf};
  for (const auto& [name, order] : {std::pair<std::string, int>{"goland", 8}, {"goland", 12}, {"wing40", 12},
                                    {"wing40", 20}}) {
    const StateSpace g = assemble(generate_wing(wing_preset(name)).model);
    BalancedTruncationOptions o;
    o.order = order;
    const FrequencyLimitedResult fl = frequency_limited_truncation(g, band, o);
    const BalancedTruncationResult bt = balanced_truncation(g, o);
    const StateSpace e_fl = error_system(g, fl.reduced), e_bt = error_system(g, bt.reduced);
    const CertifiedHinf in_fl = certified_band_norm(e_fl, band), in_bt = certified_band_norm(e_bt, band);
    const CertifiedHinf all_bt = certified_band_norm(e_bt, {all});
    std::printf("%-6s n %d -> %d: in 0..150 rad/s FL %.4g [<= %.6g] vs BT %.4g [<= %.6g]; all frequencies ", name.c_str(),
                g.n(), order, in_fl.lower, in_fl.upper, in_bt.lower, in_bt.upper);
    if (fl.reduced_stable) {
      const CertifiedHinf all_fl = certified_band_norm(e_fl, {all});
      std::printf("FL %.4g vs BT %.4g (bound %.4g)\n", all_fl.lower, all_bt.lower, bt.error_bound);
    } else {
      std::printf("FL unstable (max Re %.3g) vs BT %.4g\n", fl.reduced_max_real, all_bt.lower);
    }
    EXPECT_LT(in_fl.upper, in_bt.lower) << name << " r = " << order;
    EXPECT_LE(in_bt.upper, all_bt.upper * (1 + 1e-12));  // a band's norm is at most the whole axis's
    EXPECT_LT(fl.rel_residual_c, 1e-10);
    EXPECT_LT(fl.rel_residual_o, 1e-10);
  }
}

// A resonance at 7.3 rad/s: below it the band's norm is the value at the
// upper edge (|G| rises to the peak); a band holding it has the full norm.
TEST(CertifiedBandNorm, TakesTheEdgeOrThePeakAsTheBandHolds) {
  StateSpace s;
  s.A.resize(2, 2);
  s.A << 0, 1, -7.3 * 7.3, -2 * 0.01 * 7.3;
  s.B.resize(2, 1);
  s.B << 0, 7.3 * 7.3;
  s.C.resize(1, 2);
  s.C << 1, 0;
  s.D = Eigen::MatrixXd::Zero(1, 1);
  const FrequencyResponseEvaluator ev(s);
  const CertifiedHinf below = certified_band_norm(s, {FrequencyBand{0, 5}});
  const double at5 = std::abs(ev.evaluate(5.0)(0, 0));
  EXPECT_NEAR(below.lower, at5, 1e-12 * at5);
  EXPECT_GE(below.upper, at5);
  EXPECT_EQ(below.omega_peak, 5.0);
  const CertifiedHinf around = certified_band_norm(s, {FrequencyBand{0, 1}, FrequencyBand{6, 9}});
  const CertifiedHinf full = certified_hinf_norm(s);
  EXPECT_NEAR(around.lower, full.lower, 1e-7 * full.lower);
  EXPECT_GT(around.omega_peak, 6.0);
  // Above the peak, between two bands: the band's norm is at its lower edge.
  const CertifiedHinf above = certified_band_norm(s, {FrequencyBand{20, 30}});
  EXPECT_NEAR(above.lower, std::abs(ev.evaluate(20.0)(0, 0)), 1e-12);
  EXPECT_THAT([&] { certified_band_norm(s, {}); }, ::testing::ThrowsMessage<InvalidInput>(HasSubstr("no frequency band")));
  EXPECT_THAT([&] { certified_band_norm(s, {FrequencyBand{3, 2}}); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("band 3:2 is not 0 <= W1 < W2")));
}

// The reduce job with a band (ase-client reduce --band 0:150): the model it
// returns is the frequency-limited one, and the document certifies both
// methods in the band and over all frequencies.
TEST(FrequencyLimited, AReduceJobWithABandReturnsTheFrequencyLimitedModel) {
  const StateSpace g = assemble(generate_wing(wing_preset("goland")).model);
  ReduceJob job;
  job.options.order = 8;
  job.bands = {FrequencyBand{0, 150}};
  const ReduceJobResult res = run_reduce_job(g, job, nullptr, nullptr);
  const nlohmann::json& f = res.document["frequency_limited"];
  ASSERT_TRUE(f.is_object()) << res.document.dump().substr(0, 400);
  EXPECT_EQ(res.document["reduced_by"], "frequency_limited");
  const FrequencyLimitedResult direct = frequency_limited_truncation(g, job.bands, job.options);
  ASSERT_TRUE(res.reduced.has_value());
  const FrequencyResponseEvaluator a(*res.reduced), b(direct.reduced);
  for (double w : {0.0, 10.0, 100.0}) EXPECT_LT((a.evaluate(w) - b.evaluate(w)).norm(), 1e-9 * b.evaluate(w).norm());
  const nlohmann::json& in_fl = f["in_band"]["frequency_limited"];
  const nlohmann::json& in_bt = f["in_band"]["balanced"];
  ASSERT_TRUE(in_fl["certified"].get<bool>()) << in_fl.dump();
  ASSERT_TRUE(in_bt["certified"].get<bool>()) << in_bt.dump();
  EXPECT_LT(in_fl["upper"].get<double>(), in_bt["lower"].get<double>());
  EXPECT_LE(in_fl["omega_peak"].get<double>(), 150.0);
  // The in-band error of ordinary BT is at most its error over all
  // frequencies, which is its hinf_error.
  EXPECT_LE(in_bt["upper"].get<double>(),
            f["all_frequencies"]["balanced"]["upper"].get<double>() * (1 + 1e-12));
  EXPECT_NEAR(f["all_frequencies"]["balanced"]["lower"].get<double>(),
              res.document["hinf_error"]["lower"].get<double>(), 1e-6 * res.document["hinf_error"]["lower"].get<double>());
  // No order: refused by name.
  ReduceJob no_order;
  no_order.options.hsv_tol = 1.0;
  no_order.bands = job.bands;
  EXPECT_THAT([&] { run_reduce_job(g, no_order, nullptr, nullptr); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("reduce --band: give --order")));
}

TEST(FrequencyLimited, NamesBadInput) {
  const StateSpace s = test::random_stable_system(6, 1, 1, 5);
  BalancedTruncationOptions o;
  o.order = 2;
  EXPECT_THAT([&] { frequency_limited_truncation(s, {{0, 2}, {1, 3}}, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("bands 0:2 and 1:3 overlap")));
  EXPECT_THAT([&] { frequency_limited_truncation(s, {}, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("no frequency band")));
  StateSpace unstable = s;
  unstable.A(0, 0) += 50;
  EXPECT_THAT([&] { frequency_limited_truncation(unstable, {{0, 2}}, o); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("needs a stable model: 1 eigenvalue has Re >= 0")));
  BalancedTruncationOptions bound;
  bound.error_bound = 0.1;
  EXPECT_THAT([&] { frequency_limited_truncation(s, {{0, 2}}, bound); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("no a-priori error bound")));
  EXPECT_THAT([&] { parse_frequency_band("5"); }, ::testing::ThrowsMessage<InvalidInput>(HasSubstr("band '5': no ':'")));
  EXPECT_THAT([&] { parse_frequency_band("a:3"); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("'a' is not a number")));
  EXPECT_THAT([&] { parse_frequency_band("4:3"); },
              ::testing::ThrowsMessage<InvalidInput>(HasSubstr("W2 must be above W1")));
  const FrequencyBand b = parse_frequency_band("0:inf");
  EXPECT_EQ(b.low, 0);
  EXPECT_TRUE(std::isinf(b.high));
  StateSpace nan = s;
  nan.B(0, 0) = std::nan("");
  EXPECT_THROW(frequency_limited_truncation(nan, {{0, 2}}, o), InvalidInput);
}

}  // namespace
}  // namespace ase
