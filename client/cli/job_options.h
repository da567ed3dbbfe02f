#pragma once
// The options of ase-client's job commands (sweep, reduce, study, analyze,
// synthesize), bound to the job layer's option structs: one definition for
// the command line and for the client library (asered/client.h), which
// takes a job's options as the same words ({"--order", "10"}).

#include <CLI/CLI.hpp>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client.h"
#include "io/model_file.h"
#include "sparse/sparse_model.h"

namespace ase::cli {

// What one job command collects: the job, its MODEL and output file.
struct JobArgs {
  std::string command;
  std::string target;
  std::string out_path;
  std::string plot_path;  // --plot FIGURE
  JobSpec spec;
  // Flags whose text is turned into the job's fields after parsing.
  std::vector<std::string> output_kinds, methods;
  std::string lyapunov, path, adi_shifts, alpha, method, optimizer, key_states, sweep_variable;
  std::string speeds, q_grid;  // study: the grid of V or of q
  std::string study_do = "reduce", mach_models;  // study: --do, --mach-models M2,M3,...
  std::string study_basis;                       // study: --basis aligned|global
  std::vector<double> mach;                      // study: --mach
  CLI::Option *order = nullptr, *hsv_tol = nullptr, *error_bound = nullptr;
  // Options that exclude each other (finish() refuses both rather than
  // letting one win silently).
  CLI::Option *alpha_grid = nullptr, *alpha_list = nullptr, *design_q = nullptr, *design_q_factor = nullptr;
  std::vector<CLI::Option*> grid_options;  // --alpha-min, --alpha-max, --points
};


/// Registers the five job subcommands on `app`, each with its MODEL (PLANT)
/// argument and options bound to a JobArgs of its own; the one the user
/// chose is handed to `chosen` after parsing.
void add_job_options(CLI::App& app, const std::function<void(std::shared_ptr<JobArgs>)>& chosen);

/// Text flags -> the job's fields, and the checks CLI11 cannot express.
/// @throws Usage naming the option.
void finish(JobArgs& a);

/// The job that ase-client's `command` with these options describes (the
/// words after the MODEL argument, as on the command line), checked as the
/// command line checks it. Options that only the command line has (-o,
/// --plot) are refused: the library returns the result.
/// @throws InvalidInput naming the option and the command.
JobSpec job_spec_from_options(const std::string& command, const std::vector<std::string>& options);

/// A MODEL argument: a file read (and checked) before any DDS, or the id of a
/// published model.
struct ModelArgument {
  std::optional<ModelFile> model;
  std::optional<SparseDescriptorModel> sparse;
  std::string model_id;
};
/// @throws InvalidInput for an unreadable file, a path that does not exist,
/// or a model of the wrong kind for `command` (analyze and synthesize need an
/// ASE model).
ModelArgument read_model_argument(const std::string& command, const std::string& target);

/// Puts the model into the job as `command` sends it: a sparse model as
/// triplets, an ASE model for analyze, synthesize and study (and assembled
/// for its outputs for a sweep), a state space, or the published id.
void attach_model(JobSpec& spec, const std::string& command, ModelArgument&& model);

/// A CLI11 check that a figure path has a known extension (.svg, .png, .pdf).
std::string check_figure_path(const std::string& path);

}  // namespace ase::cli
