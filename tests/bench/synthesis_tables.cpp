// Prints the tables of docs/numerics.md of reduced-order flutter-suppression controllers
// in the manner of [N]'s Tables I and II (V. Mukhopadhyay, J. R. Newsom,
// I. Abel, NASA TP-1876, 1981): for the nasa-form Goland plants, per R_u and
// method (full-order LQG, the 4th-order reoptimized controller, and the
// residualized and truncated LQG controllers), J (eq 15) and its ratio to
// the LQG J, the rms of the control, the flap deflection and rate and the
// sensor by covariance (eq 11 with the physical noise), the gain and phase
// margins of the loop broken at the actuator command, the closed-loop flutter
// dynamic pressure, the optimizer iterations and the start used; then BFGS
// against Polak-Ribiere conjugate gradients on the same problems.
//
// Every number comes from run_synthesize_job, the function the server runs,
// with the job's defaults, so each table equals
//   ase-client generate goland --modes M --lags L --form nasa -o plant.json
//   ase-client --embedded --json synthesize plant.json --order 4 --design-q-factor F
//
//   build/tests/synthesis_tables
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "jobs/synthesis_job.h"
#include "aeroelastic/wing_generator.h"

using namespace ase;

namespace {

struct Case {
  int modes, lags;
  double factor;
};

// The model of `ase-client generate goland --modes M --lags L --form nasa`.
AseModel goland_nasa(int modes, int lags) {
  WingParameters p = wing_preset("goland");
  p.form = AseForm::kNasa;
  p.modes = modes;
  p.lags = lags;
  p.velocity = 160.0;  // the client's default for --form nasa
  return generate_wing(p).model;
}

// 1.234e5 style.
std::string sci(double v, int digits = 4) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  std::string s(buf);
  const size_t e = s.find('e');
  const int exponent = std::stoi(s.substr(e + 1));
  return s.substr(0, e) + "e" + std::to_string(exponent);
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// The crossings nearest 0 (dB or deg) on the negative and positive side.
std::string nearest_pair(const nlohmann::json& margins, const char* f) {
  double neg = -INFINITY, pos = INFINITY;
  for (const auto& m : margins) {
    const double v = m["value"];
    if (v < 0) neg = std::max(neg, v);
    else pos = std::min(pos, v);
  }
  auto one = [&](double v) { return std::isfinite(v) ? fmt(f, v) : std::string("none"); };
  return one(neg) + " / " + one(pos);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Run {
  nlohmann::json result;
  double seconds = 0.0;
};

Run run(const AseModel& m, const SynthesizeJob& job) {
  const auto t0 = std::chrono::steady_clock::now();
  Run r;
  r.result = run_synthesize_job(m, job, nullptr);
  r.seconds = seconds_since(t0);
  return r;
}

const nlohmann::json* find_design(const nlohmann::json& r, const std::string& method, double ru) {
  for (const auto& d : r["designs"]) {
    if (d["method"] == method && d["R_u"].get<double>() == ru) return &d;
  }
  return nullptr;
}

void print_table(const Case& c, const AseModel& m, const SynthesizeJob& job, const Run& run) {
  const nlohmann::json& r = run.result;
  const double qf = r["open_loop_flutter_q"], qd = r["design_q"];
  std::printf("\n%d states (%d modes, %d lags), design at %.2f q_f = %.4g Pa (open-loop flutter q_f = %.4g Pa, "
              "%.1f rad/s, at V = %.0f m/s); key states:",
              r["plant_order"].get<int>(), c.modes, c.lags, c.factor, qd, qf,
              r["open_loop_flutter_frequency"].get<double>(), m.flight.velocity);
  for (size_t i = 0; i < r["key_states"].size(); i += 2) {
    const auto& ev = r["key_states"][i]["eigenvalue"];
    std::printf("%s %.1f %+.1fi", i ? "," : "", ev[0].get<double>(), ev[1].get<double>());
  }
  std::printf(" (and conjugates); job %.1f s.\n", run.seconds);
  std::printf("`ase-client generate goland --modes %d --lags %d --form nasa -o plant.json && "
              "ase-client --embedded synthesize plant.json --order %d --design-q-factor %g`\n\n",
              c.modes, c.lags, job.order, c.factor);
  std::printf("| R_u (rad^2 s) | method | order | J | J / J_LQG - 1 | rms u (deg) | rms delta (deg) | "
              "rms rate (deg/s) | rms sensor (m/s^2) | gain margins (dB) | phase margins (deg) | "
              "closed-loop flutter q (kPa) | iterations | start |\n");
  std::printf("|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|---:|---|\n");
  for (double ru : job.Ru) {
    const nlohmann::json* lqg = find_design(r, "lqg", ru);
    const double J_lqg = lqg ? (*lqg)["J"].get<double>() : NAN;
    for (const char* method : {"lqg", "reoptimized", "residualized", "truncated", "balanced"}) {
      const nlohmann::json* dp = find_design(r, method, ru);
      if (!dp) continue;
      const nlohmann::json& d = *dp;
      std::printf("| %g | %s | %d |", ru, method, d["order"].get<int>());
      if (d.contains("error")) {
        std::printf(" failed: %s | | | | | | | | | | |\n", d["error"].get<std::string>().c_str());
        continue;
      }
      if (!d["closed_loop_stable"].get<bool>()) {
        std::printf(" unstable (max Re lambda = %+.3g) | | | | | | | | | | |\n",
                    d["closed_loop_spectral_abscissa"].get<double>());
        continue;
      }
      const double J = d["J"];
      const auto& rms = d["rms"];
      std::string flutter;
      if (d["closed_loop_flutter_q"].is_null()) {
        flutter = "> " + fmt("%.1f", 3.0 * qd / 1000.0) + " (stable to 3 q_d)";
      } else {
        const double q = d["closed_loop_flutter_q"];
        flutter = fmt("%.1f", q / 1000.0) + " (" + fmt("%.2f", q / qf) + " q_f)";
      }
      std::string iterations = "-", start = "-";
      if (std::string(method) == "reoptimized") {
        const int newton = d["newton_steps"];
        iterations = std::to_string(d["iterations"].get<int>() - newton) + " + " + std::to_string(newton);
        const int steps = d["continuation_steps"];
        start = steps == 0 ? "eqs 21-23" : "continuation, " + std::to_string(steps) + " steps";
        if (!d["converged"].get<bool>()) start += "; not converged: " + d["stop_reason"].get<std::string>();
      }
      std::printf(" %s | %s | %.3f | %.3f | %.1f | %.1f | %s | %s | %s | %s | %s |\n", sci(J).c_str(),
                  std::string(method) == "lqg" ? "-" : fmt("%+.2f%%", 100.0 * (J / J_lqg - 1.0)).c_str(),
                  rms["u"].get<double>(), rms["delta"].get<double>(), rms["delta_rate"].get<double>(),
                  rms["sensor"].get<double>(), nearest_pair(d["gain_margins_db"], "%+.2f").c_str(),
                  nearest_pair(d["phase_margins_deg"], "%+.1f").c_str(), flutter.c_str(), iterations.c_str(),
                  start.c_str());
    }
  }
}

}  // namespace

int main() {
  const std::vector<Case> cases{{5, 2, 1.3}, {5, 2, 1.44}, {10, 4, 1.3}};
  const SynthesizeJob defaults;
  std::printf("Reduced-order controllers ([N] Tables I-II) by run_synthesize_job with the job defaults: order %d, "
              "Q1 = %g, Q2 = %.4g per rad^2, R_w = %g, R_v = %g, R_u in {",
              defaults.order, defaults.Q1, defaults.Q2, defaults.Rw, defaults.Rv);
  for (size_t i = 0; i < defaults.Ru.size(); ++i) std::printf("%s%g", i ? ", " : "", defaults.Ru[i]);
  std::printf("} rad^2 s, BFGS. Margins: the crossings nearest 0 dB / 0 deg on each side of the loop broken at the "
              "actuator command. Iterations: BFGS iterations in all (continuation included) + Newton steps at the "
              "design point.\n");
  struct Comparison {
    int plant_order;
    double ru, J_lqg;
    double J[2];
    int iterations[2], newton[2], evaluations[2];
    bool converged[2];
  };
  std::vector<Comparison> comparisons;
  // The reoptimization from the balanced controller (the default) against
  // the start of [N] (eqs 21-23, else the continuation in q and Q2).
  struct Starts {
    int plant_order;
    double factor, ru, J_lqg;
    bool balanced_used;
    double J[2];
    int iterations[2], newton[2], evaluations[2], continuation[2];
  };
  std::vector<Starts> starts;
  for (const Case& c : cases) {
    const AseModel m = goland_nasa(c.modes, c.lags);
    SynthesizeJob job;
    job.design_q_factor = c.factor;
    const Run bfgs = run(m, job);
    print_table(c, m, job, bfgs);
    for (double ru : job.Ru) {
      const nlohmann::json& d = *find_design(bfgs.result, "reoptimized", ru);
      Starts k{bfgs.result["plant_order"].get<int>(), c.factor, ru,
               (*find_design(bfgs.result, "lqg", ru))["J"].get<double>(), false, {}, {}, {}, {}, {}};
      k.balanced_used = d["starts"]["balanced"]["used"].get<bool>();
      int i = 0;
      for (const char* which : {"balanced", "paper"}) {
        const nlohmann::json& r = d["starts"][which];
        if (r.value("used", true)) {
          k.J[i] = r["J"];
          k.newton[i] = r["newton_steps"];
          k.iterations[i] = r["iterations"].get<int>() - k.newton[i];
          k.evaluations[i] = r["evaluations"];
          k.continuation[i] = r.value("continuation_steps", 0);
        }
        ++i;
      }
      starts.push_back(k);
    }
    if (c.factor != 1.3) continue;
    // The same reoptimization by conjugate gradients ([N]'s method).
    SynthesizeJob cg = job;
    cg.methods = {"lqg", "reoptimized"};
    cg.optimizer.method = OptimizerMethod::kConjugateGradient;
    const Run rc = run(m, cg);
    for (double ru : job.Ru) {
      Comparison k{bfgs.result["plant_order"].get<int>(), ru, (*find_design(bfgs.result, "lqg", ru))["J"].get<double>(),
                   {}, {}, {}, {}, {}};
      int i = 0;
      for (const Run* rr : {&bfgs, &rc}) {
        const nlohmann::json& d = *find_design(rr->result, "reoptimized", ru);
        k.J[i] = d["J"];
        k.newton[i] = d["newton_steps"];
        k.iterations[i] = d["iterations"].get<int>() - k.newton[i];
        k.evaluations[i] = d["evaluations"];
        k.converged[i] = d["converged"];
        ++i;
      }
      comparisons.push_back(k);
    }
  }
  std::printf("\nBFGS against Polak-Ribiere conjugate gradients (the reoptimized 4th-order controller at 1.3 q_f; "
              "iterations in all, continuation included, + Newton steps; J + gradient evaluations in all, Newton's "
              "difference Hessians included; BFGS / CG stop by [N]'s rule, |J_k - J_k-1| < %g J_0 three times, "
              "then Newton to a local minimum, at most %d steps):\n\n",
              defaults.optimizer.tolerance, defaults.optimizer.newton_max_steps);
  std::printf("| plant | R_u (rad^2 s) | BFGS J / J_LQG - 1 | BFGS iterations + Newton / evaluations | "
              "CG J / J_LQG - 1 | CG iterations + Newton / evaluations |\n|---|---|---:|---:|---:|---:|\n");
  for (const Comparison& k : comparisons) {
    std::printf("| %d states | %g |", k.plant_order, k.ru);
    for (int i = 0; i < 2; ++i) {
      std::printf(" %+.2f%%%s | %d + %d / %d |", 100.0 * (k.J[i] / k.J_lqg - 1.0),
                  k.converged[i] ? "" : " (not converged)", k.iterations[i], k.newton[i], k.evaluations[i]);
    }
    std::printf("\n");
  }
  std::printf("\nThe reoptimization's two starts (both run by the job, the lower J kept): the closed-loop "
              "balanced controller in eq 24's structure, where it stabilizes, and [N]'s (eqs 21-23, else the "
              "continuation in q and Q2); BFGS iterations (continuation included) + Newton steps, J + gradient "
              "evaluations:\n\n");
  std::printf("| plant | q / q_f | R_u (rad^2 s) | from balanced: J / J_LQG - 1 | iterations + Newton / evaluations | "
              "from [N]'s start: J / J_LQG - 1 | iterations + Newton / evaluations (continuation steps) |\n"
              "|---|---:|---|---:|---:|---:|---:|\n");
  for (const Starts& k : starts) {
    if (k.balanced_used) {
      std::printf("| %d states | %.2f | %g | %+.3f%% | %d + %d / %d |", k.plant_order, k.factor, k.ru,
                  100.0 * (k.J[0] / k.J_lqg - 1.0), k.iterations[0], k.newton[0], k.evaluations[0]);
    } else {
      std::printf("| %d states | %.2f | %g | not used (the balanced controller does not stabilize) | |", k.plant_order,
                  k.factor, k.ru);
    }
    std::printf(" %+.3f%% | %d + %d / %d (%d) |\n", 100.0 * (k.J[1] / k.J_lqg - 1.0), k.iterations[1], k.newton[1],
                k.evaluations[1], k.continuation[1]);
  }
  return 0;
}
