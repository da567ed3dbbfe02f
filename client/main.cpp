// ase-client: the command line of DESIGN.md over ase::Client (DDS).
//
//   ase-client [--domain N] [--server ID] [--embedded] [--json] [--timeout S]
//              [--profile FILE.xml] [--client-id ID] COMMAND ...
//     servers | publish MODEL [--id ID] | status JOB | cancel JOB | result JOB [-o OUT]
//     sweep  MODEL [--alpha-min A --alpha-max B --points K | --alpha LIST]
//                  [--output displacement|velocity|acceleration[,...]]
//                  [--lyapunov hammarling|bartels-stewart] [--no-sensitivity]
//     reduce MODEL (--order R | --hsv-tol T | --error-bound E) [--alpha A|auto]
//                  [--method eig|sqrt|bfsqrt|spa] [--stability-boundary X]
//                  [--lyapunov hammarling|bartels-stewart] [-o OUT]
//     analyze MODEL --sweep V|q --from A --to B [--points K]
//     synthesize PLANT --order M [--design-q Q | --design-q-factor F] [--q1 X --q2 X
//                  --rw X --rv X] [--ru LIST] [--key-states auto|LIST]
//                  [--methods LIST] [--optimizer bfgs|cg] [--max-iterations N]
//   local (no server):
//     generate KIND [--params FILE.json] [--modes N] [--lags L] [--lag-values LIST]
//                   [--velocity V | --q Q] [--output-kind K] [--form hammerand|nasa]
//                   [--gust] [--gaf TABLE] -o MODEL
//     rfa TABLE [--lags L | --lag-values LIST] [--fixed-lags] [--free-steady] [-o RFA.json]
//       (Q(0) is matched exactly unless --free-steady)
//
// --embedded starts an in-process asered on a private domain (loopback only)
// and talks to it over DDS like any other client. Exit status: 0 when the job
// succeeded, 1 when it failed (reason on stderr) or no server answered within
// --timeout, 2 for a usage error.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>

#include "client.h"
#include "errors.h"
#include "io/ase_json.h"
#include "io/json.h"
#include "io/model_file.h"
#include "time_scaling.h"
#include "sparse_wing.h"
#include "wing_generator.h"
#include "jobs.h"
#include "reduction_server.h"
#include "thread_pool.h"
#include "wire/convert.h"

namespace {

struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const char* kUsage =
    "usage: ase-client [--domain N] [--server ID] [--embedded] [--json] [--timeout S]\n"
    "                  [--profile FILE.xml] [--client-id ID] COMMAND ...\n"
    "  servers                          live servers and their load\n"
    "  publish MODEL [--id ID]          publish a model, print its model_id\n"
    "  status JOB | cancel JOB | result JOB [-o OUT]\n"
    "  sweep  MODEL [--alpha-min A --alpha-max B --points K | --alpha LIST]\n"
    "               [--output displacement|velocity|acceleration[,...]]\n"
    "               [--lyapunov hammarling|bartels-stewart] [--no-sensitivity]\n"
    "  reduce MODEL (--order R | --hsv-tol T | --error-bound E) [--alpha A|auto]\n"
    "               [--method eig|sqrt|bfsqrt|spa] [--stability-boundary X]\n"
    "               [--lyapunov hammarling|bartels-stewart] [-o OUT]\n"
    "  sweep/reduce of a sparse model (.mat with E or M, K; ase-sparse/1 .json):\n"
    "               [--path auto|dense|lowrank] [--adi-tol T] [--adi-shifts projection|penzl]\n"
    "               [--marginal-tol T]  (dense path: |Re lambda| < T ||A~||_F is marginal; 1e-10)\n"
    "  analyze MODEL --sweep V|q --from A --to B [--points K]\n"
    "  synthesize PLANT --order M [--design-q Q | --design-q-factor F] [--q1 X] [--q2 X]\n"
    "               [--rw X] [--rv X] [--ru LIST] [--key-states auto|LIST]\n"
    "               [--methods lqg,reoptimized,truncated,residualized] [--optimizer bfgs|cg]\n"
    "               [--max-iterations N]   reduced-order flutter-suppression control laws\n"
    "               (NASA TP-1876) for a nasa-form plant; see synthesize --help\n"
    "               flutter and root locus of an ASE model (ase-aeroelastic/1)\n"
    "  generate KIND [--params FILE.json] [--modes N] [--lags L] [--lag-values LIST]\n"
    "               [--velocity V | --q Q] [--output-kind K] [--form hammerand|nasa]\n"
    "               [--gust] [--gaf TABLE.json|.mat] -o MODEL     (local, no server)\n"
    "               KIND: hammerand3 goland wing40 s4t120; see generate --help\n"
    "  generate fe-wing (--elements N | --states n) [--velocity V] [--lags L] -o MODEL.json\n"
    "               the Goland wing in physical FE coordinates, sparse (n = 10 N + 9)\n"
    "  rfa TABLE [--lags L | --lag-values LIST] [--fixed-lags] [--free-steady] [-o RFA.json]\n"
    "               Roger fit of a GAF table (ase-gaf/1 .json or .mat)   (local)\n"
    "MODEL files: ase-model/1, ase-aeroelastic/1 or ase-sparse/1 (.json) or .mat; an\n"
    "ASE model is assembled at its nominal flight condition for sweep and reduce; a\n"
    "descriptor or second-order .mat (E, or M and K) and ase-sparse/1 stay sparse.\n";

const char* kSynthesizeHelp =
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
    "  --methods LIST  any of lqg,reoptimized,truncated,residualized\n"
    "  --optimizer bfgs|cg   (bfgs; either is followed by Newton steps on a\n"
    "             difference Hessian to a certified local minimum)\n"
    "  --max-iterations N    BFGS / CG iterations at the design point (400)\n";

const char* kGenerateHelp =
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

double to_double(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(x)) throw Usage(flag + ": not a number: '" + v + "'");
  return x;
}

int to_int(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0') throw Usage(flag + ": not an integer: '" + v + "'");
  return static_cast<int>(x);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

ase::LyapunovMethod parse_lyapunov(const std::string& v) {
  if (v == "hammarling") return ase::LyapunovMethod::kHammarling;
  if (v == "bartels-stewart" || v == "bs") return ase::LyapunovMethod::kBartelsStewart;
  throw Usage("--lyapunov: expected hammarling or bartels-stewart, got '" + v + "'");
}

class Args {
 public:
  Args(std::vector<std::string> a) : a_(std::move(a)) {}
  bool empty() const { return i_ >= a_.size(); }
  const std::string& peek() const { return a_[i_]; }
  std::string next() { return a_[i_++]; }
  std::string value(const std::string& flag) {
    if (empty()) throw Usage(flag + " needs a value");
    return next();
  }

 private:
  std::vector<std::string> a_;
  size_t i_ = 0;
};

std::string fmt(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

void print_reduce_text(const nlohmann::json& r) {
  const auto& m = r["model"];
  std::cout << "model        " << m["name"].get<std::string>() << "  (n = " << m["n"] << ", m = "
            << m["m"] << ", p = " << m["p"] << ", output " << m["output_kind"].get<std::string>()
            << ")\n";
  std::cout << "alpha        " << fmt(r["alpha"]) << (r.contains("alpha_selection") ? "  (auto: alpha sweep)" : "")
            << "\n";
  std::cout << "method       " << r["method"].get<std::string>() << "\n";
  std::cout << "order        " << r["order"] << "  (stable kept " << r["stable_kept"] << " of "
            << r["stable_states"] << ", unstable kept exactly " << r["unstable_states"] << ")\n";
  std::cout << "HSV          ";
  int shown = 0;
  for (const auto& s : r["hsv"]) {
    if (shown++ == 12) {
      std::cout << "... (" << r["hsv"].size() << " in all)";
      break;
    }
    std::cout << fmt(s) << " ";
  }
  std::cout << "\n";
  std::cout << "error bound  2*sum(tail HSV) = " << fmt(r["error_bound"]) << "\n";
  std::cout << "||G-Gr||inf  " << fmt(r["hinf_error_estimate"]) << "  (grid estimate";
  if (r.contains("hinf_error_omega")) std::cout << ", peak at omega = " << r["hinf_error_omega"].dump();
  std::cout << " rad/" << "time unit)\n";
  const auto& d = r["diagnostics"];
  if (r.value("path", std::string()) == "lowrank") {
    const auto& c = d["adi"]["controllability"];
    const auto& o = d["adi"]["observability"];
    std::cout << "path         low-rank ADI (" << d["shift_strategy"].get<std::string>() << " shifts, tol "
              << fmt(d["adi_tol"]) << "): iterations " << c["iterations"] << " / " << o["iterations"]
              << ", ranks " << c["rank"] << " / " << o["rank"] << ", residuals " << fmt(c["residual"]) << " / "
              << fmt(o["residual"]) << ", LUs " << o["factorizations"] << "\n";
  } else {
    if (r.contains("path")) std::cout << "path         dense (E^-1 A formed)\n";
    std::cout << "diagnostics  cond(A~) = " << fmt(d["cond_A_tilde"]) << ", eps_c = " << fmt(d["eps_c"])
              << ", eps_o = " << fmt(d["eps_o"]) << ", rel. residuals " << fmt(d["rel_residual_c"])
              << " / " << fmt(d["rel_residual_o"]) << "\n";
  }
  std::cout << "             " << d["time_scaling"].get<std::string>() << "\n";
  if (r.contains("notes")) std::cout << "notes        " << r["notes"].get<std::string>() << "\n";
  if (!r["reduced"].is_null() && r["order"].get<int>() <= 8) {
    std::cout << "reduced model (original time units):\n";
    for (const char* name : {"A", "B", "C", "D"}) {
      std::cout << "  " << name << " =\n";
      for (const auto& row : r["reduced"][name]) {
        std::cout << "    ";
        for (const auto& x : row) {
          char b[32];
          std::snprintf(b, sizeof b, "%13.5e ", x.get<double>());
          std::cout << b;
        }
        std::cout << "\n";
      }
    }
  }
}

void print_sweep_text(const nlohmann::json& r) {
  if (r.value("path", std::string()) == "lowrank") {
    std::printf("%12s %11s %11s %21s %9s  %s\n", "alpha", "ADI it c/o", "rank c/o", "residual c/o", "seconds",
                "leading HSVs");
    for (const auto& p : r["points"]) {
      if (p.contains("error")) {
        std::printf("%12.4g  [%s]\n", p["alpha"].get<double>(), p["error"].get<std::string>().c_str());
        continue;
      }
      std::printf("%12.4g %5d/%-5d %5d/%-5d %10.2e/%-10.2e %9.3f ", p["alpha"].get<double>(),
                  p["adi_iterations_c"].get<int>(), p["adi_iterations_o"].get<int>(), p["rank_c"].get<int>(),
                  p["rank_o"].get<int>(), p["residual_c"].get<double>(), p["residual_o"].get<double>(),
                  p["seconds"].get<double>());
      int k = 0;
      for (const auto& h : p["hsv"])
        if (k++ < 3) std::printf(" %.6e", h.get<double>());
      std::printf("\n");
    }
    std::cout << "recommended alpha: " << fmt(r["recommended_alpha"]) << "\n  (" << r["criterion"].get<std::string>()
              << ")\n";
    return;
  }
  std::printf("%12s %12s %12s", "alpha", "cond(A~)", "eps_c");
  const auto& first = r["points"][0]["eps_o"];
  for (auto it = first.begin(); it != first.end(); ++it)
    std::printf(" %14s", ("eps_o(" + it.key().substr(0, 5) + ")").c_str());
  std::printf(" %10s %10s %10s %10s\n", "relres_c", "relres_o", "LHS", "RHS");
  for (const auto& p : r["points"]) {
    std::printf("%12.4g %12.4e %12.4e", p["alpha"].get<double>(), p["cond_A_tilde"].get<double>(),
                p["eps_c"].get<double>());
    double ro = 0;
    for (auto it = p["eps_o"].begin(); it != p["eps_o"].end(); ++it) std::printf(" %14.4e", it.value().get<double>());
    for (auto it = p["rel_residual_o"].begin(); it != p["rel_residual_o"].end(); ++it)
      ro = std::max(ro, it.value().get<double>());
    std::printf(" %10.2e %10.2e", p["rel_residual_c"].get<double>(), ro);
    if (p.contains("lhs")) std::printf(" %10.4g %10.4g", p["lhs"].get<double>(), p["rhs"].get<double>());
    if (p.contains("error")) std::printf("  [%s]", p["error"].get<std::string>().c_str());
    std::printf("\n");
  }
  std::cout << "recommended alpha: " << fmt(r["recommended_alpha"]) << "\n  ("
            << r["criterion"].get<std::string>() << ")\n";
}

void progress_bar(double f, const std::string& stage) {
  static bool tty = isatty(2);
  if (!tty) return;
  const int width = 30, filled = static_cast<int>(f * width + 0.5);
  std::fprintf(stderr, "\r  [%s%s] %3d%%  %-28.28s", std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), static_cast<int>(100 * f + 0.5), stage.c_str());
  std::fflush(stderr);
}

void print_analyze_text(const nlohmann::json& r);
void print_synthesize_text(const nlohmann::json& r);

int report(const ase::JobOutcome& o, bool json, const std::string& command, const std::string& out_path) {
  if (isatty(2)) std::fprintf(stderr, "\r%80s\r", "");
  if (!o.succeeded()) {
    std::cerr << "ase-client: job " << o.job_id << " " << ase::wire::to_string(o.state) << " on "
              << o.server_id << ": " << o.message << "\n";
    return 1;
  }
  const nlohmann::json result = nlohmann::json::parse(o.document);
  const std::string kind = result.value("job", command);
  if (kind == "reduce" && !out_path.empty()) ase::write_reduce_result(out_path, result);
  if (json) {
    std::cout << result.dump(2) << "\n";
  } else if (kind == "sweep") {
    print_sweep_text(result);
  } else if (kind == "analyze") {
    print_analyze_text(result);
  } else if (kind == "synthesize") {
    print_synthesize_text(result);
  } else {
    print_reduce_text(result);
    if (!out_path.empty()) std::cout << "wrote " << out_path << "\n";
  }
  return 0;
}

void print_analyze_text(const nlohmann::json& r) {
  const auto& m = r["model"];
  std::cout << "model        " << m["name"].get<std::string>() << "  (" << m["form"].get<std::string>()
            << " form, " << m["modes"] << " modes, " << m["states"] << " states)\n";
  const auto& sw = r["sweep"];
  const bool by_v = sw["variable"] == "V";
  std::cout << "sweep        " << (by_v ? "V" : "q") << " from " << fmt(sw["from"]) << " to " << fmt(sw["to"])
            << (by_v ? " m/s" : " Pa") << ", " << sw["points"] << " points"
            << (by_v ? ", rho = " + fmt(r["density"]) + " kg/m^3" : ", V = " + fmt(r["velocity"]) + " m/s") << "\n";
  if (r["flutter"].is_null()) {
    std::cout << "flutter      none in the range" << (r["unstable_at_start"].get<bool>() ? " (unstable at the start)" : "")
              << "\n";
  } else {
    const auto& f = r["flutter"];
    std::cout << "flutter      " << (f["divergence"].get<bool>() ? "divergence" : "flutter") << " at V = "
              << fmt(f["speed"]) << " m/s, q = " << fmt(f["dynamic_pressure"]) << " Pa, omega = "
              << fmt(f["frequency"]) << " rad/s\n";
  }
  // Root-locus table: frequency / damping of the first tracked branches.
  const auto& pts = r["points"];
  if (pts.empty()) return;
  const size_t nb = std::min<size_t>(4, pts[0]["modes"].size());
  std::printf("%12s %12s", by_v ? "V (m/s)" : "q (Pa)", "max Re");
  for (size_t b = 0; b < nb; ++b) std::printf("   branch%zu w, zeta  ", b + 1);
  std::printf("\n");
  for (const auto& p : pts) {
    std::printf("%12.6g %12.4g", p["value"].get<double>(), p["max_real"].get<double>());
    for (size_t b = 0; b < nb; ++b)
      std::printf("  %9.4g %9.4f", p["modes"][b]["frequency"].get<double>(), p["modes"][b]["damping"].get<double>());
    std::printf("\n");
  }
}

void print_synthesize_text(const nlohmann::json& r) {
  auto num = [](const nlohmann::json& j, const char* f = "%.4g") {
    if (j.is_null()) return std::string("-");
    char b[64];
    std::snprintf(b, sizeof b, f, j.get<double>());
    return std::string(b);
  };
  std::cout << "plant        " << r["plant_order"] << " states, V = " << fmt(r["velocity"]) << " m/s\n";
  std::cout << "flutter q    " << num(r["open_loop_flutter_q"]) << " Pa (open loop), design q " << num(r["design_q"])
            << " Pa\n";
  std::printf("%-13s %5s %9s %10s %8s %8s %9s %9s %7s %16s %16s %10s %5s\n", "method", "order", "R_u", "J",
              "rms u", "delta", "rate", "sensor", "stable", "GM dB (-/+)", "PM deg (-/+)", "CL flut q", "iter");
  for (const auto& d : r["designs"]) {
    auto pick = [](const nlohmann::json& ms, bool neg) {
      nlohmann::json best = nullptr;
      for (const auto& m : ms) {
        const double v = m["value"];
        if ((neg && v < 0 && (best.is_null() || v > best.get<double>())) ||
            (!neg && v >= 0 && (best.is_null() || v < best.get<double>())))
          best = v;
      }
      return best;
    };
    const bool stable = d.value("closed_loop_stable", false);
    const nlohmann::json& rms = d.contains("rms") ? d["rms"] : nlohmann::json(nullptr);
    std::printf("%-13s %5d %9.3g %10s %8s %8s %9s %9s %7s %7s/%-8s %7s/%-8s %10s %5d\n",
                d["method"].get<std::string>().c_str(), d["order"].get<int>(), d["R_u"].get<double>(),
                num(d.contains("J") ? d["J"] : nlohmann::json(nullptr)).c_str(),
                rms.is_null() ? "-" : num(rms["u"]).c_str(), rms.is_null() ? "-" : num(rms["delta"]).c_str(),
                rms.is_null() ? "-" : num(rms["delta_rate"]).c_str(), rms.is_null() ? "-" : num(rms["sensor"]).c_str(),
                stable ? "yes" : "NO", num(pick(d.value("gain_margins_db", nlohmann::json::array()), true), "%.1f").c_str(),
                num(pick(d.value("gain_margins_db", nlohmann::json::array()), false), "%.1f").c_str(),
                num(pick(d.value("phase_margins_deg", nlohmann::json::array()), true), "%.0f").c_str(),
                num(pick(d.value("phase_margins_deg", nlohmann::json::array()), false), "%.0f").c_str(),
                num(d.contains("closed_loop_flutter_q") ? d["closed_loop_flutter_q"] : nlohmann::json(nullptr)).c_str(),
                d.value("iterations", 0));
    if (d.contains("start")) std::cout << "              start: " << d["start"].get<std::string>() << "\n";
    if (d.contains("error")) std::cout << "              error: " << d["error"].get<std::string>() << "\n";
  }
}

std::vector<double> parse_list(const std::string& flag, const std::string& v) {
  std::vector<double> out;
  for (const auto& s : split(v, ',')) out.push_back(to_double(flag, s));
  if (out.empty()) throw Usage(flag + ": empty list");
  return out;
}

nlohmann::json fit_summary(const std::vector<double>& lags, const ase::RfaFitReport& f) {
  return {{"lags", lags},
          {"fit_error", {{"modes", f.modes}, {"controls", f.controls}, {"gusts", f.gusts}, {"overall", f.overall}}},
          {"fit_rms", {{"modes", f.modes_rms}, {"controls", f.controls_rms}, {"gusts", f.gusts_rms}}}};
}

int run_generate(Args& args, bool json) {
  if (!args.empty() && (args.peek() == "--help" || args.peek() == "-h")) {
    std::cout << kGenerateHelp << ase::wing_override_help();
    return 0;
  }
  if (args.empty()) throw Usage("generate: no KIND given");
  const std::string kind = args.next();
  std::string out, params_path, gaf_path;
  std::optional<int> modes, lags, elements;
  std::optional<long> states;
  std::optional<double> velocity, q;
  std::optional<std::vector<double>> lag_values;
  std::optional<ase::OutputKind> output_kind;
  std::optional<ase::AseForm> form;
  bool gust = false;
  while (!args.empty()) {
    const std::string f = args.next();
    if (f == "-o" || f == "--out") out = args.value(f);
    else if (f == "--params") params_path = args.value(f);
    else if (f == "--modes") modes = to_int(f, args.value(f));
    else if (f == "--lags") lags = to_int(f, args.value(f));
    else if (f == "--lag-values") lag_values = parse_list(f, args.value(f));
    else if (f == "--velocity") velocity = to_double(f, args.value(f));
    else if (f == "--q") q = to_double(f, args.value(f));
    else if (f == "--output-kind") output_kind = ase::parse_output_kind(args.value(f));
    else if (f == "--form") form = ase::parse_ase_form(args.value(f));
    else if (f == "--gust") gust = true;
    else if (f == "--gaf") gaf_path = args.value(f);
    else if (f == "--elements") elements = to_int(f, args.value(f));
    else if (f == "--states") states = to_int(f, args.value(f));
    else if (f == "--help" || f == "-h") {
      std::cout << kGenerateHelp << ase::wing_override_help();
      return 0;
    } else throw Usage("generate: unknown option " + f);
  }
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
  if (q && !velocity) p.velocity = std::sqrt(2.0 * *q / p.rho);
  // A flutter-suppression plant: at 160 m/s the constant-V q root locus of the
  // Goland wing has a flutter crossing (at 100 m/s divergence comes first).
  if (p.form == ase::AseForm::kNasa && !velocity && !q) p.velocity = 160.0;
  if (output_kind) p.output_kind = *output_kind;
  p.gust = gust;
  ase::GeneratedWing g = ase::generate_wing(p);
  if (q) g.model.flight.dynamic_pressure = *q;
  if (!gaf_path.empty()) ase::write_gaf_file(gaf_path, g.table);
  ase::write_ase_model_file(out, g.model);
  const ase::StateSpace sys = ase::assemble(g.model);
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

int run_rfa(Args& args, bool json) {
  if (args.empty()) throw Usage("rfa: no TABLE given");
  const std::string path = args.next();
  ase::RfaFitOptions o;
  o.optimize_lags = true;
  std::string out;
  while (!args.empty()) {
    const std::string f = args.next();
    if (f == "--lags") o.n_lags = to_int(f, args.value(f));
    else if (f == "--lag-values") o.lags = parse_list(f, args.value(f));
    else if (f == "--fixed-lags") o.optimize_lags = false;
    else if (f == "--free-steady") o.match_steady = false;
    else if (f == "-o" || f == "--out") out = args.value(f);
    else throw Usage("rfa: unknown option " + f);
  }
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

int run(int argc, char** argv) {
  Args args(std::vector<std::string>(argv + 1, argv + argc));
  bool embedded = false, json = false;
  ase::Client::Options copt;
  double timeout_s = 10;
  while (!args.empty() && args.peek().rfind("--", 0) == 0) {
    const std::string f = args.next();
    if (f == "--embedded") embedded = true;
    else if (f == "--json") json = true;
    else if (f == "--domain") copt.domain = to_int(f, args.value(f));
    else if (f == "--server") copt.server = args.value(f);
    else if (f == "--timeout") timeout_s = to_double(f, args.value(f));
    else if (f == "--profile") copt.profile = args.value(f);
    else if (f == "--client-id") copt.client_id = args.value(f);
    else if (f == "--help" || f == "-h") {
      std::cout << kUsage;
      return 0;
    } else throw Usage("unknown option " + f);
  }
  if (args.empty()) throw Usage("no command given");
  const std::string command = args.next();
  const std::vector<std::string> known = {"sweep", "reduce", "analyze", "synthesize", "servers", "publish",
                                          "status", "cancel", "result", "generate", "rfa"};
  if (std::find(known.begin(), known.end(), command) == known.end()) throw Usage("unknown command '" + command + "'");
  if (command == "generate") return run_generate(args, json);
  if (command == "rfa") return run_rfa(args, json);
  if (command == "synthesize" && !args.empty() && (args.peek() == "--help" || args.peek() == "-h")) {
    std::cout << kSynthesizeHelp;
    return 0;
  }

  std::string target;  // MODEL or JOB
  if (command != "servers") {
    if (args.empty()) throw Usage(command + ": no " + std::string(command == "status" || command == "cancel" || command == "result" ? "JOB" : "MODEL") + " given");
    target = args.next();
  }
  ase::JobSpec spec;
  spec.kind = command == "sweep"        ? ase_wire::JOB_SWEEP
              : command == "analyze"    ? ase_wire::JOB_ANALYZE
              : command == "synthesize" ? ase_wire::JOB_SYNTHESIZE
                                        : ase_wire::JOB_REDUCE;
  ase::SynthesizeJob& syn = spec.synthesize;
  bool have_order = false;
  ase::FlutterOptions& analyze = spec.analyze;
  bool have_sweep_var = false, have_from = false, have_to = false;
  ase::ReduceJob& reduce = spec.reduce;
  ase::AlphaSweepOptions& sweep = spec.sweep;
  std::string out_path, publish_id;
  bool have_rule = false;
  while (!args.empty()) {
    const std::string f = args.next();
    if (command == "sweep" && f == "--alpha-min") sweep.alpha_min = to_double(f, args.value(f));
    else if (command == "sweep" && f == "--alpha-max") sweep.alpha_max = to_double(f, args.value(f));
    else if (command == "sweep" && f == "--points") sweep.points = to_int(f, args.value(f));
    else if (command == "sweep" && f == "--alpha") {
      for (const auto& s : split(args.value(f), ',')) sweep.alphas.push_back(to_double(f, s));
    } else if (command == "sweep" && f == "--output") {
      for (const auto& s : split(args.value(f), ',')) sweep.output_kinds.push_back(ase::parse_output_kind(s));
    } else if (command == "sweep" && f == "--no-sensitivity") sweep.sensitivity = false;
    else if ((command == "sweep" || command == "reduce") && f == "--path") {
      reduce.path = ase::parse_reduce_path(args.value(f));
    } else if (command == "reduce" && f == "--marginal-tol") {
      reduce.options.marginal_tol = to_double(f, args.value(f));
    } else if ((command == "sweep" || command == "reduce") && f == "--adi-tol") {
      reduce.adi.tol = to_double(f, args.value(f));
      if (!(reduce.adi.tol > 0 && reduce.adi.tol < 1)) throw Usage("--adi-tol must be in (0, 1)");
    } else if ((command == "sweep" || command == "reduce") && f == "--adi-shifts") {
      const std::string v = args.value(f);
      if (v == "projection") reduce.adi.shift_strategy = ase::AdiShiftStrategy::kProjection;
      else if (v == "penzl") reduce.adi.shift_strategy = ase::AdiShiftStrategy::kPenzl;
      else throw Usage("--adi-shifts: projection or penzl, not '" + v + "'");
    } else if ((command == "sweep" || command == "reduce") && f == "--lyapunov") {
      const auto m = parse_lyapunov(args.value(f));
      sweep.lyapunov = m;
      reduce.options.lyapunov = m;
    } else if (command == "reduce" && f == "--order") {
      reduce.options.order = to_int(f, args.value(f));
      have_rule = true;
    } else if (command == "reduce" && f == "--hsv-tol") {
      reduce.options.hsv_tol = to_double(f, args.value(f));
      have_rule = true;
    } else if (command == "reduce" && f == "--error-bound") {
      reduce.options.error_bound = to_double(f, args.value(f));
      have_rule = true;
    } else if (command == "reduce" && f == "--alpha") {
      const std::string v = args.value(f);
      if (v == "auto") reduce.auto_alpha = true;
      else reduce.options.alpha = to_double(f, v);
    } else if (command == "reduce" && f == "--method") {
      reduce.options.method = ase::parse_balance_method(args.value(f));
    } else if (command == "reduce" && f == "--stability-boundary") {
      reduce.options.stability_boundary = to_double(f, args.value(f));
    } else if ((command == "reduce" || command == "result") && (f == "-o" || f == "--out")) {
      out_path = args.value(f);
    } else if (command == "publish" && f == "--id") {
      publish_id = args.value(f);
    } else if (command == "analyze" && f == "--sweep") {
      analyze.variable = ase::parse_sweep_variable(args.value(f));
      have_sweep_var = true;
    } else if (command == "analyze" && f == "--from") {
      analyze.from = to_double(f, args.value(f));
      have_from = true;
    } else if (command == "analyze" && f == "--to") {
      analyze.to = to_double(f, args.value(f));
      have_to = true;
    } else if (command == "analyze" && f == "--points") {
      analyze.points = to_int(f, args.value(f));
    } else if (command == "synthesize" && f == "--order") {
      syn.order = to_int(f, args.value(f));
      have_order = true;
    } else if (command == "synthesize" && f == "--design-q") {
      syn.design_q = to_double(f, args.value(f));
    } else if (command == "synthesize" && f == "--design-q-factor") {
      syn.design_q_factor = to_double(f, args.value(f));
    } else if (command == "synthesize" && f == "--q1") {
      syn.Q1 = to_double(f, args.value(f));
    } else if (command == "synthesize" && f == "--q2") {
      syn.Q2 = to_double(f, args.value(f));
    } else if (command == "synthesize" && f == "--rw") {
      syn.Rw = to_double(f, args.value(f));
    } else if (command == "synthesize" && f == "--rv") {
      syn.Rv = to_double(f, args.value(f));
    } else if (command == "synthesize" && f == "--ru") {
      syn.Ru = parse_list(f, args.value(f));
    } else if (command == "synthesize" && f == "--key-states") {
      const std::string v = args.value(f);
      syn.key_states.clear();
      if (v != "auto")
        for (double x : parse_list(f, v)) syn.key_states.push_back(static_cast<int>(x));
    } else if (command == "synthesize" && f == "--methods") {
      syn.methods = split(args.value(f), ',');
    } else if (command == "synthesize" && f == "--optimizer") {
      const std::string v = args.value(f);
      if (v == "bfgs") syn.optimizer.method = ase::OptimizerMethod::kBfgs;
      else if (v == "cg") syn.optimizer.method = ase::OptimizerMethod::kConjugateGradient;
      else throw Usage("--optimizer: expected bfgs or cg, got '" + v + "'");
    } else if (command == "synthesize" && f == "--max-iterations") {
      syn.optimizer.max_iterations = to_int(f, args.value(f));
    } else if ((command == "sweep" || command == "reduce" || command == "analyze" || command == "synthesize") &&
               f == "--time-limit") {
      spec.time_limit_s = to_double(f, args.value(f));
    } else throw Usage(command + ": unknown option " + f);
  }
  if (command == "reduce" && !have_rule) throw Usage("reduce: give --order, --hsv-tol or --error-bound");
  if (command == "synthesize" && !have_order) throw Usage("synthesize: give --order M");
  if (command == "analyze" && (!have_sweep_var || !have_from || !have_to))
    throw Usage("analyze: give --sweep V|q, --from and --to");
  if (!(timeout_s > 0)) throw Usage("--timeout must be positive");

  // A model argument that is a file is read (and checked) here, before any DDS.
  std::optional<ase::ModelFile> model;
  std::optional<ase::SparseDescriptorModel> sparse;
  const bool takes_model = command == "sweep" || command == "reduce" || command == "analyze" || command == "synthesize";
  if ((takes_model || command == "publish") && std::filesystem::exists(target) &&
      (sparse = ase::read_sparse_model_file(target))) {
    if (command == "analyze" || command == "synthesize") {
      throw ase::InvalidInput(command + ": " + target + " is a sparse descriptor model; " + command +
                              " needs an ASE model (ase-aeroelastic/1)");
    }
  } else if ((takes_model || command == "publish") && std::filesystem::exists(target)) {
    model = ase::read_model_file(target);
    if ((command == "analyze" || command == "synthesize") && !model->ase) {
      throw ase::InvalidInput(command + ": " + target + " is a plain state space; " + command + " needs an ASE "
                              "model (ase-aeroelastic/1, e.g. from ase-client generate goland)");
    }
  } else if (command == "publish") {
    throw ase::InvalidInput("publish: cannot read " + target + ": no such file");
  } else if (takes_model &&
             (target.find('/') != std::string::npos || target.find(".json") != std::string::npos ||
              target.find(".mat") != std::string::npos)) {
    throw ase::InvalidInput("read_model_file: " + target + ": no such file");
  }

  std::unique_ptr<ase::server::ReductionServer> local;
  if (embedded) {
    ase::server::ServerOptions so;
    so.domain = 200 + static_cast<int>(getpid() % 30);  // private domain (200-229), loopback only
    so.profile = copt.profile;
    so.id = "embedded-" + std::to_string(getpid());
    local = std::make_unique<ase::server::ReductionServer>(so);
    copt.domain = so.domain;
    copt.server = so.id;
  }
  ase::Client client(copt);
  const auto timeout = std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000));

  if (command == "servers") {
    const auto list = client.servers(timeout);
    if (json) {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& s : list)
        a.push_back({{"id", s.id}, {"version", s.version}, {"workers", s.workers}, {"queue_depth", s.queue_depth},
                     {"running", s.running}, {"jobs_done", s.jobs_done}, {"capabilities", s.capabilities}});
      std::cout << nlohmann::json{{"servers", a}}.dump(2) << "\n";
    } else {
      std::printf("%-36s %8s %8s %8s %10s\n", "server", "workers", "running", "queued", "jobs done");
      for (const auto& s : list)
        std::printf("%-36s %8d %8d %8d %10llu\n", s.id.c_str(), s.workers, s.running, s.queue_depth,
                    static_cast<unsigned long long>(s.jobs_done));
    }
    if (list.empty()) {
      std::cerr << "ase-client: no server answered on domain " << copt.domain << "\n";
      return 1;
    }
    return 0;
  }
  if (command == "publish") {
    const std::string id = sparse       ? client.publish_model(*sparse, publish_id)
                           : model->ase ? client.publish_model(*model->ase, publish_id)
                                        : client.publish_model(model->sys, publish_id);
    // Transient-local: the sample stays available while this process lives.
    client.servers(std::chrono::milliseconds(1500));
    std::cout << id << "\n";
    return 0;
  }
  if (command == "status" || command == "cancel" || command == "result") {
    if (command == "cancel") client.cancel(target);
    if (command == "result") {
      const auto o = client.wait(target, timeout);
      if (!o) {
        std::cerr << "ase-client: no result for job " << target << " within " << timeout_s << " s\n";
        return 1;
      }
      return report(*o, json, "result", out_path);
    }
    const auto st = client.status(target, timeout);
    if (!st) {
      std::cerr << "ase-client: no status for job " << target << " within " << timeout_s << " s\n";
      return 1;
    }
    std::cout << target << " " << ase::wire::to_string(st->state()) << " " << static_cast<int>(100 * st->progress())
              << "% " << st->stage() << (st->message().empty() ? "" : " (" + st->message() + ")") << "\n";
    return 0;
  }
  if (sparse) spec.sparse = std::move(*sparse);
  else if (model && (command == "analyze" || command == "synthesize")) spec.ase = *model->ase;
  else if (model && model->ase && command == "sweep") spec.model = ase::assemble_for_outputs(*model->ase, sweep.output_kinds);
  else if (model) spec.model = model->sys;
  else spec.model_id = target;
  const std::string job = client.submit(spec, timeout);
  const auto outcome = client.wait(job, std::chrono::hours(24), json ? nullptr : progress_bar);
  if (!outcome) {
    std::cerr << "ase-client: job " << job << " did not finish\n";
    return 1;
  }
  const int rc = report(*outcome, json, command, out_path);
  if (local) local->stop();
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const Usage& e) {
    std::cerr << "ase-client: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "ase-client: error: " << e.what() << "\n";
    return 1;
  }
}
