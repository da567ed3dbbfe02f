#pragma once
// Preconditions shared by every layer, with one message format, and the
// constants more than one module needs.
//   shape_string(M)                  "3 x 4"
//   require_finite(ctx, "A", M)      throws InvalidInput "ctx: A(2,1) is NaN"
//                                    (or "... is infinite"), naming the first
//                                    offending entry in column-major order
//   max_real_part(eigenvalues)       the spectral abscissa, -inf when empty

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <string>

namespace ase {

inline constexpr double kPi = 3.14159265358979323846;

std::string shape_string(Eigen::Index rows, Eigen::Index cols);
template <class Matrix>
std::string shape_string(const Matrix& M) {
  return shape_string(M.rows(), M.cols());
}

/// @throws InvalidInput "<context>: <name>(i,j) is NaN|infinite". Cost O(size).
void require_finite(const std::string& context, const std::string& name,
                    const Eigen::Ref<const Eigen::MatrixXd>& M);
/// The same over the stored entries of a sparse matrix. Cost O(nnz).
void require_finite(const std::string& context, const std::string& name,
                    const Eigen::SparseMatrix<double>& S);

/// max_i Re(lambda_i); -infinity for no eigenvalues.
double max_real_part(const Eigen::Ref<const Eigen::VectorXcd>& eigenvalues);

}  // namespace ase
