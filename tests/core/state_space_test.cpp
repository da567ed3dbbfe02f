#include "core/state_space.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/thread_pool.h"

namespace ase {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

TEST(StateSpace, DefaultsDToZero) {
  const StateSpace s = make_state_space(Eigen::MatrixXd::Identity(2, 2) * -1,
                                        Eigen::MatrixXd::Ones(2, 3), Eigen::MatrixXd::Ones(4, 2));
  EXPECT_EQ(s.D.rows(), 4);
  EXPECT_EQ(s.D.cols(), 3);
  EXPECT_EQ(s.D.norm(), 0.0);
}

TEST(StateSpace, RejectsWrongShapesNamingTheMatrix) {
  const Eigen::MatrixXd A = -Eigen::MatrixXd::Identity(4, 4);
  EXPECT_THAT([&] { make_state_space(A, Eigen::MatrixXd::Ones(3, 1), Eigen::MatrixXd::Ones(1, 4)); },
              ThrowsMessage<InvalidInput>(HasSubstr("B has 3 rows, A has 4")));
  EXPECT_THAT([&] { make_state_space(A, Eigen::MatrixXd::Ones(4, 1), Eigen::MatrixXd::Ones(1, 3)); },
              ThrowsMessage<InvalidInput>(HasSubstr("C has 3 columns")));
  EXPECT_THAT([&] { make_state_space(Eigen::MatrixXd::Ones(2, 3), Eigen::MatrixXd::Ones(2, 1), Eigen::MatrixXd::Ones(1, 3)); },
              ThrowsMessage<InvalidInput>(HasSubstr("A must be square")));
  EXPECT_THAT([&] { make_state_space(A, Eigen::MatrixXd::Ones(4, 1), Eigen::MatrixXd::Ones(1, 4), Eigen::MatrixXd::Ones(2, 2)); },
              ThrowsMessage<InvalidInput>(HasSubstr("D is 2 x 2, expected 1 x 1")));
  EXPECT_THAT([&] { make_state_space(Eigen::MatrixXd(), Eigen::MatrixXd(), Eigen::MatrixXd()); },
              ThrowsMessage<InvalidInput>(HasSubstr("empty")));
  EXPECT_THAT([&] { make_state_space(A, Eigen::MatrixXd::Ones(4, 1), Eigen::MatrixXd::Ones(1, 4), {}, {StateKind::kVelocity}); },
              ThrowsMessage<InvalidInput>(HasSubstr("1 state kinds given for 4 states")));
}

TEST(StateSpace, RejectsNonFiniteEntriesNamingThePosition) {
  Eigen::MatrixXd B = Eigen::MatrixXd::Ones(2, 1);
  B(1, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THAT([&] { make_state_space(-Eigen::MatrixXd::Identity(2, 2), B, Eigen::MatrixXd::Ones(1, 2)); },
              ThrowsMessage<InvalidInput>(HasSubstr("B(1,0) is infinite")));
}

TEST(StateSpace, ParsesKindsAndRejectsUnknownOnes) {
  EXPECT_EQ(parse_state_kind("lag"), StateKind::kLag);
  EXPECT_EQ(parse_state_kind("aerodynamic_lag"), StateKind::kLag);
  EXPECT_EQ(time_derivative_order(StateKind::kVelocity), 1);
  EXPECT_EQ(time_derivative_order(StateKind::kLag), 0);
  EXPECT_EQ(parse_output_kind(to_string(OutputKind::kAcceleration)), OutputKind::kAcceleration);
  EXPECT_THAT([] { parse_state_kind("speed"); },
              ThrowsMessage<InvalidInput>(HasSubstr("unknown state kind 'speed'")));
}

TEST(ThreadPool, ParallelForRunsEveryIndexOnceAndPropagatesErrors) {
  ThreadPool pool(2, false);
  std::vector<int> hits(100, 0);
  pool.parallel_for(100, [&](int i) { hits[i] += 1; });
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_THROW(pool.parallel_for(10, [](int i) { if (i == 7) throw InvalidInput("seven"); }),
               InvalidInput);
  // Nested use from a pool thread runs inline instead of deadlocking.
  auto f = pool.submit([&] {
    int sum = 0;
    pool.parallel_for(5, [&](int i) { sum += i; });
    return sum;
  });
  EXPECT_EQ(f.get(), 10);
}

}  // namespace
}  // namespace ase
