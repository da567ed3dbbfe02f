// NICONET benchmark models (Chahlaoui & Van Dooren, SLICOT Working Note
// 2002-2): Hankel singular values against the stored `hsv`, and the a-priori
// error bound ||G - G_r||_inf <= 2 sum(tail) at orders 10 and 20.

#include <gtest/gtest.h>

#include "reduction/balanced_truncation.h"
#include "reduction/frequency_response.h"
#include "support/test_data.h"

namespace ase {
namespace {

class Niconet : public ::testing::TestWithParam<const char*> {};

TEST_P(Niconet, HankelValuesMatchStoredHsvAndErrorBoundHolds) {
  const std::string name = GetParam();
  ASE_REQUIRE_DATA("niconet/" + name + ".mat");
  const ModelFile mf = test::load_niconet(name);
  ASSERT_TRUE(mf.reference_hsv.has_value()) << name << " stores no hsv";
  const Eigen::VectorXd& ref = *mf.reference_hsv;
  for (int r : {10, 20}) {
    BalancedTruncationOptions o;
    o.order = r;
    const BalancedTruncationResult res = balanced_truncation(mf.sys, o);
    ASSERT_EQ(res.unstable_states, 0) << name;
    if (r == 10) {
      const double s1 = ref(0);
      int checked = 0;
      for (int i = 0; i < std::min<Eigen::Index>(ref.size(), res.hsv.size()); ++i) {
        const double relerr = std::abs(res.hsv(i) - ref(i)) / ref(i);
        if (ref(i) >= 1e-3 * s1) {
          EXPECT_LT(relerr, 1e-7) << name << " sigma_" << i << " = " << ref(i);
          ++checked;
        } else if (ref(i) >= 1e-6 * s1) {
          EXPECT_LT(relerr, 1e-5) << name << " sigma_" << i << " = " << ref(i);
          ++checked;
        }
      }
      EXPECT_GT(checked, 0);
      RecordProperty("hsv_checked", checked);
    }
    // ||G - G_r||_inf on the balanced error system (no cancellation between
    // |G| ~ 1e7 and |G_r| at resonances, which a plain difference suffers).
    const int kept = res.stable_kept;  // r, unless capped at the minimal order
    const HinfEstimate e = estimate_truncation_error(res.balanced_stable, kept,
                                                     default_frequency_grid(res.stable_part, 400));
    // G and its minimal-order balanced realization differ by at most
    // 2 * sum of the HSVs below n*eps*sigma_1.
    const double below_minimal = 2 * res.hsv.tail(res.hsv.size() - res.minimal_order).sum();
    EXPECT_LE(e.value, res.error_bound * (1 + 1e-8) + below_minimal) << name << " r = " << r;
    // And the plain difference agrees wherever it is above its noise floor.
    const HinfEstimate d = estimate_hinf_error(res.stable_part, res.reduced_stable_part,
                                               default_frequency_grid(res.stable_part, 400));
    EXPECT_LE(e.value, d.value * (1 + 1e-3) + 1e-9 * estimate_hinf_norm(res.stable_part, default_frequency_grid(res.stable_part, 100)).value);
    if (kept < res.minimal_order) {
      EXPECT_GE(e.value, res.hsv(kept) * (1 - 1e-3)) << name << " r = " << r;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Models, Niconet,
                         ::testing::Values("building", "CDplayer", "heat-cont", "random", "iss",
                                           "beam"),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (char& c : s)
                             if (c == '-') c = '_';
                           return s;
                         });

}  // namespace
}  // namespace ase
