#include "sparse_model.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "errors.h"
#include "io/json.h"
#include "io/mat.h"
#include "shifted_solver.h"
#include "time_scaling.h"

namespace ase {

namespace {

std::string shape(Eigen::Index r, Eigen::Index c) { return std::to_string(r) + " x " + std::to_string(c); }

void check_finite_sparse(const Eigen::SparseMatrix<double>& S, const std::string& context, const char* name) {
  for (int j = 0; j < S.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(S, j); it; ++it) {
      if (!std::isfinite(it.value())) {
        std::ostringstream os;
        os << context << ": " << name << "(" << it.row() << "," << it.col() << ") is "
           << (std::isnan(it.value()) ? "NaN" : "infinite");
        throw InvalidInput(os.str());
      }
    }
  }
}

void check_finite_dense(const Eigen::MatrixXd& M, const std::string& context, const char* name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      if (!std::isfinite(M(i, j))) {
        std::ostringstream os;
        os << context << ": " << name << "(" << i << "," << j << ") is " << (std::isnan(M(i, j)) ? "NaN" : "infinite");
        throw InvalidInput(os.str());
      }
    }
  }
}

}  // namespace

void SparseDescriptorModel::validate(const std::string& context) const {
  if (A.rows() == 0 || A.rows() != A.cols()) {
    throw InvalidInput(context + ": A is " + shape(A.rows(), A.cols()) + ", expected square and non-empty");
  }
  const Eigen::Index nn = A.rows();
  if (!identity_E() && (E.rows() != nn || E.cols() != nn)) {
    throw InvalidInput(context + ": E is " + shape(E.rows(), E.cols()) + ", A is " + shape(nn, nn) +
                       " (E must be empty for the identity, or the size of A)");
  }
  if (B.rows() != nn) throw InvalidInput(context + ": B has " + std::to_string(B.rows()) + " rows, A has " + std::to_string(nn));
  if (B.cols() == 0) throw InvalidInput(context + ": B has no columns (no inputs)");
  if (C.cols() != nn) throw InvalidInput(context + ": C has " + std::to_string(C.cols()) + " columns, A has " + std::to_string(nn));
  if (C.rows() == 0) throw InvalidInput(context + ": C has no rows (no outputs)");
  if (D.size() != 0 && (D.rows() != C.rows() || D.cols() != B.cols())) {
    throw InvalidInput(context + ": D is " + shape(D.rows(), D.cols()) + ", expected " + shape(C.rows(), B.cols()) +
                       " (p x m) or empty");
  }
  if (!state_kinds.empty() && static_cast<Eigen::Index>(state_kinds.size()) != nn) {
    throw InvalidInput(context + ": " + std::to_string(state_kinds.size()) + " state kinds for " +
                       std::to_string(nn) + " states");
  }
  check_finite_sparse(A, context, "A");
  if (!identity_E()) check_finite_sparse(E, context, "E");
  check_finite_dense(B, context, "B");
  check_finite_dense(C, context, "C");
  check_finite_dense(D, context, "D");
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
  if (nq == 0 || M.cols() != nq) throw InvalidInput(fn + ": M is " + shape(M.rows(), M.cols()) + ", expected square and non-empty");
  if (K.rows() != nq || K.cols() != nq) throw InvalidInput(fn + ": K is " + shape(K.rows(), K.cols()) + ", M is " + shape(nq, nq));
  const bool damped = Dmp.size() != 0;
  if (damped && (Dmp.rows() != nq || Dmp.cols() != nq)) {
    throw InvalidInput(fn + ": the damping matrix is " + shape(Dmp.rows(), Dmp.cols()) + ", M is " + shape(nq, nq));
  }
  if (B_in.rows() != nq) throw InvalidInput(fn + ": B has " + std::to_string(B_in.rows()) + " rows, M has " + std::to_string(nq));
  if (C_pos.size() == 0 && C_vel.size() == 0) throw InvalidInput(fn + ": both C_pos and C_vel are empty (no outputs)");
  const Eigen::Index p = C_pos.size() != 0 ? C_pos.rows() : C_vel.rows();
  if (C_pos.size() != 0 && C_pos.cols() != nq) {
    throw InvalidInput(fn + ": C_pos has " + std::to_string(C_pos.cols()) + " columns, M has " + std::to_string(nq));
  }
  if (C_vel.size() != 0 && (C_vel.cols() != nq || C_vel.rows() != p)) {
    throw InvalidInput(fn + ": C_vel is " + shape(C_vel.rows(), C_vel.cols()) + ", expected " + shape(p, nq));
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

SparseDescriptorModel read_sparse_mat(const std::string& path) {
  const std::string fn = "read_sparse_mat: " + path;
  std::vector<std::string> present;
  std::map<std::string, Eigen::SparseMatrix<double>> vars;
  try {
    present = list_mat_variables(path);
    vars = read_mat_sparse_variables(path, {"E", "A", "B", "C", "D", "M", "K"});
  } catch (const InvalidInput& e) {
    throw InvalidInput("read_sparse_mat: " + std::string(e.what()));
  }
  auto list = [&present]() {
    std::string s;
    for (const auto& v : present) s += (s.empty() ? "" : ", ") + v;
    return s.empty() ? std::string("none") : s;
  };
  auto need = [&](const char* name, const char* role) -> const Eigen::SparseMatrix<double>& {
    auto it = vars.find(name);
    if (it == vars.end()) {
      throw InvalidInput(fn + ": no variable '" + name + "' (" + role + "); variables present: " + list());
    }
    return it->second;
  };
  SparseDescriptorModel model;
  const bool first_order = vars.count("A") != 0;
  const bool second_order = vars.count("M") != 0 || vars.count("K") != 0;
  if (!first_order && !second_order) {
    throw InvalidInput(fn + ": neither 'A' (first order: E, A, B, C) nor 'M' and 'K' (second order: M, D, K, B, C)"
                            " found; variables present: " + list());
  }
  if (first_order) {
    if (second_order) throw InvalidInput(fn + ": holds both 'A' and 'M'/'K'; cannot tell first from second order");
    model.A = need("A", "the state matrix");
    if (vars.count("E") != 0) model.E = vars.at("E");
    model.B = Eigen::MatrixXd(need("B", "the input matrix"));
    model.C = Eigen::MatrixXd(need("C", "the output matrix"));
    if (vars.count("D") != 0) model.D = Eigen::MatrixXd(vars.at("D"));
    const Eigen::Index n = model.A.rows();
    if (model.A.cols() != n) throw InvalidInput(fn + ": variable 'A' is " + shape(n, model.A.cols()) + ", not square");
    if (!model.identity_E() && (model.E.rows() != n || model.E.cols() != n)) {
      throw InvalidInput(fn + ": variable 'E' is " + shape(model.E.rows(), model.E.cols()) + ", 'A' is " + shape(n, n));
    }
  } else {
    const auto& M = need("M", "the mass matrix");
    const auto& K = need("K", "the stiffness matrix");
    const Eigen::Index nq = M.rows();
    Eigen::SparseMatrix<double> Dmp;
    if (vars.count("D") != 0) {
      Dmp = vars.at("D");
      if (Dmp.rows() != nq || Dmp.cols() != nq) {
        throw InvalidInput(fn + ": variable 'D' (the damping of a second-order model) is " +
                           shape(Dmp.rows(), Dmp.cols()) + ", 'M' is " + shape(nq, M.cols()));
      }
    }
    if (M.cols() != nq) throw InvalidInput(fn + ": variable 'M' is " + shape(nq, M.cols()) + ", not square");
    if (K.rows() != nq || K.cols() != nq) throw InvalidInput(fn + ": variable 'K' is " + shape(K.rows(), K.cols()) + ", 'M' is " + shape(nq, nq));
    const Eigen::MatrixXd B = Eigen::MatrixXd(need("B", "the input matrix"));
    const Eigen::MatrixXd C = Eigen::MatrixXd(need("C", "the output matrix"));
    if (B.rows() != nq) throw InvalidInput(fn + ": variable 'B' has " + std::to_string(B.rows()) + " rows, 'M' has " + std::to_string(nq));
    if (C.cols() == nq) {
      model = from_second_order(M, Dmp, K, B, C, Eigen::MatrixXd());
    } else if (C.cols() == 2 * nq) {
      model = from_second_order(M, Dmp, K, B, C.leftCols(nq), C.rightCols(nq));
    } else {
      throw InvalidInput(fn + ": variable 'C' has " + std::to_string(C.cols()) + " columns, expected " +
                         std::to_string(nq) + " (positions) or " + std::to_string(2 * nq) + " (positions, velocities)");
    }
  }
  model.name = std::filesystem::path(path).stem().string();
  model.validate(fn);
  return model;
}

nlohmann::json sparse_to_json(const Eigen::SparseMatrix<double>& S) {
  nlohmann::json row = nlohmann::json::array(), col = nlohmann::json::array(), val = nlohmann::json::array();
  for (int j = 0; j < S.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(S, j); it; ++it) {
      row.push_back(it.row());
      col.push_back(it.col());
      val.push_back(it.value());
    }
  }
  return {{"rows", S.rows()}, {"cols", S.cols()}, {"row", row}, {"col", col}, {"value", val}};
}

Eigen::SparseMatrix<double> sparse_from_json(const nlohmann::json& j, const std::string& what) {
  const std::string fn = "sparse_from_json: " + what;
  if (!j.is_object()) throw InvalidInput(fn + ": expected an object with rows, cols, row, col, value");
  for (const char* k : {"rows", "cols", "row", "col", "value"}) {
    if (!j.contains(k)) throw InvalidInput(fn + ": missing field '" + k + "'");
  }
  if (!j["rows"].is_number_integer() || !j["cols"].is_number_integer() || j["rows"].get<long long>() < 0 ||
      j["cols"].get<long long>() < 0) {
    throw InvalidInput(fn + ": 'rows' and 'cols' must be non-negative integers");
  }
  const long long rows = j["rows"].get<long long>(), cols = j["cols"].get<long long>();
  const auto &r = j["row"], &c = j["col"], &v = j["value"];
  if (!r.is_array() || !c.is_array() || !v.is_array()) throw InvalidInput(fn + ": 'row', 'col' and 'value' must be arrays");
  if (r.size() != c.size() || r.size() != v.size()) {
    throw InvalidInput(fn + ": 'row', 'col' and 'value' have " + std::to_string(r.size()) + ", " +
                       std::to_string(c.size()) + " and " + std::to_string(v.size()) + " entries");
  }
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(r.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    if (!r[k].is_number_integer() || !c[k].is_number_integer() || !v[k].is_number()) {
      throw InvalidInput(fn + ": entry " + std::to_string(k) + " is not (integer, integer, number)");
    }
    const long long i = r[k].get<long long>(), jj = c[k].get<long long>();
    const double x = v[k].get<double>();
    if (i < 0 || i >= rows || jj < 0 || jj >= cols) {
      throw InvalidInput(fn + ": entry " + std::to_string(k) + " at (" + std::to_string(i) + "," + std::to_string(jj) +
                         ") is outside " + shape(rows, cols));
    }
    if (!std::isfinite(x)) throw InvalidInput(fn + ": entry " + std::to_string(k) + " is not finite");
    t.emplace_back(static_cast<int>(i), static_cast<int>(jj), x);
  }
  Eigen::SparseMatrix<double> S(rows, cols);
  S.setFromTriplets(t.begin(), t.end());
  S.makeCompressed();
  return S;
}

nlohmann::json to_json(const SparseDescriptorModel& model) {
  model.validate("to_json");
  nlohmann::json j;
  j["name"] = model.name;
  if (!model.identity_E()) j["E"] = sparse_to_json(model.E);
  j["A"] = sparse_to_json(model.A);
  j["B"] = matrix_to_json(model.B, "to_json: B");
  j["C"] = matrix_to_json(model.C, "to_json: C");
  j["D"] = matrix_to_json(model.feedthrough(), "to_json: D");
  nlohmann::json kinds = nlohmann::json::array();
  for (StateKind k : model.state_kinds) kinds.push_back(to_string(k));
  j["state_kinds"] = kinds;
  j["output_kind"] = to_string(model.output_kind);
  return j;
}

SparseDescriptorModel sparse_model_from_json(const nlohmann::json& j) {
  const std::string fn = "sparse_model_from_json";
  if (!j.is_object()) throw InvalidInput(fn + ": expected an object");
  for (const char* k : {"A", "B", "C"}) {
    if (!j.contains(k)) throw InvalidInput(fn + ": missing field '" + k + "'");
  }
  SparseDescriptorModel m;
  if (j.contains("name") && j["name"].is_string()) m.name = j["name"].get<std::string>();
  if (j.contains("E")) m.E = sparse_from_json(j["E"], "E");
  m.A = sparse_from_json(j["A"], "A");
  m.B = matrix_from_json(j["B"], fn + ": B");
  m.C = matrix_from_json(j["C"], fn + ": C");
  if (j.contains("D")) m.D = matrix_from_json(j["D"], fn + ": D");
  if (j.contains("state_kinds")) {
    if (!j["state_kinds"].is_array()) throw InvalidInput(fn + ": 'state_kinds' must be an array of strings");
    for (const auto& k : j["state_kinds"]) {
      if (!k.is_string()) throw InvalidInput(fn + ": 'state_kinds' must be an array of strings");
      m.state_kinds.push_back(parse_state_kind(k.get<std::string>()));
    }
  }
  if (j.contains("output_kind")) {
    if (!j["output_kind"].is_string()) throw InvalidInput(fn + ": 'output_kind' must be a string");
    m.output_kind = parse_output_kind(j["output_kind"].get<std::string>());
  }
  m.validate(fn);
  return m;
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
  out.r = time_scale_vector(model.state_kinds, model.n(), alpha, "time_scale");
  out.alpha = alpha;
  out.beta = output_beta(model.output_kind, alpha);
  const int n = model.n();
  out.used_state_kinds = !model.state_kinds.empty();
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
