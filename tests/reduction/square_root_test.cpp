#include "reduction/square_root.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

#include "core/errors.h"
#include "linalg/lapack.h"
#include "reduction/balanced_truncation.h"
#include "reduction/gramians.h"
#include "sparse/lowrank_balanced_truncation.h"
#include "support/test_models.h"

namespace ase {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

const Eigen::VectorXd kSigma = (Eigen::VectorXd(6) << 8, 4, 2, 1, 0.5, 0.25).finished();

TEST(SquareRoot, OrderRuleHonoursEachRuleAndItsPriority) {
  std::string notes;
  EXPECT_EQ(select_order(kSigma, {3, std::nullopt, std::nullopt}, 0, 6, &notes), 3);
  EXPECT_EQ(select_order(kSigma, {3, std::nullopt, std::nullopt}, 2, 6, &notes), 1);  // 2 kept exactly
  EXPECT_EQ(select_order(kSigma, {std::nullopt, 1.5, std::nullopt}, 0, 6, &notes), 3);
  EXPECT_EQ(select_order(kSigma, {std::nullopt, 100.0, std::nullopt}, 0, 6, &notes), 0);
  // Tails 2*(0.25) = 0.5, 2*(0.75) = 1.5, 2*(1.75) = 3.5: a bound of 1.5 keeps 4.
  EXPECT_EQ(select_order(kSigma, {std::nullopt, std::nullopt, 1.5}, 0, 6, &notes), 4);
  EXPECT_EQ(select_order(kSigma, {std::nullopt, std::nullopt, 1.4999}, 0, 6, &notes), 5);
  EXPECT_EQ(select_order(kSigma, {std::nullopt, std::nullopt, 0.0}, 0, 6, &notes), 6);
  EXPECT_EQ(select_order(kSigma, {std::nullopt, std::nullopt, 1e9}, 0, 6, &notes), 0);
  // order wins over the others.
  EXPECT_EQ(select_order(kSigma, {2, 0.0, 0.0}, 0, 6, &notes), 2);
  EXPECT_TRUE(notes.empty()) << notes;
}

TEST(SquareRoot, OrderIsCappedAtTheRankAndTheCapIsNoted) {
  std::string notes;
  EXPECT_EQ(select_order(kSigma, {5, std::nullopt, std::nullopt}, 0, 3, &notes), 3);
  EXPECT_THAT(notes, HasSubstr("kept 3 instead of 5"));
  notes.clear();
  EXPECT_EQ(select_order(kSigma, {9, std::nullopt, std::nullopt}, 0, 6, &notes), 6);
  EXPECT_THAT(notes, HasSubstr("order 9 exceeds"));
  EXPECT_THAT([] { select_order(kSigma, {1, std::nullopt, std::nullopt}, 2, 6, nullptr); },
              ThrowsMessage<InvalidInput>(HasSubstr("order 1 is below the number of unstable states (2)")));
}

TEST(SquareRoot, BoundAndNumericalRank) {
  EXPECT_DOUBLE_EQ(truncation_bound(kSigma, 4), 2 * 0.75);
  EXPECT_DOUBLE_EQ(truncation_bound(kSigma, 6), 0.0);
  EXPECT_EQ(numerical_rank(kSigma), 6);
  Eigen::VectorXd s = kSigma;
  s(5) = 1e-17;  // below 6 eps * 8 = 1.07e-14
  s(4) = 1e-13;  // above
  EXPECT_EQ(numerical_rank(s), 5);
  EXPECT_EQ(numerical_rank(Eigen::VectorXd()), 0);
}

// The bases of a stable model's Gramian factors: T_l^T T_r = I and both
// Gramians of the projected model equal diag(sigma_1..sigma_k), to a few
// hundred eps relative to sigma_1 (the invariant square-root BT rests on).
TEST(SquareRoot, BasesBalanceTheProjectedModel) {
  const StateSpace s = test::random_stable_system(30, 2, 3, 7);
  const lapack::RealSchur schur = lapack::real_schur(s.A);
  const GramianResult g = compute_gramians(schur, s.A, s.B, s.C);
  const int k = 8;
  const SquareRootBases b = square_root_bases(g.L_c, g.L_o, g.U_h, g.V_h, g.hsv, k);
  const double eps = std::numeric_limits<double>::epsilon();
  EXPECT_LT((b.T_l.transpose() * b.T_r - Eigen::MatrixXd::Identity(k, k)).norm(), 1e3 * eps * g.hsv(0) / g.hsv(k - 1));
  const Eigen::MatrixXd Wc = b.T_l.transpose() * g.W_c * b.T_l;  // projected controllability Gramian
  const Eigen::MatrixXd Wo = b.T_r.transpose() * g.W_o * b.T_r;
  const Eigen::MatrixXd S = g.hsv.head(k).asDiagonal();
  EXPECT_LT((Wc - S).norm(), 1e-10 * g.hsv(0));
  EXPECT_LT((Wo - S).norm(), 1e-10 * g.hsv(0));
}

// The dense and the low-rank reductors share the rule: on the same model
// (sparse form of a dense one) and the same error bound they pick the same
// order, and their HSVs agree to the ADI tolerance.
TEST(SquareRoot, DenseAndLowRankPickTheSameOrderFromOneBound) {
  const StateSpace s = test::random_stable_system(40, 2, 2, 11);
  BalancedTruncationOptions dense;
  dense.error_bound = 1e-3;
  const BalancedTruncationResult d = balanced_truncation(s, dense);
  SparseDescriptorModel m;
  m.A = s.A.sparseView();
  m.B = s.B;
  m.C = s.C;
  m.D = s.D;
  LowRankBalancedTruncationOptions lr;
  lr.error_bound = 1e-3;
  lr.adi.tol = 1e-13;
  const LowRankBalancedTruncationResult l = lowrank_balanced_truncation(m, lr);
  EXPECT_EQ(l.order, d.order);
  const int n = static_cast<int>(std::min(l.hsv.size(), d.hsv.size()));
  ASSERT_GE(n, d.order + 1);
  EXPECT_LT((l.hsv.head(d.order + 1) - d.hsv.head(d.order + 1)).cwiseAbs().maxCoeff(), 1e-8 * d.hsv(0));
  EXPECT_LE(d.error_bound, 1e-3);
  EXPECT_LE(l.error_bound, 1e-3 + 1e-8 * d.hsv(0));
}

}  // namespace
}  // namespace ase
