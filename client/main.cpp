// ase-client: the command line of DESIGN.md over the job layer.
//
//   ase-client [--domain N] [--server ID] [--embedded] [--json] [--timeout S] COMMAND ...
//     sweep  MODEL [--alpha-min A --alpha-max B --points K | --alpha LIST]
//                  [--output displacement|velocity|acceleration[,...]]
//                  [--lyapunov hammarling|bartels-stewart] [--no-sensitivity]
//     reduce MODEL (--order R | --hsv-tol T | --error-bound E) [--alpha A|auto]
//                  [--method eig|sqrt|bfsqrt|spa] [--stability-boundary X]
//                  [--lyapunov hammarling|bartels-stewart] [-o OUT]
//
// --embedded runs the job in this process. Exit status: 0 when the job
// succeeded, 1 when it failed (reason on stderr), 2 for a usage error.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "errors.h"
#include "io/model_file.h"
#include "jobs.h"
#include "thread_pool.h"

namespace {

struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

const char* kUsage =
    "usage: ase-client [--domain N] [--server ID] [--embedded] [--json] [--timeout S] COMMAND ...\n"
    "  sweep  MODEL [--alpha-min A --alpha-max B --points K | --alpha LIST]\n"
    "               [--output displacement|velocity|acceleration[,...]]\n"
    "               [--lyapunov hammarling|bartels-stewart] [--no-sensitivity]\n"
    "  reduce MODEL (--order R | --hsv-tol T | --error-bound E) [--alpha A|auto]\n"
    "               [--method eig|sqrt|bfsqrt|spa] [--stability-boundary X]\n"
    "               [--lyapunov hammarling|bartels-stewart] [-o OUT]\n";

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
  std::cout << "diagnostics  cond(A~) = " << fmt(d["cond_A_tilde"]) << ", eps_c = " << fmt(d["eps_c"])
            << ", eps_o = " << fmt(d["eps_o"]) << ", rel. residuals " << fmt(d["rel_residual_c"])
            << " / " << fmt(d["rel_residual_o"]) << "\n";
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

int run(int argc, char** argv) {
  Args args(std::vector<std::string>(argv + 1, argv + argc));
  bool embedded = false, json = false;
  while (!args.empty() && args.peek().rfind("--", 0) == 0) {
    const std::string f = args.next();
    if (f == "--embedded") embedded = true;
    else if (f == "--json") json = true;
    else if (f == "--domain" || f == "--server" || f == "--timeout") args.value(f);
    else if (f == "--help" || f == "-h") {
      std::cout << kUsage;
      return 0;
    } else throw Usage("unknown option " + f);
  }
  if (args.empty()) throw Usage("no command given");
  const std::string command = args.next();
  if (command != "sweep" && command != "reduce") throw Usage("unknown command '" + command + "'");
  if (args.empty()) throw Usage(command + ": no MODEL given");
  const std::string model_path = args.next();

  ase::ReduceJob reduce;
  ase::AlphaSweepOptions sweep;
  std::string out_path;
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
    else if (f == "--lyapunov") {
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
    } else if (command == "reduce" && (f == "-o" || f == "--out")) {
      out_path = args.value(f);
    } else throw Usage(command + ": unknown option " + f);
  }
  if (command == "reduce" && !have_rule) throw Usage("reduce: give --order, --hsv-tol or --error-bound");

  if (!embedded) {
    std::cerr << "ase-client: this build has no DDS transport yet; run the job in process with "
                 "--embedded\n";
    return 2;
  }
  const ase::ModelFile model = ase::read_model_file(model_path);
  ase::ThreadPool pool(0);
  nlohmann::json result;
  if (command == "sweep") {
    result = ase::run_sweep_job(model.sys, sweep, &pool, nullptr);
    if (json) std::cout << result.dump(2) << "\n";
    else print_sweep_text(result);
  } else {
    result = ase::run_reduce_job(model.sys, reduce, &pool, nullptr);
    if (!out_path.empty()) ase::write_reduce_result(out_path, result);
    if (json) std::cout << result.dump(2) << "\n";
    else print_reduce_text(result);
    if (!out_path.empty() && !json) std::cout << "wrote " << out_path << "\n";
  }
  return 0;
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
