#pragma once
// Sparse descriptor models in files: .mat (matio, sparse kept sparse) and the
// JSON triplet form of the model format (io/json.h).

#include <nlohmann/json.hpp>

#include <string>

#include "sparse/sparse_model.h"

namespace ase {

/// Reads a .mat file (matio, sparse kept sparse) holding either
///   first order:  A, B, C and optionally E (identity when absent) and D
///                 (the feedthrough, p x m), as the NICONET rail models; or
///   second order: M, K, B, C and optionally D (the DAMPING, n_q x n_q, as in
///                 the NICONET LF10 file) -> from_second_order with C the
///                 position output (a C with 2 n_q columns is [C_pos, C_vel]).
/// The model is validated; name = the file's stem.
/// @throws InvalidInput "read_sparse_mat: <path>: ..." naming the missing or
/// misshapen variable (and the variables present), or what the .mat reader throws.
SparseDescriptorModel read_sparse_mat(const std::string& path);

/// {"rows": r, "cols": c, "row": [...], "col": [...], "value": [...]} with
/// 0-based indices, one entry per stored element.
nlohmann::json sparse_to_json(const Eigen::SparseMatrix<double>& S);
/// Inverse of sparse_to_json; duplicates are summed.
/// @throws InvalidInput "sparse_from_json: <what>: ..." for a missing field,
/// arrays of different lengths, an index out of range or a non-finite value.
Eigen::SparseMatrix<double> sparse_from_json(const nlohmann::json& j, const std::string& what);
/// {"name", "E" (triplets, omitted for identity), "A" (triplets), "B", "C",
/// "D" (row-major arrays of rows), "state_kinds", "output_kind"}.
nlohmann::json to_json(const SparseDescriptorModel& model);
/// @throws InvalidInput naming the field; the result is validated.
SparseDescriptorModel sparse_model_from_json(const nlohmann::json& j);

}  // namespace ase
