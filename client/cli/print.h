#pragma once
// Text renderings of the result documents (the --json output is the document
// itself), the progress bar, and the report of a finished job.

#include <nlohmann/json.hpp>

#include <string>

#include "client.h"

namespace ase::cli {

/// %.6g
std::string fmt(double x);
std::string fmt(const nlohmann::json& x);  ///< "-" for null (a NaN) or absent
void print_reduce_text(const nlohmann::json& r);
void print_sweep_text(const nlohmann::json& r);
void print_study_text(const nlohmann::json& r);
/// A study's family as .json or .mat (io/family_file.h).
/// @throws InvalidInput for another extension or an unwritable file.
void write_study_family(const std::string& path, const nlohmann::json& result);
void print_analyze_text(const nlohmann::json& r);
void print_synthesize_text(const nlohmann::json& r);
/// A progress bar on stderr when it is a terminal.
void progress_bar(double fraction, const std::string& stage);

/// Prints a finished job (its document with --json, else text; a reduce
/// result is also written to out_path, and its figure to plot_path, when
/// given). Returns the exit code: 0 when it succeeded, 1 otherwise (the
/// reason on stderr; also when the figure could not be drawn).
int report(const JobOutcome& outcome, bool json, const std::string& command, const std::string& out_path,
           const std::string& plot_path = "");

}  // namespace ase::cli
