#include "reduction/square_root.h"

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

}  // namespace ase
