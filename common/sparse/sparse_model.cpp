#include "sparse/sparse_model.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "core/checks.h"
#include "sparse/shifted_solver.h"
#include "reduction/time_scaling.h"

namespace ase {

namespace {

}  // namespace

void SparseDescriptorModel::validate(const std::string& context) const {
  if (A.rows() == 0 || A.rows() != A.cols()) {
    throw InvalidInput(context + ": A is " + shape_string(A.rows(), A.cols()) + ", expected square and non-empty");
  }
  const Eigen::Index nn = A.rows();
  if (!identity_E() && (E.rows() != nn || E.cols() != nn)) {
    throw InvalidInput(context + ": E is " + shape_string(E.rows(), E.cols()) + ", A is " + shape_string(nn, nn) +
                       " (E must be empty for the identity, or the size of A)");
  }
  if (B.rows() != nn) throw InvalidInput(context + ": B has " + std::to_string(B.rows()) + " rows, A has " + std::to_string(nn));
  if (B.cols() == 0) throw InvalidInput(context + ": B has no columns (no inputs)");
  if (C.cols() != nn) throw InvalidInput(context + ": C has " + std::to_string(C.cols()) + " columns, A has " + std::to_string(nn));
  if (C.rows() == 0) throw InvalidInput(context + ": C has no rows (no outputs)");
  if (D.size() != 0 && (D.rows() != C.rows() || D.cols() != B.cols())) {
    throw InvalidInput(context + ": D is " + shape_string(D.rows(), D.cols()) + ", expected " + shape_string(C.rows(), B.cols()) +
                       " (p x m) or empty");
  }
  if (!state_kinds.empty() && static_cast<Eigen::Index>(state_kinds.size()) != nn) {
    throw InvalidInput(context + ": " + std::to_string(state_kinds.size()) + " state kinds for " +
                       std::to_string(nn) + " states");
  }
  require_finite(context, "A", A);
  if (!identity_E()) require_finite(context, "E", E);
  require_finite(context, "B", B);
  require_finite(context, "C", C);
  require_finite(context, "D", D);
}

Eigen::MatrixXd SparseDescriptorModel::feedthrough() const {
  if (D.size() != 0) return D;
  return Eigen::MatrixXd::Zero(C.rows(), B.cols());
}

SparseDescriptorModel from_second_order(const Eigen::SparseMatrix<double>& M,
                                        const Eigen::SparseMatrix<double>& Dmp,
                                        const Eigen::SparseMatrix<double>& K,
                                        const Eigen::Ref<const Eigen::MatrixXd>& B_in,
                                        const Eigen::Ref<const Eigen::MatrixXd>& C_pos,
                                        const Eigen::Ref<const Eigen::MatrixXd>& C_vel) {
  const std::string fn = "from_second_order";
  const Eigen::Index nq = M.rows();
  if (nq == 0 || M.cols() != nq) throw InvalidInput(fn + ": M is " + shape_string(M.rows(), M.cols()) + ", expected square and non-empty");
  if (K.rows() != nq || K.cols() != nq) throw InvalidInput(fn + ": K is " + shape_string(K.rows(), K.cols()) + ", M is " + shape_string(nq, nq));
  const bool damped = Dmp.size() != 0;
  if (damped && (Dmp.rows() != nq || Dmp.cols() != nq)) {
    throw InvalidInput(fn + ": the damping matrix is " + shape_string(Dmp.rows(), Dmp.cols()) + ", M is " + shape_string(nq, nq));
  }
  if (B_in.rows() != nq) throw InvalidInput(fn + ": B has " + std::to_string(B_in.rows()) + " rows, M has " + std::to_string(nq));
  if (C_pos.size() == 0 && C_vel.size() == 0) throw InvalidInput(fn + ": both C_pos and C_vel are empty (no outputs)");
  const Eigen::Index p = C_pos.size() != 0 ? C_pos.rows() : C_vel.rows();
  if (C_pos.size() != 0 && C_pos.cols() != nq) {
    throw InvalidInput(fn + ": C_pos has " + std::to_string(C_pos.cols()) + " columns, M has " + std::to_string(nq));
  }
  if (C_vel.size() != 0 && (C_vel.cols() != nq || C_vel.rows() != p)) {
    throw InvalidInput(fn + ": C_vel is " + shape_string(C_vel.rows(), C_vel.cols()) + ", expected " + shape_string(p, nq));
  }

  using T = Eigen::Triplet<double>;
  const Eigen::Index n = 2 * nq;
  std::vector<T> e, a;
  for (Eigen::Index i = 0; i < nq; ++i) {
    e.emplace_back(i, i, 1.0);
    a.emplace_back(i, nq + i, 1.0);
  }
  auto add = [](std::vector<T>& t, const Eigen::SparseMatrix<double>& S, Eigen::Index r0, Eigen::Index c0, double s) {
    for (int j = 0; j < S.outerSize(); ++j)
      for (Eigen::SparseMatrix<double>::InnerIterator it(S, j); it; ++it) t.emplace_back(r0 + it.row(), c0 + it.col(), s * it.value());
  };
  add(e, M, nq, nq, 1.0);
  add(a, K, nq, 0, -1.0);
  if (damped) add(a, Dmp, nq, nq, -1.0);

  SparseDescriptorModel out;
  out.E.resize(n, n);
  out.E.setFromTriplets(e.begin(), e.end());
  out.A.resize(n, n);
  out.A.setFromTriplets(a.begin(), a.end());
  out.E.makeCompressed();
  out.A.makeCompressed();
  out.B = Eigen::MatrixXd::Zero(n, B_in.cols());
  out.B.bottomRows(nq) = B_in;
  out.C = Eigen::MatrixXd::Zero(p, n);
  if (C_pos.size() != 0) out.C.leftCols(nq) = C_pos;
  if (C_vel.size() != 0) out.C.rightCols(nq) = C_vel;
  out.D = Eigen::MatrixXd::Zero(p, B_in.cols());
  out.state_kinds.assign(nq, StateKind::kDisplacement);
  out.state_kinds.insert(out.state_kinds.end(), nq, StateKind::kVelocity);
  out.output_kind = C_vel.size() == 0 ? OutputKind::kDisplacement
                                      : (C_pos.size() == 0 ? OutputKind::kVelocity : OutputKind::kUnspecified);
  out.validate(fn);
  return out;
}

Eigen::SparseMatrix<double> sparse_from_triplets(long long rows, long long cols, const std::vector<long long>& row,
                                                 const std::vector<long long>& col, const std::vector<double>& value,
                                                 const std::string& context) {
  if (rows < 0 || cols < 0) {
    throw InvalidInput(context + ": the shape " + shape_string(rows, cols) + " is negative");
  }
  if (row.size() != value.size() || col.size() != value.size()) {
    throw InvalidInput(context + ": row, col and value have " + std::to_string(row.size()) + ", " +
                       std::to_string(col.size()) + " and " + std::to_string(value.size()) + " entries");
  }
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(value.size());
  for (size_t k = 0; k < value.size(); ++k) {
    const long long i = row[k], j = col[k];
    if (i < 0 || i >= rows || j < 0 || j >= cols) {
      throw InvalidInput(context + ": entry " + std::to_string(k) + " at (" + std::to_string(i) + "," +
                         std::to_string(j) + ") is outside " + shape_string(rows, cols));
    }
    if (!std::isfinite(value[k])) {
      throw InvalidInput(context + "(" + std::to_string(i) + "," + std::to_string(j) + ") is " +
                         (std::isnan(value[k]) ? "NaN" : "infinite"));
    }
    t.emplace_back(static_cast<int>(i), static_cast<int>(j), value[k]);
  }
  Eigen::SparseMatrix<double> S(rows, cols);
  S.setFromTriplets(t.begin(), t.end());
  S.makeCompressed();
  return S;
}

StateSpace to_dense_state_space(const SparseDescriptorModel& model) {
  model.validate("to_dense_state_space");
  StateSpace s;
  const Eigen::MatrixXd A = Eigen::MatrixXd(model.A);
  if (model.identity_E()) {
    s.A = A;
    s.B = model.B;
  } else {
    const Eigen::MatrixXd E = Eigen::MatrixXd(model.E);
    Eigen::PartialPivLU<Eigen::MatrixXd> lu(E);
    const double rc = lu.rcond();
    if (!(rc > model.n() * std::numeric_limits<double>::epsilon())) {
      std::ostringstream os;
      os << "to_dense_state_space: E is singular to working precision (reciprocal condition estimate " << rc << ")";
      throw NumericalError(os.str());
    }
    s.A = lu.solve(A);
    s.B = lu.solve(model.B);
  }
  s.C = model.C;
  s.D = model.feedthrough();
  s.state_kinds = model.state_kinds;
  s.output_kind = model.output_kind;
  s.name = model.name;
  s.validate("to_dense_state_space");
  return s;
}

std::vector<Eigen::MatrixXcd> sparse_frequency_response(const SparseDescriptorModel& model,
                                                        const Eigen::VectorXd& omega) {
  model.validate("sparse_frequency_response");
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    if (!std::isfinite(omega(k))) {
      throw InvalidInput("sparse_frequency_response: omega(" + std::to_string(k) + ") is not finite");
    }
  }
  ShiftedSparseSolver solver(model.A, model.E);
  const Eigen::MatrixXcd B = model.B.cast<std::complex<double>>();
  const Eigen::MatrixXcd D = model.feedthrough().cast<std::complex<double>>();
  std::vector<Eigen::MatrixXcd> G;
  G.reserve(omega.size());
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    // (j w E - A)^{-1} B = -(A + p E)^{-1} B with p = -j w.
    const std::complex<double> p(0.0, -omega(k));
    Eigen::MatrixXcd X;
    try {
      X = solver.solve(p, B);
    } catch (const NumericalError& e) {
      std::ostringstream os;
      os << "sparse_frequency_response: j omega E - A is singular at omega = " << omega(k) << " (" << e.what() << ")";
      throw NumericalError(os.str());
    }
    G.push_back(D - model.C * X);
    solver.clear();  // one frequency at a time: keep one LU in memory
  }
  return G;
}

SparseTimeScaledModel time_scale(const SparseDescriptorModel& model, double alpha) {
  model.validate("time_scale");
  SparseTimeScaledModel out;
  static_cast<TimeScale&>(out) =
      time_scale_factors(model.state_kinds, model.n(), model.output_kind, alpha, "time_scale");
  const int n = model.n();
  const Eigen::VectorXd& r = out.r;
  SparseDescriptorModel& t = out.model;
  t = model;
  // E~ = R^{-1} E R, A~ = (1/alpha) R^{-1} A R: entry (i,j) times r_j / r_i (/ alpha).
  for (int j = 0; j < t.A.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(t.A, j); it; ++it) it.valueRef() *= r(j) / (alpha * r(it.row()));
  if (!t.identity_E()) {
    for (int j = 0; j < t.E.outerSize(); ++j)
      for (Eigen::SparseMatrix<double>::InnerIterator it(t.E, j); it; ++it) it.valueRef() *= r(j) / r(it.row());
  }
  for (int i = 0; i < n; ++i) t.B.row(i) = model.B.row(i) / (alpha * r(i));
  for (int j = 0; j < n; ++j) t.C.col(j) = model.C.col(j) * (r(j) / out.beta);
  t.D = model.feedthrough() / out.beta;
  return out;
}

}  // namespace ase
