#pragma once
// File formats of the ASE modelling layer (nlohmann-json 3, strict keys as in
// io/json.h: an unknown key is an error, only "metadata" is free-form).
//
// "ase-aeroelastic/1": an AseModel (ase_model.h), parametric in the flight
// condition:
//   { "format": "ase-aeroelastic/1", "name": "goland", "form": "hammerand" | "nasa",
//     "metadata": { ... },
//     "structure": { "mass": [[..]], "damping": [[..]], "stiffness": [[..]],
//                    "mode_names": ["mode1", ...] },            // optional
//        or, finite-element form ([H] eqs 2-7):
//     "structure": { "fe": { "M": [[..]], "C": [[..]], "K": [[..]],
//                            "Phi": [[..]] | "modes": N } },    // eq 5 when no Phi
//        (sensor rows "phi" and control rows "r" may then be given over the FE
//        DOFs; they are projected on the modes)
//     "sensors": { "phi": [[..]], "names": [..], "output_kind": "acceleration" },
//     "aerodynamics": { "reference_chord": 1.8288, "lags": [..],
//                       "n_controls": 0, "n_gusts": 0,
//                       "A0": [[..]], "A1": [[..]], "A2": [[..]], "B": [ [[..]], ... ] },
//     "controls": [ { "name": "flap1",
//                     "r": [[..]], "stiffness": 2e5, "rate_feedback": 0.002 }   // hammerand
//                 | { "name": "flap1", "actuator": { "num": [..], "den": [..] } } ], // nasa
//     "gust": { "enabled": true, "sigma": 1, "scale_length": 30.48 },
//     "flight": { "velocity": 100, "dynamic_pressure": 6125 }, "density": 1.225 }
//
// "ase-gaf/1": a table of generalized aerodynamic forces as a doublet-lattice
// code writes them:
//   { "format": "ase-gaf/1", "k": [0, 0.1, ...], "n_controls": 1, "n_gusts": 1,
//     "real": Q_re[mode][column][frequency], "imag": Q_im[...] }
// The .mat form holds k (vector), Q (complex, modes x columns x frequencies)
// and optionally n_controls, n_gusts (scalars, default 0).
#include <nlohmann/json.hpp>
#include <string>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/rfa.h"

namespace ase {

inline constexpr const char* kAseModelFormatTag = "ase-aeroelastic/1";
inline constexpr const char* kGafFormatTag = "ase-gaf/1";

/// @throws ase::InvalidInput when the model fails AseModel::validate.
nlohmann::json ase_model_to_json(const AseModel& model);
/// @throws ase::InvalidInput starting with `context` naming the key or entry
/// ("aerodynamics.B[1]: row 2 has 3 entries ...", "unknown key \"mas\"").
AseModel ase_model_from_json(const nlohmann::json& doc, const std::string& context);

nlohmann::json gaf_table_to_json(const GafTable& table);
GafTable gaf_table_from_json(const nlohmann::json& doc, const std::string& context);

/// Reads an "ase-aeroelastic/1" JSON file.
/// @throws ase::InvalidInput "read_ase_model_file: <path>: ..." (missing file,
/// malformed JSON, another format, any error of ase_model_from_json).
AseModel read_ase_model_file(const std::string& path);
/// Writes the model as pretty JSON (<path>.tmp, then renamed).
void write_ase_model_file(const std::string& path, const AseModel& model);

/// Reads a GAF table from .json ("ase-gaf/1") or .mat.
GafTable read_gaf_file(const std::string& path);
/// Writes a GAF table as .json or .mat.
void write_gaf_file(const std::string& path, const GafTable& table);

}  // namespace ase
