#pragma once
// The JSON model format "ase-model/1" (nlohmann-json 3):
//
//   { "format": "ase-model/1", "name": "wing", "time_unit": "s",
//     "metadata": { ... },                       // optional, any JSON, ignored
//     "state_space": { "A": [[...], ...], "B": [[...]], "C": [[...]],
//                      "D": [[...]],              // optional, zero when omitted
//                      "E": [[...]],              // optional descriptor matrix
//                      "state_kinds": ["displacement", "velocity", "lag", ...],
//                      "output_kind": "displacement" } }   // both optional
//
// Matrices are row-major arrays of rows: [[a00, a01], [a10, a11]]. Decisions:
//  * A 1-D array of numbers is NOT accepted as a matrix (it is ambiguous
//    between a row and a column): write a row as [[1, 2, 3]] and a column as
//    [[1], [2], [3]].
//  * The empty array [] is the 0 x 0 matrix; [[], []] is 2 x 0.
//  * Entries must be JSON numbers (integers or reals); true/false, null and
//    strings such as "NaN" or "Inf" are rejected with their row and column
//    (0-based). JSON has no NaN or infinity, so a model holding one cannot be
//    written either.
//  * Keys are checked: an unknown key in the document or in "state_space" is
//    an error (a misspelt "state_kind" must not be dropped silently). The
//    only free-form place is the top-level "metadata" value.
//  * "format" is required and must be exactly "ase-model/1".
//  * "name" defaults to "" and "time_unit" to "s" when absent.
// Doubles are written by nlohmann's shortest round-trip formatting (Grisu2,
// at most 17 significant digits), so write-then-read is bit-exact.
//
// Every error is an ase::InvalidInput whose message starts with the `context`
// argument, followed by ": " and the failed condition, e.g.
// "read_model_file: m.json: state_space.B: row 2 has 3 entries, row 0 has 2".
// Pass a context that starts with the calling function's name.

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "io/model_file.h"
#include "core/state_space.h"

namespace ase {

/// The format tag written to and required in "format".
inline constexpr const char* kModelFormatTag = "ase-model/1";

/// Converts M to a row-major array of rows ([] for a matrix with no rows).
/// @throws ase::InvalidInput "<context>: entry (i,j) is NaN|infinite; JSON
/// cannot hold it" when an entry is not finite.
nlohmann::json matrix_to_json(const Eigen::MatrixXd& M,
                              const std::string& context = "matrix_to_json");

/// Reads a row-major array of rows of numbers.
/// @throws ase::InvalidInput starting with `context` when j is not an array
/// ("is an object, expected an array of rows"), when it is a 1-D array of
/// numbers, when a row is not an array ("row 1 is a number, expected an
/// array"), when rows differ in length ("row 2 has 3 entries, row 0 has 2"),
/// or when an entry is not a finite number ("entry (1,2) is the string
/// \"NaN\", expected a finite number").
Eigen::MatrixXd matrix_from_json(const nlohmann::json& j,
                                 const std::string& context = "matrix_from_json");

/// The "state_space" object of sys: A, B, C, D always; "state_kinds" when
/// sys has kinds; "output_kind" when it is not kUnspecified.
/// @throws ase::InvalidInput "state_space_to_json: ..." when sys fails
/// StateSpace::validate (wrong shapes, NaN/Inf).
nlohmann::json state_space_to_json(const StateSpace& sys);

/// Reads a "state_space" object (name and time_unit are left at their
/// defaults: they live in the enclosing document). D defaults to zeros
/// (p x m). When the object has "E", it is stored in *E (checked n x n and
/// finite) if E is non-null, and rejected otherwise, since a StateSpace cannot
/// hold it.
/// @throws ase::InvalidInput starting with `context` when j is not an object,
/// a key is unknown, A/B/C is missing, a matrix is malformed (see
/// matrix_from_json; the context then names "A", "B", ...), a state kind or
/// the output kind is unknown or not a string ("state_kinds[1]: unknown state
/// kind 'speed' ..."), or StateSpace::validate fails (shapes, count of state
/// kinds, NaN).
StateSpace state_space_from_json(const nlohmann::json& j, const std::string& context,
                                 std::optional<Eigen::MatrixXd>* E = nullptr);

/// The whole document: {"format": "ase-model/1", "name", "time_unit",
/// "state_space": state_space_to_json(sys)}.
/// @throws ase::InvalidInput "model_to_json: ..." when sys fails validate.
nlohmann::json model_to_json(const StateSpace& sys);

/// Pretty-prints j with 2-space indentation, but writes an array that holds
/// no arrays or objects on one line, so each matrix row is one line:
///   "A": [
///     [-1.0, 2.0],
///     [0.0, -3.0]
///   ],
/// Numbers use nlohmann's shortest round-trip form, as j.dump() does.
/// @throws nlohmann::json::type_error (316) when a string is not valid UTF-8.
std::string pretty_json(const nlohmann::json& j);

/// Reads a whole document into a ModelFile (sys with name and time_unit, the
/// optional E; reference_hsv and source are left empty).
/// @throws ase::InvalidInput starting with `context` when the document is
/// not an object, "format" is missing or not "ase-model/1", a key is unknown,
/// "name"/"time_unit" is not a string (or time_unit is empty),
/// "state_space" is missing, or the state_space object fails as in
/// state_space_from_json (keys and entries are then named
/// "state_space.B", "state_space.state_kinds[1]"; shape and NaN messages come
/// from StateSpace::validate(context), e.g. "<context>: B has 3 rows, A has 4").
ModelFile model_from_json(const nlohmann::json& doc, const std::string& context);

}  // namespace ase
