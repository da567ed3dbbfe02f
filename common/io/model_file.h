#pragma once
// Reading and writing a model file: the JSON format "ase-model/1" (see
// io/json.h) or a MATLAB .mat file holding A, B, C (D, E, hsv optional), as
// the NICONET benchmark collection does (Chahlaoui & Van Dooren, "A
// collection of benchmark examples for model reduction of linear time
// invariant dynamical systems", SLICOT Working Note 2002-2).

#include <Eigen/Dense>

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "aeroelastic/ase_model.h"
#include "io/sparse_file.h"
#include "sparse/sparse_model.h"
#include "core/state_space.h"

namespace ase {

struct ModelFile {
  /// The model; validated (shapes, finite entries, kinds count).
  StateSpace sys;
  /// Descriptor matrix of E x' = A x + B u when the file has one (n x n,
  /// finite; its invertibility is not checked here).
  std::optional<Eigen::MatrixXd> E;
  /// Reference Hankel singular values stored with the model (.mat variable
  /// `hsv`, as in the NICONET files), as read: not sorted, not checked for sign.
  std::optional<Eigen::VectorXd> reference_hsv;
  /// The path the model was read from.
  std::string source;
  /// Set when the file is an "ase-aeroelastic/1" model (io/ase_json.h): sys
  /// is then that model assembled at its nominal flight condition.
  std::optional<AseModel> ase;
};

/// Reads a model, choosing the format by the extension (case-insensitive):
///  * .json: the "ase-model/1" document (see io/json.h); when it has no
///    "name" the file stem is used;
///  * .mat: variables A, B, C (required), D (default zero p x m), E and hsv
///    (optional); any numeric class, dense or sparse (see io/mat.h). Other
///    variables are ignored. The name is the file stem, the time unit "s",
///    and there are no state kinds (a .mat file cannot say them).
/// @throws ase::InvalidInput whose message starts "read_model_file: <path>: "
/// and names the problem: unknown extension, missing or unreadable file,
/// malformed JSON (with nlohmann's parse error, which gives line and column),
/// a duplicate key in a JSON object, "variable 'B' is missing", wrong shapes
/// ("B has 3 rows, A has 4"), NaN/Inf ("A(2,1) is NaN"), an E that is not
/// n x n, or an hsv that is not a vector of 1..n finite values.
ModelFile read_model_file(const std::string& path);

/// Writes sys by extension (case-insensitive), replacing any existing file:
///  * .json: model_to_json(sys) printed by pretty_json (2-space indentation,
///    one matrix row per line);
///    doubles use nlohmann's shortest round-trip form (<= 17 significant
///    digits), so read_model_file gives back bit-identical matrices;
///  * .mat: A, B, C, D as MAT v5 double matrices. name, time_unit,
///    state_kinds and output_kind are NOT stored (the .mat layout has no place
///    for them); use .json to keep them.
/// The file is written to "<path>.tmp" and renamed over path, so a failed
/// write never leaves a truncated model.
/// @throws ase::InvalidInput "write_model_file: <path>: ..." when sys fails
/// validate, the extension is unknown, or the file cannot be written.
void write_model_file(const std::string& path, const StateSpace& sys);

/// A model file that is a LARGE SPARSE model, read as such (nothing is
/// densified): a .mat with E (descriptor, as NICONET's rail models) or with M
/// and K (second order, as LF10) via read_sparse_mat, or a JSON document with
/// "format": "ase-sparse/1" (sparse_model.h to_json). nullopt for any other
/// file (read those with read_model_file).
/// @throws ase::InvalidInput what read_sparse_mat / sparse_model_from_json throw.
std::optional<SparseDescriptorModel> read_sparse_model_file(const std::string& path);

/// Writes an "ase-sparse/1" JSON document (.json only).
/// @throws ase::InvalidInput "write_sparse_model_file: <path>: ..." for another
/// extension or a failed write.
void write_sparse_model_file(const std::string& path, const SparseDescriptorModel& model);

/// Parses a JSON file strictly (duplicate keys are errors).
/// @throws ase::InvalidInput "<context>: cannot be opened ...",
/// "<context>: malformed JSON: ..." (with line and column).
nlohmann::json read_json_document(const std::string& path, const std::string& context);

/// Writes text to "<path>.tmp" and renames it over path.
/// @throws ase::InvalidInput "<fn>: <path>: ..." when writing fails.
void write_text_file(const std::string& path, const std::string& text, const std::string& fn);

}  // namespace ase
