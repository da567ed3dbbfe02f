// Local commands (no server): generate an example model, fit an RFA.
#include <cmath>
#include <fstream>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/print.h"
#include "plot/plot.h"
#include "cli/cli_support.h"
#include "aeroelastic/rfa.h"
#include "reduction/time_scaling.h"
#include "aeroelastic/sparse_wing.h"
#include "aeroelastic/wing_generator.h"
#include "io/ase_json.h"
#include "io/json.h"
#include "io/model_file.h"

namespace ase::cli {

namespace {

constexpr const char* kGenerateHelp =
    "usage: ase-client generate KIND [options] -o MODEL\n"
    "  KIND        hammerand3 ([H] eqs 79-84, a state space), goland (default 5 modes\n"
    "              incl. the flap mode, 2 lags), wing40 (8 modes, 3 lags: 40 states),\n"
    "              s4t120 (30 modes, 2 lags, 3 flaps, 8 sensors: 120 states)\n"
    "  --form F    hammerand: the flap is a structural DOF on an actuator spring\n"
    "              ([H] eqs 17-24); nasa: the flap is driven by [N] eq 27's actuator,\n"
    "              with a Dryden gust (eq 28) and its noise input ([N] App. A);\n"
    "              --modes then counts elastic modes only (goland --modes 5 --lags 2\n"
    "              --form nasa is [N]'s 25-state plant)\n"
    "  --modes N   modal coordinates kept      --lags L   aerodynamic lags (RFA)\n"
    "  --lag-values a,b,..  explicit lags (default: optimized, Tiffany-Adams start)\n"
    "  --velocity V  nominal speed, m/s (100; 160 for --form nasa, where the constant-V\n"
    "              q root locus has its flutter crossing)  --q Q  nominal dynamic pressure, Pa\n"
    "              (with --q alone, V = sqrt(2 q / rho))\n"
    "  --output-kind displacement|velocity|acceleration (acceleration)\n"
    "  --gust      add the Dryden gust input to the hammerand form\n"
    "  --gaf FILE  also write the tabulated GAFs (ase-gaf/1 .json or .mat)\n";

nlohmann::json fit_summary(const std::vector<double>& lags, const ase::RfaFitReport& f) {
  return {{"lags", lags},
          {"fit_error", {{"modes", f.modes}, {"controls", f.controls}, {"gusts", f.gusts}, {"overall", f.overall}}},
          {"fit_rms", {{"modes", f.modes_rms}, {"controls", f.controls_rms}, {"gusts", f.gusts_rms}}}};
}

struct GenerateArgs {
  std::string kind, out, params_path, gaf_path;
  int modes_v = 0, lags_v = 0, elements_v = 0;
  long states_v = 0;
  double velocity_v = 0, q_v = 0, mach_v = 0;
  std::vector<double> lag_values_v;
  std::string output_kind_v, form_v;
  bool gust = false;
  CLI::Option *modes_o, *lags_o, *elements_o, *states_o, *velocity_o, *q_o, *lag_values_o, *output_kind_o,
      *form_o, *mach_o;
};

int run_generate(const GenerateArgs& a, bool json) {
  auto get = [](CLI::Option* o, auto v) { return o->count() ? std::optional<decltype(v)>(v) : std::nullopt; };
  const std::string& kind = a.kind;
  const std::string& out = a.out;
  const std::string& params_path = a.params_path;
  const std::string& gaf_path = a.gaf_path;
  const bool gust = a.gust;
  const std::optional<int> modes = get(a.modes_o, a.modes_v), lags = get(a.lags_o, a.lags_v),
                           elements = get(a.elements_o, a.elements_v);
  const std::optional<long> states = get(a.states_o, a.states_v);
  const std::optional<double> velocity = get(a.velocity_o, a.velocity_v), q = get(a.q_o, a.q_v);
  const std::optional<std::vector<double>> lag_values = get(a.lag_values_o, a.lag_values_v);
  std::optional<ase::OutputKind> output_kind;
  if (a.output_kind_o->count()) output_kind = ase::parse_output_kind(a.output_kind_v);
  std::optional<ase::AseForm> form;
  if (a.form_o->count()) form = ase::parse_ase_form(a.form_v);
  if (out.empty()) throw Usage("generate: give -o MODEL");
  if (kind == "fe-wing") {
    if (modes || form || gust || !gaf_path.empty() || !params_path.empty() || q)
      throw Usage("generate fe-wing: takes --elements or --states, --velocity, --lags, --lag-values, "
                  "--output-kind displacement|velocity");
    ase::SparseWingParameters p;
    if (lags) p.wing.lags = *lags;
    if (lag_values) {
      p.wing.lag_values = *lag_values;
      p.wing.lags = static_cast<int>(lag_values->size());
    }
    if (velocity) p.wing.velocity = *velocity;
    if (output_kind) p.output_kind = *output_kind;
    if (elements && states) throw Usage("generate fe-wing: give --elements or --states, not both");
    p.wing.elements = elements ? *elements
                               : ase::sparse_wing_elements_for(states ? *states : 1000, p.wing.lags, p.gust);
    const ase::SparseWing g = ase::generate_sparse_wing(p);
    ase::write_sparse_model_file(out, g.model);
    const nlohmann::json summary = {{"model", out}, {"name", g.model.name}, {"states", g.model.n()},
                                    {"elements", g.elements}, {"inputs", g.model.m()}, {"outputs", g.model.p()},
                                    {"nnz_A", g.model.A.nonZeros()}, {"nnz_E", g.model.E.nonZeros()},
                                    {"velocity", p.wing.velocity}, {"dynamic_pressure", g.dynamic_pressure},
                                    {"rfa", fit_summary(g.section_rfa.lags, g.fit)}};
    if (json) std::cout << summary.dump(2) << "\n";
    else
      std::cout << "model        " << g.model.name << "  (sparse descriptor: " << g.model.n() << " states, "
                << g.elements << " beam elements, nnz(A) = " << g.model.A.nonZeros() << ", nnz(E) = "
                << g.model.E.nonZeros() << ")\nflight       V = " << fmt(p.wing.velocity) << " m/s, q = "
                << fmt(g.dynamic_pressure) << " Pa\nwrote " << out << "\n";
    return 0;
  }
  if (elements || states) throw Usage("generate: --elements and --states are for fe-wing");
  if (kind == "hammerand3") {
    if (modes || lags || lag_values || velocity || q || form || gust || !params_path.empty() || !gaf_path.empty())
      throw Usage("generate hammerand3: the three-state example of [H] eqs 79-84 takes no model options");
    ase::StateSpace sys = ase::hammerand_three_state();
    if (output_kind) sys = ase::with_output_kind(sys, *output_kind);
    ase::write_model_file(out, sys);
    if (json) std::cout << nlohmann::json{{"model", out}, {"states", sys.n()}}.dump(2) << "\n";
    else std::cout << "wrote " << out << "  (hammerand3: 3 states, [H] eqs 79-84)\n";
    return 0;
  }
  ase::WingParameters p = ase::wing_preset(kind);
  if (!params_path.empty()) {
    ase::apply_wing_overrides(p, ase::read_json_document(params_path, "generate: --params " + params_path));
  }
  if (form) p.form = *form;
  if (modes) p.modes = *modes;
  if (lags) p.lags = *lags;
  if (lag_values) {
    p.lag_values = *lag_values;
    p.lags = static_cast<int>(lag_values->size());
  }
  if (velocity) p.velocity = *velocity;
  if (a.mach_o->count()) p.mach = a.mach_v;
  if (q && !velocity) p.velocity = std::sqrt(2.0 * *q / p.rho);
  // A flutter-suppression plant: at 160 m/s the constant-V q root locus of the
  // Goland wing has a flutter crossing (at 100 m/s divergence comes first).
  if (p.form == ase::AseForm::kNasa && !velocity && !q) p.velocity = 160.0;
  if (output_kind) p.output_kind = *output_kind;
  p.gust = gust;
  ase::GeneratedWing g = ase::generate_wing(p);
  if (q) g.model.flight.dynamic_pressure = *q;
  if (!gaf_path.empty()) ase::write_gaf_file(gaf_path, g.table);
  const ase::StateSpace sys = ase::assemble(g.model);
  // The extension names the format: .json keeps the ingredients (flight
  // condition sweeps, analyze, synthesize); .mat the state space assembled
  // at the nominal condition, as MATLAB reads it.
  const bool mat = std::filesystem::path(out).extension() == ".mat";
  if (mat) ase::write_model_file(out, sys);
  else ase::write_ase_model_file(out, g.model);
  if (mat && !json) {
    std::cerr << "generate: " << out << " holds the state space assembled at V = " << fmt(g.model.flight.velocity)
              << " m/s (A, B, C, D and the state kinds); the ASE ingredients (for analyze, synthesize and flight "
                 "condition sweeps) need a .json file\n";
  }
  std::vector<double> w(g.natural_frequencies.data(), g.natural_frequencies.data() + g.natural_frequencies.size());
  nlohmann::json summary = {{"model", out},
                            {"name", g.model.name},
                            {"form", ase::to_string(g.model.form)},
                            {"modes", g.model.n_modes()},
                            {"states", sys.n()},
                            {"inputs", sys.m()},
                            {"outputs", sys.p()},
                            {"velocity", g.model.flight.velocity},
                            {"dynamic_pressure", g.model.flight.dynamic_pressure},
                            {"natural_frequencies", w},
                            {"rfa", fit_summary(g.model.aero.lags, g.fit)}};
  if (!gaf_path.empty()) summary["gaf"] = gaf_path;
  if (json) {
    std::cout << summary.dump(2) << "\n";
    return 0;
  }
  std::cout << "model        " << g.model.name << "  (" << ase::to_string(g.model.form) << " form: " << sys.n()
            << " states, " << sys.m() << " inputs, " << sys.p() << " outputs, "
            << ase::to_string(sys.output_kind) << ")\n";
  std::cout << "flight       V = " << fmt(g.model.flight.velocity) << " m/s, q = " << fmt(g.model.flight.dynamic_pressure)
            << " Pa (parametric: analyze sweeps V or q)\n";
  std::cout << "modes (rad/s)";
  for (double x : w) std::cout << " " << fmt(x);
  std::cout << "\nRFA lags    ";
  for (double x : g.model.aero.lags) std::cout << " " << fmt(x);
  std::cout << "\nfit error    modes " << fmt(100 * g.fit.modes) << "%, controls " << fmt(100 * g.fit.controls)
            << "%, gusts " << fmt(100 * g.fit.gusts) << "% of max |Q| (k <= " << fmt(g.table.k.back()) << ")\n";
  std::cout << "wrote " << out << (gaf_path.empty() ? "" : " and " + gaf_path) << "\n";
  return 0;
}


struct RfaArgs {
  std::string path, out;
  ase::RfaFitOptions o;
};

int run_rfa(RfaArgs& a, bool json) {
  const std::string& path = a.path;
  const std::string& out = a.out;
  const ase::RfaFitOptions& o = a.o;
  const ase::GafTable t = ase::read_gaf_file(path);
  const ase::RfaFit fit = ase::fit_roger(t, o);
  nlohmann::json doc = fit_summary(fit.rfa.lags, fit.report);
  doc["initial_lags"] = fit.initial_lags;
  doc["table"] = {{"modes", t.n_modes}, {"controls", t.n_controls}, {"gusts", t.n_gusts}, {"frequencies", t.k.size()},
                  {"k_max", t.k.back()}};
  if (!out.empty()) {
    nlohmann::json B = nlohmann::json::array();
    for (const auto& b : fit.rfa.B) B.push_back(ase::matrix_to_json(b));
    nlohmann::json rfa = {{"lags", fit.rfa.lags}, {"n_controls", t.n_controls}, {"n_gusts", t.n_gusts},
                          {"A0", ase::matrix_to_json(fit.rfa.A0)}, {"A1", ase::matrix_to_json(fit.rfa.A1)},
                          {"A2", ase::matrix_to_json(fit.rfa.A2)}, {"B", B}};
    ase::write_text_file(out, ase::pretty_json(rfa) + "\n", "rfa");
    doc["written"] = out;
  }
  if (json) {
    std::cout << doc.dump(2) << "\n";
    return 0;
  }
  std::cout << "table        " << t.n_modes << " modes, " << t.n_controls << " controls, " << t.n_gusts << " gusts, "
            << t.k.size() << " reduced frequencies up to " << fmt(t.k.back()) << "\n";
  std::cout << "lags        ";
  for (double x : fit.rfa.lags) std::cout << " " << fmt(x);
  std::cout << (o.optimize_lags ? "  (optimized)" : "") << "\n";
  std::cout << "fit error    modes " << fmt(100 * fit.report.modes) << "%, controls " << fmt(100 * fit.report.controls)
            << "%, gusts " << fmt(100 * fit.report.gusts) << "% of max |Q| per class\n";
  if (!out.empty()) std::cout << "wrote " << out << "\n";
  return 0;
}

struct PlotArgs {
  std::string result, out, panel, script;
  int width = 0, height = 0;
  bool list = false;
};

int run_plot(const PlotArgs& a) {
  const nlohmann::json doc = plot::read_result_document(a.result);
  if (a.list) {
    for (const std::string& p : plot::panel_names(doc)) std::cout << p << "\n";
    return 0;
  }
  if (a.out.empty()) throw InvalidInput("plot: -o FIGURE is required (.svg, .png or .pdf), or --list-panels");
  plot::PlotOptions o;
  o.panel = a.panel;
  o.width = a.width;
  o.height = a.height;
  const std::string script = plot::gnuplot_script(doc, a.out, o);
  if (!a.script.empty()) {
    std::ofstream f(a.script);
    if (!(f << script)) throw InvalidInput("plot: cannot write the script to '" + a.script + "'");
    std::cout << "wrote " << a.script << " (gnuplot " << a.script << " redraws " << a.out << ")\n";
  }
  plot::render(script, a.out);
  std::cout << "wrote " << a.out << "\n";
  return 0;
}

}  // namespace

void add_local_commands(CLI::App& app, const GlobalOptions& global, Action& action) {
  auto g = std::make_shared<GenerateArgs>();
  CLI::App* gen = app.add_subcommand("generate", "write an example model locally (no server)");
  gen->add_option("KIND", g->kind, "hammerand3, goland, wing40, s4t120 or fe-wing")->required();
  gen->add_option("-o,--out", g->out, "the model file to write (.json or .mat)")->required();
  gen->add_option("--params", g->params_path, "wing parameters (JSON, keys below)")->check(CLI::ExistingFile);
  g->modes_o = gen->add_option("--modes", g->modes_v, "modal coordinates kept");
  g->lags_o = gen->add_option("--lags", g->lags_v, "aerodynamic lags (RFA)");
  g->lag_values_o = gen->add_option("--lag-values", g->lag_values_v, "explicit lags a,b,.. (default: optimized)")
                        ->delimiter(',');
  g->velocity_o = gen->add_option("--velocity", g->velocity_v, "nominal speed, m/s");
  g->q_o = gen->add_option("--q", g->q_v, "nominal dynamic pressure, Pa");
  g->mach_o = gen->add_option("--mach", g->mach_v,
                              "Mach number of the strip aerodynamics: Prandtl-Glauert 1/sqrt(1 - M^2) on the "
                              "circulatory terms (test data for Mach axes, not compressible aerodynamics)");
  g->output_kind_o = gen->add_option("--output-kind", g->output_kind_v, "displacement|velocity|acceleration");
  g->form_o = gen->add_option("--form", g->form_v, "hammerand|nasa");
  gen->add_flag("--gust", g->gust, "add the Dryden gust input to the hammerand form");
  gen->add_option("--gaf", g->gaf_path, "also write the tabulated GAFs (ase-gaf/1 .json or .mat)");
  g->elements_o = gen->add_option("--elements", g->elements_v, "fe-wing: beam elements");
  g->states_o = gen->add_option("--states", g->states_v, "fe-wing: about this many states (n = 10 N + 9)");
  gen->footer(std::string(kGenerateHelp) + ase::wing_override_help());
  gen->callback([g, &global, &action] { action = [g, &global] { return run_generate(*g, global.json); }; });

  auto r = std::make_shared<RfaArgs>();
  r->o.optimize_lags = true;
  CLI::App* rfa = app.add_subcommand("rfa", "Roger fit of a GAF table (ase-gaf/1 .json or .mat), local");
  rfa->add_option("TABLE", r->path, "the GAF table")->required();
  rfa->add_option("--lags", r->o.n_lags, "number of lags");
  rfa->add_option("--lag-values", r->o.lags, "explicit lags a,b,..")->delimiter(',');
  rfa->add_flag("--fixed-lags", [r](int64_t) { r->o.optimize_lags = false; }, "do not optimize the lags");
  rfa->add_flag("--free-steady", [r](int64_t) { r->o.match_steady = false; }, "do not match Q(0) exactly");
  rfa->add_option("-o,--out", r->out, "write the fitted RFA (JSON)");
  rfa->callback([r, &global, &action] { action = [r, &global] { return run_rfa(*r, global.json); }; });

  auto pa = std::make_shared<PlotArgs>();
  CLI::App* plot = app.add_subcommand("plot", "draw a saved result's figure (gnuplot), local");
  plot->add_option("RESULT", pa->result, "a result document (--json output) or a reduce -o .json model")
      ->required()
      ->check(CLI::ExistingFile);
  plot->add_option("-o,--out", pa->out, "the figure: .svg, .png or .pdf")
      ->check(CLI::Validator(check_figure_path, "FIGURE"));
  plot->add_option("--panel", pa->panel, "draw this panel alone (--list-panels names them)");
  plot->add_flag("--list-panels", pa->list, "print the result's panel names");
  plot->add_option("--script", pa->script, "also write the gnuplot script (data inline) to this file");
  plot->add_option("--width", pa->width, "figure width, pixels (PDF: 100 per inch; default by the layout)")
      ->check(CLI::PositiveNumber);
  plot->add_option("--height", pa->height, "figure height, pixels")->check(CLI::PositiveNumber);
  plot->footer(
      "panels: reduce hsv, magnitude, phase; sweep conditioning, errors; analyze damping, frequency,\n"
      "root-locus; synthesize nyquist, cost, gain-margins, phase-margins, control, surface, rate, sensor");
  plot->callback([pa, &action] { action = [pa] { return run_plot(*pa); }; });
}

}  // namespace ase::cli
