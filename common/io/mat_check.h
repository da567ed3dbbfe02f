#pragma once
// The sizes a MAT-file declares, checked before matio reads it.
//
// matio 1.5.23 allocates what a file declares before it reads the bytes
// that should hold it: a 365-byte level-5 file whose dimensions subelement
// declares 4 GiB made Mat_VarReadNextInfo calloc 8 GB and touch 1 GB of it
// for 43 s (found by tests/fuzz/fuzz_mat_files; the input is
// tests/fuzz/regressions/mat_files/oom-matio-declared-dims). The check walks
// the file's elements as the MAT-File Format document (MathWorks, level 5,
// and level 4 for the older files) lays them out and refuses, naming the
// element and both sizes, every declared size that the bytes holding it
// cannot back:
// - level 5: each data element's byte count within its container; a matrix's
//   rank (2..32), name (<= 4096 bytes) and the byte count of its real and
//   imaginary parts equal to the product of its dimensions times the stored
//   type's size; cells and structs walked element by element (each element
//   holds at least its 8-byte tag), at most 16 deep; sparse index arrays
//   within the matrix; compressed elements inflated (zlib) as far as the
//   walk needs, cells and structs whole up to kMaxInflatedBytes;
// - level 4: each matrix's name length and its data within the file.
// Level 7.3 (HDF5) files are left to HDF5.

#include <cstddef>
#include <string>

namespace ase {

/// How far a compressed cell, struct or object is inflated for the check.
inline constexpr std::size_t kMaxInflatedBytes = std::size_t{64} << 20;
/// Elements of one compressed numeric matrix (2 GiB of doubles).
inline constexpr std::size_t kMaxCompressedElements = std::size_t{1} << 28;

/// Throws InvalidInput "<fn>: <path>: ..." naming the first declared size
/// that the file cannot hold; returns for a file matio may read. A file that
/// is no MAT-file at all is left to matio (Mat_Open's own refusal).
void check_mat_file_sizes(const std::string& fn, const std::string& path);

}  // namespace ase
