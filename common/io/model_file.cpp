#include "io/model_file.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "core/errors.h"
#include "io/json.h"
#include "io/mat.h"
#include "io/ase_json.h"

namespace ase {

namespace {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

/// Re-labels an exception thrown by a helper ("read_mat_variables: <path>: ...")
/// so that the message starts with this function's name.
[[noreturn]] void rethrow_as(const std::string& fn, const std::string& helper, const InvalidInput& e) {
  std::string msg = e.what();
  const std::string prefix = helper + ": ";
  if (msg.compare(0, prefix.size(), prefix) == 0) msg = msg.substr(prefix.size());
  throw InvalidInput(fn + ": " + msg);
}

nlohmann::json read_json_document_impl(const std::string& path, const std::string& ctx) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(ctx + ": cannot be opened for reading");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InvalidInput(ctx + ": reading the file failed");

  // nlohmann keeps the last of duplicate keys silently; reject them instead.
  std::vector<std::set<std::string>> open_objects;
  auto reject_duplicates = [&](int /*depth*/, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (event == E::object_start) {
      open_objects.emplace_back();
    } else if (event == E::object_end) {
      if (!open_objects.empty()) open_objects.pop_back();
    } else if (event == E::key && !open_objects.empty()) {
      const std::string key = parsed.get<std::string>();
      if (!open_objects.back().insert(key).second) {
        throw InvalidInput(ctx + ": malformed JSON: duplicate key \"" + key + "\" in an object");
      }
    }
    return true;
  };
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text, reject_duplicates);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(ctx + ": malformed JSON: " + e.what());
  }
  return doc;
}

ModelFile read_json_model(const std::string& path, const std::string& ctx) {
  const nlohmann::json doc = read_json_document_impl(path, ctx);
  if (doc.is_object() && doc.contains("format") && doc["format"] == kAseModelFormatTag) {
    // An ASE model: assembled at its nominal flight condition.
    ModelFile out;
    out.ase = ase_model_from_json(doc, ctx);
    out.sys = assemble(*out.ase);
    if (out.sys.name.empty()) out.sys.name = fs::path(path).stem().string();
    return out;
  }
  ModelFile out = model_from_json(doc, ctx);
  if (!doc.contains("name")) out.sys.name = fs::path(path).stem().string();
  return out;
}

ModelFile read_mat_model(const std::string& path, const std::string& ctx) {
  std::map<std::string, Eigen::MatrixXd> vars;
  try {
    vars = read_mat_variables(path, {"A", "B", "C", "D", "E", "hsv"});
  } catch (const InvalidInput& e) {
    rethrow_as("read_model_file", "read_mat_variables", e);
  }
  for (const char* required : {"A", "B", "C"}) {
    if (vars.count(required) == 0) {
      std::string have;
      for (const std::string& n : list_mat_variables(path)) have += (have.empty() ? "" : ", ") + n;
      throw InvalidInput(ctx + ": variable '" + required + "' is missing (A, B and C are required; the file has " +
                         (have.empty() ? std::string("no variables") : have) + ")");
    }
  }
  ModelFile out;
  out.sys.A = std::move(vars["A"]);
  out.sys.B = std::move(vars["B"]);
  out.sys.C = std::move(vars["C"]);
  if (vars.count("D") != 0) {
    out.sys.D = std::move(vars["D"]);
  } else {
    out.sys.D = Eigen::MatrixXd::Zero(out.sys.C.rows(), out.sys.B.cols());
  }
  out.sys.name = fs::path(path).stem().string();
  out.sys.validate(ctx);
  const Eigen::Index n = out.sys.A.rows();

  if (vars.count("E") != 0) {
    Eigen::MatrixXd& E = vars["E"];
    if (E.rows() != n || E.cols() != n) {
      std::ostringstream os;
      os << ctx << ": variable 'E' is " << E.rows() << " x " << E.cols() << ", expected " << n << " x " << n
         << " (the size of A)";
      throw InvalidInput(os.str());
    }
    for (Eigen::Index k = 0; k < E.size(); ++k) {
      if (!std::isfinite(E.data()[k])) {
        std::ostringstream os;
        os << ctx << ": E(" << k % n << "," << k / n << ") is " << (std::isnan(E.data()[k]) ? "NaN" : "infinite");
        throw InvalidInput(os.str());
      }
    }
    out.E = std::move(E);
  }
  if (vars.count("hsv") != 0) {
    const Eigen::MatrixXd& h = vars["hsv"];
    if ((h.rows() != 1 && h.cols() != 1) || h.size() == 0 || h.size() > n) {
      std::ostringstream os;
      os << ctx << ": variable 'hsv' is " << h.rows() << " x " << h.cols() << ", expected a vector of 1 to " << n
         << " Hankel singular values";
      throw InvalidInput(os.str());
    }
    Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(h.data(), h.size());
    for (Eigen::Index k = 0; k < v.size(); ++k) {
      if (!std::isfinite(v(k))) {
        throw InvalidInput(ctx + ": hsv(" + std::to_string(k) + ") is " + (std::isnan(v(k)) ? "NaN" : "infinite"));
      }
    }
    out.reference_hsv = std::move(v);
  }
  return out;
}

}  // namespace

ModelFile read_model_file(const std::string& path) {
  const std::string ctx = "read_model_file: " + path;
  const std::string ext = lower_extension(path);
  if (ext != ".json" && ext != ".mat") {
    throw InvalidInput(ctx + ": unknown extension '" + ext + "' (expected .json or .mat)");
  }
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw InvalidInput(ctx + ": file does not exist");
  if (fs::is_directory(status)) throw InvalidInput(ctx + ": is a directory, not a model file");

  ModelFile out = ext == ".json" ? read_json_model(path, ctx) : read_mat_model(path, ctx);
  out.source = path;
  return out;
}

void write_model_file(const std::string& path, const StateSpace& sys) {
  const std::string ctx = "write_model_file: " + path;
  const std::string ext = lower_extension(path);
  if (ext != ".json" && ext != ".mat") {
    throw InvalidInput(ctx + ": unknown extension '" + ext + "' (expected .json or .mat)");
  }
  sys.validate(ctx);
  const std::string tmp = path + ".tmp";
  std::error_code ec;

  if (ext == ".json") {
    std::string text;
    try {
      text = pretty_json(model_to_json(sys)) + "\n";
    } catch (const nlohmann::json::exception& e) {  // e.g. a name that is not valid UTF-8
      throw InvalidInput(ctx + ": cannot serialize the model: " + e.what());
    }
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw InvalidInput(ctx + ": cannot create " + tmp + " (missing folder or no permission)");
      out << text;
      out.close();
      if (!out) {
        fs::remove(tmp, ec);
        throw InvalidInput(ctx + ": writing " + tmp + " failed (disk full?)");
      }
    }
  } else {
    try {
      write_mat_variables(tmp, {{"A", sys.A}, {"B", sys.B}, {"C", sys.C}, {"D", sys.D}});
    } catch (const InvalidInput& e) {
      rethrow_as("write_model_file", "write_mat_variables", e);
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw InvalidInput(ctx + ": cannot replace the file: " + ec.message());
  }
}

nlohmann::json read_json_document(const std::string& path, const std::string& context) {
  return read_json_document_impl(path, context);
}

void write_text_file(const std::string& path, const std::string& text, const std::string& fn) {
  const std::string ctx = fn + ": " + path;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InvalidInput(ctx + ": cannot create " + tmp + " (missing folder or no permission)");
    out << text;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InvalidInput(ctx + ": writing " + tmp + " failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw InvalidInput(ctx + ": renaming " + tmp + " failed: " + ec.message());
  }
}

std::optional<SparseDescriptorModel> read_sparse_model_file(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".mat") {
    const std::vector<std::string> names = list_mat_variables(path);
    auto has = [&](const char* v) { return std::find(names.begin(), names.end(), v) != names.end(); };
    if (!has("E") && !(has("M") && has("K"))) return std::nullopt;
    return read_sparse_mat(path);
  }
  if (ext == ".json") {
    const nlohmann::json j = read_json_document(path, "read_sparse_model_file: " + path);
    // Not nlohmann's value(): it throws a type_error for a "format" that is
    // not a string (found by tests/fuzz/fuzz_model_files); such a file is not
    // a sparse model, and read_model_file then names the problem.
    const auto format = j.is_object() ? j.find("format") : j.end();
    if (format == j.end() || !format->is_string() || format->get<std::string>() != "ase-sparse/1") {
      return std::nullopt;
    }
    SparseDescriptorModel m = sparse_model_from_json(j);
    if (m.name.empty()) m.name = fs::path(path).stem().string();
    return m;
  }
  return std::nullopt;
}

void write_sparse_model_file(const std::string& path, const SparseDescriptorModel& model) {
  if (fs::path(path).extension() != ".json") {
    throw InvalidInput("write_sparse_model_file: " + path + ": sparse models are written as .json (ase-sparse/1)");
  }
  nlohmann::json j = to_json(model);
  j["format"] = "ase-sparse/1";
  write_text_file(path, j.dump() + "\n", "write_sparse_model_file");
}

}  // namespace ase
