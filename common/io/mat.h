#pragma once
// MATLAB .mat files (matio 1.5): reading 2-D real numeric variables into
// dense Eigen matrices and writing double matrices.
//
// Reading follows the MAT-file level 5 layout (The MathWorks, "MAT-File
// Format", matfile_format.pdf) as decoded by matio; v7.3 (HDF5) files are read
// too when matio was built with HDF5 (Debian's libmatio11 is). Conversions:
//  * every numeric class (double, single, int8 ... uint64) and logical is
//    cast to double (several NICONET files store B, C or D as uint8/logical);
//  * sparse variables are expanded to dense (MATLAB's compressed-column
//    ir/jc/data storage; matio keeps the stored element type, e.g. uint8, and
//    only the first jc[cols] stored entries are live: ISS12A's A has
//    nzmax 2121 but 2118 entries);
//  * complex variables, char arrays, cells, structs, objects, function
//    handles and arrays with more than 2 non-singleton dimensions are errors.
// Values are returned as stored: NaN and Inf are not rejected here (a caller
// that needs finite data, e.g. read_model_file, checks).

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace ase {

/// The .mat flavour write_mat_variables produces.
enum class MatVersion { kV5, kV73 };

/// Names of every variable in the file, in file order.
/// @throws ase::InvalidInput "list_mat_variables: <path>: ..." when the file
/// does not exist or matio cannot open it as a .mat file.
std::vector<std::string> list_mat_variables(const std::string& path);

/// Reads the variables `names` that exist in the file; a name that is not in
/// the file is simply absent from the result.
/// @throws ase::InvalidInput "read_mat_variables: <path>: ..." when the file
/// does not exist or is not a readable .mat file, or when a requested
/// variable exists but cannot be read or converted: "variable 'mag' is
/// complex; only real matrices are supported", "variable 's' is a char array,
/// not a numeric matrix", "variable 'T' has 3 dimensions (2 x 2 x 2)",
/// "variable 'A' is sparse with a row index 9 >= 5 rows".
std::map<std::string, Eigen::MatrixXd> read_mat_variables(const std::string& path,
                                                          const std::vector<std::string>& names);

/// As read_mat_variables, but keeps sparse variables sparse (no n x n dense
/// expansion, for the large NICONET descriptor models such as rail_5177):
/// sparse variables keep their stored entries (explicit zeros included),
/// dense numeric ones are converted with their zeros dropped. Same errors,
/// with the prefix "read_mat_sparse_variables: <path>: ".
std::map<std::string, Eigen::SparseMatrix<double>> read_mat_sparse_variables(
    const std::string& path, const std::vector<std::string>& names);

/// Writes `vars` as double matrices, in order, replacing any existing file:
/// MAT v5 with zlib compression (v7.3/HDF5 when version is kV73, for tests of
/// the reader). NaN/Inf entries are written as they are.
/// @throws ase::InvalidInput "write_mat_variables: <path>: ..." when a name
/// is not a MATLAB identifier (a letter, then letters, digits or '_', at most
/// 63 characters), a name repeats, the file cannot be created, or matio
/// fails to write a variable (the partial file is then removed).
void write_mat_variables(const std::string& path,
                         const std::vector<std::pair<std::string, Eigen::MatrixXd>>& vars,
                         MatVersion version = MatVersion::kV5);

/// An N-D double array, real or complex, column-major as MATLAB stores it
/// (element (i, j, k) at i + d0 (j + d1 k)). im is empty for a real array.
struct MatArray {
  std::vector<size_t> dims;
  std::vector<double> re, im;
  size_t size() const;
};
/// Reads one numeric variable of any rank (real or complex, any numeric
/// class cast to double; sparse is rejected).
/// @throws ase::InvalidInput "read_mat_array: <path>: ..." when the file
/// cannot be read, the variable is missing ("variable 'Q' is missing") or is
/// not a dense numeric array.
MatArray read_mat_array(const std::string& path, const std::string& name);
/// Writes arrays (complex when im is non-empty) to a MAT v5 file, replacing it.
/// @throws ase::InvalidInput "write_mat_arrays: <path>: ..." on failure.
void write_mat_arrays(const std::string& path,
                      const std::vector<std::pair<std::string, MatArray>>& arrays);

}  // namespace ase
