#include "lyapunov.h"

#include <cmath>
#include <sstream>

#include "errors.h"

namespace ase {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void check_square_schur(const lapack::RealSchur& schur, const char* fn) {
  if (schur.T.rows() != schur.T.cols() || schur.U.rows() != schur.T.rows() ||
      schur.U.cols() != schur.T.rows()) {
    throw InvalidInput(std::string(fn) + ": the Schur form is not square");
  }
}

// Solves the 2x2 Lyapunov equation t^T Y + Y t = -G for symmetric Y
// (three unknowns y00, y01, y11), t a standardized 2x2 Schur block.
Eigen::Matrix2d lyapunov_2x2(const Eigen::Matrix2d& t, const Eigen::Matrix2d& G) {
  Eigen::Matrix3d M;
  M << 2 * t(0, 0), 2 * t(1, 0), 0,       //
      t(0, 1), t(0, 0) + t(1, 1), t(1, 0),  //
      0, 2 * t(0, 1), 2 * t(1, 1);
  const Eigen::Vector3d rhs(-G(0, 0), -0.5 * (G(0, 1) + G(1, 0)), -G(1, 1));
  const Eigen::Vector3d y = M.fullPivLu().solve(rhs);
  Eigen::Matrix2d Y;
  Y << y(0), y(1), y(1), y(2);
  return Y;
}

// Upper triangular u with u^T u = Y for a 2x2 symmetric positive
// semidefinite Y (negative pivots from rounding are clamped to zero).
Eigen::Matrix2d cholesky_upper_2x2(const Eigen::Matrix2d& Y) {
  Eigen::Matrix2d u = Eigen::Matrix2d::Zero();
  const double y00 = std::max(Y(0, 0), 0.0);
  if (y00 == 0) {
    u(1, 1) = std::sqrt(std::max(Y(1, 1), 0.0));
    return u;
  }
  u(0, 0) = std::sqrt(y00);
  u(0, 1) = Y(0, 1) / u(0, 0);
  const double det = Y(0, 0) * Y(1, 1) - Y(0, 1) * Y(0, 1);
  u(1, 1) = std::sqrt(std::max(det, 0.0) / y00);
  return u;
}

// Applies a Givens rotation to rows i and k of R (columns c..end) so that
// R(k, c) becomes zero.
void givens_rows(RowMatrix& R, int i, int k, int c) {
  const double a = R(i, c), b = R(k, c);
  if (b == 0) return;
  const double r = std::hypot(a, b);
  const double cs = a / r, sn = b / r;
  const int len = static_cast<int>(R.cols()) - c;
  double* ri = &R(i, c);
  double* rk = &R(k, c);
  for (int t = 0; t < len; ++t) {
    const double x = ri[t], y = rk[t];
    ri[t] = cs * x + sn * y;
    rk[t] = -sn * x + cs * y;
  }
  rk[0] = 0;
}

// Solves t11^T Z + Z T22 = C for Z (s x N, s <= 2), T22 upper quasi-triangular
// in Schur canonical form, overwriting C. This is DTRSYL('T','N',+1) for the
// thin right-hand sides of Hammarling's method, without DTRSYL's O(N^2) norm
// evaluations per call (which made it the bottleneck): columns are swept left
// to right in panels of 64, the contribution of finished panels is subtracted
// with one GEMM per panel, and each 1x1 or 2x2 diagonal block of T22 gives a
// Kronecker system of order s*w <= 4 (as LAPACK DLASY2 solves).
void solve_thin_sylvester(const Eigen::Ref<const Eigen::MatrixXd>& t11,
                          const Eigen::Ref<const Eigen::MatrixXd>& T22, Eigen::MatrixXd& Z) {
  const int s = static_cast<int>(Z.rows());
  const int N = static_cast<int>(Z.cols());
  constexpr int kPanel = 64;
  int c = 0;
  while (c < N) {
    int c1 = std::min(N, c + kPanel);
    if (c1 < N && T22(c1, c1 - 1) != 0.0) ++c1;  // keep 2x2 blocks whole
    if (c > 0) Z.middleCols(c, c1 - c).noalias() -= Z.leftCols(c) * T22.block(0, c, c, c1 - c);
    int l = c;
    while (l < c1) {
      const int w = (l + 1 < c1 && T22(l + 1, l) != 0.0) ? 2 : 1;
      if (l > c) Z.middleCols(l, w).noalias() -= Z.middleCols(c, l - c) * T22.block(c, l, l - c, w);
      // (I_w (x) t11^T + T_ll^T (x) I_s) vec(X) = vec(C_l)
      const int q = s * w;
      Eigen::Matrix4d K = Eigen::Matrix4d::Zero();
      Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
      for (int b = 0; b < w; ++b) {
        for (int a = 0; a < w; ++a) {
          const double tab = T22(l + a, l + b);  // (T_ll^T)(b, a)
          for (int i = 0; i < s; ++i) K(b * s + i, a * s + i) += tab;
        }
        for (int i = 0; i < s; ++i) {
          for (int k = 0; k < s; ++k) K(b * s + i, b * s + k) += t11(k, i);
          rhs(b * s + i) = Z(i, l + b);
        }
      }
      const Eigen::VectorXd x = K.topLeftCorner(q, q).fullPivLu().solve(rhs.head(q));
      for (int b = 0; b < w; ++b)
        for (int i = 0; i < s; ++i) Z(i, l + b) = x(b * s + i);
      l += w;
    }
    c = c1;
  }
}

}  // namespace

double spectral_abscissa(const lapack::RealSchur& schur) {
  double a = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < schur.eigenvalues.size(); ++i) a = std::max(a, schur.eigenvalues(i).real());
  return a;
}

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

Eigen::MatrixXd hammarling_upper(const Eigen::Ref<const Eigen::MatrixXd>& T,
                                 const Eigen::Ref<const Eigen::MatrixXd>& R0) {
  const int n = static_cast<int>(T.rows());
  if (T.cols() != n || R0.cols() != n) {
    throw InvalidInput("hammarling_upper: T must be n x n and R0 k x n");
  }
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n, n);
  if (n == 0 || R0.rows() == 0) return U;

  // Upper trapezoidal factor of the right-hand side: R0 = Q R.
  const int k = static_cast<int>(R0.rows());
  int rows = std::min(k, n);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(R0);
  RowMatrix R = qr.matrixQR().topRows(rows).triangularView<Eigen::Upper>();

  Eigen::MatrixXd Z, u12, y;
  int j = 0;
  while (j < n) {
    const int s = (j + 1 < n && T(j + 1, j) != 0.0) ? 2 : 1;
    const int n2 = n - j - s;
    const int sp = std::min(rows, s);  // rows of r11
    const auto t12 = T.block(j, j + s, s, n2);
    const auto T22 = T.block(j + s, j + s, n2, n2);
    Eigen::MatrixXd r11 = R.block(0, j, sp, s);
    Eigen::MatrixXd r12 = R.block(0, j + s, sp, n2);

    Eigen::MatrixXd u11 = Eigen::MatrixXd::Zero(s, s);
    Eigen::MatrixXd Y11(s, s);
    if (s == 1) {
      const double lambda = T(j, j);
      if (!(lambda < 0)) {
        throw InvalidInput("hammarling_upper: T is not stable (eigenvalue " +
                           std::to_string(lambda) + ")");
      }
      const double r = sp > 0 ? r11(0, 0) : 0.0;
      u11(0, 0) = std::abs(r) / std::sqrt(-2 * lambda);
      Y11(0, 0) = u11(0, 0) * u11(0, 0);
    } else {
      const Eigen::Matrix2d t11 = T.block<2, 2>(j, j);
      if (!(t11(0, 0) < 0)) {
        throw InvalidInput("hammarling_upper: T is not stable (complex pair with real part " +
                           std::to_string(t11(0, 0)) + ")");
      }
      const Eigen::Matrix2d G11 = r11.transpose() * r11;
      Y11 = lyapunov_2x2(t11, G11);
      u11 = cholesky_upper_2x2(Y11);
    }

    const bool singular = (s == 1) ? (u11(0, 0) == 0) : (u11(0, 0) == 0 || u11(1, 1) == 0);
    if (sp == 0 || (u11.array() == 0).all()) {
      // r11 = 0: then Y11 = 0, Y12 = 0, u12 = 0 and y = r12 ([H82] sec. 6).
      u12 = Eigen::MatrixXd::Zero(s, n2);
      y = r12;
    } else {
      // (1,2) block:  t11^T Z + Z T22 = -r11^T r12 - Y11 t12,  Z = u11^T u12.
      Z = -(r11.transpose() * r12) - Y11 * t12;
      if (n2 > 0) solve_thin_sylvester(T.block(j, j, s, s), T22, Z);
      if (singular) {
        // Rank-deficient 2x2 factor (cannot happen for a stable complex pair
        // with r11 != 0, which is always observable); least squares keeps going.
        u12 = u11.transpose().completeOrthogonalDecomposition().solve(Z);
      } else {
        u12 = u11.transpose().triangularView<Eigen::Lower>().solve(Z);
      }
      // y = r12 - a u12,  a = r11 u11^{-1}  (a^T a = -(b + b^T), see header).
      Eigen::MatrixXd a = singular ? Eigen::MatrixXd(r11 * u11.completeOrthogonalDecomposition().pseudoInverse())
                                   : Eigen::MatrixXd(u11.transpose().triangularView<Eigen::Lower>().solve(r11.transpose()).transpose());
      y = r12 - a * u12;
    }
    U.block(j, j, s, s) = u11;
    U.block(j, j + s, s, n2) = u12;

    // New right-hand-side factor [R22; y] for the trailing (n2 x n2) problem.
    const int c0 = j + s;
    const int keep = rows - sp;
    for (int i = 0; i < keep; ++i) R.block(i, c0, 1, n2) = R.block(i + sp, c0, 1, n2);
    int new_rows = keep;
    for (int t = 0; t < sp; ++t) {
      const int rr = new_rows;
      R.block(rr, c0, 1, n2) = y.row(t);
      const int folds = std::min(rr, n2);
      for (int i = 0; i < folds; ++i) givens_rows(R, i, rr, c0 + i);
      if (rr < n2) ++new_rows;  // else the folded row is zero: drop it
    }
    rows = new_rows;
    j += s;
  }
  return U;
}

Eigen::MatrixXd lyapunov_factor(const lapack::RealSchur& schur,
                                const Eigen::Ref<const Eigen::MatrixXd>& G, LyapunovForm form) {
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
  if (form == LyapunovForm::kObservability) {
    if (G.cols() != n) {
      std::ostringstream os;
      os << "lyapunov_factor: C has " << G.cols() << " columns, A has " << n << " rows";
      throw InvalidInput(os.str());
    }
    // T^T Y + Y T = -(G U)^T (G U),  Y = Uh^T Uh,  X = (U Uh^T)(U Uh^T)^T.
    const Eigen::MatrixXd Uh = hammarling_upper(schur.T, G * U);
    return U * Uh.transpose();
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
  const Eigen::MatrixXd Uh = hammarling_upper(T_flip, R0);
  // Y = P Uh^T Uh P  =>  X = (U P Uh^T)(U P Uh^T)^T.
  return U.rowwise().reverse() * Uh.transpose();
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
