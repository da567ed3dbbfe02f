#pragma once
// A study's family of reduced models (jobs/study_job.h) written as a file
// that MATLAB, Octave and NumPy read directly.

#include <nlohmann/json.hpp>

#include <string>

namespace ase {

/// Writes the family of a study result document by the file's extension:
///   .json  format "ase-family/1": variable, grid, order and A, B, C, D as
///          N stacked matrices (rows of rows);
///   .mat   MAT v5: A (r x r x N), B (r x m x N), C (p x r x N), D (p x m x N)
///          as MATLAB indexes them (A(:, :, k) is the model at grid(k)), the
///          grid as `grid` (N x 1) and under the variable's own name (`V` or
///          `q`).
/// @throws InvalidInput for another extension, a document without a family
/// or with stacks of unequal sizes, or a file that cannot be written.
void write_family_file(const std::string& path, const nlohmann::json& study);

}  // namespace ase
