// The LAPACK wrappers of linalg/lapack.h that have no other direct test: the
// partial SVD (DGEBRD + DBDSQR + DBDSVDX + DORMBR), the thin Q, and the
// eigenvalue routines (DGEEV, DGGEV), against DGESDD, Eigen, and matrices
// with a known spectrum.

#include "linalg/lapack.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "core/blas_threads.h"
#include "core/errors.h"
#include "support/test_models.h"

namespace ase {
namespace {

const double eps = test::eps();

/// Q diag(s) W^T with random orthogonal Q (m x n) and W (n x n).
Eigen::MatrixXd with_singular_values(int m, const Eigen::VectorXd& s, std::mt19937& rng) {
  const int n = static_cast<int>(s.size());
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(test::gaussian(m, n, rng)).householderQ() *
                            Eigen::MatrixXd::Identity(m, n);
  const Eigen::MatrixXd W = Eigen::HouseholderQR<Eigen::MatrixXd>(test::gaussian(n, n, rng)).householderQ();
  return Q * s.asDiagonal() * W.transpose();
}

void expect_leading_vectors(const Eigen::MatrixXd& M, const lapack::PartialSvd& p, const Eigen::VectorXd& ref,
                            int k, lapack::PartialSvd::VectorMethod method);

void expect_partial_svd_of(const Eigen::MatrixXd& M, int k) {
  const int n = static_cast<int>(M.cols());
  const lapack::PartialSvd p(M);
  const Eigen::VectorXd ref = lapack::singular_values(M);
  ASSERT_EQ(p.values().size(), n);
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(p.values()(i), ref(i), 10 * n * eps * ref(0)) << "sigma_" << i + 1;
    if (i > 0) {
      EXPECT_LE(p.values()(i), p.values()(i - 1));
    }
  }
  for (const auto method : {lapack::PartialSvd::VectorMethod::kBisection,
                            lapack::PartialSvd::VectorMethod::kDivideAndConquer}) {
    SCOPED_TRACE(method == lapack::PartialSvd::VectorMethod::kBisection ? "DBDSVDX" : "DBDSDC");
    expect_leading_vectors(M, p, ref, k, method);
  }
}

void expect_leading_vectors(const Eigen::MatrixXd& M, const lapack::PartialSvd& p, const Eigen::VectorXd& ref,
                            int k, lapack::PartialSvd::VectorMethod method) {
  const int n = static_cast<int>(M.cols());
  Eigen::MatrixXd U, V;
  p.leading_vectors(k, &U, &V, method);
  ASSERT_EQ(U.rows(), M.rows());
  ASSERT_EQ(U.cols(), k);
  ASSERT_EQ(V.rows(), n);
  ASSERT_EQ(V.cols(), k);
  if (k == 0) return;
  const double tol = 10 * n * eps;
  // M V = U S column by column, relative to ||M||, and orthonormal columns.
  const Eigen::MatrixXd R = M * V - U * p.values().head(k).asDiagonal();
  EXPECT_LT(R.colwise().norm().maxCoeff(), tol * ref(0));
  EXPECT_LT((U.transpose() * U - Eigen::MatrixXd::Identity(k, k)).norm(), tol);
  EXPECT_LT((V.transpose() * V - Eigen::MatrixXd::Identity(k, k)).norm(), tol);
  // The same leading subspace as DGESDD's (so that clusters and signs do not
  // matter), to the accuracy the gap allows: eps ||M|| / (sigma_k - sigma_k+1).
  const lapack::Svd full = lapack::svd(M);
  const Eigen::MatrixXd Uref = full.U.leftCols(k);
  const double gap = k < n ? ref(k - 1) - ref(k) : ref(k - 1);
  EXPECT_LT((U - Uref * (Uref.transpose() * U)).norm(), 100 * n * eps * ref(0) / gap);
}

TEST(SingleThreadedBlas, ScopesOpenedAndClosedOnTwoThreadsInAnyOrderRestoreTheCount) {
  // The scopes are counted: OpenBLAS has one process-wide thread count, and a
  // scope closed by one thread must not restore it under another's open one.
  lapack::set_blas_threads(2);
  auto first = std::make_unique<lapack::SingleThreadedBlas>();
  EXPECT_EQ(lapack::blas_threads(), 1);
  std::unique_ptr<lapack::SingleThreadedBlas> second;
  std::thread([&] { second = std::make_unique<lapack::SingleThreadedBlas>(); }).join();
  first.reset();  // the first to open closes first: the other is still open
  EXPECT_EQ(lapack::blas_threads(), 1);
  std::thread([&] { second.reset(); }).join();
  EXPECT_EQ(lapack::blas_threads(), 2);
  {
    const lapack::SingleThreadedBlas again;  // and a later scope saves the count anew
    EXPECT_EQ(lapack::blas_threads(), 1);
  }
  EXPECT_EQ(lapack::blas_threads(), 2);
}

TEST(PartialSvd, GradedSquareMatrixMatchesDgesdd) {
  std::mt19937 rng(7);
  const int n = 150;
  Eigen::VectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = std::pow(10.0, -12.0 * i / (n - 1));  // 1 down to 1e-12
  expect_partial_svd_of(with_singular_values(n, s, rng), 20);
}

TEST(PartialSvd, TallGaussianMatrixEveryVector) {
  std::mt19937 rng(8);
  expect_partial_svd_of(test::gaussian(90, 60, rng), 60);
}

TEST(PartialSvd, ClusteredValuesKeepOrthogonalVectors) {
  // sigma = 1 (x 10), 0.5 (x 10), then a geometric tail: the leading 20
  // vectors span two 10-dimensional clusters, resolved only as subspaces.
  std::mt19937 rng(9);
  const int n = 80;
  Eigen::VectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = i < 10 ? 1.0 : i < 20 ? 0.5 : 0.4 * std::pow(0.8, i - 20);
  expect_partial_svd_of(with_singular_values(n, s, rng), 20);
}

TEST(PartialSvd, BidiagonalThatSplitsBelowRoundoff) {
  // Singular values from 1 down to 1e-40: the bidiagonal form has entries
  // below DBDSVDX's threshold, which splits it into blocks (the case of a
  // Gramian factor product with fast-decaying HSVs).
  std::mt19937 rng(13);
  const int n = 120;
  Eigen::VectorXd s(n);
  for (int i = 0; i < n; ++i) s(i) = std::pow(10.0, -40.0 * i / (n - 1));
  expect_partial_svd_of(with_singular_values(n, s, rng), 10);
  expect_partial_svd_of(with_singular_values(n, s, rng), 37);
}

TEST(PartialSvd, NoVectorsAndBadArguments) {
  std::mt19937 rng(10);
  expect_partial_svd_of(test::gaussian(12, 12, rng), 0);
  const lapack::PartialSvd p(test::gaussian(5, 5, rng));
  Eigen::MatrixXd U, V;
  EXPECT_THROW(p.leading_vectors(6, &U, &V), InvalidInput);
  EXPECT_THROW(p.leading_vectors(-1, &U, &V), InvalidInput);
  EXPECT_THROW(lapack::PartialSvd(test::gaussian(4, 5, rng)), InvalidInput);
}

TEST(TriangularProduct, LeftAndRightMatchTheDenseProducts) {
  // DTRMM reads only T's own triangle: the other is filled with garbage.
  std::mt19937 rng(5);
  const Eigen::MatrixXd M = test::gaussian(7, 7, rng), B = test::gaussian(7, 4, rng);
  for (bool upper : {true, false}) {
    Eigen::MatrixXd T = upper ? Eigen::MatrixXd(M.triangularView<Eigen::Upper>())
                              : Eigen::MatrixXd(M.triangularView<Eigen::Lower>());
    Eigen::MatrixXd garbage = T;
    if (upper) garbage.triangularView<Eigen::StrictlyLower>().setConstant(1e300);
    else garbage.triangularView<Eigen::StrictlyUpper>().setConstant(1e300);
    for (bool transpose : {false, true}) {
      Eigen::MatrixXd got = B;
      lapack::multiply_by_triangular_left(got, garbage, upper, transpose);
      const Eigen::MatrixXd want = transpose ? Eigen::MatrixXd(T.transpose() * B) : Eigen::MatrixXd(T * B);
      EXPECT_LT((got - want).norm(), 10 * eps * T.norm() * B.norm());
    }
    Eigen::MatrixXd got = B.transpose();
    lapack::multiply_by_triangular_right(got, garbage, upper);
    EXPECT_LT((got - B.transpose() * T).norm(), 10 * eps * T.norm() * B.norm());
  }
  Eigen::MatrixXd wrong = B;
  EXPECT_THAT([&] { lapack::multiply_by_triangular_left(wrong, M.topRows(4), true, false); },
              ::testing::ThrowsMessage<InvalidInput>(::testing::HasSubstr("T is 4x7, B 7x4")));
}

TEST(QrQ, OrthonormalBasisOfTheRange) {
  std::mt19937 rng(11);
  const Eigen::MatrixXd M = test::gaussian(70, 12, rng);
  const Eigen::MatrixXd Q = lapack::qr_q(M);
  ASSERT_EQ(Q.rows(), 70);
  ASSERT_EQ(Q.cols(), 12);
  EXPECT_LT((Q.transpose() * Q - Eigen::MatrixXd::Identity(12, 12)).norm(), 100 * eps);
  EXPECT_LT((M - Q * (Q.transpose() * M)).norm(), 100 * eps * M.norm());  // range(M) = range(Q)
}

/// max over `want` of the distance to the nearest of `got` (same sizes).
double spectrum_distance(const std::vector<std::complex<double>>& got, const std::vector<std::complex<double>>& want) {
  EXPECT_EQ(got.size(), want.size());
  double worst = 0;
  for (auto w : want) {
    double best = INFINITY;
    for (auto g : got) best = std::min(best, std::abs(g - w));
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(Eigenvalues, KnownSpectrumUnderASimilarity) {
  // Block diagonal with -1, -2 and the pair -0.5 +- 3i, under a random similarity.
  std::mt19937 rng(12);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(4, 4);
  D(0, 0) = -1;
  D(1, 1) = -2;
  D(2, 2) = D(3, 3) = -0.5;
  D(2, 3) = 3;
  D(3, 2) = -3;
  const Eigen::MatrixXd S = test::gaussian(4, 4, rng) + 4 * Eigen::MatrixXd::Identity(4, 4);
  const Eigen::MatrixXd M = S * D * S.inverse();
  const Eigen::VectorXcd ev = lapack::eigenvalues(M);
  const std::vector<std::complex<double>> want = {{-1, 0}, {-2, 0}, {-0.5, 3}, {-0.5, -3}};
  EXPECT_LT(spectrum_distance({ev.data(), ev.data() + ev.size()}, want), 1e-12 * M.norm());
  // Generalized: (S D, S) has the same eigenvalues; a singular B gives beta = 0.
  const lapack::GeneralizedEigenvalues ge = lapack::generalized_eigenvalues(S * D, S);
  std::vector<std::complex<double>> gen;
  for (int i = 0; i < 4; ++i) gen.push_back(ge.alpha(i) / ge.beta(i));
  EXPECT_LT(spectrum_distance(gen, want), 1e-12 * M.norm());
  Eigen::MatrixXd Bs = Eigen::MatrixXd::Identity(4, 4);
  Bs(3, 3) = 0;
  const lapack::GeneralizedEigenvalues inf = lapack::generalized_eigenvalues(D, Bs);
  EXPECT_EQ((inf.beta.array().abs() < 1e-14).count(), 1);
  EXPECT_THROW(lapack::eigenvalues(Eigen::MatrixXd::Zero(3, 2)), InvalidInput);
}

}  // namespace
}  // namespace ase
