#include "reduction/parametric.h"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "core/errors.h"

namespace ase {

namespace {

Eigen::MatrixXd concatenated(const std::vector<Eigen::MatrixXd>& factors, const char* which, Eigen::Index n) {
  Eigen::Index cols = 0;
  for (const auto& f : factors) cols += f.cols();
  Eigen::MatrixXd X(n, cols);
  Eigen::Index at = 0;
  for (size_t i = 0; i < factors.size(); ++i) {
    if (factors[i].rows() != n) {
      throw InvalidInput(std::string("global_basis: ") + which + "[" + std::to_string(i) + "] has " +
                         std::to_string(factors[i].rows()) + " rows, expected " + std::to_string(n));
    }
    X.middleCols(at, factors[i].cols()) = factors[i];
    at += factors[i].cols();
  }
  return X;
}

}  // namespace

GlobalBasis global_basis(const std::vector<Eigen::MatrixXd>& Lc, const std::vector<Eigen::MatrixXd>& Lo, int r) {
  if (Lc.empty() || Lc.size() != Lo.size()) {
    throw InvalidInput("global_basis: " + std::to_string(Lc.size()) + " controllability and " +
                       std::to_string(Lo.size()) + " observability factors (expected the same number, at least one)");
  }
  const Eigen::Index n = Lc.front().rows();
  if (r < 1 || r > n) throw InvalidInput("global_basis: r = " + std::to_string(r) + " is not in [1, " + std::to_string(n) + "]");
  Eigen::MatrixXd Xc = concatenated(Lc, "Lc", n), Xo = concatenated(Lo, "Lo", n);
  if (Xc.cols() != Xo.cols()) {
    throw InvalidInput("global_basis: " + std::to_string(Xc.cols()) + " controllability columns, " +
                       std::to_string(Xo.cols()) + " observability columns");
  }
  // More columns than states (many points of a small model): each factor
  // compressed to an n x n one of the same Gramian, X^T = Q R (Householder,
  // LAPACK dgeqrf's algorithm) so X X^T = R^T R and X is replaced by R^T.
  // The Hankel singular values of (P, Q) and the pair they give are those
  // of the uncompressed factors; the SVD below is then n x n, not K x K
  // (200 points of a 20-state model: K = 4000, 8.9 s -> milliseconds).
  if (Xc.cols() > n) {
    auto compressed = [n](const Eigen::MatrixXd& X) {
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(X.transpose());
      return Eigen::MatrixXd(qr.matrixQR().topRows(n).triangularView<Eigen::Upper>().transpose());
    };
    Xc = compressed(Xc);
    Xo = compressed(Xo);
  }
  // The square-root method on the summed Gramians: X_o^T X_c = U S Z^T.
  Eigen::BDCSVD<Eigen::MatrixXd> svd(Xo.transpose() * Xc, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& S = svd.singularValues();
  if (S.size() < r || !(S(r - 1) > 1e3 * std::numeric_limits<double>::epsilon() * S(0))) {
    throw NumericalError("global_basis: the summed Gramians have fewer than r = " + std::to_string(r) +
                         " nonzero Hankel singular values (give each point more columns, or a lower order)");
  }
  const Eigen::VectorXd s_inv_half = S.head(r).array().rsqrt();
  GlobalBasis g;
  g.V = Xc * svd.matrixV().leftCols(r) * s_inv_half.asDiagonal();
  g.W = Xo * svd.matrixU().leftCols(r) * s_inv_half.asDiagonal();
  g.sigma = S / static_cast<double>(Lc.size());
  return g;
}

StateSpace project(const StateSpace& sys, const Eigen::MatrixXd& V, const Eigen::MatrixXd& W) {
  if (V.rows() != sys.n() || W.rows() != sys.n() || V.cols() != W.cols()) {
    throw InvalidInput("project: V is " + std::to_string(V.rows()) + " x " + std::to_string(V.cols()) + ", W is " +
                       std::to_string(W.rows()) + " x " + std::to_string(W.cols()) + ", the model has " +
                       std::to_string(sys.n()) + " states");
  }
  StateSpace r;
  r.A = W.transpose() * sys.A * V;
  r.B = W.transpose() * sys.B;
  r.C = sys.C * V;
  r.D = sys.D;
  r.name = sys.name;
  r.output_kind = sys.output_kind;
  return r;
}

StateSpace interpolate(const std::vector<double>& grid, const std::vector<StateSpace>& family, double p,
                       Interpolation method) {
  const size_t N = grid.size();
  if (N != family.size() || N < (method == Interpolation::kCubic ? 3u : 2u)) {
    throw InvalidInput("interpolate: " + std::to_string(N) + " grid points for " + std::to_string(family.size()) +
                       " models (at least " + (method == Interpolation::kCubic ? "3" : "2") + ", the same number)");
  }
  for (size_t k = 1; k < N; ++k) {
    if (!(grid[k] > grid[k - 1])) throw InvalidInput("interpolate: the grid is not strictly ascending at " + std::to_string(k));
  }
  if (!(p >= grid.front() && p <= grid.back())) {
    throw InvalidInput("interpolate: p = " + std::to_string(p) + " is outside the grid [" + std::to_string(grid.front()) +
                       ", " + std::to_string(grid.back()) + "]");
  }
  const StateSpace& f0 = family.front();
  const Eigen::Index n = f0.n(), m = f0.m(), q = f0.p();
  const Eigen::Index L = (n + q) * (n + m);
  // Row k: [A B; C D] of model k, column-major.
  Eigen::MatrixXd Y(N, L);
  for (size_t k = 0; k < N; ++k) {
    const StateSpace& s = family[k];
    if (s.n() != n || s.m() != m || s.p() != q) throw InvalidInput("interpolate: model " + std::to_string(k) + " has another size");
    Eigen::MatrixXd S(n + q, n + m);
    S << s.A, s.B, s.C, s.D;
    Y.row(k) = Eigen::Map<const Eigen::RowVectorXd>(S.data(), L);
  }
  size_t k = std::upper_bound(grid.begin(), grid.end(), p) - grid.begin();
  k = std::min(std::max<size_t>(k, 1), N - 1);  // p in [grid[k-1], grid[k]]
  const double h = grid[k] - grid[k - 1], t = (p - grid[k - 1]) / h;
  Eigen::RowVectorXd y = (1 - t) * Y.row(k - 1) + t * Y.row(k);
  if (method == Interpolation::kCubic) {
    // Natural spline: second derivatives M_0 = M_{N-1} = 0 and, inside,
    // h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}).
    Eigen::MatrixXd Mdd = Eigen::MatrixXd::Zero(N, L);
    if (N > 2) {
      const size_t K = N - 2;
      Eigen::MatrixXd T = Eigen::MatrixXd::Zero(K, K), R(K, L);
      for (size_t i = 1; i + 1 < N; ++i) {
        const double h0 = grid[i] - grid[i - 1], h1 = grid[i + 1] - grid[i];
        T(i - 1, i - 1) = 2 * (h0 + h1);
        if (i > 1) T(i - 1, i - 2) = h0;
        if (i + 2 < N) T(i - 1, i) = h1;
        R.row(i - 1) = 6 * ((Y.row(i + 1) - Y.row(i)) / h1 - (Y.row(i) - Y.row(i - 1)) / h0);
      }
      Mdd.middleRows(1, K) = T.partialPivLu().solve(R);
    }
    // The spline on [grid[k-1], grid[k]]: the linear part plus the curvature terms.
    y += (h * h / 6.0) * (((1 - t) * (1 - t) * (1 - t) - (1 - t)) * Mdd.row(k - 1) + (t * t * t - t) * Mdd.row(k));
  }
  Eigen::MatrixXd S = Eigen::Map<const Eigen::MatrixXd>(y.data(), n + q, n + m);
  StateSpace out;
  out.A = S.topLeftCorner(n, n);
  out.B = S.topRightCorner(n, m);
  out.C = S.bottomLeftCorner(q, n);
  out.D = S.bottomRightCorner(q, m);
  out.name = f0.name;
  out.output_kind = f0.output_kind;
  return out;
}

}  // namespace ase
