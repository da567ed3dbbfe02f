#include "cli/print.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <string>

#include "cli/cli_support.h"
#include "core/errors.h"
#include "io/family_file.h"
#include "jobs/jobs.h"
#include "plot/plot.h"
#include "wire/convert.h"

namespace ase::cli {

std::string fmt(double x) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}
// A number of a document, "-" where it is null or absent (a NaN written as null).
std::string fmt(const nlohmann::json& x) { return x.is_number() ? fmt(x.get<double>()) : std::string("-"); }

// Prints `text` from column 15 on, wrapped at 100 columns (label first).
void print_wrapped(const std::string& label, const std::string& text) {
  std::string line = label;
  line.resize(13, ' ');
  size_t at = 0;
  while (at < text.size()) {
    size_t take = std::min<size_t>(87, text.size() - at);
    if (at + take < text.size()) {
      const size_t space = text.rfind(' ', at + take);
      if (space != std::string::npos && space > at) take = space - at;
    }
    std::cout << line << text.substr(at, take) << "\n";
    at += take;
    while (at < text.size() && text[at] == ' ') ++at;
    line = std::string(13, ' ');
  }
}

// "<= X certified", "~ X (grid estimate)" (the low-rank path) or "not
// certified (why)" for an entry of a band job's document.
std::string certified_text(const nlohmann::json& c) {
  if (c.value("certified", false)) return "<= " + fmt(c["upper"]) + " certified";
  if (c.contains("estimate")) return "~ " + fmt(c["estimate"]) + " (grid estimate)";
  return "not certified (" + c.value("reason", std::string("?")) + ")";
}

// A band job (reduction/frequency_limited.h): the model returned is the
// frequency-limited one; ordinary balanced truncation at the same order
// beside it.
void print_frequency_limited(const nlohmann::json& r) {
  const nlohmann::json& f = r["frequency_limited"];
  std::string bands;
  for (const auto& b : f["bands"]) {
    bands += (bands.empty() ? "" : ", ") + fmt(b[0]) + ":" + (b[1].is_string() ? b[1].get<std::string>() : fmt(b[1]));
  }
  std::cout << "band         " << bands << " rad/time unit, frequency-limited BT (Gawronski-Juang), "
            << (f.value("reduced_stable", false) ? "stable" : "UNSTABLE") << " reduced model\n";
  std::cout << "in band      FL " << certified_text(f["in_band"]["frequency_limited"]) << "; ordinary BT "
            << certified_text(f["in_band"]["balanced"]) << "\n";
  std::cout << "all omega    FL " << certified_text(f["all_frequencies"]["frequency_limited"]) << "; ordinary BT "
            << certified_text(f["all_frequencies"]["balanced"]) << "\n";
  if (f.contains("quadrature")) {
    const nlohmann::json& q = f["quadrature"];
    std::cout << "quadrature   band Gramians from " << q["nodes"] << " nodes (sparse LUs), ranks " << q["rank_c"]
              << " / " << q["rank_o"] << ", est. errors " << fmt(q["estimated_error_c"]) << " / "
              << fmt(q["estimated_error_o"]) << "\n";
  }
  print_wrapped("", f["error_bound_note"].get<std::string>());
}

void print_reduce_text(const nlohmann::json& r) {
  const auto& m = r["model"];
  // The answer first: the order reached and its error.
  const nlohmann::json cert = r.value("hinf_error", nlohmann::json::object());
  if (r.contains("frequency_limited")) {
    std::cout << "reduced      " << m["n"] << " -> " << r["order"] << " states by frequency-limited BT, in-band error "
              << certified_text(r["frequency_limited"]["in_band"]["frequency_limited"]) << "\n";
    print_frequency_limited(r);
    std::cout << "ordinary BT  at the same order (for comparison; not the model returned):\n";
  } else if (cert.value("certified", false)) {
    std::cout << "reduced      " << m["n"] << " -> " << r["order"] << " states, ||G-Gr||inf <= " << fmt(cert["upper"])
              << " certified (bound 2*sum(tail HSV) = " << fmt(r["error_bound"]) << ")\n";
  } else {
    std::cout << "reduced      " << m["n"] << " -> " << r["order"] << " states, ||G-Gr||inf ~ "
              << fmt(r["hinf_error_estimate"]) << " (bound 2*sum(tail HSV) = " << fmt(r["error_bound"]) << ")\n";
  }
  std::cout << "model        " << m["name"].get<std::string>() << "  (n = " << m["n"] << ", m = "
            << m["m"] << ", p = " << m["p"] << ", output " << m["output_kind"].get<std::string>()
            << ")\n";
  std::cout << "alpha        " << fmt(r["alpha"]) << (r.contains("alpha_selection") ? "  (auto: alpha sweep)" : "")
            << "\n";
  std::cout << "method       " << r["method"].get<std::string>() << "\n";
  std::cout << "order        " << r["order"] << "  (stable kept " << r["stable_kept"] << " of "
            << r["stable_states"] << ", unstable kept exactly " << r["unstable_states"] << ")\n";
  // As many HSVs as fit in 100 columns.
  std::string hsv = "HSV         ";
  const std::string all = " ... (" + std::to_string(r["hsv"].size()) + " in all)";
  for (size_t i = 0; i < r["hsv"].size(); ++i) {
    const std::string next = " " + fmt(r["hsv"][i]);
    if (hsv.size() + next.size() + (i + 1 < r["hsv"].size() ? all.size() : 0) > 100) {
      hsv += all;
      break;
    }
    hsv += next;
  }
  std::cout << hsv << "\n";
  std::cout << "error bound  2*sum(tail HSV) = " << fmt(r["error_bound"]) << "\n";
  if (cert.value("certified", false)) {
    // Certified (reduction/hinf_norm.h): lower attained, upper proven.
    std::cout << "||G-Gr||inf  in [" << fmt(cert["lower"]) << ", " << fmt(cert["upper"])
              << "]  certified, peak at omega = " << cert["omega_peak"].dump() << " rad/time unit\n";
  } else {
    std::cout << "||G-Gr||inf  " << fmt(r["hinf_error_estimate"]) << "  (grid estimate, a lower bound";
    if (r.contains("hinf_error_omega")) {
      const nlohmann::json& w = r["hinf_error_omega"];
      std::cout << "; peak at omega = " << (w.is_number() ? fmt(w.get<double>()) : w.dump()) << " rad/time unit";
    }
    std::cout << ")\n";
    if (cert.contains("reason")) print_wrapped("", "not certified: " + cert["reason"].get<std::string>());
  }
  const auto& d = r["diagnostics"];
  if (r.value("path", std::string()) == "lowrank") {
    const auto& c = d["adi"]["controllability"];
    const auto& o = d["adi"]["observability"];
    std::cout << "path         low-rank ADI (" << d["shift_strategy"].get<std::string>() << " shifts, tol "
              << fmt(d["adi_tol"]) << "), controllability / observability:\n"
              << "             iterations " << c["iterations"] << " / " << o["iterations"] << ", ranks " << c["rank"]
              << " / " << o["rank"] << ", residuals " << fmt(c["residual"]) << " / " << fmt(o["residual"])
              << ", LUs " << o["factorizations"] << "\n";
  } else {
    if (r.contains("path")) std::cout << "path         dense (E^-1 A formed)\n";
    std::cout << "diagnostics  cond(A~) = " << fmt(d["cond_A_tilde"]) << ", eps_c = " << fmt(d["eps_c"])
              << ", eps_o = " << fmt(d["eps_o"]) << "\n"
              << "             relative Lyapunov residuals " << fmt(d["rel_residual_c"]) << " / "
              << fmt(d["rel_residual_o"]) << "\n";
  }
  print_wrapped("", d["time_scaling"].get<std::string>());
  if (r.contains("notes")) print_wrapped("notes", r["notes"].get<std::string>());
  if (r.contains("path_note")) print_wrapped("path", r["path_note"].get<std::string>());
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

// The smallest |value| of a list of margins ({value, frequency}), "-" for none.
std::string governing_margin(const nlohmann::json& ms) {
  double best = std::numeric_limits<double>::infinity(), v = 0;
  if (ms.is_array()) {
    for (const auto& m : ms) {
      if (m.contains("value") && m["value"].is_number() && std::abs(m["value"].get<double>()) < best) {
        v = m["value"].get<double>();
        best = std::abs(v);
      }
    }
  }
  return std::isfinite(best) ? fmt(v) : std::string("-");
}

void print_study_text(const nlohmann::json& r) {
  if (r.value("do", "reduce") == "synthesize") {
    std::cout << "study        control laws of order " << r["order"] << " at " << r["grid"].size()
              << " dynamic pressures from " << fmt(r["grid"].front()) << " to " << fmt(r["grid"].back()) << " Pa\n"
              << "  q (Pa)       method        R_u        J/J_LQG      stable  gain margin (dB)  phase margin (deg)  server\n";
    for (const auto& p : r["points"]) {
      for (const auto& d : p["designs"]) {
        std::printf("  %-12s %-13s %-10s %-12s %-7s %-17s %-19s %s\n", fmt(p["value"]).c_str(),
                    d.value("method", std::string("?")).c_str(), fmt(d.value("R_u", nlohmann::json())).c_str(),
                    fmt(d.value("J_over_J_lqg", nlohmann::json())).c_str(),
                    d.value("closed_loop_stable", false) ? "yes" : "no",
                    governing_margin(d.value("gain_margins_db", nlohmann::json())).c_str(),
                    governing_margin(d.value("phase_margins_deg", nlohmann::json())).c_str(),
                    p.value("server", std::string("-")).c_str());
      }
    }
    for (const auto& sc : r["schedules"]) {
      std::cout << "schedule     " << sc["method"].get<std::string>() << " at R_u = " << fmt(sc["R_u"]) << ": stable at "
                << sc["stable_at"] << " of " << r["grid"].size() << " points; coordinates "
                << sc["coordinates"].get<std::string>() << "\n";
    }
    return;
  }
  if (r.value("do", "reduce") == "analyze") {
    const bool family = r.contains("family_study");
    std::cout << "study        flutter boundary over " << r["mach"].size() << " Mach numbers, "
              << r["variable"].get<std::string>() << " from " << fmt(r["grid"].front()) << " to "
              << fmt(r["grid"].back()) << " (" << r["grid"].size() << " points each)";
    if (family) std::cout << "; the family of order " << r["order"] << " beside it";
    std::cout << "\n  Mach   flutter speed   dynamic pressure   frequency   server" << (family ? "   family (relative error)" : "")
              << "\n";
    for (const auto& b : r["boundary"]) {
      const nlohmann::json& f = b["flutter"];
      if (f.is_object() && f.contains("speed")) {
        std::printf("  %-6s %-15s %-18s %-11s %-8s", fmt(b["mach"]).c_str(), fmt(f["speed"]).c_str(),
                    fmt(f["dynamic_pressure"]).c_str(), fmt(f["frequency"]).c_str(),
                    b.value("server", std::string("-")).c_str());
        if (b.contains("family")) {
          std::printf(" %s (%s)", fmt(b["family"]["value"]).c_str(), fmt(b["family"].value("relative_error", nlohmann::json())).c_str());
        }
        std::printf("\n");
      } else {
        std::printf("  %-6s no flutter in the sweep\n", fmt(b["mach"]).c_str());
      }
    }
    return;
  }
  const auto& pts = r["points"];
  const bool aligned = r["basis"].value("kind", "global") == "aligned";
  const bool over_mach = r.contains("mach");
  std::cout << "study        " << pts.size() << " points of " << r["variable"].get<std::string>() << " from "
            << fmt(r["grid"].front()) << " to " << fmt(r["grid"].back());
  if (over_mach) std::cout << " at " << r["mach"].size() << " Mach numbers";
  std::cout << ", order " << r["order"]
            << (aligned ? ", each point's own truncation in consistent coordinates (aligned)"
                        : ", one basis (balanced for the summed Gramians; cond(V) = " + fmt(r["basis"]["cond_V"]) + ")")
            << "\n";
  std::cout << (over_mach ? "  Mach   " : "  ") << "value        family err   local BT err  local bound\n";
  for (const auto& p : pts) {
    if (over_mach) std::printf("  %-6s", fmt(p["mach"]).c_str());
    std::printf("  %-12s %-12s %-13s %s\n", fmt(p["value"]).c_str(), fmt(p["error"]).c_str(),
                fmt(p["local_error"]).c_str(), fmt(p["local_bound"]).c_str());
  }
  std::cout << "midpoints    relative ||G - G_interp||inf (full model assembled there)\n"
            << (over_mach ? "  Mach   " : "  ") << "value        linear       cubic        "
            << (aligned ? "global pair's cubic" : "aligned cubic") << "\n";
  for (const auto& m : r["midpoints"]) {
    if (over_mach) std::printf("  %-6s", fmt(m["mach"]).c_str());
    std::printf("  %-12s %-12s %-12s %s\n", fmt(m["value"]).c_str(), fmt(m["linear_error"]).c_str(),
                fmt(m["cubic_error"]).c_str(), fmt(m.value(aligned ? "global_cubic_error" : "aligned_cubic_error", nlohmann::json())).c_str());
  }
  std::vector<nlohmann::json> flutter;
  if (r.contains("flutter")) flutter.push_back(r["flutter"]);
  if (r.contains("flutter_by_mach")) for (const auto& f : r["flutter_by_mach"]) flutter.push_back(f);
  for (const auto& f : flutter) {
    if (!f.contains("full")) continue;
    std::cout << "flutter      ";
    if (f.contains("mach")) std::cout << "Mach " << fmt(f["mach"]) << ": ";
    std::cout << "full model " << fmt(f["full"]["value"]);
    if (f.contains("family")) {
      std::cout << ", family (cubic) " << fmt(f["family"]["value"]) << " (relative error " << fmt(f["relative_error"]) << ")";
    }
    std::cout << "\n";
  }
}

void write_study_family(const std::string& path, const nlohmann::json& r) { write_family_file(path, r); }

void print_sweep_text(const nlohmann::json& r) {
  std::cout << "recommended alpha: " << fmt(r["recommended_alpha"]) << "\n";
  if (r.contains("path_note")) print_wrapped("path", r["path_note"].get<std::string>());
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
        if (k++ < 2) std::printf(" %.4e", h.get<double>());
      std::printf("\n");
    }
    print_wrapped("criterion", r["criterion"].get<std::string>());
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
  print_wrapped("criterion", r["criterion"].get<std::string>());
}

void progress_bar(double f, const std::string& stage) {
  static bool tty = isatty(2);
  if (!tty) return;
  const int width = 30, filled = static_cast<int>(f * width + 0.5);
  std::fprintf(stderr, "\r  [%s%s] %3d%%  %-28.28s", std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), static_cast<int>(100 * f + 0.5), stage.c_str());
  std::fflush(stderr);
}


void print_analyze_text(const nlohmann::json& r) {
  const auto& m = r["model"];
  const auto& sw = r["sweep"];
  const bool by_v = sw["variable"] == "V";
  // The answer first: the flutter point.
  if (r["flutter"].is_null()) {
    std::cout << "flutter      none in the range" << (r["unstable_at_start"].get<bool>() ? " (unstable at the start)" : "")
              << "\n";
  } else {
    const auto& f = r["flutter"];
    std::cout << "flutter      " << (f["divergence"].get<bool>() ? "divergence" : "flutter") << " at V = "
              << fmt(f["speed"]) << " m/s, q = " << fmt(f["dynamic_pressure"]) << " Pa, omega = "
              << fmt(f["frequency"]) << " rad/s\n";
  }
  std::cout << "model        " << m["name"].get<std::string>() << "  (" << m["form"].get<std::string>()
            << " form, " << m["modes"] << " modes, " << m["states"] << " states)\n";
  std::cout << "sweep        " << (by_v ? "V" : "q") << " from " << fmt(sw["from"]) << " to " << fmt(sw["to"])
            << (by_v ? " m/s" : " Pa") << ", " << sw["points"] << " points"
            << (by_v ? ", rho = " + fmt(r["density"]) + " kg/m^3" : ", V = " + fmt(r["velocity"]) + " m/s") << "\n";
  // Root-locus table: frequency / damping of the first tracked branches.
  const auto& pts = r["points"];
  if (pts.empty()) return;
  const size_t nb = std::min<size_t>(4, pts[0]["modes"].size());
  std::printf("%10s %9s", by_v ? "V (m/s)" : "q (Pa)", "max Re");
  for (size_t b = 0; b < nb; ++b) std::printf("  %9s %6s", ("w" + std::to_string(b + 1) + " rad/s").c_str(), "zeta");
  std::printf("\n");
  for (const auto& p : pts) {
    std::printf("%10.6g %9.4g", p["value"].get<double>(), p["max_real"].get<double>());
    for (size_t b = 0; b < nb; ++b)
      std::printf("  %9.5g %6.3f", p["modes"][b]["frequency"].get<double>(), p["modes"][b]["damping"].get<double>());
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
  // The answer first: the reduced-order design closest to LQG (J / J_LQG at
  // the same R_u) among the stabilizing ones.
  {
    std::map<double, double> j_lqg;
    for (const auto& d : r["designs"])
      if (d["method"] == "lqg" && d.contains("J") && d["J"].is_number()) j_lqg[d["R_u"].get<double>()] = d["J"];
    const nlohmann::json* best = nullptr;
    double best_ratio = 0;
    for (const auto& d : r["designs"]) {
      if (d["method"] == "lqg" || !d.value("closed_loop_stable", false) || !d.contains("J") || !d["J"].is_number())
        continue;
      const auto l = j_lqg.find(d["R_u"].get<double>());
      if (l == j_lqg.end()) continue;
      const double ratio = d["J"].get<double>() / l->second;
      if (best == nullptr || ratio < best_ratio) {
        best = &d;
        best_ratio = ratio;
      }
    }
    if (best) {
      std::cout << "best         " << (*best)["method"].get<std::string>() << " order " << (*best)["order"]
                << ": J / J_LQG = " << num(best_ratio) << " at R_u = " << num((*best)["R_u"]) << "\n";
    } else {
      std::cout << "best         no stabilizing reduced-order design\n";
    }
  }
  std::cout << "plant        " << r["plant_order"] << " states, V = " << fmt(r["velocity"]) << " m/s\n";
  std::cout << "flutter q    " << num(r["open_loop_flutter_q"]) << " Pa (open loop), design q " << num(r["design_q"])
            << " Pa\n";
  std::printf("rms of delta (deg), rate (deg/s), sensor (m/s^2); margins: governing negative / positive\n");
  std::printf("%-12s %3s %7s %9s %6s %6s %6s %3s %11s %9s %9s %4s\n", "method", "ord", "R_u", "J", "delta", "rate",
              "sensor", "st", "GM dB", "PM deg", "CL flut q", "iter");
  for (const auto& d : r["designs"]) {
    const bool stable = d.value("closed_loop_stable", false);
    const nlohmann::json& rms = d.contains("rms") ? d["rms"] : nlohmann::json(nullptr);
    const auto pair = [&](const char* key, const char* f) {
      const plot::GoverningMargins g = plot::governing_margins(d.value(key, nlohmann::json::array()));
      const auto text = [&](double v) { return std::isfinite(v) ? num(v, f) : std::string("-"); };
      return text(g.negative) + "/" + text(g.positive);
    };
    std::printf("%-12s %3d %7.2g %9s %6s %6s %6s %3s %11s %9s %9s %4d\n", d["method"].get<std::string>().c_str(),
                d["order"].get<int>(), d["R_u"].get<double>(),
                num(d.contains("J") ? d["J"] : nlohmann::json(nullptr)).c_str(),
                rms.is_null() ? "-" : num(rms["delta"], "%.3g").c_str(),
                rms.is_null() ? "-" : num(rms["delta_rate"], "%.4g").c_str(),
                rms.is_null() ? "-" : num(rms["sensor"], "%.4g").c_str(), stable ? "yes" : "NO",
                pair("gain_margins_db", "%.1f").c_str(), pair("phase_margins_deg", "%.0f").c_str(),
                num(d.contains("closed_loop_flutter_q") ? d["closed_loop_flutter_q"] : nlohmann::json(nullptr)).c_str(),
                d.value("iterations", 0));
    if (d.contains("start")) print_wrapped("  start", d["start"].get<std::string>());
    if (d.contains("starts")) {
      // Both runs of the reoptimization (the lower J is the design).
      const nlohmann::json& b = d["starts"]["balanced"];
      const nlohmann::json& p = d["starts"]["paper"];
      std::string text = "[N]'s start J " + num(p["J"]) + " in " + std::to_string(p.value("iterations", 0)) +
                         " iterations; balanced start ";
      text += b.value("used", false) ? "J " + num(b["J"]) + " in " + std::to_string(b.value("iterations", 0)) +
                                           " iterations"
                                     : "not used (" + b.value("why_not", std::string("?")) + ")";
      print_wrapped("  starts", text);
    }
    if (d.contains("weights")) print_wrapped("  weights", d["weights"].get<std::string>());
    if (d.contains("error")) print_wrapped("  error", d["error"].get<std::string>());
  }
}

// Where the job's time went: the total and the three largest stages.
void print_timings(const nlohmann::json& r) {
  if (!r.contains("timings") || !r["timings"].is_object()) return;
  const nlohmann::json& t = r["timings"];
  const auto ms = [](double s) {
    char b[32];
    std::snprintf(b, sizeof b, s < 1 ? "%.3g ms" : "%.3g s", s < 1 ? 1e3 * s : s);
    return std::string(b);
  };
  std::vector<std::pair<double, std::string>> stages;
  for (const auto& e : t.value("stages", nlohmann::json::array())) {
    stages.emplace_back(e.value("seconds", 0.0), e.value("stage", std::string("?")));
  }
  std::sort(stages.begin(), stages.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::string line = "time         " + ms(t.value("total_s", t.value("job_s", 0.0))) + " total";
  if (t.contains("queue_wait_s")) line += " (" + ms(t["queue_wait_s"].get<double>()) + " queued)";
  for (size_t i = 0; i < stages.size() && i < 3; ++i) {
    const std::string more = (i ? ", " : "; ") + stages[i].second + " " + ms(stages[i].first);
    if (line.size() + more.size() > 100) break;  // the output fits in 100 columns
    line += more;
  }
  std::cout << line << "\n";
}

int report(const JobOutcome& o, bool json, const std::string& command, const std::string& out_path,
           const std::string& plot_path) {
  if (isatty(2)) std::fprintf(stderr, "\r%80s\r", "");
  if (o.server_lost) {
    std::cerr << "ase-client: " << o.message << "\n";
    return 1;
  }
  if (!o.succeeded()) {
    std::cerr << "ase-client: job " << o.job_id << " " << ase::wire::to_string(o.state) << " on "
              << o.server_id << ": " << with_flags(o.message) << "\n";
    return 1;
  }
  const nlohmann::json result = nlohmann::json::parse(o.document);
  const std::string kind = result.value("job", command);
  // Options the job's path did not use: said, on stderr (the document has them too).
  if (result.contains("unused_options")) {
    for (const auto& note : result["unused_options"]) std::cerr << "ase-client: note: " << note.get<std::string>() << "\n";
  }
  if (kind == "reduce" && !out_path.empty()) ase::write_reduce_result(out_path, result);
  if (kind == "study" && !out_path.empty() && result.contains("family")) write_study_family(out_path, result);
  if (json) {
    std::cout << result.dump(2) << "\n";
  } else if (kind == "sweep") {
    print_sweep_text(result);
  } else if (kind == "analyze") {
    print_analyze_text(result);
  } else if (kind == "synthesize") {
    print_synthesize_text(result);
  } else if (kind == "study") {
    print_study_text(result);
    if (!out_path.empty()) std::cout << "wrote " << out_path << "\n";
  } else {
    print_reduce_text(result);
    if (!out_path.empty()) std::cout << "wrote " << out_path << "\n";
  }
  if (!json) print_timings(result);
  if (!plot_path.empty()) {
    try {
      const std::vector<std::string> panels = plot::plot_result(result, plot_path);
      std::string names;
      for (const auto& p : panels) names += (names.empty() ? "" : ", ") + p;
      (json ? std::cerr : std::cout) << "wrote " << plot_path << " (" << names << ")\n";
    } catch (const std::exception& e) {
      std::cerr << "ase-client: job " << o.job_id << " succeeded, but its figure was not drawn: " << e.what() << "\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace ase::cli
