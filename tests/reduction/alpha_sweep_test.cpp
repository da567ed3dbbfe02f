#include "reduction/alpha_sweep.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"
#include "support/test_models.h"
#include "reduction/time_scaling.h"

namespace ase {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(AlphaSweep, LogGridAndRecommendedAlphaFollowTheDocumentedCriterion) {
  AlphaSweepOptions o;
  o.alpha_min = 1;
  o.alpha_max = 1e5;
  o.points = 11;
  const AlphaSweepResult r = alpha_sweep(test::hammerand3(), o);
  ASSERT_EQ(r.points.size(), 11u);
  EXPECT_NEAR(r.points[5].alpha, std::sqrt(1e5), 1e-9 * std::sqrt(1e5));
  // The recommended alpha minimizes max(eps_c, eps_o) up to the factor-2 tie rule.
  double best = 1e300;
  for (const AlphaPoint& p : r.points) best = std::min(best, std::max(p.eps_c, p.outputs[0].eps_o));
  const AlphaPoint* rec = nullptr;
  for (const AlphaPoint& p : r.points)
    if (p.alpha == r.recommended_alpha) rec = &p;
  ASSERT_NE(rec, nullptr);
  EXPECT_LE(std::max(rec->eps_c, rec->outputs[0].eps_o), 2 * best);
  // cond(A~) falls by orders of magnitude from alpha = 1 (the paper's point).
  EXPECT_GT(r.points.front().cond_A_tilde / r.points[6].cond_A_tilde, 1e5);
  // Every point's relative residual is at round-off level.
  for (const AlphaPoint& p : r.points) {
    EXPECT_LT(p.rel_residual_c, 100 * test::eps()) << p.alpha;
    EXPECT_LT(p.outputs[0].rel_residual_o, 100 * test::eps()) << p.alpha;
    ASSERT_TRUE(p.sensitivity.has_value());
    EXPECT_LE(p.sensitivity->lhs, p.sensitivity->rhs);
  }
}

TEST(AlphaSweep, ParallelSweepEqualsSerialSweep) {
  const StateSpace s = test::random_stable_system(30, 2, 2, 3);
  AlphaSweepOptions o;
  o.alphas = {0.1, 1, 10, 100, 1000};
  o.sensitivity = false;
  ThreadPool pool(2, false);
  const AlphaSweepResult a = alpha_sweep(s, o, &pool);
  const AlphaSweepResult b = alpha_sweep(s, o, nullptr);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].alpha, b.points[i].alpha);
    EXPECT_EQ(a.points[i].eps_c, b.points[i].eps_c);
    EXPECT_EQ(a.points[i].cond_A_tilde, b.points[i].cond_A_tilde);
  }
  EXPECT_EQ(a.recommended_alpha, b.recommended_alpha);
}

TEST(AlphaSweep, EvaluatesEveryRequestedOutputKind) {
  const StateSpace s = test::hammerand3();
  AlphaSweepOptions o;
  o.alphas = {1, 100, 1e4};
  o.output_kinds = {OutputKind::kDisplacement, OutputKind::kVelocity, OutputKind::kAcceleration};
  const AlphaSweepResult r = alpha_sweep(s, o);
  for (const AlphaPoint& p : r.points) {
    ASSERT_EQ(p.outputs.size(), 3u);
    EXPECT_EQ(p.outputs[2].kind, OutputKind::kAcceleration);
    // HSVs in original units do not depend on alpha: compare with alpha = 1.
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(p.outputs[k].hsv(i) / r.points[0].outputs[k].hsv(i), 1.0, 1e-7);
  }
}

TEST(AlphaSweep, RejectsBadAlphas) {
  AlphaSweepOptions o;
  o.alphas = {1.0, -2.0};
  EXPECT_THAT([&] { alpha_sweep(test::hammerand3(), o); },
              ThrowsMessage<InvalidInput>(HasSubstr("positive and finite, got -2")));
  AlphaSweepOptions g;
  g.alpha_min = 10;
  g.alpha_max = 1;
  EXPECT_THAT([&] { alpha_sweep(test::hammerand3(), g); },
              ThrowsMessage<InvalidInput>(HasSubstr("alpha_min <= alpha_max")));
}

TEST(AlphaSweep, CancellationStopsTheSweep) {
  std::atomic<bool> cancel{true};
  JobControl ctl;
  ctl.cancel = &cancel;
  AlphaSweepOptions o;
  EXPECT_THROW(alpha_sweep(test::hammerand3(), o, nullptr, &ctl), Cancelled);
}

TEST(AlphaSweep, ReportsProgressUpToOne) {
  std::vector<double> seen;
  std::mutex mu;
  JobControl ctl;
  ctl.progress = [&](double f, const std::string&) {
    std::lock_guard<std::mutex> lock(mu);
    seen.push_back(f);
  };
  AlphaSweepOptions o;
  o.points = 4;
  ThreadPool pool(2, false);
  alpha_sweep(test::hammerand3(), o, &pool, &ctl);
  ASSERT_EQ(seen.size(), 4u);
  EXPECT_DOUBLE_EQ(*std::max_element(seen.begin(), seen.end()), 1.0);
}

}  // namespace
}  // namespace ase
