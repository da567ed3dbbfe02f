#include "reduction/frequency_response.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <memory>
#include <cmath>
#include <functional>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>

#include "core/errors.h"
#include "linalg/lapack.h"

namespace ase {

namespace {

using cd = std::complex<double>;
using Eigen::Index;
using RowMajorMatrixXcd = Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double x) {
  std::ostringstream os;
  os << std::setprecision(17) << x;
  return os.str();
}

std::string num(cd z) {
  std::ostringstream os;
  os << std::setprecision(17) << z.real() << (z.imag() < 0 ? " - " : " + ")
     << std::abs(z.imag()) << "j";
  return os.str();
}

/// True when every entry below A's first subdiagonal is zero: a real Schur
/// form (the stable part of a split) already is upper Hessenberg, and its
/// O(n^3) reduction can be skipped.
bool is_upper_hessenberg(const Eigen::MatrixXd& A) {
  const Index n = A.rows();
  for (Index j = 0; j < n; ++j)
    for (Index i = j + 2; i < n; ++i)
      if (A(i, j) != 0.0) return false;
  return true;
}

/// Eigenvalues of an upper Hessenberg matrix by Francis QR (Eigen::RealSchur
/// from the Hessenberg form, no Schur vectors), scaled by the largest entry
/// to avoid overflow as RealSchur::compute does. The 2x2 blocks are resolved
/// as in Eigen::EigenSolver.
std::vector<cd> hessenberg_eigenvalues(const Eigen::MatrixXd& H, const char* function) {
  const Index n = H.rows();
  std::vector<cd> lambda;
  lambda.reserve(static_cast<size_t>(n));
  const double scale = n > 0 ? H.cwiseAbs().maxCoeff() : 0.0;
  if (scale == 0.0) {
    lambda.assign(static_cast<size_t>(n), cd(0.0, 0.0));
    return lambda;
  }
  Eigen::RealSchur<Eigen::MatrixXd> schur(n);
  const Eigen::MatrixXd Hs = H / scale;
  const Eigen::MatrixXd unused_q;
  schur.computeFromHessenberg(Hs, unused_q, false);
  if (schur.info() != Eigen::Success) {
    throw NumericalError(std::string(function) +
                         ": the QR iteration for the eigenvalues of A did not converge");
  }
  const Eigen::MatrixXd& T = schur.matrixT();
  Index i = 0;
  while (i < n) {
    if (i == n - 1 || T(i + 1, i) == 0.0) {
      lambda.emplace_back(T(i, i) * scale, 0.0);
      ++i;
    } else {
      const double p = 0.5 * (T(i, i) - T(i + 1, i + 1));
      double t0 = T(i + 1, i), t1 = T(i, i + 1);
      const double maxval = std::max(std::abs(p), std::max(std::abs(t0), std::abs(t1)));
      t0 /= maxval;
      t1 /= maxval;
      const double p0 = p / maxval;
      const double z = maxval * std::sqrt(std::abs(p0 * p0 + t0 * t1));
      lambda.emplace_back((T(i + 1, i + 1) + p) * scale, z * scale);
      lambda.emplace_back((T(i + 1, i + 1) + p) * scale, -z * scale);
      i += 2;
    }
  }
  return lambda;
}

double sigma_max(const Eigen::MatrixXcd& M) {
  if (M.size() == 1) return std::abs(M(0, 0));
  Eigen::JacobiSVD<Eigen::MatrixXcd> svd(M);
  return svd.singularValues()(0);
}

double sigma_max(const Eigen::MatrixXd& M) {
  if (M.size() == 1) return std::abs(M(0, 0));
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
  return svd.singularValues()(0);
}

/// Damped natural frequencies Im(lambda) > tol of the eigenvalues of H.
void add_pole_frequencies(const Eigen::MatrixXd& H, const char* function,
                          std::vector<double>* out) {
  const Index n = H.rows();
  const double tol = static_cast<double>(n) * kEps * H.cwiseAbs().colwise().sum().maxCoeff();
  for (const cd& l : hessenberg_eigenvalues(H, function)) {
    if (l.imag() > tol && std::isfinite(l.imag())) out->push_back(l.imag());
  }
}

void check_grid(const Eigen::VectorXd& omega_grid, const char* function) {
  if (omega_grid.size() == 0) {
    throw InvalidInput(std::string(function) + ": omega_grid is empty");
  }
  for (Index k = 0; k < omega_grid.size(); ++k) {
    const double w = omega_grid(k);
    if (!std::isfinite(w) || w < 0.0) {
      throw InvalidInput(std::string(function) + ": omega_grid(" + std::to_string(k) + ") = " +
                         num(w) + " is " + (std::isfinite(w) ? "negative" : "not finite") +
                         " (frequencies must be finite and >= 0)");
    }
  }
}

enum class Status { kFinite, kInfinite, kSkip };
struct Sample {
  Status status;
  double value;
};

/// Grid search over {0} U candidates, golden-section refinement in log(omega)
/// around the best point, and the omega = infinity limit d_value. `f` counts
/// nothing; evaluations are counted here.
HinfEstimate grid_and_refine(const std::function<Sample(double)>& f,
                             std::vector<double> candidates, double d_value,
                             int refine_iterations) {
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                  [](double w) { return !(w > 0.0); }),
                   candidates.end());

  HinfEstimate result;
  auto value_of = [](const Sample& s) { return s.status == Status::kFinite ? s.value : -kInf; };
  auto infinite_at = [&result](double w) {
    result.value = kInf;
    result.omega_peak = w;
    return result;
  };

  double best = -kInf;
  double best_omega = 0.0;
  Index best_index = -1;  // -1: DC (or nothing evaluated yet)

  ++result.evaluations;
  const Sample dc = f(0.0);
  if (dc.status == Status::kInfinite) return infinite_at(0.0);
  best = value_of(dc);

  const Index N = static_cast<Index>(candidates.size());
  std::vector<double> values(static_cast<size_t>(N));
  for (Index k = 0; k < N; ++k) {
    ++result.evaluations;
    const Sample s = f(candidates[static_cast<size_t>(k)]);
    if (s.status == Status::kInfinite) return infinite_at(candidates[static_cast<size_t>(k)]);
    values[static_cast<size_t>(k)] = value_of(s);
    if (value_of(s) > best) {
      best = value_of(s);
      best_index = k;
    }
  }
  for (size_t k = 0; k < values.size(); ++k) {
    const double left = k > 0 ? values[k - 1] : value_of(dc);
    const double right = k + 1 < values.size() ? values[k + 1] : -kInf;
    if (values[k] > -kInf && values[k] > left && values[k] >= right) result.local_maxima.push_back(candidates[k]);
  }
  if (best_index >= 0) best_omega = candidates[static_cast<size_t>(best_index)];

  // Golden-section bracket search for a maximum of f(exp(x)) (Press et al.,
  // Numerical Recipes 3rd ed., sec. 10.2): the triple (a, x, b) always holds
  // the best point x; each step probes the larger side at the golden ratio.
  if (best_index >= 0 && refine_iterations > 0 && best > -kInf) {
    const auto at = [&](Index k) { return candidates[static_cast<size_t>(k)]; };
    const double wk = at(best_index);
    double wl, wr;
    if (N == 1) {
      wl = wk / 10.0;
      wr = wk * 10.0;
    } else {
      wl = best_index > 0 ? at(best_index - 1) : wk * (wk / at(best_index + 1));
      wr = best_index + 1 < N ? at(best_index + 1) : wk * (wk / at(best_index - 1));
    }
    double a = std::log(wl), b = std::log(wr), x = std::log(wk), fx = best;
    const double r = 0.5 * (3.0 - std::sqrt(5.0));  // 0.381966...
    for (int it = 0; it < refine_iterations; ++it) {
      const double width_floor =
          4.0 * kEps * std::max({1.0, std::abs(a), std::abs(b)});
      if (b - a <= width_floor) break;
      const double u = (b - x > x - a) ? x + r * (b - x) : x - r * (x - a);
      const double wu = std::exp(u);
      ++result.evaluations;
      const Sample s = f(wu);
      if (s.status == Status::kInfinite) return infinite_at(wu);
      const double fu = value_of(s);
      if (fu > fx) {
        if (u > x) a = x; else b = x;
        x = u;
        fx = fu;
      } else {
        if (u > x) b = u; else a = u;
      }
    }
    if (fx > best) {
      best = fx;
      best_omega = std::exp(x);
    }
  }

  if (d_value > best) {
    best = d_value;
    best_omega = kInf;
  }
  result.value = best;
  result.omega_peak = best_omega;
  return result;
}

}  // namespace

namespace {

[[noreturn]] void throw_singular(const char* function, bool on_axis, cd s, Index k, Index n, double piv,
                                 double tol) {
  std::ostringstream os;
  os << function << ": ";
  if (on_axis) {
    os << "(j*omega*I - A) is singular to working precision at omega = " << num(s.imag());
  } else {
    os << "(s*I - A) is singular to working precision at s = " << num(s);
  }
  os << " (LU pivot " << k << " of " << n << " has modulus " << num(piv)
     << " <= n*eps*(||H||_1 + |s|) = " << num(tol) << "); ";
  if (on_axis) {
    os << "A has an eigenvalue on the imaginary axis at +-j*" << num(std::abs(s.imag()))
       << " to working precision, so the response is infinite there";
  } else {
    os << "s is an eigenvalue of A to working precision, so G(s) is infinite";
  }
  throw NumericalError(os.str());
}

void check_finite_response(const Eigen::MatrixXcd& G, const char* function, bool on_axis, cd s) {
  if (G.allFinite()) return;
  std::ostringstream os;
  os << function << ": the response overflowed at "
     << (on_axis ? "omega = " + num(s.imag()) : "s = " + num(s))
     << " (a pole is within rounding of this point)";
  throw NumericalError(os.str());
}

}  // namespace

// ---------------------------------------------------------------------------
// FrequencyResponseEvaluator

FrequencyResponseEvaluator::FrequencyResponseEvaluator(const StateSpace& sys, EvaluatorForm form) {
  sys.validate("FrequencyResponseEvaluator");
  const Index n = sys.A.rows();
  // Diagonal balancing first (LAPACK DGEBAL, JOB = 'S'; SLICOT TB05AD
  // balances A the same way before its Hessenberg form): A~ = D^-1 A D,
  // B~ = D^-1 B, C~ = C D, exact in floating point (powers of 2), the same
  // G. A modal ASE model's stiffness rows (omega^2, 1e12 for a 200-mode FE
  // wing) otherwise set ||H||_1 and so the singularity tolerance below, which
  // then refuses regular low frequencies. A Hessenberg or quasi-triangular A
  // stays one.
  const Eigen::VectorXd d = n > 1 ? lapack::balancing_scaling(sys.A) : Eigen::VectorXd::Ones(n);
  const Eigen::MatrixXd A = d.cwiseInverse().asDiagonal() * sys.A * d.asDiagonal();
  const Eigen::MatrixXd B = d.cwiseInverse().asDiagonal() * sys.B;
  const Eigen::MatrixXd C = sys.C * d.asDiagonal();
  if (n == 1 || is_upper_hessenberg(A)) {
    H_ = A;
    B_ = B;
    C_ = C;
  } else if (form == EvaluatorForm::kSchur) {
    lapack::RealSchur schur = lapack::real_schur(A);  // A~ = U T U^T
    H_ = std::move(schur.T);
    B_ = schur.U.transpose() * B;
    C_ = C * schur.U;
  } else {
    Eigen::HessenbergDecomposition<Eigen::MatrixXd> hess(A);
    H_ = hess.matrixH();
    // B^ = Q^T B~ and C^ = C~ Q, applying the Householder sequence directly.
    B_ = hess.matrixQ().adjoint() * B;
    C_ = C * hess.matrixQ();
  }
  D_ = sys.D;
  norm1_H_ = H_.cwiseAbs().colwise().sum().maxCoeff();
  // Quasi-triangular: no two adjacent nonzeros on the subdiagonal.
  quasi_ = true;
  for (Index i = 0; i < n;) {
    block_.push_back(i);
    const bool pair = i + 1 < n && H_(i + 1, i) != 0.0;
    if (pair && i + 2 < n && H_(i + 2, i + 1) != 0.0) {
      quasi_ = false;
      break;
    }
    i += pair ? 2 : 1;
  }
  if (!quasi_) {
    block_.clear();
    H_row_ = H_;
  }
}

Eigen::MatrixXcd FrequencyResponseEvaluator::evaluate(double omega) const {
  if (!std::isfinite(omega)) {
    throw InvalidInput("FrequencyResponseEvaluator::evaluate: omega = " + num(omega) +
                       " is not finite");
  }
  return evaluate_impl(cd(0.0, omega), "FrequencyResponseEvaluator::evaluate", true);
}

Eigen::MatrixXcd FrequencyResponseEvaluator::evaluate_s(std::complex<double> s) const {
  if (!std::isfinite(s.real()) || !std::isfinite(s.imag())) {
    throw InvalidInput("FrequencyResponseEvaluator::evaluate_s: s = " + num(s) +
                       " is not finite");
  }
  return evaluate_impl(s, "FrequencyResponseEvaluator::evaluate_s", false);
}

Eigen::MatrixXcd FrequencyResponseEvaluator::evaluate_impl(cd s, const char* function,
                                                           bool on_axis) const {
  if (quasi_) return evaluate_quasi_triangular(s, function, on_axis);
  const Index n = H_.rows();
  const Index m = B_.cols();
  const Index p = C_.rows();

  // M = sI - H, upper Hessenberg, row-major so that row operations are
  // contiguous. Only entries (i, j >= i-1) are ever read: the rest stay unset.
  RowMajorMatrixXcd U(n, n);
  for (Index i = 0; i < n; ++i) {
    const Index j0 = i > 0 ? i - 1 : 0;
    U.row(i).segment(j0, n - j0) = -H_row_.row(i).segment(j0, n - j0).cast<cd>();
    U(i, i) += s;
  }

  // Gaussian elimination with partial pivoting between rows k and k+1 (the
  // only rows with a nonzero in column k): E_{n-2} ... E_0 M = U with
  // E_k = L_k P_k, L_k = I - l_k e_{k+1} e_k^T. O(n^2).
  std::vector<cd> mult(static_cast<size_t>(std::max<Index>(n - 1, 0)));
  std::vector<char> swapped(mult.size(), 0);
  for (Index k = 0; k + 1 < n; ++k) {
    if (std::abs(U(k + 1, k)) > std::abs(U(k, k))) {
      U.row(k).segment(k, n - k).swap(U.row(k + 1).segment(k, n - k));
      swapped[static_cast<size_t>(k)] = 1;
    }
    const cd pivot = U(k, k);
    const cd l = pivot == cd(0.0, 0.0) ? cd(0.0, 0.0) : U(k + 1, k) / pivot;
    mult[static_cast<size_t>(k)] = l;
    if (l != cd(0.0, 0.0)) {
      U.row(k + 1).segment(k + 1, n - k - 1).noalias() -= l * U.row(k).segment(k + 1, n - k - 1);
    }
    U(k + 1, k) = 0.0;
  }

  // Singular to working precision: a pivot <= n eps ||sI - H||_1 (bounded above
  // by ||H||_1 + |s|). With adjacent-row pivoting the growth factor is <= n.
  const double tol = static_cast<double>(n) * kEps * (norm1_H_ + std::abs(s));
  for (Index k = 0; k < n; ++k) {
    const double piv = std::abs(U(k, k));
    if (!(piv > tol)) throw_singular(function, on_axis, s, k, n, piv, tol);
  }

  Eigen::MatrixXcd G;
  if (m <= p) {
    // X = M^{-1} B^: apply E_0, ..., E_{n-2}, then back-substitute with U.
    Eigen::MatrixXcd X = B_.cast<cd>();
    for (Index k = 0; k + 1 < n; ++k) {
      if (swapped[static_cast<size_t>(k)]) X.row(k).swap(X.row(k + 1));
      const cd l = mult[static_cast<size_t>(k)];
      if (l != cd(0.0, 0.0)) X.row(k + 1) -= l * X.row(k);
    }
    for (Index k = n - 1; k >= 0; --k) {
      if (k + 1 < n) {
        X.row(k) -= U.row(k).segment(k + 1, n - k - 1) * X.bottomRows(n - k - 1);
      }
      X.row(k) /= U(k, k);
    }
    G = C_.cast<cd>() * X;
  } else {
    // Z = C^ M^{-1} = (C^ U^{-1}) E_{n-2} ... E_0: forward solve Z U = C^ by
    // rows of U, then apply the E_k from the right in reverse order.
    Eigen::MatrixXcd Z = C_.cast<cd>();
    for (Index k = 0; k < n; ++k) {
      Z.col(k) /= U(k, k);
      if (k + 1 < n) {
        Z.rightCols(n - k - 1).noalias() -= Z.col(k) * U.row(k).segment(k + 1, n - k - 1);
      }
    }
    for (Index k = n - 2; k >= 0; --k) {
      const cd l = mult[static_cast<size_t>(k)];
      if (l != cd(0.0, 0.0)) Z.col(k) -= l * Z.col(k + 1);
      if (swapped[static_cast<size_t>(k)]) Z.col(k).swap(Z.col(k + 1));
    }
    G = Z * B_.cast<cd>();
  }
  G += D_.cast<cd>();
  check_finite_response(G, function, on_axis, s);
  return G;
}

Eigen::MatrixXcd FrequencyResponseEvaluator::evaluate_quasi_triangular(cd s, const char* function,
                                                                       bool on_axis) const {
  const Index n = H_.rows(), m = B_.cols(), p = C_.rows();
  const Index blocks = static_cast<Index>(block_.size());
  const auto start = [&](Index b) { return block_[static_cast<size_t>(b)]; };
  const auto size = [&](Index b) { return (b + 1 < blocks ? start(b + 1) : n) - start(b); };
  // The inverse of each diagonal block of sI - H from its LU with partial
  // pivoting: the pivots the Hessenberg LU would have (it eliminates only
  // within these blocks), checked against the same tolerance.
  const double tol = static_cast<double>(n) * kEps * (norm1_H_ + std::abs(s));
  std::vector<Eigen::Matrix2cd> inverse(static_cast<size_t>(blocks));
  for (Index b = 0; b < blocks; ++b) {
    const Index i = start(b);
    Eigen::Matrix2cd& X = inverse[static_cast<size_t>(b)];
    if (size(b) == 1) {
      const cd d = s - H_(i, i);
      if (!(std::abs(d) > tol)) throw_singular(function, on_axis, s, i, n, std::abs(d), tol);
      X(0, 0) = 1.0 / d;
      continue;
    }
    Eigen::Matrix2cd M;
    M << s - H_(i, i), -H_(i, i + 1), -H_(i + 1, i), s - H_(i + 1, i + 1);
    const bool swap = std::abs(M(1, 0)) > std::abs(M(0, 0));
    if (swap) M.row(0).swap(M.row(1));
    const cd l = M(1, 0) / M(0, 0);
    const cd u11 = M(1, 1) - l * M(0, 1);
    if (!(std::abs(M(0, 0)) > tol)) throw_singular(function, on_axis, s, i, n, std::abs(M(0, 0)), tol);
    if (!(std::abs(u11) > tol)) throw_singular(function, on_axis, s, i + 1, n, std::abs(u11), tol);
    // (P M)^{-1} = U^{-1} L^{-1}; M^{-1} = (P M)^{-1} P swaps its columns.
    X << 1.0 / M(0, 0) + M(0, 1) * l / (M(0, 0) * u11), -M(0, 1) / (M(0, 0) * u11), -l / u11, 1.0 / u11;
    if (swap) X.col(0).swap(X.col(1));
  }
  // Real and imaginary parts kept apart: the updates are real GEMVs with H.
  Eigen::MatrixXd Gr, Gi;
  if (m <= p) {
    // (sI - H) X = B^ by blocks from the last: X_b = inv_b (B_b + H_{b,>b} X_{>b}).
    Eigen::MatrixXd Xr = B_, Xi = Eigen::MatrixXd::Zero(n, m);
    for (Index b = blocks - 1; b >= 0; --b) {
      const Index i = start(b), k = size(b);
      const Eigen::MatrixXcd x = inverse[static_cast<size_t>(b)].topLeftCorner(k, k) *
                                 (Xr.middleRows(i, k).cast<cd>() + cd(0, 1) * Xi.middleRows(i, k).cast<cd>());
      Xr.middleRows(i, k) = x.real();
      Xi.middleRows(i, k) = x.imag();
      if (i > 0) {
        Xr.topRows(i).noalias() += H_.block(0, i, i, k) * Xr.middleRows(i, k);
        Xi.topRows(i).noalias() += H_.block(0, i, i, k) * Xi.middleRows(i, k);
      }
    }
    Gr = C_ * Xr;
    Gi = C_ * Xi;
  } else {
    // Z (sI - H) = C^ by blocks from the first: Z_b = (C_b + Z_{<b} H_{<b,b}) inv_b.
    Eigen::MatrixXd Zr(p, n), Zi(p, n);
    for (Index b = 0; b < blocks; ++b) {
      const Index i = start(b), k = size(b);
      Eigen::MatrixXd ar = C_.middleCols(i, k), ai = Eigen::MatrixXd::Zero(p, k);
      if (i > 0) {
        ar.noalias() += Zr.leftCols(i) * H_.block(0, i, i, k);
        ai.noalias() += Zi.leftCols(i) * H_.block(0, i, i, k);
      }
      const Eigen::MatrixXcd z =
          (ar.cast<cd>() + cd(0, 1) * ai.cast<cd>()) * inverse[static_cast<size_t>(b)].topLeftCorner(k, k);
      Zr.middleCols(i, k) = z.real();
      Zi.middleCols(i, k) = z.imag();
    }
    Gr = Zr * B_;
    Gi = Zi * B_;
  }
  Eigen::MatrixXcd G = (Gr + D_).cast<cd>() + cd(0, 1) * Gi.cast<cd>();
  check_finite_response(G, function, on_axis, s);
  return G;
}

// ---------------------------------------------------------------------------

FrequencyResponse frequency_response(const StateSpace& sys, const Eigen::VectorXd& omega) {
  sys.validate("frequency_response");
  for (Index k = 0; k < omega.size(); ++k) {
    if (!std::isfinite(omega(k))) {
      throw InvalidInput("frequency_response: omega(" + std::to_string(k) + ") = " +
                         num(omega(k)) + " is not finite");
    }
  }
  FrequencyResponse r;
  r.omega = omega;
  r.G.reserve(static_cast<size_t>(omega.size()));
  if (omega.size() == 0) return r;
  const FrequencyResponseEvaluator ev(sys);
  for (Index k = 0; k < omega.size(); ++k) r.G.push_back(ev.evaluate(omega(k)));
  return r;
}

Eigen::VectorXd default_frequency_grid(const StateSpace& sys, int points) {
  if (points < 2) {
    throw InvalidInput("default_frequency_grid: points = " + std::to_string(points) +
                       " must be >= 2");
  }
  sys.validate("default_frequency_grid");
  const Index n = sys.A.rows();
  const double norm1_A = sys.A.cwiseAbs().colwise().sum().maxCoeff();
  const double zero_tol = static_cast<double>(n) * kEps * norm1_A;

  std::vector<cd> lambda;
  if (n == 1) {
    lambda.emplace_back(sys.A(0, 0), 0.0);
  } else if (is_upper_hessenberg(sys.A)) {  // e.g. a Schur form: deflates at once
    lambda = hessenberg_eigenvalues(sys.A, "default_frequency_grid");
  } else {
    Eigen::HessenbergDecomposition<Eigen::MatrixXd> hess(sys.A);
    lambda = hessenberg_eigenvalues(hess.matrixH(), "default_frequency_grid");
  }
  double lo = kInf, hi = 0.0;
  for (const cd& l : lambda) {
    const double r = std::abs(l);
    if (r > zero_tol) {
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
  }
  if (!(hi > 0.0)) {  // every eigenvalue is zero: integrators only
    const double scale = norm1_A > 0.0 ? norm1_A : 1.0;
    lo = scale;
    hi = scale;
  }
  const double l0 = std::log10(lo / 100.0);
  const double l1 = std::log10(hi * 100.0);
  Eigen::VectorXd w(points);
  for (int i = 0; i < points; ++i) {
    w(i) = std::pow(10.0, l0 + (l1 - l0) * static_cast<double>(i) / (points - 1));
  }
  w(0) = lo / 100.0;
  w(points - 1) = hi * 100.0;
  return w;
}

namespace {
void check_refine(int refine_iterations, const char* fn) {
  if (refine_iterations < 0) {
    throw InvalidInput(std::string(fn) + ": refine_iterations = " + std::to_string(refine_iterations) +
                       " must be >= 0");
  }
}
// G - Gr needs the same inputs and outputs on both sides.
void check_same_io(const StateSpace& G, const StateSpace& Gr, const char* fn) {
  if (G.m() != Gr.m() || G.p() != Gr.p()) {
    throw InvalidInput(std::string(fn) + ": G has " + std::to_string(G.m()) + " inputs and " +
                       std::to_string(G.p()) + " outputs but Gr has " + std::to_string(Gr.m()) +
                       " inputs and " + std::to_string(Gr.p()) + " outputs (they must be equal)");
  }
}
}  // namespace

// The real Schur form (EvaluatorForm::kSchur): the reference evaluates G at
// every candidate, hundreds of points, where the quasi-triangular solve pays
// for DGEES; it reads H alone, with no n x n complex LU (16 MB at n = 1000),
// and the pole frequencies come from its diagonal blocks. Measured on a
// 1000-state wing's study checks: 2.2 s per check instead of 5.5 s alone,
// and with two servers at once 1.5 s each instead of 19 s (the LU's working
// set, two of them in this machine's cache; docs/benchmarks.md).
HinfReference::HinfReference(const StateSpace& G, const Eigen::VectorXd& omega_grid)
    : G_(G), ev_(G, EvaluatorForm::kSchur) {
  check_grid(omega_grid, "hinf_reference");
  candidates_.assign(omega_grid.data(), omega_grid.data() + omega_grid.size());
  add_pole_frequencies(ev_.hessenberg(), "hinf_reference", &candidates_);
  // G at every shared candidate (and DC, which grid_and_refine adds), once.
  for (double w : candidates_) {
    if (table_.count(w)) continue;
    try {
      table_.emplace(w, ev_.evaluate(w));
    } catch (const NumericalError&) {
      table_.emplace(w, std::nullopt);
    }
  }
  if (!table_.count(0.0)) {
    try {
      table_.emplace(0.0, ev_.evaluate(0.0));
    } catch (const NumericalError&) {
      table_.emplace(0.0, std::nullopt);
    }
  }
}

std::optional<Eigen::MatrixXcd> HinfReference::response(double omega) const {
  const auto it = table_.find(omega);
  if (it != table_.end()) return it->second;
  try {
    return ev_.evaluate(omega);
  } catch (const NumericalError&) {
    return std::nullopt;
  }
}

HinfEstimate HinfReference::norm(int refine_iterations) const {
  check_refine(refine_iterations, "hinf_reference");
  const auto f = [this](double w) -> Sample {
    const std::optional<Eigen::MatrixXcd> g = response(w);
    return g ? Sample{Status::kFinite, sigma_max(*g)} : Sample{Status::kInfinite, kInf};
  };
  return grid_and_refine(f, candidates_, sigma_max(G_.D), refine_iterations);
}

HinfEstimate HinfReference::error(const StateSpace& Gr, int refine_iterations) const {
  const char* fn = "estimate_hinf_error";
  Gr.validate("estimate_hinf_error: Gr");
  check_same_io(G_, Gr, fn);
  check_refine(refine_iterations, fn);
  const FrequencyResponseEvaluator evr(Gr);
  std::vector<double> candidates = candidates_;
  add_pole_frequencies(evr.hessenberg(), fn, &candidates);
  const auto f = [this, &evr](double w) -> Sample {
    const std::optional<Eigen::MatrixXcd> g = response(w);
    Eigen::MatrixXcd gr;
    bool singular_r = false;
    try {
      gr = evr.evaluate(w);
    } catch (const NumericalError&) {
      singular_r = true;
    }
    if (!g && singular_r) return {Status::kSkip, 0.0};
    if (!g || singular_r) return {Status::kInfinite, kInf};
    return {Status::kFinite, sigma_max(Eigen::MatrixXcd(*g - gr))};
  };
  const Eigen::MatrixXd dD = G_.D - Gr.D;
  return grid_and_refine(f, std::move(candidates), sigma_max(dD), refine_iterations);
}

HinfEstimate estimate_hinf_norm(const StateSpace& sys, const Eigen::VectorXd& omega_grid,
                                int refine_iterations) {
  const char* fn = "estimate_hinf_norm";
  sys.validate(fn);
  check_grid(omega_grid, fn);
  check_refine(refine_iterations, fn);
  return HinfReference(sys, omega_grid).norm(refine_iterations);
}

HinfEstimate estimate_hinf_error(const StateSpace& G, const StateSpace& Gr,
                                 const Eigen::VectorXd& omega_grid, int refine_iterations) {
  const char* fn = "estimate_hinf_error";
  G.validate("estimate_hinf_error: G");
  Gr.validate("estimate_hinf_error: Gr");
  check_same_io(G, Gr, fn);
  check_grid(omega_grid, fn);
  check_refine(refine_iterations, fn);
  return HinfReference(G, omega_grid).error(Gr, refine_iterations);
}

}  // namespace ase

namespace ase {

HinfEstimate estimate_truncation_error(const StateSpace& balanced, int r,
                                       const Eigen::VectorXd& omega_grid, int refine_iterations) {
  const char* fn = "estimate_truncation_error";
  balanced.validate(fn);
  check_grid(omega_grid, fn);
  const int k = balanced.n();
  if (r < 0 || r > k) {
    throw InvalidInput(std::string(fn) + ": r = " + std::to_string(r) + " is not in [0, " +
                       std::to_string(k) + "]");
  }
  if (r == k) return HinfEstimate{};
  const int m = balanced.m(), p = balanced.p(), q = k - r;
  // H2 = (A, [0; I], C, 0): p x q.   F = (A11, B1, A21, B2): q x m (static when r = 0).
  StateSpace h2;
  h2.A = balanced.A;
  h2.B = Eigen::MatrixXd::Zero(k, q);
  h2.B.bottomRows(q).setIdentity();
  h2.C = balanced.C;
  h2.D = Eigen::MatrixXd::Zero(p, q);
  // Hundreds of points (the grid, the pole frequencies, the refinement): the
  // Schur form's cheaper points pay for its reduction.
  const FrequencyResponseEvaluator ev_h2(h2, EvaluatorForm::kSchur);
  std::unique_ptr<FrequencyResponseEvaluator> ev_f;
  if (r > 0) {
    StateSpace f;
    f.A = balanced.A.topLeftCorner(r, r);
    f.B = balanced.B.topRows(r);
    f.C = balanced.A.bottomLeftCorner(q, r);
    f.D = balanced.B.bottomRows(q);
    ev_f = std::make_unique<FrequencyResponseEvaluator>(f, EvaluatorForm::kSchur);
  }
  const Eigen::MatrixXcd B2 = balanced.B.bottomRows(q).cast<cd>();
  std::vector<double> candidates(omega_grid.data(), omega_grid.data() + omega_grid.size());
  add_pole_frequencies(ev_h2.hessenberg(), fn, &candidates);
  if (ev_f) add_pole_frequencies(ev_f->hessenberg(), fn, &candidates);
  (void)m;
  const auto fval = [&](double w) -> Sample {
    try {
      const Eigen::MatrixXcd F = ev_f ? ev_f->evaluate(w) : B2;
      return {Status::kFinite, sigma_max(Eigen::MatrixXcd(ev_h2.evaluate(w) * F))};
    } catch (const NumericalError&) {
      return {Status::kInfinite, kInf};
    }
  };
  return grid_and_refine(fval, std::move(candidates), 0.0, refine_iterations);
}

}  // namespace ase
