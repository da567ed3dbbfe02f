#include "reduction/square_root.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"

namespace ase {

int numerical_rank(const Eigen::VectorXd& sigma) {
  if (sigma.size() == 0) return 0;
  const double cut = static_cast<double>(sigma.size()) * std::numeric_limits<double>::epsilon() * sigma(0);
  return static_cast<int>((sigma.array() > cut).count());
}

int select_order(const Eigen::VectorXd& sigma, const OrderRule& rule, int fixed_states, int rank,
                 std::string* notes) {
  const int n = static_cast<int>(sigma.size());
  std::ostringstream os;
  int r = 0;
  if (rule.order) {
    r = *rule.order - fixed_states;
    if (r < 0) {
      std::ostringstream e;
      e << "order " << *rule.order << " is below the number of unstable states (" << fixed_states
        << "), which are kept exactly";
      throw InvalidInput(e.str());
    }
    if (r > n) {
      os << "order " << *rule.order << " exceeds the model order; keeping all " << n << " stable states. ";
      r = n;
    }
  } else if (rule.hsv_tol) {
    while (r < n && sigma(r) > *rule.hsv_tol) ++r;
  } else if (rule.error_bound) {
    // Smallest r with 2 sum_{i > r} sigma_i <= error_bound, the tail summed
    // from the smallest value up.
    r = n;
    double tail = 0;
    while (r > 0 && 2 * (tail + sigma(r - 1)) <= *rule.error_bound) tail += sigma(--r);
  }
  if (r > rank) {
    os << "kept " << rank << " instead of " << r
       << " stable states: the others have Hankel singular values below n*eps*sigma_1 "
          "(uncontrollable or unobservable). ";
    r = rank;
  }
  if (notes) *notes += os.str();
  return r;
}

double truncation_bound(const Eigen::VectorXd& sigma, int r) {
  return 2 * sigma.tail(sigma.size() - r).sum();
}

SquareRootBases square_root_bases(const Eigen::Ref<const Eigen::MatrixXd>& L_c,
                                  const Eigen::Ref<const Eigen::MatrixXd>& L_o,
                                  const Eigen::Ref<const Eigen::MatrixXd>& U,
                                  const Eigen::Ref<const Eigen::MatrixXd>& V,
                                  const Eigen::Ref<const Eigen::VectorXd>& s, int k) {
  const Eigen::VectorXd isq = s.head(k).cwiseSqrt().cwiseInverse();
  SquareRootBases b;
  b.T_r = L_c * V.leftCols(k) * isq.asDiagonal();
  b.T_l = L_o * U.leftCols(k) * isq.asDiagonal();
  return b;
}

namespace {

// +1 or -1: the sign of the first entry of v within 1e-8 of its largest
// magnitude; 0 when v is zero.
double leading_sign(const Eigen::Ref<const Eigen::VectorXd>& v) {
  const double top = v.size() ? v.cwiseAbs().maxCoeff() : 0.0;
  if (!(top > 0)) return 0.0;
  for (Eigen::Index j = 0; j < v.size(); ++j) {
    if (std::abs(v(j)) >= (1 - 1e-8) * top) return v(j) > 0 ? 1.0 : -1.0;
  }
  return 1.0;
}

}  // namespace

Eigen::VectorXd canonicalize_signs(Eigen::MatrixXd& V, Eigen::MatrixXd& W, const Eigen::Ref<const Eigen::MatrixXd>& B,
                                   const Eigen::Ref<const Eigen::MatrixXd>& C) {
  const Eigen::Index k = V.cols();
  Eigen::VectorXd signs = Eigen::VectorXd::Ones(k);
  if (k == 0) return signs;
  const Eigen::MatrixXd Br = W.transpose() * B;  // k x m
  const Eigen::MatrixXd Cr = C * V;              // p x k
  const double row_scale = Br.size() ? Br.rowwise().norm().maxCoeff() : 0.0;
  for (Eigen::Index i = 0; i < k; ++i) {
    double s = Br.cols() && Br.row(i).norm() > 1e-12 * row_scale ? leading_sign(Br.row(i).transpose()) : 0.0;
    if (s == 0.0 && Cr.rows()) s = leading_sign(Cr.col(i));
    if (s < 0) {
      V.col(i) *= -1;
      W.col(i) *= -1;
      signs(i) = -1;
    }
  }
  return signs;
}

}  // namespace ase
