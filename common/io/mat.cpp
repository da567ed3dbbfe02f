#include "io/mat.h"

#include <matio.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <set>
#include <sstream>
#include <system_error>

#include "core/errors.h"
#include "io/mat_check.h"

namespace ase {

namespace {

struct MatCloser {
  void operator()(mat_t* m) const {
    if (m != nullptr) Mat_Close(m);
  }
};
struct VarFreer {
  void operator()(matvar_t* v) const {
    if (v != nullptr) Mat_VarFree(v);
  }
};
using MatPtr = std::unique_ptr<mat_t, MatCloser>;
using VarPtr = std::unique_ptr<matvar_t, VarFreer>;

/// Opens path read-only; throws "<fn>: <path>: ..." when it is missing or not a .mat file.
MatPtr open_for_reading(const std::string& fn, const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    throw InvalidInput(fn + ": " + path + ": file does not exist");
  }
  if (std::filesystem::is_directory(status)) {
    throw InvalidInput(fn + ": " + path + ": is a directory, not a .mat file");
  }
  check_mat_file_sizes(fn, path);
  MatPtr mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) {
    throw InvalidInput(fn + ": " + path +
                       ": cannot be opened as a MATLAB .mat file (unreadable, or not a v4/v5/v7.3 MAT-file)");
  }
  return mat;
}

std::vector<std::string> variable_names(mat_t* mat) {
  std::vector<std::string> names;
  Mat_Rewind(mat);
  while (true) {
    VarPtr info(Mat_VarReadNextInfo(mat));
    if (!info) break;
    if (info->name != nullptr) names.emplace_back(info->name);
  }
  Mat_Rewind(mat);
  return names;
}

const char* class_description(matio_classes c) {
  switch (c) {
    case MAT_C_CELL: return "a cell array";
    case MAT_C_STRUCT: return "a struct";
    case MAT_C_OBJECT: return "an object";
    case MAT_C_CHAR: return "a char array";
    case MAT_C_FUNCTION: return "a function handle";
    case MAT_C_OPAQUE: return "an opaque MATLAB object (e.g. a string or a class instance)";
    default: return nullptr;
  }
}

/// Element k of a numeric buffer of matio type t, as a double; false when t is not numeric.
bool element_as_double(const void* data, matio_types t, std::size_t k, double* out) {
  switch (t) {
    case MAT_T_DOUBLE: *out = static_cast<const double*>(data)[k]; return true;
    case MAT_T_SINGLE: *out = static_cast<const float*>(data)[k]; return true;
    case MAT_T_INT8: *out = static_cast<const std::int8_t*>(data)[k]; return true;
    case MAT_T_UINT8: *out = static_cast<const std::uint8_t*>(data)[k]; return true;
    case MAT_T_INT16: *out = static_cast<const std::int16_t*>(data)[k]; return true;
    case MAT_T_UINT16: *out = static_cast<const std::uint16_t*>(data)[k]; return true;
    case MAT_T_INT32: *out = static_cast<const std::int32_t*>(data)[k]; return true;
    case MAT_T_UINT32: *out = static_cast<const std::uint32_t*>(data)[k]; return true;
    case MAT_T_INT64: *out = static_cast<double>(static_cast<const std::int64_t*>(data)[k]); return true;
    case MAT_T_UINT64: *out = static_cast<double>(static_cast<const std::uint64_t*>(data)[k]); return true;
    default: return false;
  }
}

/// Checks the compressed-column storage of a 2-D sparse variable (rows x cols
/// = v.dims[0..1]) and calls f(row, col, value) for every live stored entry.
template <typename F>
void for_each_sparse_entry(const matvar_t& v, const std::string& where, F&& f) {
  const std::size_t rows = v.dims[0], cols = v.dims[1];
  const auto* s = static_cast<const mat_sparse_t*>(v.data);
  if (s->jc == nullptr || s->njc < cols + 1) {
    throw InvalidInput(where + " is sparse with " + std::to_string(s->njc) +
                       " column pointers for " + std::to_string(cols) + " columns");
  }
  const std::size_t nnz = s->jc[cols];
  if (s->jc[0] != 0 || nnz > s->nir || nnz > s->ndata || (nnz > 0 && (s->ir == nullptr || s->data == nullptr))) {
    throw InvalidInput(where + " is sparse with inconsistent storage (jc[0] = " + std::to_string(s->jc[0]) +
                       ", jc[cols] = " + std::to_string(nnz) + ", " + std::to_string(s->nir) +
                       " row indices, " + std::to_string(s->ndata) + " values)");
  }
  for (std::size_t c = 0; c < cols; ++c) {
    if (s->jc[c + 1] < s->jc[c]) {
      throw InvalidInput(where + " is sparse with decreasing column pointers at column " + std::to_string(c));
    }
    for (std::size_t k = s->jc[c]; k < s->jc[c + 1]; ++k) {
      if (s->ir[k] >= rows) {
        throw InvalidInput(where + " is sparse with a row index " + std::to_string(s->ir[k]) + " >= " +
                           std::to_string(rows) + " rows");
      }
      double x = 0;
      if (!element_as_double(s->data, v.data_type, k, &x)) {
        throw InvalidInput(where + " is sparse with non-numeric element type " + std::to_string(v.data_type));
      }
      f(static_cast<std::size_t>(s->ir[k]), c, x);
    }
  }
}

Eigen::MatrixXd convert(const matvar_t& v, const std::string& where) {
  if (v.class_type == MAT_C_EMPTY) return Eigen::MatrixXd(0, 0);
  if (const char* what = class_description(v.class_type)) {
    throw InvalidInput(where + " is " + what + ", not a numeric matrix");
  }
  if (v.isComplex) throw InvalidInput(where + " is complex; only real matrices are supported");
  if (v.rank < 2 || v.dims == nullptr) {
    throw InvalidInput(where + " has rank " + std::to_string(v.rank) + ", expected a 2-D matrix");
  }
  for (int d = 2; d < v.rank; ++d) {
    if (v.dims[d] != 1) {
      std::ostringstream os;
      os << where << " has " << v.rank << " dimensions (";
      for (int e = 0; e < v.rank; ++e) os << (e ? " x " : "") << v.dims[e];
      os << "), expected a 2-D matrix";
      throw InvalidInput(os.str());
    }
  }
  const std::size_t rows = v.dims[0], cols = v.dims[1];
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  if (rows == 0 || cols == 0) return M;
  if (v.data == nullptr) throw InvalidInput(where + " has no data although it is " +
                                            std::to_string(rows) + " x " + std::to_string(cols));

  if (v.class_type == MAT_C_SPARSE) {
    for_each_sparse_entry(v, where, [&M](std::size_t r, std::size_t c, double x) {
      // MATLAB never stores duplicates; summing them matches sparse(i, j, s) if a writer did.
      M(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) += x;
    });
    return M;
  }

  // Dense numeric (double, single, integers, logical = uint8 with the logical flag).
  const std::size_t numel = rows * cols;
  const std::size_t elsize = Mat_SizeOf(v.data_type);
  double probe = 0;
  if (elsize == 0 || !element_as_double(v.data, v.data_type, 0, &probe)) {
    throw InvalidInput(where + " has non-numeric data (class " + std::to_string(v.class_type) + ", type " +
                       std::to_string(v.data_type) + ")");
  }
  if (v.nbytes < numel * elsize) {
    throw InvalidInput(where + " holds " + std::to_string(v.nbytes) + " bytes, expected " +
                       std::to_string(numel * elsize) + " for " + std::to_string(rows) + " x " +
                       std::to_string(cols));
  }
  // MATLAB stores column-major, as Eigen's default.
  for (std::size_t k = 0; k < numel; ++k) {
    double x = 0;
    element_as_double(v.data, v.data_type, k, &x);
    M.data()[k] = x;
  }
  return M;
}

bool is_matlab_identifier(const std::string& name) {
  if (name.empty() || name.size() > 63) return false;
  auto alpha = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  if (!alpha(name[0])) return false;
  for (char c : name) {
    if (!alpha(c) && !digit(c) && c != '_') return false;
  }
  return true;
}

}  // namespace

std::vector<std::string> list_mat_variables(const std::string& path) {
  MatPtr mat = open_for_reading("list_mat_variables", path);
  return variable_names(mat.get());
}

std::map<std::string, Eigen::MatrixXd> read_mat_variables(const std::string& path,
                                                          const std::vector<std::string>& names) {
  const std::string fn = "read_mat_variables";
  MatPtr mat = open_for_reading(fn, path);
  const std::vector<std::string> present_list = variable_names(mat.get());
  const std::set<std::string> present(present_list.begin(), present_list.end());

  std::map<std::string, Eigen::MatrixXd> out;
  for (const std::string& name : names) {
    if (present.count(name) == 0 || out.count(name) != 0) continue;
    const std::string where = fn + ": " + path + ": variable '" + name + "'";
    VarPtr var(Mat_VarRead(mat.get(), name.c_str()));
    if (!var) throw InvalidInput(where + " is listed in the file but could not be read (corrupt data?)");
    out.emplace(name, convert(*var, where));
  }
  return out;
}

std::map<std::string, Eigen::SparseMatrix<double>> read_mat_sparse_variables(
    const std::string& path, const std::vector<std::string>& names) {
  const std::string fn = "read_mat_sparse_variables";
  MatPtr mat = open_for_reading(fn, path);
  const std::vector<std::string> present_list = variable_names(mat.get());
  const std::set<std::string> present(present_list.begin(), present_list.end());

  std::map<std::string, Eigen::SparseMatrix<double>> out;
  for (const std::string& name : names) {
    if (present.count(name) == 0 || out.count(name) != 0) continue;
    const std::string where = fn + ": " + path + ": variable '" + name + "'";
    VarPtr var(Mat_VarRead(mat.get(), name.c_str()));
    if (!var) throw InvalidInput(where + " is listed in the file but could not be read (corrupt data?)");
    const bool sparse_2d = var->class_type == MAT_C_SPARSE && !var->isComplex && var->rank == 2 &&
                           var->dims != nullptr && var->data != nullptr;
    if (!sparse_2d) {
      // Dense (or empty) numeric data, and every error case, as read_mat_variables.
      const Eigen::MatrixXd dense = convert(*var, where);
      out.emplace(name, dense.sparseView(0.0, 0.0));
      continue;
    }
    std::vector<Eigen::Triplet<double>> triplets;
    for_each_sparse_entry(*var, where, [&triplets](std::size_t r, std::size_t c, double x) {
      triplets.emplace_back(static_cast<int>(r), static_cast<int>(c), x);
    });
    Eigen::SparseMatrix<double> S(static_cast<Eigen::Index>(var->dims[0]), static_cast<Eigen::Index>(var->dims[1]));
    S.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates, as sparse(i, j, s)
    S.makeCompressed();
    out.emplace(name, std::move(S));
  }
  return out;
}

void write_mat_variables(const std::string& path,
                         const std::vector<std::pair<std::string, Eigen::MatrixXd>>& vars,
                         MatVersion version) {
  const std::string fn = "write_mat_variables: " + path;
  std::set<std::string> seen;
  for (const auto& [name, M] : vars) {
    if (!is_matlab_identifier(name)) {
      throw InvalidInput(fn + ": variable name '" + name +
                         "' is not a MATLAB identifier (a letter, then letters, digits or '_', at most 63)");
    }
    if (!seen.insert(name).second) throw InvalidInput(fn + ": variable name '" + name + "' appears twice");
  }

  const mat_ft ft = version == MatVersion::kV73 ? MAT_FT_MAT73 : MAT_FT_MAT5;
  MatPtr mat(Mat_CreateVer(path.c_str(), nullptr, ft));
  if (!mat) {
    throw InvalidInput(fn + ": cannot create the file (missing folder, no permission" +
                       std::string(version == MatVersion::kV73 ? ", or matio built without HDF5)" : ")"));
  }
  auto fail = [&](const std::string& why) {
    mat.reset();
    std::error_code ec;
    std::filesystem::remove(path, ec);
    throw InvalidInput(fn + ": " + why);
  };
  for (const auto& [name, M] : vars) {
    size_t dims[2] = {static_cast<size_t>(M.rows()), static_cast<size_t>(M.cols())};
    // MAT_F_DONT_COPY_DATA: matio only reads the buffer while writing and does not free it.
    VarPtr var(Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                             const_cast<double*>(M.data()), MAT_F_DONT_COPY_DATA));
    if (!var) fail("matio could not create variable '" + name + "'");
    if (Mat_VarWrite(mat.get(), var.get(), MAT_COMPRESSION_ZLIB) != 0) {
      fail("matio failed to write variable '" + name + "' (disk full or no permission?)");
    }
  }
  mat_t* raw = mat.release();
  if (Mat_Close(raw) != 0) {
    std::error_code ec;
    std::filesystem::remove(path, ec);
    throw InvalidInput(fn + ": closing the file failed; it was removed");
  }
}

size_t MatArray::size() const {
  size_t n = 1;
  for (size_t d : dims) n *= d;
  return dims.empty() ? 0 : n;
}

MatArray read_mat_array(const std::string& path, const std::string& name) {
  const std::string fn = "read_mat_array";
  MatPtr mat = open_for_reading(fn, path);
  const std::string where = fn + ": " + path + ": variable '" + name + "'";
  const std::vector<std::string> present = variable_names(mat.get());
  if (std::find(present.begin(), present.end(), name) == present.end()) {
    throw InvalidInput(where + " is missing");
  }
  VarPtr var(Mat_VarRead(mat.get(), name.c_str()));
  if (!var) throw InvalidInput(where + " could not be read (corrupt data?)");
  const matvar_t& v = *var;
  if (v.class_type == MAT_C_SPARSE) throw InvalidInput(where + " is sparse; a dense array is needed");
  if (const char* what = class_description(v.class_type)) {
    throw InvalidInput(where + " is " + what + ", not a numeric array");
  }
  MatArray a;
  for (int d = 0; d < v.rank; ++d) a.dims.push_back(v.dims[d]);
  const size_t n = a.size();
  if (n == 0) return a;
  if (v.data == nullptr) throw InvalidInput(where + " has no data");
  a.re.resize(n);
  const void* re = v.data;
  const void* im = nullptr;
  if (v.isComplex) {
    const auto* split = static_cast<const mat_complex_split_t*>(v.data);
    re = split->Re;
    im = split->Im;
    a.im.resize(n);
  }
  for (size_t k = 0; k < n; ++k) {
    if (!element_as_double(re, v.data_type, k, &a.re[k]) ||
        (im != nullptr && !element_as_double(im, v.data_type, k, &a.im[k]))) {
      throw InvalidInput(where + " has an element type matio cannot convert");
    }
  }
  return a;
}

void write_mat_arrays(const std::string& path,
                      const std::vector<std::pair<std::string, MatArray>>& arrays) {
  const std::string fn = "write_mat_arrays: " + path;
  MatPtr mat(Mat_CreateVer(path.c_str(), nullptr, MAT_FT_MAT5));
  if (!mat) throw InvalidInput(fn + ": cannot create the file");
  for (const auto& [name, a] : arrays) {
    if (!is_matlab_identifier(name)) throw InvalidInput(fn + ": '" + name + "' is not a MATLAB identifier");
    if (a.re.size() != a.size() || (!a.im.empty() && a.im.size() != a.size())) {
      throw InvalidInput(fn + ": '" + name + "' has data of the wrong length for its dimensions");
    }
    std::vector<size_t> dims = a.dims;
    mat_complex_split_t split{const_cast<double*>(a.re.data()), const_cast<double*>(a.im.data())};
    VarPtr var(a.im.empty()
                   ? Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, static_cast<int>(dims.size()),
                                   dims.data(), const_cast<double*>(a.re.data()), MAT_F_DONT_COPY_DATA)
                   : Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, static_cast<int>(dims.size()),
                                   dims.data(), &split, MAT_F_DONT_COPY_DATA | MAT_F_COMPLEX));
    if (!var || Mat_VarWrite(mat.get(), var.get(), MAT_COMPRESSION_NONE) != 0) {
      throw InvalidInput(fn + ": matio failed to write '" + name + "'");
    }
  }
}

}  // namespace ase
