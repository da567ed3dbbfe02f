#include "core/checks.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace ase {

namespace {
[[noreturn]] void throw_not_finite(const std::string& context, const std::string& name,
                                   Eigen::Index i, Eigen::Index j, double v) {
  throw InvalidInput(context + ": " + name + "(" + std::to_string(i) + "," + std::to_string(j) +
                     ") is " + (std::isnan(v) ? "NaN" : "infinite"));
}
}  // namespace

std::string shape_string(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

void require_finite(const std::string& context, const std::string& name,
                    const Eigen::Ref<const Eigen::MatrixXd>& M) {
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      if (!std::isfinite(M(i, j))) throw_not_finite(context, name, i, j, M(i, j));
    }
  }
}

void require_finite(const std::string& context, const std::string& name,
                    const Eigen::SparseMatrix<double>& S) {
  for (Eigen::Index j = 0; j < S.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(S, j); it; ++it) {
      if (!std::isfinite(it.value())) throw_not_finite(context, name, it.row(), it.col(), it.value());
    }
  }
}

double max_real_part(const Eigen::Ref<const Eigen::VectorXcd>& eigenvalues) {
  double a = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) a = std::max(a, eigenvalues(i).real());
  return a;
}

}  // namespace ase
