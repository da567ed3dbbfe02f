#include "io/family_file.h"

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "io/mat.h"

namespace ase {

namespace {

// An N-stack of p x q matrices (JSON rows of rows) as a p x q x N array,
// column-major as MATLAB stores it.
MatArray stack_array(const nlohmann::json& stack, const std::string& name, const std::string& ctx) {
  if (!stack.is_array() || stack.empty() || !stack[0].is_array()) {
    throw InvalidInput(ctx + ": the family has no " + name + " stack");
  }
  const size_t N = stack.size(), p = stack[0].size(), q = p > 0 ? stack[0][0].size() : 0;
  MatArray a;
  a.dims = {p, q, N};
  a.re.resize(p * q * N);
  for (size_t k = 0; k < N; ++k) {
    if (stack[k].size() != p) throw InvalidInput(ctx + ": " + name + "[" + std::to_string(k) + "] has another size");
    for (size_t i = 0; i < p; ++i) {
      if (stack[k][i].size() != q) throw InvalidInput(ctx + ": " + name + "[" + std::to_string(k) + "] has another size");
      for (size_t j = 0; j < q; ++j) a.re[i + p * (j + q * k)] = stack[k][i][j].get<double>();
    }
  }
  return a;
}

}  // namespace

void write_family_file(const std::string& path, const nlohmann::json& study) {
  const std::string ctx = "write_family_file: " + path;
  const std::string ext = std::filesystem::path(path).extension().string();
  if (!study.contains("family") || !study.contains("grid")) throw InvalidInput(ctx + ": the document is not a study");
  const nlohmann::json& f = study["family"];
  if (ext == ".json") {
    std::ofstream out(path);
    if (!out) throw InvalidInput(ctx + ": cannot write the file");
    nlohmann::json out_doc = {{"format", "ase-family/1"}, {"variable", study["variable"]}, {"grid", study["grid"]},
                              {"order", study["order"]}, {"A", f["A"]}, {"B", f["B"]}, {"C", f["C"]}, {"D", f["D"]}};
    // Over a Mach axis: the stacks hold Mach-major points, k * grid + j.
    if (study.contains("mach")) out_doc["mach"] = study["mach"];
    out << out_doc.dump(1) << "\n";
    if (!out) throw InvalidInput(ctx + ": the write failed");
    return;
  }
  if (ext != ".mat") throw InvalidInput(ctx + ": unknown extension '" + ext + "' (a family is written as .json or .mat)");
  MatArray grid;
  grid.dims = {study["grid"].size(), 1};
  for (const auto& v : study["grid"]) grid.re.push_back(v.get<double>());
  const std::string variable = study.value("variable", std::string("V"));
  std::vector<std::pair<std::string, MatArray>> arrays = {{"A", stack_array(f["A"], "A", ctx)},
                                                          {"B", stack_array(f["B"], "B", ctx)},
                                                          {"C", stack_array(f["C"], "C", ctx)},
                                                          {"D", stack_array(f["D"], "D", ctx)},
                                                          {"grid", grid},
                                                          {variable == "q" ? "q" : "V", grid}};
  if (study.contains("mach") && study["mach"].is_array() && study["mach"].size() > 1) {
    // Over a Mach axis: A(:, :, j, k) is the model at grid(j) and mach(k).
    const size_t M = study["mach"].size(), Nv = grid.re.size();
    MatArray mach;
    mach.dims = {M, 1};
    for (const auto& m : study["mach"]) mach.re.push_back(m.get<double>());
    for (size_t i = 0; i < 4; ++i) {
      MatArray& a = arrays[i].second;
      if (a.dims[2] != M * Nv) throw InvalidInput(ctx + ": the family holds " + std::to_string(a.dims[2]) + " models, not " + std::to_string(M * Nv));
      a.dims = {a.dims[0], a.dims[1], Nv, M};
    }
    arrays.push_back({"mach", mach});
  }
  write_mat_arrays(path, arrays);
}

}  // namespace ase
