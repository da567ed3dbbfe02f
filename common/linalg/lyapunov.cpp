#include "linalg/lyapunov.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "core/checks.h"

namespace ase {

namespace {

void check_square_schur(const lapack::RealSchur& schur, const char* fn) {
  if (schur.T.rows() != schur.T.cols() || schur.U.rows() != schur.T.rows() ||
      schur.U.cols() != schur.T.rows()) {
    throw InvalidInput(std::string(fn) + ": the Schur form is not square");
  }
}

}  // namespace

double spectral_abscissa(const lapack::RealSchur& schur) { return max_real_part(schur.eigenvalues); }

Eigen::MatrixXd solve_lyapunov(const lapack::RealSchur& schur,
                               const Eigen::Ref<const Eigen::MatrixXd>& Q, LyapunovForm form) {
  check_square_schur(schur, "solve_lyapunov");
  const Eigen::Index n = schur.T.rows();
  if (Q.rows() != n || Q.cols() != n) {
    std::ostringstream os;
    os << "solve_lyapunov: Q is " << Q.rows() << " x " << Q.cols() << ", A is " << n << " x " << n;
    throw InvalidInput(os.str());
  }
  const Eigen::MatrixXd& U = schur.U;
  // Y = U^T Q U, then  T Y + Y T^T = -Q~  (controllability)
  //                 or T^T Y + Y T = -Q~  (observability).
  Eigen::MatrixXd Qs = 0.5 * (Q + Q.transpose());
  Eigen::MatrixXd Y = -(U.transpose() * Qs * U);
  const double scale = form == LyapunovForm::kControllability
                           ? lapack::trsyl('N', 'T', 1, schur.T, schur.T, Y)
                           : lapack::trsyl('T', 'N', 1, schur.T, schur.T, Y);
  if (scale != 1.0) Y /= scale;
  Eigen::MatrixXd X = U * Y * U.transpose();
  return 0.5 * (X + X.transpose());
}

Eigen::MatrixXd solve_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& Q, LyapunovForm form) {
  if (A.rows() != A.cols()) throw InvalidInput("solve_lyapunov: A must be square");
  return solve_lyapunov(lapack::real_schur(A), Q, form);
}

namespace {

using cd = std::complex<double>;
using MatC = Eigen::MatrixXcd;
using RowMatrixC = Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RealView = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

// Leaves of the recursive Sylvester solver below: at most kColumnLeaf
// columns of T22 and kRowLeaf rows of L are solved entry by entry.
constexpr int kColumnLeaf = 32;
constexpr int kRowLeaf = 16;
// Columns per block of the blocked Hammarling method (the inner pass costs
// O(nb^2) per column, the rest is GEMM).
constexpr int kHammarlingBlock = 64;

// The rows r0..r1-1, columns c0..c1-1 of the complex column-major W as a real
// matrix with interleaved real and imaginary rows (2 (r1 - r0) rows): a
// product with a real matrix from the right is then one real GEMM.
RealView real_rows(MatC& W, int r0, int r1, int c0, int c1) {
  double* base = reinterpret_cast<double*>(W.data());
  const Eigen::Index ld = W.rows();
  return RealView(base + 2 * (r0 + c0 * ld), 2 * (r1 - r0), c1 - c0,
                  Eigen::OuterStride<>(2 * ld));
}

// Solves  L W + W T22 = W_in  in place on the rows r0..r1-1 and columns
// c0..c1-1 of W, once the contributions of the rows above r0 and the columns
// left of c0 have been subtracted. L is complex lower triangular, T22 real
// upper quasi-triangular (Schur canonical form); their spectra are in the open
// left half-plane, so L(i,i) + lambda(T22) != 0.
//
// Recursive blocking in the style of Jonsson and Kagstrom's RECSY (ACM TOMS
// 28(4), 2002): a split of T22's columns costs one real GEMM with all rows,
// a split of L's rows one complex GEMM; the leaves are small.
void block_sylvester(const MatC& L, const Eigen::Ref<const Eigen::MatrixXd>& T22, MatC& W,
                     int r0, int r1, int c0, int c1) {
  const int nr = r1 - r0, nc = c1 - c0;
  if (nr <= 0 || nc <= 0) return;
  if (nc > kColumnLeaf) {
    int mid = c0 + nc / 2;
    if (T22(mid, mid - 1) != 0.0) ++mid;  // never split a 2x2 block
    block_sylvester(L, T22, W, r0, r1, c0, mid);
    real_rows(W, r0, r1, mid, c1).noalias() -=
        real_rows(W, r0, r1, c0, mid) * T22.block(c0, mid, mid - c0, c1 - mid);
    block_sylvester(L, T22, W, r0, r1, mid, c1);
    return;
  }
  if (nr > kRowLeaf) {
    const int mid = r0 + nr / 2;
    block_sylvester(L, T22, W, r0, mid, c0, c1);
    W.block(mid, c0, r1 - mid, nc).noalias() -=
        L.block(mid, r0, r1 - mid, mid - r0) * W.block(r0, c0, mid - r0, nc);
    block_sylvester(L, T22, W, mid, r1, c0, c1);
    return;
  }
  // Leaf: column by column (a 2x2 block of T22 as a pair), row by row.
  int l = c0;
  while (l < c1) {
    const int w = (l + 1 < c1 && T22(l + 1, l) != 0.0) ? 2 : 1;
    for (int t = 0; t < w; ++t) {
      for (int q = c0; q < l; ++q) {
        const double tq = T22(q, l + t);
        if (tq != 0.0) W.block(r0, l + t, nr, 1) -= tq * W.block(r0, q, nr, 1);
      }
    }
    for (int i = r0; i < r1; ++i) {
      cd b0 = W(i, l), b1 = w == 2 ? W(i, l + 1) : cd(0);
      for (int q = r0; q < i; ++q) {
        b0 -= L(i, q) * W(q, l);
        if (w == 2) b1 -= L(i, q) * W(q, l + 1);
      }
      const cd mu = L(i, i);
      if (w == 1) {
        W(i, l) = b0 / (T22(l, l) + mu);
      } else {
        // [x0 x1] M = [b0 b1],  M = T22(l:l+2, l:l+2) + mu I (Cramer's rule).
        const cd m00 = T22(l, l) + mu, m01 = T22(l, l + 1), m10 = T22(l + 1, l),
                 m11 = T22(l + 1, l + 1) + mu;
        const cd det = m00 * m11 - m01 * m10;
        W(i, l) = (b0 * m11 - b1 * m10) / det;
        W(i, l + 1) = (b1 * m00 - b0 * m01) / det;
      }
    }
    l += w;
  }
}

// z / |z| without losing bits when z is subnormal (1 for z = 0).
cd unit_phase(cd z) {
  const double s = std::max(std::abs(z.real()), std::abs(z.imag()));
  if (s == 0.0) return cd(1);
  const cd zs = z / s;  // components in [-1, 1], full precision
  return zs / std::abs(zs);
}

// Zeroes R(k, c) against R(i, c) with a complex Givens rotation on columns c..
// The coefficients are formed from the scaled pair, so the rotation stays
// unitary to working precision when the pair is subnormal (the right-hand
// side of a strongly graded Gramian decays to ~1e-320 while later columns
// are O(1); a rotation that is off by a few percent there would scale them).
void givens_rows_complex(RowMatrixC& R, int i, int k, int c) {
  const cd a = R(i, c), b = R(k, c);
  if (b == cd(0)) return;
  const int len = static_cast<int>(R.cols()) - c;
  cd* ri = &R(i, c);
  cd* rk = &R(k, c);
  if (a == cd(0)) {
    for (int t = 0; t < len; ++t) std::swap(ri[t], rk[t]);
    return;
  }
  const double t = std::max({std::abs(a.real()), std::abs(a.imag()), std::abs(b.real()),
                             std::abs(b.imag())});
  const cd as = a / t, bs = b / t;
  const double na = std::abs(as), r = std::hypot(na, std::abs(bs));
  const double cs = na / r;
  const cd sn = unit_phase(a) * std::conj(bs) / r;
  for (int q = 0; q < len; ++q) {
    const cd x = ri[q], y = rk[q];
    ri[q] = cs * x + sn * y;
    rk[q] = -std::conj(sn) * x + cs * y;
  }
  rk[0] = 0;
}

// The 2x2 unitary G = [v, w] with t11 v = lambda v (Im lambda > 0), w
// orthogonal to v: G^H t11 G is upper triangular.
Eigen::Matrix2cd triangularizer(const Eigen::Matrix2d& t11) {
  const double mu_im = std::sqrt(std::abs(t11(0, 1) * t11(1, 0)));
  const cd lambda(0.5 * (t11(0, 0) + t11(1, 1)), mu_im);
  Eigen::Vector2cd v;
  if (std::abs(t11(0, 1)) >= std::abs(t11(1, 0))) v << t11(0, 1), lambda - t11(0, 0);
  else v << lambda - t11(1, 1), t11(1, 0);
  v.normalize();
  Eigen::Matrix2cd G;
  G << v(0), -std::conj(v(1)), v(1), std::conj(v(0));
  return G;
}

// M(:, pos:pos+2) <- M(:, pos:pos+2) G for every rotation (pos relative to M).
template <typename Matrix>
void rotate_columns(Matrix&& M, const std::vector<std::pair<int, Eigen::Matrix2cd>>& rot,
                    int offset) {
  for (const auto& [pos, G] : rot) {
    const int c = pos - offset;
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      const cd a = M(i, c), b = M(i, c + 1);
      M(i, c) = a * G(0, 0) + b * G(1, 0);
      M(i, c + 1) = a * G(0, 1) + b * G(1, 1);
    }
  }
}

// a = r / u with u = |r| / sqrt(-2 Re lambda), formed as
// sqrt(-2 Re lambda) r / |r| so that |a| is exact when r is subnormal: once
// the right-hand side of the fast modes has decayed to ~1e-320, r / u would
// carry a few bits and corrupt the trailing right-hand side through y = r12 -
// a u12 (|a| sets the all-pass factor every trailing entry is multiplied by).
// a = 0 when r = 0: then u = 0, u12 = 0 and y = r12, equally valid.
cd bounded_coefficient(cd r, cd lambda) {
  if (r == cd(0)) return cd(0);
  return std::sqrt(-2 * lambda.real()) * unit_phase(r);
}

// The first `rows` rows of the R factor of M's QR (upper trapezoidal), by
// Givens rotations: M has few rows, and a Householder reflector formed from a
// subnormal column (Eigen's makeHouseholder squares it) is not orthogonal.
MatC upper_trapezoid(const MatC& M, int rows) {
  RowMatrixC R = M;
  const int m = static_cast<int>(R.rows()), cols = static_cast<int>(R.cols());
  for (int c = 0; c < std::min(m - 1, cols); ++c) {
    for (int k = m - 1; k > c; --k) givens_rows_complex(R, k - 1, k, c);
  }
  return R.topRows(rows);
}

}  // namespace

// Hammarling's method ([H82] Hammarling, IMA J. Numer. Anal. 2 (1982)) in
// complex arithmetic, blocked as in Kressner's block variants (ACM TOMS 34(1),
// 2008) so that all but O(n^2 nb) of the work is level-3.
//
// The scalar step (eigenvalue lambda, first right-hand-side row r, coupling
// row t of T, trailing T22) is
//   u = |r| / sqrt(-2 Re lambda),  a = r / u  (a = 0 when u = 0),
//   u12 (conj(lambda) I + T22) = -conj(a) r12 - u t12,
//   y = r12 - a u12,  new right-hand-side factor [R22; y],
// with bounded coefficients (|a| = sqrt(-2 Re lambda)): tiny Gramian
// eigenvalues keep their relative accuracy. Each 2x2 block of the real Schur
// form is triangularized by a 2x2 unitary (its eigenvector), so every step is
// a 1x1 step; a real 2x2 step that forms Y11 and its Cholesky factor loses
// accuracy next to a real double eigenvalue.
//
// Blocking: the steps of a block of nb columns are run on the block's own
// columns only. Their effect on the trailing columns is linear in the
// trailing rows W = U(block, trailing) and in the trailing right-hand side
// R12, so the inner pass carries the coefficients along as extra columns of
// the right-hand-side factor (identity for R12, zero for W; step i adds -a e_i
// to W's). Row i of the trailing equation is then
//   conj(lambda_i) w_i + sum_{q<i} conj(a_i) c_iq w_q + w_i T22
//       = -conj(a_i) p_i R12 - (U11 T12)_i,
// one triangular Sylvester equation  L W + W T22 = RHS  for the whole block
// (block_sylvester), and the new right-hand side is P R12 + C W, triangularized
// by one QR. The Givens folds of the inner pass stop at the block's last
// column, so the rotations depend on the block's columns alone.
Eigen::MatrixXd hammarling_factor(const Eigen::Ref<const Eigen::MatrixXd>& T,
                                  const Eigen::Ref<const Eigen::MatrixXd>& R0,
                                  const JobControl* ctl, int block_size) {
  const int n = static_cast<int>(T.rows());
  if (T.cols() != n || R0.cols() != n) {
    throw InvalidInput("hammarling_upper: T must be n x n and R0 k x n");
  }
  if (n == 0 || R0.rows() == 0) return Eigen::MatrixXd::Zero(n, n);
  const int nb = block_size > 0 ? block_size : kHammarlingBlock;
  int rows = std::min(static_cast<int>(R0.rows()), n);
  // Right-hand-side factor over the columns j0..n-1 (upper trapezoidal).
  MatC R = lapack::qr_r(R0).topRows(rows).cast<cd>();
  // The triangular factor Uc = Ure + i Uim (kept as two real matrices: they
  // become the pair the real factor is formed from without another n x n
  // copy; fresh n x n allocations cost page faults comparable to the work).
  Eigen::MatrixXd Ure = Eigen::MatrixXd::Zero(n, n), Uim = Eigen::MatrixXd::Zero(n, n);
  // The 2x2 rotations, applied at the end to form the factor: Y = Q Uc^H Uc Q^H.
  std::vector<std::pair<int, Eigen::Matrix2cd>> rotations;

  int j0 = 0;
  while (j0 < n) {
    if (ctl) ctl->check("Hammarling's method");
    int j1 = std::min(n, j0 + nb);
    if (j1 < n && T(j1, j1 - 1) != 0.0) ++j1;  // keep 2x2 blocks whole
    const int b = j1 - j0, n2 = n - j1;

    // Complex triangular form of the diagonal block: T11 <- Q^H T11 Q,
    // T12 <- Q^H T12; the block's columns of U's rows above and of R follow.
    std::vector<std::pair<int, Eigen::Matrix2cd>> block_rot;
    for (int i = j0; i < j1;) {
      if (i + 1 < j1 && T(i + 1, i) != 0.0) {
        block_rot.emplace_back(i, triangularizer(T.block<2, 2>(i, i)));
        i += 2;
      } else {
        ++i;
      }
    }
    MatC T11 = T.block(j0, j0, b, b).cast<cd>();
    MatC T12 = T.block(j0, j1, b, n2).cast<cd>();
    for (const auto& [pos, G] : block_rot) {
      const int c = pos - j0;
      T11.middleRows(c, 2) = G.adjoint() * T11.middleRows(c, 2);
      // Not on the last block's empty T12: Eigen's block of an empty matrix
      // offsets a null pointer (UBSan: pointer-overflow).
      if (n2 > 0) T12.middleRows(c, 2) = G.adjoint() * T12.middleRows(c, 2);
    }
    rotate_columns(T11, block_rot, j0);
    T11.triangularView<Eigen::StrictlyLower>().setZero();
    if (j0 > 0) {
      MatC above = Ure.block(0, j0, j0, b).cast<cd>() + cd(0, 1) * Uim.block(0, j0, j0, b).cast<cd>();
      rotate_columns(above, block_rot, j0);
      Ure.block(0, j0, j0, b) = above.real();
      Uim.block(0, j0, j0, b) = above.imag();
    }
    if (!block_rot.empty()) {
      // The rotated columns break R's trapezoidal shape: one QR restores it.
      rotate_columns(R.leftCols(b), block_rot, j0);
      R = upper_trapezoid(R, rows);
    }
    rotations.insert(rotations.end(), block_rot.begin(), block_rot.end());

    // Inner pass on the block's columns, with the coefficient columns
    // [block columns | P (rows) | C (b)].
    const int vr = b, vw = b + rows;
    RowMatrixC Ra = RowMatrixC::Zero(rows, b + rows + b);
    Ra.leftCols(b) = R.leftCols(b);
    Ra.middleCols(vr, rows).setIdentity();
    MatC Lm = MatC::Zero(b, b), Kh = MatC::Zero(b, rows);
    Eigen::RowVectorXcd uin(b);
    MatC U11 = MatC::Zero(b, b);
    for (int i = 0; i < b; ++i) {
      const cd lambda = T11(i, i);
      if (!(lambda.real() < 0)) {
        throw InvalidInput("hammarling_upper: T is not stable (eigenvalue with real part " +
                           std::to_string(lambda.real()) + ")");
      }
      const cd r = Ra(0, i);
      const double u = std::abs(r) / std::sqrt(-2 * lambda.real());
      const cd a = bounded_coefficient(r, lambda);
      const cd mu = std::conj(lambda);
      for (int l = i + 1; l < b; ++l) {
        cd s = -std::conj(a) * Ra(0, l) - u * T11(i, l);
        for (int q = i + 1; q < l; ++q) s -= uin(q) * T11(q, l);
        uin(l) = s / (mu + T11(l, l));
      }
      U11(i, i) = u;
      for (int l = i + 1; l < b; ++l) U11(i, l) = uin(l);
      Lm(i, i) = mu;
      for (int q = 0; q < i; ++q) Lm(i, q) = std::conj(a) * Ra(0, vw + q);
      Kh.row(i) = std::conj(a) * Ra.block(0, vr, 1, rows);
      // y = r12 - a u12 (block and coefficient columns), then [R22; y].
      Eigen::RowVectorXcd y = Ra.row(0);
      for (int l = i + 1; l < b; ++l) y(l) -= a * uin(l);
      y(vw + i) -= a;
      for (int t = 0; t + 1 < rows; ++t) Ra.row(t) = Ra.row(t + 1);
      Ra.row(rows - 1) = y;
      Ra.row(rows - 1).head(i + 1).setZero();
      for (int t = 0; t + 1 < rows && i + 1 + t < b; ++t) givens_rows_complex(Ra, t, rows - 1, i + 1 + t);
    }
    Ure.block(j0, j0, b, b) = U11.real();
    Uim.block(j0, j0, b, b) = U11.imag();
    if (n2 == 0) break;

    // The block's trailing rows: L W + W T22 = -K^H R12 - U11 T12.
    const MatC R12 = R.rightCols(n2);
    MatC W = -(Kh * R12);
    W.noalias() -= U11.triangularView<Eigen::Upper>() * T12;
    block_sylvester(Lm, T.bottomRightCorner(n2, n2), W, 0, b, 0, n2);
    Ure.block(j0, j1, b, n2) = W.real();
    Uim.block(j0, j1, b, n2) = W.imag();
    // The trailing right-hand side P R12 + C W, triangularized.
    MatC Y = Ra.middleCols(vr, rows) * R12;
    Y.noalias() += Ra.rightCols(b) * W;
    rows = std::min(rows, n2);
    R = upper_trapezoid(Y, rows);
    j0 = j1;
  }

  // L = Q Uc^H (Q = blockdiag of the G's): Y = L L^H is real, so
  // Y = [Re L, Im L] [Re L, Im L]^T and a QR of that n x 2n matrix's
  // transpose gives the real factor. Formed in place as conj(L^T) = Uc Q^H,
  // whose real part is Re(L)^T and imaginary part -Im(L)^T (the sign of the
  // second block of the pair does not change A^T A + B^T B).
  if (rotations.empty()) {  // Uc is real
    Ure.transposeInPlace();
    return Ure;
  }
  for (const auto& [pos, G] : rotations) {
    for (int i = 0; i < n; ++i) {
      const cd za(Ure(i, pos), Uim(i, pos)), zb(Ure(i, pos + 1), Uim(i, pos + 1));
      const cd ya = za * std::conj(G(0, 0)) + zb * std::conj(G(0, 1)),
               yb = za * std::conj(G(1, 0)) + zb * std::conj(G(1, 1));
      Ure(i, pos) = ya.real();
      Uim(i, pos) = ya.imag();
      Ure(i, pos + 1) = yb.real();
      Uim(i, pos + 1) = yb.imag();
    }
  }
  // L is lower triangular but for one superdiagonal entry per 2x2 block, so
  // A = Re(L)^T and B = Im(L)^T are upper triangular but for one subdiagonal
  // entry per block: a Givens rotation of the two rows removes it (an
  // orthogonal change of the stacked rows keeps A^T A + B^T B = Y), then
  // DTPQRT factors the triangular pair.
  Eigen::MatrixXd& A = Ure;
  Eigen::MatrixXd& B = Uim;
  for (Eigen::MatrixXd* M : {&A, &B}) {
    for (const auto& entry : rotations) {
      const int pos = entry.first;
      const double a = (*M)(pos, pos), b = (*M)(pos + 1, pos);
      if (b == 0.0) continue;
      const double r = std::hypot(a, b), cs = a / r, sn = b / r;
      for (int c = pos; c < n; ++c) {
        const double x = (*M)(pos, c), y2 = (*M)(pos + 1, c);
        (*M)(pos, c) = cs * x + sn * y2;
        (*M)(pos + 1, c) = -sn * x + cs * y2;
      }
      (*M)(pos + 1, pos) = 0.0;
    }
  }
  lapack::triangular_pair_qr(A, B);
  A.transposeInPlace();
  return std::move(A);
}

Eigen::MatrixXd hammarling_upper(const Eigen::Ref<const Eigen::MatrixXd>& T,
                                 const Eigen::Ref<const Eigen::MatrixXd>& R0) {
  // F F^T = Y with F lower triangular when there are 2x2 blocks (from the QR
  // above) or F = Uc^H real lower triangular otherwise: U = F^T.
  return hammarling_factor(T, R0).transpose();
}

Eigen::MatrixXd lyapunov_factor(const lapack::RealSchur& schur,
                                const Eigen::Ref<const Eigen::MatrixXd>& G, LyapunovForm form,
                                const JobControl* ctl) {
  check_square_schur(schur, "lyapunov_factor");
  const Eigen::Index n = schur.T.rows();
  const double abscissa = spectral_abscissa(schur);
  if (!(abscissa < 0)) {
    std::ostringstream os;
    os << "lyapunov_factor: A is not Hurwitz (largest real part of an eigenvalue is " << abscissa
       << "); Gramians exist only for stable systems";
    throw InvalidInput(os.str());
  }
  const Eigen::MatrixXd& U = schur.U;
  // The Schur form of a matrix that is already quasi-triangular (the stable
  // part of a split) has U = I: skip the two n^3 products with it.
  const bool identity = U.isIdentity(0.0);
  if (form == LyapunovForm::kObservability) {
    if (G.cols() != n) {
      std::ostringstream os;
      os << "lyapunov_factor: C has " << G.cols() << " columns, A has " << n << " rows";
      throw InvalidInput(os.str());
    }
    // T^T Y + Y T = -(G U)^T (G U),  Y = Uh^T Uh,  X = (U Uh^T)(U Uh^T)^T.
    if (identity) return hammarling_factor(schur.T, G, ctl);
    return U * hammarling_factor(schur.T, G * U, ctl);
  }
  if (G.rows() != n) {
    std::ostringstream os;
    os << "lyapunov_factor: B has " << G.rows() << " rows, A has " << n;
    throw InvalidInput(os.str());
  }
  // T Y + Y T^T = -(U^T G)(U^T G)^T. With the flip P (P_ij = 1 for i + j = n-1),
  // T_flip = P T^T P is upper quasi-triangular in Schur canonical form and
  // T_flip^T (P Y P) + (P Y P) T_flip = -(G^T U P)^T (G^T U P).
  const Eigen::MatrixXd T_flip = schur.T.transpose().colwise().reverse().rowwise().reverse();
  const Eigen::MatrixXd R0 = (G.transpose() * U).rowwise().reverse();
  Eigen::MatrixXd F = hammarling_factor(T_flip, R0, ctl);
  // Y = P F F^T P = (P F P)(P F P)^T  =>  X = (U P F P)(U P F P)^T, and
  // P F P is upper triangular (F is lower): with the observability factor
  // (lower) the Hankel product L_o^T L_c is upper triangular, as SLICOT's
  // R S in AB09AX.
  F.reverseInPlace();
  if (identity) return F;
  return U * F;
}

LyapunovResidual lyapunov_residual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                   const Eigen::Ref<const Eigen::MatrixXd>& X,
                                   const Eigen::Ref<const Eigen::MatrixXd>& Q, LyapunovForm form) {
  Eigen::MatrixXd AX = form == LyapunovForm::kControllability ? Eigen::MatrixXd(A * X)
                                                               : Eigen::MatrixXd(A.transpose() * X);
  const Eigen::MatrixXd res = AX + AX.transpose() + Q;
  const double r = res.norm(), a = A.norm();
  LyapunovResidual out;
  out.eps = a > 0 ? r / a : r;
  const double denom = 2 * a * X.norm() + Q.norm();
  out.relative = denom > 0 ? r / denom : r;
  return out;
}

}  // namespace ase
