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
using RowMatrixC = Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Solves z (T22 + mu I) = rhs for the complex row z, T22 real upper
// quasi-triangular (Schur canonical form), optionally preceded by one complex
// diagonal entry `lead` with its real-part-free coupling row `lead_row`
// (the second eigenvalue of a 2x2 block already triangularized):
//   [lead  lead_row]
//   [0     T22     ]
// Columns are swept in panels of 64 (two real GEMVs per panel for the
// finished columns), 2x2 diagonal blocks of T22 by Cramer's rule.
void solve_complex_row(const Eigen::Ref<const Eigen::MatrixXd>& T22, cd mu, Eigen::RowVectorXcd& z) {
  const int N = static_cast<int>(z.size());
  constexpr int kPanel = 64;
  // Real and imaginary parts of the solved columns as the two rows of one
  // real matrix, so each panel update reads T22 once (one 2 x c GEMM).
  Eigen::Matrix<double, 2, Eigen::Dynamic> zri(2, N);
  int c = 0;
  while (c < N) {
    int c1 = std::min(N, c + kPanel);
    if (c1 < N && T22(c1, c1 - 1) != 0.0) ++c1;
    if (c > 0) {
      const Eigen::Matrix<double, 2, Eigen::Dynamic> d = zri.leftCols(c) * T22.block(0, c, c, c1 - c);
      for (int l = c; l < c1; ++l) z(l) -= cd(d(0, l - c), d(1, l - c));
    }
    int l = c;
    while (l < c1) {
      const int w = (l + 1 < c1 && T22(l + 1, l) != 0.0) ? 2 : 1;
      for (int t = 0; t < w; ++t) {  // contributions from this panel's finished columns
        cd acc = 0;
        for (int q = c; q < l; ++q) acc += z(q) * T22(q, l + t);
        z(l + t) -= acc;
      }
      if (w == 1) {
        z(l) /= (T22(l, l) + mu);
      } else {
        // [z_l z_{l+1}] M = [b_l b_{l+1}],  M = T_ll + mu I.
        const cd m00 = T22(l, l) + mu, m01 = T22(l, l + 1), m10 = T22(l + 1, l),
                 m11 = T22(l + 1, l + 1) + mu;
        const cd det = m00 * m11 - m01 * m10;
        const cd b0 = z(l), b1 = z(l + 1);
        z(l) = (b0 * m11 - b1 * m10) / det;
        z(l + 1) = (b1 * m00 - b0 * m01) / det;
      }
      for (int t = 0; t < w; ++t) {
        zri(0, l + t) = z(l + t).real();
        zri(1, l + t) = z(l + t).imag();
      }
      l += w;
    }
    c = c1;
  }
}

// Zeroes R(k, c) against R(i, c) with a complex Givens rotation on columns c..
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
  const double r = std::hypot(std::abs(a), std::abs(b));
  const cd alpha = a / std::abs(a);
  const double cs = std::abs(a) / r;
  const cd sn = alpha * std::conj(b) / r;
  for (int t = 0; t < len; ++t) {
    const cd x = ri[t], y = rk[t];
    ri[t] = cs * x + sn * y;
    rk[t] = -std::conj(sn) * x + cs * y;
  }
  rk[0] = 0;
}

}  // namespace

// Hammarling's method in complex arithmetic ([H82] sec. 5; Hammarling's own
// treatment of complex eigenvalues): each 2x2 block of the real Schur form is
// triangularized by a 2x2 unitary G (its eigenvector), so every step is a 1x1
// step whose formulas are well conditioned: u = |r| / sqrt(-2 Re lambda),
// a = r / u with |a| = sqrt(-2 Re lambda). (A real 2x2 step that forms
// Y11 and its Cholesky factor loses accuracy when the block is close to a
// real double eigenvalue.) Returns the real n x n factor F with
// F F^T = Y,  T^T Y + Y T = -R0^T R0.
Eigen::MatrixXd hammarling_factor(const Eigen::Ref<const Eigen::MatrixXd>& T,
                                  const Eigen::Ref<const Eigen::MatrixXd>& R0,
                                  const JobControl* ctl) {
  const int n = static_cast<int>(T.rows());
  if (T.cols() != n || R0.cols() != n) {
    throw InvalidInput("hammarling_upper: T must be n x n and R0 k x n");
  }
  if (n == 0 || R0.rows() == 0) return Eigen::MatrixXd::Zero(n, n);
  const int k = static_cast<int>(R0.rows());
  int rows = std::min(k, n);
  RowMatrixC R = lapack::qr_r(R0).topRows(rows).cast<cd>();
  Eigen::MatrixXcd Uc = Eigen::MatrixXcd::Zero(n, n);
  // The 2x2 rotations, applied later to form the factor: Y = Q Uc^H Uc Q^H.
  std::vector<std::pair<int, Eigen::Matrix2cd>> rotations;

  // One complex 1x1 step at column `col` with eigenvalue lambda, coupling
  // row t12 (over columns col+1..n-1) and trailing matrix described by
  // (lead, lead_row, T22 = T(first_real.., first_real..)).
  auto step = [&](int col, cd lambda, const Eigen::RowVectorXcd& t12, bool has_lead, cd lead,
                  const Eigen::RowVectorXcd& lead_row) {
    if (!(lambda.real() < 0)) {
      throw InvalidInput("hammarling_upper: T is not stable (eigenvalue with real part " +
                         std::to_string(lambda.real()) + ")");
    }
    const int n2 = n - col - 1;
    const cd r = rows > 0 ? R(0, col) : cd(0);
    const double u = std::abs(r) / std::sqrt(-2 * lambda.real());
    Eigen::RowVectorXcd r12 = rows > 0 ? Eigen::RowVectorXcd(R.block(0, col + 1, 1, n2))
                                       : Eigen::RowVectorXcd::Zero(n2);
    Eigen::RowVectorXcd u12 = Eigen::RowVectorXcd::Zero(n2), y = r12;
    if (u > 0 && n2 > 0) {
      // (1,2): conj(lambda) z + z T22 = -conj(r) r12 - u^2 t12,  z = u u12.
      Eigen::RowVectorXcd z = -std::conj(r) * r12 - (u * u) * t12;
      const cd mu = std::conj(lambda);
      if (has_lead) {
        z(0) /= (lead + mu);
        if (n2 > 1) {
          z.tail(n2 - 1) -= z(0) * lead_row;
          Eigen::RowVectorXcd rest = z.tail(n2 - 1);
          solve_complex_row(T.bottomRightCorner(n2 - 1, n2 - 1), mu, rest);
          z.tail(n2 - 1) = rest;
        }
      } else {
        solve_complex_row(T.bottomRightCorner(n2, n2), mu, z);
      }
      u12 = z / u;
      y = r12 - (r / u) * u12;  // a = r / u
    }
    Uc(col, col) = u;
    if (n2 > 0) Uc.block(col, col + 1, 1, n2) = u12;
    // New right-hand-side factor [R22; y] over columns col+1..
    const int c0 = col + 1;
    const int sp = std::min(rows, 1);
    const int keep = rows - sp;
    for (int i = 0; i < keep; ++i) R.block(i, c0, 1, n2) = R.block(i + 1, c0, 1, n2);
    int new_rows = keep;
    if (sp == 1 && n2 > 0) {
      const int rr = new_rows;
      R.block(rr, c0, 1, n2) = y;
      const int folds = std::min(rr, n2);
      for (int i = 0; i < folds; ++i) givens_rows_complex(R, i, rr, c0 + i);
      if (rr < n2) ++new_rows;
    }
    rows = std::min(new_rows, n2);
  };

  int j = 0;
  int since_check = 0;
  while (j < n) {
    if (ctl && ++since_check >= 32) {
      since_check = 0;
      ctl->check("Hammarling's method");
    }
    const bool block = j + 1 < n && T(j + 1, j) != 0.0;
    if (!block) {
      const Eigen::RowVectorXcd t12 = T.block(j, j + 1, 1, n - j - 1).cast<cd>();
      step(j, cd(T(j, j), 0.0), t12, false, 0.0, Eigen::RowVectorXcd());
      j += 1;
      continue;
    }
    // Triangularize the 2x2 block: G = [v, w], t11 v = lambda v, w orthogonal.
    const Eigen::Matrix2d t11 = T.block<2, 2>(j, j);
    const double mu_im = std::sqrt(std::abs(t11(0, 1) * t11(1, 0)));
    const cd lambda(0.5 * (t11(0, 0) + t11(1, 1)), mu_im);
    Eigen::Vector2cd v;
    if (std::abs(t11(0, 1)) >= std::abs(t11(1, 0))) v << t11(0, 1), lambda - t11(0, 0);
    else v << lambda - t11(1, 1), t11(1, 0);
    v.normalize();
    Eigen::Matrix2cd G;
    G << v(0), -std::conj(v(1)), v(1), std::conj(v(0));
    const Eigen::Matrix2cd Tb = G.adjoint() * t11.cast<cd>() * G;  // upper triangular
    const int n2 = n - j - 2;
    const Eigen::MatrixXcd Trows = G.adjoint() * T.block(j, j + 2, 2, n2).cast<cd>();
    // R(:, j:j+2) <- R(:, j:j+2) G, then restore the trapezoidal shape.
    if (rows > 0) {
      for (int i = 0; i < rows; ++i) {
        const cd a = R(i, j), b = R(i, j + 1);
        R(i, j) = a * G(0, 0) + b * G(1, 0);
        R(i, j + 1) = a * G(0, 1) + b * G(1, 1);
      }
      if (rows > 1) givens_rows_complex(R, 0, 1, j);
    }
    // Rows of U computed so far hold columns j, j+1 in the old coordinates:
    // rotate them too, so U is in the transformed coordinates throughout.
    if (j > 0) Uc.block(0, j, j, 2) = Uc.block(0, j, j, 2) * G;
    rotations.emplace_back(j, G);
    // Step A: eigenvalue Tb(0,0); coupling row [Tb(0,1), Trows.row(0)];
    // trailing matrix [Tb(1,1) Trows.row(1); 0 T22].
    Eigen::RowVectorXcd tA(n2 + 1);
    tA(0) = Tb(0, 1);
    tA.tail(n2) = Trows.row(0);
    step(j, Tb(0, 0), tA, true, Tb(1, 1), Trows.row(1));
    // Step B: eigenvalue Tb(1,1), coupling row Trows.row(1), trailing T22.
    step(j + 1, Tb(1, 1), Trows.row(1), false, 0.0, Eigen::RowVectorXcd());
    j += 2;
  }
  // L = Q Uc^H (Q = blockdiag of the G's): Y = L L^H is real, so
  // Y = [Re L, Im L] [Re L, Im L]^T and a QR of that n x 2n matrix's
  // transpose gives the real factor.
  Eigen::MatrixXcd L = Uc.adjoint();
  for (const auto& [pos, G] : rotations) {
    L.middleRows(pos, 2) = G * L.middleRows(pos, 2);
  }
  if (rotations.empty()) return L.real();
  // L is lower triangular but for one superdiagonal entry per 2x2 block, so
  // A = Re(L)^T and B = Im(L)^T are upper triangular but for one subdiagonal
  // entry per block: a Givens rotation of the two rows removes it (an
  // orthogonal change of the stacked rows keeps A^T A + B^T B = Y), then
  // DTPQRT factors the triangular pair.
  Eigen::MatrixXd A = L.real().transpose(), B = L.imag().transpose();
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
  return A.transpose();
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
  if (form == LyapunovForm::kObservability) {
    if (G.cols() != n) {
      std::ostringstream os;
      os << "lyapunov_factor: C has " << G.cols() << " columns, A has " << n << " rows";
      throw InvalidInput(os.str());
    }
    // T^T Y + Y T = -(G U)^T (G U),  Y = Uh^T Uh,  X = (U Uh^T)(U Uh^T)^T.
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
  const Eigen::MatrixXd F = hammarling_factor(T_flip, R0, ctl);
  // Y = P F F^T P  =>  X = (U P F)(U P F)^T.
  return U.rowwise().reverse() * F;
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
