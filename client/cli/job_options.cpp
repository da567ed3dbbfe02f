// The job commands' options (cli/job_options.h) and the model argument.
#include "cli/job_options.h"

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "aeroelastic/ase_model.h"
#include "aeroelastic/flutter.h"
#include "cli/cli_support.h"
#include "core/errors.h"
#include "jobs/jobs.h"
#include "jobs/synthesis_job.h"
#include "plot/plot.h"
#include "reduction/balanced_truncation.h"
#include "reduction/frequency_limited.h"

namespace ase::cli {

namespace {

constexpr const char* kSynthesizeHelp =
    "usage: ase-client synthesize PLANT --order M [options]\n"
    "  PLANT is a nasa-form ASE model (ase-client generate goland --modes 5 --lags 2\n"
    "  --form nasa -o PLANT: actuator of [N] eq 27, Dryden gust of eq 28, tip\n"
    "  accelerometer). Units: u and the flap in rad, the sensor in m/s^2.\n"
    "  --design-q Q         design dynamic pressure, Pa\n"
    "  --design-q-factor F  design at F x the open-loop flutter q at the plant's V (1.3)\n"
    "  --q1 X  weight on y_D^2 = sensor^2 ([N]: 1e-4)\n"
    "  --q2 X  weight on u^2 per rad^2 (default 1.64e8 = [N]'s 5e4 per deg^2)\n"
    "  --rw X --rv X  gust and sensor noise intensities ([N]: 1, 1)\n"
    "  --ru LIST  fictitious input-noise intensities, rad^2 s (default 0,1e-5,4e-4:\n"
    "             from no effect to -5.1/+16.5 dB, -47.3/+48.3 deg on the Goland\n"
    "             plant at 1.3 q_f; [N]'s 0, 1e-5, 1e-4 are in its own units)\n"
    "  --key-states auto|LIST  columns of the plant's modal basis ([N]'s choice:\n"
    "             the lowest-frequency structural modes and their rates)\n"
    "  --methods LIST  any of lqg,reoptimized,truncated,residualized,balanced\n"
    "  --optimizer bfgs|cg   (bfgs; either is followed by Newton steps on a\n"
    "             difference Hessian to a certified local minimum)\n"
    "  --max-iterations N    BFGS / CG iterations at the design point (400)\n";

// A validator that accepts what the core's own parser accepts (one mapping
// from text to enum, in the core), and reports its message otherwise.
template <class Parse>
CLI::Validator parsed_by(Parse parse, const std::string& what) {
  return CLI::Validator(
      [parse](std::string& text) {
        try {
          parse(text);
          return std::string();
        } catch (const std::exception& e) {
          return std::string(e.what());
        }
      },
      what);
}

// Sparse-model and Lyapunov options shared by sweep and reduce; the ADI
// options land in `adi` (the sweep's or the reduce job's).
void add_sparse_options(CLI::App* c, JobArgs& a, LowRankAdiOptions& adi) {
  c->add_option("--path", a.path, "sparse models: auto|dense|lowrank (default auto: low-rank above 500 states)")
      ->check(parsed_by(parse_reduce_path, "auto|dense|lowrank"));
  c->add_option("--adi-tol", adi.tol, "low-rank ADI relative residual tolerance, in (0, 1)")
      ->check(CLI::Validator(
          [](std::string& text) {
            const double t = std::strtod(text.c_str(), nullptr);
            return t > 0 && t < 1 ? std::string() : "--adi-tol must be in (0, 1), got " + text;
          },
          "in (0, 1)"));
  c->add_option("--adi-shifts", a.adi_shifts,
                "low-rank ADI shifts: projection|penzl (default " + to_string(LowRankAdiOptions{}.shift_strategy) + ")")
      ->check(parsed_by(parse_adi_shift_strategy, "projection|penzl"));
  c->add_option("--lyapunov", a.lyapunov,
                "hammarling|bartels-stewart (default " + to_string(BalancedTruncationOptions{}.lyapunov) + ")")
      ->check(parsed_by(parse_lyapunov_method, "hammarling|bartels-stewart"));
}

void add_time_limit(CLI::App* c, JobArgs& a) {
  c->add_option("--time-limit", a.spec.time_limit_s, "this job's time limit, s (0: the server's --time-limit)")->check(CLI::PositiveNumber);
}

}  // namespace

void finish(JobArgs& a) {
  JobSpec& s = a.spec;
  if (!a.lyapunov.empty()) s.sweep.options.lyapunov = s.reduce.options.lyapunov = parse_lyapunov_method(a.lyapunov);
  if (!a.path.empty()) s.sweep.path = s.reduce.path = parse_reduce_path(a.path);
  if (!a.adi_shifts.empty()) {
    s.sweep.adi.shift_strategy = s.reduce.adi.shift_strategy = parse_adi_shift_strategy(a.adi_shifts);
  }
  for (const std::string& k : a.output_kinds) s.sweep.options.output_kinds.push_back(parse_output_kind(k));
  if (a.command == "reduce") {
    if (a.order->count() + a.hsv_tol->count() + a.error_bound->count() == 0) {
      throw Usage("reduce: give --order, --hsv-tol or --error-bound");
    }
    const std::string ext = std::filesystem::path(a.out_path).extension().string();
    if (!a.out_path.empty() && ext != ".json" && ext != ".mat") {
      throw Usage("reduce -o " + a.out_path + ": the reduced model is written as .json or .mat");
    }
    if (a.alpha == "auto") s.reduce.auto_alpha = true;
    else if (!a.alpha.empty()) s.reduce.options.alpha = std::stod(a.alpha);
    if (!a.method.empty()) s.reduce.options.method = parse_balance_method(a.method);
  }
  if (a.command == "analyze") s.analyze.variable = parse_sweep_variable(a.sweep_variable);
  if (a.command == "study") {
    if (a.speeds.empty() == a.q_grid.empty()) throw Usage("study: give exactly one of --speeds and --q");
    s.study.variable = a.speeds.empty() ? SweepVariable::kDynamicPressure : SweepVariable::kVelocity;
    s.study.values = parse_grid(a.speeds.empty() ? a.q_grid : a.speeds);
    if (!a.alpha.empty()) s.study.reduce.alpha = std::stod(a.alpha);
    if (!a.method.empty()) s.study.reduce.method = parse_balance_method(a.method);
    s.study.analyze = a.study_do == "analyze";
    s.study.synthesize = a.study_do == "synthesize";
    if (!s.study.analyze && !s.study.reduce.order) throw Usage("study: --do " + a.study_do + " needs --order");
    if (s.study.synthesize) {
      // Each point's design: the synthesize job's options, the controller order --order.
      if (a.q_grid.empty()) throw Usage("study --do synthesize: give the grid of dynamic pressures (--q); [N] designs at a q");
      s.synthesize.order = *s.study.reduce.order;
      if (!a.methods.empty()) s.synthesize.methods = a.methods;
      s.study.synthesis = s.synthesize;
    }
    if (!a.study_basis.empty()) s.study.basis = a.study_basis == "global" ? StudyBasis::kGlobal : StudyBasis::kAligned;
    s.study.mach = a.mach;
    std::stringstream list(a.mach_models);
    for (std::string path; std::getline(list, path, ',');) {
      if (path.empty()) continue;
      const ModelFile f = read_model_file(path);
      if (!f.ase) throw Usage("study --mach-models: " + path + " is not an ASE model (ase-aeroelastic/1)");
      s.study.mach_models.push_back(*f.ase);
    }
    if (s.study.analyze && s.study.mach.empty()) throw Usage("study: --do analyze needs --mach (and --mach-models)");
    if ((!s.study.mach.empty() || !s.study.mach_models.empty()) &&
        s.study.mach.size() != 1 + s.study.mach_models.size()) {
      throw Usage("study: --mach gives " + std::to_string(s.study.mach.size()) + " Mach numbers for " +
                  std::to_string(1 + s.study.mach_models.size()) + " models (MODEL and --mach-models)");
    }
    const std::string ext = std::filesystem::path(a.out_path).extension().string();
    if (!a.out_path.empty() && ext != ".json" && ext != ".mat") {
      throw Usage("study -o " + a.out_path + ": the family is written as .json (N stacked matrices) or .mat "
                  "(A as r x r x N, the grid beside it)");
    }
  }
  if (a.command == "sweep" && a.alpha_list->count() > 0) {
    for (const CLI::Option* o : a.grid_options) {
      if (o->count() > 0) {
        throw Usage("sweep: --alpha gives the alphas, " + o->get_name() + " makes a grid: give one or the other");
      }
    }
  }
  if (a.command == "synthesize" && a.design_q->count() > 0 && a.design_q_factor->count() > 0) {
    throw Usage("synthesize: give --design-q (a dynamic pressure) or --design-q-factor (a factor on the flutter q), "
                "not both");
  }
  if (a.command == "synthesize") {
    if (!a.optimizer.empty()) s.synthesize.optimizer.method = parse_optimizer_method(a.optimizer);
    if (!a.methods.empty()) s.synthesize.methods = a.methods;
    if (!a.key_states.empty()) {
      s.synthesize.key_states.clear();
      if (a.key_states != "auto") {
        for (const std::string& k : CLI::detail::split(a.key_states, ',')) {
          s.synthesize.key_states.push_back(static_cast<int>(std::stod(k)));
        }
      }
    }
  }
}

namespace {

CLI::App* add_job(CLI::App& app, const std::function<void(std::shared_ptr<JobArgs>)>& chosen, const std::string& name,
                  const std::string& help, ase_wire::JobKind kind, std::shared_ptr<JobArgs>& a) {
  a = std::make_shared<JobArgs>();
  a->command = name;
  a->spec.kind = kind;
  CLI::App* c = app.add_subcommand(name, help);
  c->add_option(name == "synthesize" ? "PLANT" : "MODEL", a->target,
                "a model file (.json, .mat) or a published model_id")
      ->required();
  add_time_limit(c, *a);
  c->add_option("--plot", a->plot_path, "draw the result's figure when the job succeeds (.svg, .png or .pdf)")
      ->check(CLI::Validator(check_figure_path, "FIGURE"));
  c->callback([a, chosen] { chosen(a); });
  return c;
}

}  // namespace

void add_job_options(CLI::App& app, const std::function<void(std::shared_ptr<JobArgs>)>& chosen) {
  std::shared_ptr<JobArgs> a;

  CLI::App* sweep = add_job(app, chosen, "sweep", "alpha sweep of the time-scale conversion ([H])",
                            ase_wire::JOB_SWEEP, a);
  AlphaSweepOptions& so = a->spec.sweep.options;
  a->grid_options = {
      sweep->add_option("--alpha-min", so.alpha_min, "smallest alpha")->check(CLI::PositiveNumber),
      sweep->add_option("--alpha-max", so.alpha_max, "largest alpha")->check(CLI::PositiveNumber),
      sweep->add_option("--points", so.points, "alphas, log-spaced")->check(CLI::PositiveNumber)};
  a->alpha_list = sweep->add_option("--alpha", so.alphas, "explicit alphas a,b,.. (instead of the grid)")->delimiter(',');
  sweep->add_option("--output", a->output_kinds, "displacement|velocity|acceleration[,...]")
      ->delimiter(',')
      ->check(parsed_by(parse_output_kind, "displacement|velocity|acceleration"));
  sweep->add_flag("--no-sensitivity", [&so](int64_t) { so.sensitivity = false; },
                  "skip the sensitivity bound (eqs 71-72)");
  add_sparse_options(sweep, *a, a->spec.sweep.adi);

  CLI::App* reduce = add_job(app, chosen, "reduce", "balanced truncation ([H] sec. VI)",
                             ase_wire::JOB_REDUCE, a);
  BalancedTruncationOptions& bo = a->spec.reduce.options;
  a->order = reduce->add_option_function<int>("--order", [&bo](const int& r) { bo.order = r; }, "reduced order");
  a->hsv_tol = reduce->add_option_function<double>(
      "--hsv-tol", [&bo](const double& t) { bo.hsv_tol = t; }, "keep HSVs above this");
  a->error_bound = reduce->add_option_function<double>(
      "--error-bound", [&bo](const double& e) { bo.error_bound = e; }, "largest 2*sum(tail HSV)");
  reduce->add_option("--alpha", a->alpha,
                     "time scale alpha, or auto (by an alpha sweep; default " +
                         format_number(BalancedTruncationOptions{}.alpha) + ")")
      ->check(CLI::PositiveNumber | CLI::IsMember({"auto"}));
  reduce->add_option("--method", a->method,
                     "eig|sqrt|bfsqrt|spa (default " + to_string(a->spec.reduce.options.method) + ")")
      ->check(parsed_by(parse_balance_method, "eig|sqrt|bfsqrt|spa"));
  reduce->add_option("--stability-boundary", bo.stability_boundary,
                     "poles with Re >= this are kept exactly");
  reduce->add_option("--marginal-tol", bo.marginal_tol,
                     "dense path: |Re lambda| < T ||A~||_F (A~ balanced, DGEBAL) is marginal (1e-10)");
  reduce->add_option_function<std::vector<std::string>>(
             "--band",
             [a](const std::vector<std::string>& bands) {
               for (const std::string& b : bands) a->spec.reduce.bands.push_back(parse_frequency_band(b));
             },
             "frequency-limited BT over W1:W2 rad/s (W2 may be inf; repeat for several bands; stable models, "
             "needs --order; certified errors on the dense path, estimates on the low-rank one)")
      ->check(parsed_by(parse_frequency_band, "W1:W2"));
  reduce->add_option("-o,--out", a->out_path, "write the reduced model (.json or .mat)");
  add_sparse_options(reduce, *a, a->spec.reduce.adi);

  CLI::App* study = add_job(app, chosen, "study",
                            "an envelope study: the ASE model reduced at every speed (or q) of a grid, the "
                            "reduced models in one basis, their interpolation checked at the midpoints",
                            ase_wire::JOB_STUDY, a);
  StudyJob& st = a->spec.study;
  study->add_option("--speeds", a->speeds, "the grid of V, m/s: FIRST:LAST:COUNT or a,b,c");
  study->add_option("--q", a->q_grid, "the grid of q, Pa (at the model's speed): FIRST:LAST:COUNT or a,b,c");
  study->add_option_function<int>("--order", [&st](const int& r) { st.reduce.order = r; },
                                  "reduced order (--do reduce; --do analyze: also the family's flutter)")
      ->check(CLI::PositiveNumber);
  study->add_option("--do", a->study_do,
                    "reduce: the family in one basis; analyze: each Mach model's flutter sweep over the grid, "
                    "the flutter boundary (with --order also the family's flutter point at each Mach); "
                    "synthesize: [N]'s control laws of order --order at every q of --q, a gain schedule")
      ->check(CLI::IsMember({"reduce", "analyze", "synthesize"}));
  study->add_option("--ru", a->spec.synthesize.Ru,
                    "--do synthesize: fictitious input-noise intensities a,b,.. (rad^2 s) of every design")
      ->delimiter(',');
  study->add_option("--methods", a->methods,
                    "--do synthesize: lqg,reoptimized,truncated,residualized,balanced (default all)")
      ->delimiter(',')
      ->check(CLI::IsMember({"lqg", "reoptimized", "truncated", "residualized", "balanced"}));
  study->add_option("--basis", a->study_basis,
                    "the family's common coordinates: aligned (each point's own truncation, turned onto its "
                    "neighbour's basis; default) or global (one projection pair for every point)")
      ->check(CLI::IsMember({"aligned", "global"}));
  study->add_option("--mach-models", a->mach_models,
                    "a Mach axis: the ASE models at the Mach numbers after MODEL's, M2.json,M3.json,... "
                    "(--do reduce: one family over every Mach and value; --do analyze: the flutter boundary)");
  study->add_option("--mach", a->mach, "the Mach numbers of MODEL and the --mach-models, ascending")->delimiter(',');
  study->add_option("--alpha", a->alpha, "time scale alpha of each point's reduction (default 1)")
      ->check(CLI::PositiveNumber);
  study->add_option("--method", a->method, "sqrt|bfsqrt (each point's balancing bases; default sqrt)")
      ->check(CLI::IsMember({"sqrt", "bfsqrt"}));
  study->add_option("--frequency-points", st.frequency_points, "grid of the error estimates (default 200)")
      ->check(CLI::Range(8, 100000));
  study->add_flag("--no-flutter", [&st](int64_t) { st.flutter = false; }, "skip the flutter comparison");
  study->add_option("-o,--out", a->out_path, "write the family (.json: N stacked matrices; .mat: A as r x r x N, grid)");

  CLI::App* analyze = add_job(app, chosen, "analyze",
                              "flutter and root locus of an ASE model over a V or q sweep",
                              ase_wire::JOB_ANALYZE, a);
  FlutterOptions& fo = a->spec.analyze;
  analyze->add_option("--sweep", a->sweep_variable, "V|q")
      ->required()
      ->check(parsed_by(parse_sweep_variable, "V|q"));
  analyze->add_option("--from", fo.from, "sweep start (m/s or Pa)")->required();
  analyze->add_option("--to", fo.to, "sweep end")->required();
  analyze->add_option("--points", fo.points, "sweep points")->check(CLI::PositiveNumber);

  CLI::App* syn = add_job(app, chosen, "synthesize",
                          "reduced-order flutter-suppression control laws (NASA TP-1876)",
                          ase_wire::JOB_SYNTHESIZE, a);
  SynthesizeJob& sj = a->spec.synthesize;
  syn->add_option("--order", sj.order, "controller order M")->required()->check(CLI::PositiveNumber);
  a->design_q = syn->add_option_function<double>(
      "--design-q", [&sj](const double& q) { sj.design_q = q; }, "design dynamic pressure, Pa");
  a->design_q_factor =
      syn->add_option("--design-q-factor", sj.design_q_factor, "design at F x the open-loop flutter q (instead of --design-q)");
  syn->add_option("--q1", sj.Q1, "weight on the sensor^2");
  syn->add_option("--q2", sj.Q2, "weight on u^2 per rad^2");
  syn->add_option("--rw", sj.Rw, "gust noise intensity");
  syn->add_option("--rv", sj.Rv, "sensor noise intensity");
  syn->add_option("--ru", sj.Ru, "fictitious input-noise intensities a,b,.. (rad^2 s)")->delimiter(',');
  syn->add_option("--key-states", a->key_states, "auto|LIST of modal-basis columns");
  syn->add_option("--methods", a->methods,
                  "lqg,reoptimized,truncated,residualized,balanced (balanced: closed-loop weighted BT of the LQG "
                  "controller)")
      ->delimiter(',')
      ->check(CLI::IsMember({"lqg", "reoptimized", "truncated", "residualized", "balanced"}));
  syn->add_option("--optimizer", a->optimizer, "bfgs|cg (default " + to_string(sj.optimizer.method) + ")")->check(parsed_by(parse_optimizer_method, "bfgs|cg"));
  syn->add_option("--max-iterations", sj.optimizer.max_iterations, "BFGS / CG iterations at the design point")
      ->check(CLI::PositiveNumber);
  syn->footer(kSynthesizeHelp);
}

JobSpec job_spec_from_options(const std::string& command, const std::vector<std::string>& options) {
  CLI::App app("asered client library");
  std::shared_ptr<JobArgs> job;
  add_job_options(app, [&job](std::shared_ptr<JobArgs> a) { job = std::move(a); });
  // CLI11 parses a reversed vector; the MODEL argument is the library's own.
  std::vector<std::string> words(options.rbegin(), options.rend());
  words.push_back("-");
  words.push_back(command);
  try {
    app.parse(words);
  } catch (const CLI::ParseError& e) {
    throw InvalidInput(command + ": " + e.what());
  }
  if (!job) throw InvalidInput("'" + command + "' is not a job command (sweep, reduce, study, analyze, synthesize)");
  if (!job->out_path.empty() || !job->plot_path.empty()) {
    throw InvalidInput(command + ": -o and --plot are ase-client's options: the library returns the result");
  }
  try {
    finish(*job);
  } catch (const Usage& e) {
    throw InvalidInput(e.what());
  }
  return std::move(job->spec);
}

ModelArgument read_model_argument(const std::string& command, const std::string& target) {
  ModelArgument a;
  const bool needs_ase = command == "analyze" || command == "synthesize" || command == "study";
  if (std::filesystem::exists(target) && (a.sparse = read_sparse_model_file(target))) {
    if (needs_ase) {
      throw InvalidInput(command + ": " + target + " is a sparse descriptor model; " + command +
                         " needs an ASE model (ase-aeroelastic/1)");
    }
  } else if (std::filesystem::exists(target)) {
    a.model = read_model_file(target);
    if (needs_ase && !a.model->ase) {
      throw InvalidInput(command + ": " + target + " is a plain state space; " + command +
                         " needs an ASE model (ase-aeroelastic/1, e.g. from ase-client generate goland)");
    }
  } else if (command == "publish") {
    throw InvalidInput("publish: cannot read " + target + ": no such file");
  } else if (target.find('/') != std::string::npos || target.find(".json") != std::string::npos ||
             target.find(".mat") != std::string::npos) {
    throw InvalidInput("read_model_file: " + target + ": no such file");
  } else {
    a.model_id = target;
  }
  return a;
}

void attach_model(JobSpec& spec, const std::string& command, ModelArgument&& model) {
  if (model.sparse) spec.sparse = std::move(*model.sparse);
  else if (model.model && (command == "analyze" || command == "synthesize" || command == "study"))
    spec.ase = *model.model->ase;
  else if (model.model && model.model->ase && command == "sweep")
    spec.model = assemble_for_outputs(*model.model->ase, spec.sweep.options.output_kinds);
  else if (model.model) spec.model = model.model->sys;
  else spec.model_id = model.model_id;
}

std::string check_figure_path(const std::string& path) {
  try {
    plot::format_of(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace ase::cli
