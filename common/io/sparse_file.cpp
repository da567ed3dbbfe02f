#include "io/sparse_file.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "core/checks.h"
#include "core/errors.h"
#include "io/json.h"
#include "io/mat.h"

namespace ase {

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
    if (model.A.cols() != n) throw InvalidInput(fn + ": variable 'A' is " + shape_string(n, model.A.cols()) + ", not square");
    if (!model.identity_E() && (model.E.rows() != n || model.E.cols() != n)) {
      throw InvalidInput(fn + ": variable 'E' is " + shape_string(model.E.rows(), model.E.cols()) + ", 'A' is " + shape_string(n, n));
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
                           shape_string(Dmp.rows(), Dmp.cols()) + ", 'M' is " + shape_string(nq, M.cols()));
      }
    }
    if (M.cols() != nq) throw InvalidInput(fn + ": variable 'M' is " + shape_string(nq, M.cols()) + ", not square");
    if (K.rows() != nq || K.cols() != nq) throw InvalidInput(fn + ": variable 'K' is " + shape_string(K.rows(), K.cols()) + ", 'M' is " + shape_string(nq, nq));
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
  std::vector<long long> rr(r.size()), cc(r.size());
  std::vector<double> vv(r.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    if (!r[k].is_number_integer() || !c[k].is_number_integer() || !v[k].is_number()) {
      throw InvalidInput(fn + ": entry " + std::to_string(k) + " is not (integer, integer, number)");
    }
    rr[k] = r[k].get<long long>();
    cc[k] = c[k].get<long long>();
    vv[k] = v[k].get<double>();
  }
  return sparse_from_triplets(rows, cols, rr, cc, vv, fn);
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

}  // namespace ase
