#include "io/json.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <utility>

#include "core/errors.h"

namespace ase {

namespace {

using nlohmann::json;

/// Human-readable description of a JSON value's type for error messages,
/// e.g. "the string \"NaN\"", "null", "an object".
std::string describe(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return std::string("the boolean ") + (v.get<bool>() ? "true" : "false");
    case json::value_t::string: {
      std::string s = v.get<std::string>();
      if (s.size() > 40) s = s.substr(0, 40) + "...";
      return "the string \"" + s + "\"";
    }
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    case json::value_t::binary: return "binary data";
    case json::value_t::discarded: return "a discarded value";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
    case json::value_t::number_float: return "a number";
  }
  return "an unknown value";
}

/// Throws when obj has a key outside `allowed`.
void check_keys(const json& obj, const std::set<std::string>& allowed, const std::string& context,
                const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (allowed.count(it.key()) == 0) {
      std::string list;
      for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + k;
      throw InvalidInput(context + ": unknown key \"" + it.key() + "\" in " + where +
                         " (allowed: " + list + ")");
    }
  }
}

StateSpace state_space_from_json_impl(const json& j, const std::string& context,
                                      const std::string& prefix,
                                      std::optional<Eigen::MatrixXd>* E) {
  // prefix is "" (a bare state_space object) or "state_space." (inside a document).
  const std::string label = prefix.empty() ? std::string("the state_space object") : std::string("\"state_space\"");
  if (!j.is_object()) {
    throw InvalidInput(context + ": " + label + " is " + describe(j) + ", expected an object");
  }
  check_keys(j, {"A", "B", "C", "D", "E", "state_kinds", "output_kind"}, context, label);
  for (const char* required : {"A", "B", "C"}) {
    if (!j.contains(required)) {
      throw InvalidInput(context + ": " + prefix + required + " is missing (A, B and C are required)");
    }
  }
  auto mat = [&](const char* key) { return matrix_from_json(j.at(key), context + ": " + prefix + key); };

  StateSpace sys;
  sys.A = mat("A");
  sys.B = mat("B");
  sys.C = mat("C");
  if (j.contains("D")) {
    sys.D = mat("D");
  } else {
    sys.D = Eigen::MatrixXd::Zero(sys.C.rows(), sys.B.cols());
  }

  if (j.contains("state_kinds")) {
    const json& kinds = j.at("state_kinds");
    if (!kinds.is_array()) {
      throw InvalidInput(context + ": " + prefix + "state_kinds is " + describe(kinds) +
                         ", expected an array of strings");
    }
    for (std::size_t i = 0; i < kinds.size(); ++i) {
      const std::string item = context + ": " + prefix + "state_kinds[" + std::to_string(i) + "]";
      if (!kinds[i].is_string()) {
        throw InvalidInput(item + " is " + describe(kinds[i]) + ", expected a string");
      }
      try {
        sys.state_kinds.push_back(parse_state_kind(kinds[i].get<std::string>()));
      } catch (const InvalidInput& e) {
        throw InvalidInput(item + ": " + e.what());
      }
    }
  }
  if (j.contains("output_kind")) {
    const json& ok = j.at("output_kind");
    const std::string item = context + ": " + prefix + "output_kind";
    if (!ok.is_string()) throw InvalidInput(item + " is " + describe(ok) + ", expected a string");
    try {
      sys.output_kind = parse_output_kind(ok.get<std::string>());
    } catch (const InvalidInput& e) {
      throw InvalidInput(item + ": " + e.what());
    }
  }
  sys.validate(context);

  if (j.contains("E")) {
    if (E == nullptr) {
      throw InvalidInput(context + ": " + prefix +
                         "E (a descriptor matrix) is present, but a StateSpace cannot hold it; "
                         "read the model with model_from_json or read_model_file");
    }
    Eigen::MatrixXd e = mat("E");
    if (e.rows() != sys.A.rows() || e.cols() != sys.A.cols()) {
      std::ostringstream os;
      os << context << ": " << prefix << "E is " << e.rows() << " x " << e.cols() << ", expected "
         << sys.A.rows() << " x " << sys.A.cols() << " (the size of A)";
      throw InvalidInput(os.str());
    }
    *E = std::move(e);
  } else if (E != nullptr) {
    E->reset();
  }
  return sys;
}

void pretty_into(const json& j, int indent, std::string& out) {
  const std::string pad(static_cast<std::size_t>(indent) + 2, ' ');
  if (j.is_object()) {
    if (j.empty()) {
      out += "{}";
      return;
    }
    out += "{\n";
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!first) out += ",\n";
      first = false;
      out += pad + json(it.key()).dump() + ": ";
      pretty_into(it.value(), indent + 2, out);
    }
    out += "\n" + std::string(static_cast<std::size_t>(indent), ' ') + "}";
  } else if (j.is_array()) {
    if (j.empty()) {
      out += "[]";
      return;
    }
    const bool flat = std::none_of(j.begin(), j.end(), [](const json& e) { return e.is_structured(); });
    if (flat) {
      out += "[";
      for (std::size_t k = 0; k < j.size(); ++k) out += (k ? ", " : "") + j[k].dump();
      out += "]";
      return;
    }
    out += "[\n";
    for (std::size_t k = 0; k < j.size(); ++k) {
      if (k) out += ",\n";
      out += pad;
      pretty_into(j[k], indent + 2, out);
    }
    out += "\n" + std::string(static_cast<std::size_t>(indent), ' ') + "]";
  } else {
    out += j.dump();
  }
}

}  // namespace

std::string pretty_json(const nlohmann::json& j) {
  std::string out;
  pretty_into(j, 0, out);
  return out;
}

nlohmann::json matrix_to_json(const Eigen::MatrixXd& M, const std::string& context) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index k = 0; k < M.cols(); ++k) {
      const double v = M(i, k);
      if (!std::isfinite(v)) {
        std::ostringstream os;
        os << context << ": entry (" << i << "," << k << ") is " << (std::isnan(v) ? "NaN" : "infinite")
           << "; JSON cannot hold it";
        throw InvalidInput(os.str());
      }
      row.push_back(v);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

Eigen::MatrixXd matrix_from_json(const nlohmann::json& j, const std::string& context) {
  if (!j.is_array()) {
    throw InvalidInput(context + " is " + describe(j) + ", expected an array of rows such as [[1, 2], [3, 4]]");
  }
  if (j.empty()) return Eigen::MatrixXd(0, 0);
  const json& first = j[0];
  if (first.is_number()) {
    throw InvalidInput(context +
                       " is a 1-D array of numbers; a matrix is an array of rows: write a row vector "
                       "as [[1, 2, 3]] and a column vector as [[1], [2], [3]]");
  }
  const std::size_t rows = j.size();
  std::size_t cols = 0;
  for (std::size_t i = 0; i < rows; ++i) {
    if (!j[i].is_array()) {
      throw InvalidInput(context + ": row " + std::to_string(i) + " is " + describe(j[i]) +
                         ", expected an array of numbers");
    }
    if (i == 0) {
      cols = j[i].size();
    } else if (j[i].size() != cols) {
      throw InvalidInput(context + ": row " + std::to_string(i) + " has " + std::to_string(j[i].size()) +
                         " entries, row 0 has " + std::to_string(cols) + " (ragged rows)");
    }
  }
  Eigen::MatrixXd M(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t k = 0; k < cols; ++k) {
      const json& v = j[i][k];
      if (!v.is_number()) {
        throw InvalidInput(context + ": entry (" + std::to_string(i) + "," + std::to_string(k) + ") is " +
                           describe(v) + ", expected a finite number (JSON has no NaN or Inf)");
      }
      const double d = v.get<double>();
      if (!std::isfinite(d)) {  // Unreachable from parsed text (nlohmann rejects 1e999), not from built values.
        throw InvalidInput(context + ": entry (" + std::to_string(i) + "," + std::to_string(k) +
                           ") is not finite");
      }
      M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = d;
    }
  }
  return M;
}

nlohmann::json state_space_to_json(const StateSpace& sys) {
  sys.validate("state_space_to_json");
  json j = json::object();
  j["A"] = matrix_to_json(sys.A, "state_space_to_json: A");
  j["B"] = matrix_to_json(sys.B, "state_space_to_json: B");
  j["C"] = matrix_to_json(sys.C, "state_space_to_json: C");
  j["D"] = matrix_to_json(sys.D, "state_space_to_json: D");
  if (!sys.state_kinds.empty()) {
    json kinds = json::array();
    for (StateKind k : sys.state_kinds) kinds.push_back(to_string(k));
    j["state_kinds"] = std::move(kinds);
  }
  if (sys.output_kind != OutputKind::kUnspecified) j["output_kind"] = to_string(sys.output_kind);
  return j;
}

StateSpace state_space_from_json(const nlohmann::json& j, const std::string& context,
                                 std::optional<Eigen::MatrixXd>* E) {
  return state_space_from_json_impl(j, context, "", E);
}

nlohmann::json model_to_json(const StateSpace& sys) {
  sys.validate("model_to_json");
  json doc = json::object();
  doc["format"] = kModelFormatTag;
  doc["name"] = sys.name;
  doc["time_unit"] = sys.time_unit;
  doc["state_space"] = state_space_to_json(sys);
  return doc;
}

ModelFile model_from_json(const nlohmann::json& doc, const std::string& context) {
  if (!doc.is_object()) {
    throw InvalidInput(context + ": the document is " + describe(doc) + ", expected an object with \"format\": \"" +
                       kModelFormatTag + "\"");
  }
  check_keys(doc, {"format", "name", "time_unit", "state_space", "metadata"}, context, "the document");
  if (!doc.contains("format")) {
    throw InvalidInput(context + ": \"format\" is missing (expected \"" + std::string(kModelFormatTag) + "\")");
  }
  const json& format = doc.at("format");
  if (!format.is_string() || format.get<std::string>() != kModelFormatTag) {
    throw InvalidInput(context + ": \"format\" is " + describe(format) + ", expected \"" + kModelFormatTag + "\"");
  }
  if (!doc.contains("state_space")) throw InvalidInput(context + ": \"state_space\" is missing");

  ModelFile out;
  out.sys = state_space_from_json_impl(doc.at("state_space"), context, "state_space.", &out.E);
  if (doc.contains("name")) {
    const json& name = doc.at("name");
    if (!name.is_string()) throw InvalidInput(context + ": \"name\" is " + describe(name) + ", expected a string");
    out.sys.name = name.get<std::string>();
  }
  if (doc.contains("time_unit")) {
    const json& tu = doc.at("time_unit");
    if (!tu.is_string() || tu.get<std::string>().empty()) {
      throw InvalidInput(context + ": \"time_unit\" is " + describe(tu) + ", expected a non-empty string such as \"s\"");
    }
    out.sys.time_unit = tu.get<std::string>();
  }
  return out;
}

}  // namespace ase
