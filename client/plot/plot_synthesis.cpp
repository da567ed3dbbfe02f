// The figure of a synthesize document (control-law design): Nyquist, cost,
// gain and phase margins, control, surface, rate and sensor panels; and the
// governing margins of a list (governing_margins, plot.h). Calls figure.h only.
#include "plot/figure.h"
#include "plot/plot.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace ase::plot::detail {

namespace {

// The finite governing margins (positive first), for markers.
std::vector<double> governing(const nlohmann::json& margins) {
  const GoverningMargins g = governing_margins(margins);
  std::vector<double> out;
  for (double v : {g.positive, g.negative}) {
    if (std::isfinite(v)) out.push_back(v);
  }
  return out;
}

}  // namespace

void synthesize_figure(const nlohmann::json& r, Figure& f) {
  const nlohmann::json& designs = field(r, "designs", "synthesize");
  std::vector<double> rus;
  for (const auto& d : designs) rus.push_back(num(d.value("R_u", nlohmann::json())));
  std::sort(rus.begin(), rus.end());
  rus.erase(std::unique(rus.begin(), rus.end()), rus.end());
  const bool several_ru = rus.size() > 1;
  const auto label = [&](const nlohmann::json& d) {
    std::string l = d.value("method", std::string("?")) + " (" + std::to_string(d.value("order", 0)) + ")";
    if (several_ru) l += " R_u = " + g4(num(d.value("R_u", nlohmann::json())));
    return l;
  };
  f.title = header_title(r, "flutter-suppression control laws ([N]), plant of " +
                                std::to_string(r.value("plant_order", 0)) + " states, designed at q = " +
                                g4(num(r.value("design_q", nlohmann::json()))) + " Pa");

  Panel ny{"nyquist", "Nyquist, loop broken at the actuator input", "Re L(jω)", "Im L(jω)"};
  ny.square = true;
  ny.settings.push_back("set xrange [-3:2]");
  ny.settings.push_back("set yrange [-2.5:2.5]");
  ny.settings.push_back("set key bottom right font \",8\" samplen 2");
  std::vector<double> mx, my;
  int line = 0;
  for (const auto& d : designs) {
    ++line;
    if (!d.value("closed_loop_stable", false) || !d.contains("nyquist") || !d["nyquist"].is_array()) continue;
    std::vector<double> re, im;
    for (const auto& row : d["nyquist"]) {
      if (row.is_array() && row.size() >= 3) {
        re.push_back(num(row[1]));
        im.push_back(num(row[2]));
      }
    }
    ny.curves.push_back({f.data({re, im}), "1:2", "lines lw 1.3 lc " + std::to_string(line), label(d)});
    for (double gm : governing(d.value("gain_margins_db", nlohmann::json::array()))) {
      mx.push_back(-std::pow(10.0, -gm / 20));
      my.push_back(0);
    }
    for (double pm : governing(d.value("phase_margins_deg", nlohmann::json::array()))) {
      const double a = (pm - 180) * kPi / 180;
      mx.push_back(std::cos(a));
      my.push_back(std::sin(a));
    }
  }
  std::vector<double> cx, cy;
  for (int i = 0; i <= 180; ++i) {
    cx.push_back(std::cos(2 * kPi * i / 180));
    cy.push_back(std::sin(2 * kPi * i / 180));
  }
  if (!ny.curves.empty()) {
    ny.curves.push_back({f.data({cx, cy}), "1:2", "lines dt 3 lc rgb \"#909090\"", "|L| = 1"});
    ny.curves.push_back({f.data({{-1.0}, {0.0}}), "1:2", "points pt 2 ps 2 lw 2 lc rgb \"black\"", "critical point -1"});
    if (!mx.empty()) ny.curves.push_back({f.data({mx, my}), "1:2", "points pt 6 ps 1.3 lw 1.5 lc rgb \"#c00000\"",
                                          "governing margin crossings"});
  }
  ny.empty_note = "no stabilizing design";

  // J / J_LQG and the margins against R_u, one curve per method.
  std::map<double, double> j_lqg;
  for (const auto& d : designs) {
    if (d.value("method", std::string()) == "lqg" && d.contains("J") && d["J"].is_number()) {
      j_lqg[num(d["R_u"])] = num(d["J"]);
    }
  }
  // R_u on a categorical axis (its values are few and include 0): design k
  // at x = index of its R_u, the tics labelled with the values.
  Panel pj{"cost", "cost against the input-noise adjustment", "R_u (rad^2 s)", "J / J_{LQG}"};
  Panel pgm{"gain-margins", "governing gain margins", "R_u (rad^2 s)", "gain margin (dB)"};
  Panel ppm{"phase-margins", "governing phase margins", "R_u (rad^2 s)", "phase margin (deg)"};
  std::string tics = "set xtics (";
  for (size_t i = 0; i < rus.size(); ++i) tics += (i ? ", \"" : "\"") + g4(rus[i]) + "\" " + std::to_string(i);
  tics += ")";
  const std::string range = "set xrange [-0.5:" + std::to_string(rus.size() - 0.5) + "]";
  const auto ru_index = [&](double x) {
    return static_cast<double>(std::lower_bound(rus.begin(), rus.end(), x) - rus.begin());
  };
  std::vector<std::string> methods;
  for (const auto& d : designs) {
    const std::string m = d.value("method", std::string("?"));
    if (std::find(methods.begin(), methods.end(), m) == methods.end()) methods.push_back(m);
  }
  int mi = 0;
  for (const std::string& m : methods) {
    ++mi;
    std::vector<double> ru, ratio, gr, gm, pr, pm;
    int order = 0;
    for (const auto& d : designs) {
      if (d.value("method", std::string("?")) != m) continue;
      order = d.value("order", 0);
      const double ru_value = num(d.value("R_u", nlohmann::json()));
      const double x = ru_index(ru_value);
      const auto lq = j_lqg.find(ru_value);
      ru.push_back(x);
      ratio.push_back(d.contains("J") && d["J"].is_number() && lq != j_lqg.end() ? num(d["J"]) / lq->second : kNaN);
      for (double g : governing(d.value("gain_margins_db", nlohmann::json::array()))) {
        gr.push_back(x);
        gm.push_back(g);
      }
      for (double p : governing(d.value("phase_margins_deg", nlohmann::json::array()))) {
        pr.push_back(x);
        pm.push_back(p);
      }
    }
    const std::string name = m + " (" + std::to_string(order) + ")";
    const std::string lc = " lc " + std::to_string(mi);
    if (any_finite(ratio)) pj.curves.push_back({f.data({ru, ratio}), "1:2", "linespoints pt 7 lw 1.5" + lc, name});
    if (any_finite(gm)) pgm.curves.push_back({f.data({gr, gm}), "1:2", "points pt 7 ps 1" + lc, name});
    if (any_finite(pm)) ppm.curves.push_back({f.data({pr, pm}), "1:2", "points pt 7 ps 1" + lc, name});
  }
  pj.empty_note = "no design with a finite cost";
  pgm.empty_note = ppm.empty_note = "no margins (no stabilizing design)";
  for (Panel* p : {&pj, &pgm, &ppm}) {
    p->settings.push_back("set key top left font \",8\" samplen 2");
    p->settings.push_back("set offsets 0, 0, graph 0.1, graph 0.1");
    p->settings.push_back(tics);
    p->settings.push_back(range);
  }
  pgm.settings.push_back("set xzeroaxis lt -1");
  ppm.settings.push_back("set xzeroaxis lt -1");

  struct History {
    const char* name;
    const char* key;
    const char* title;
    const char* ylabel;
  };
  const History histories[] = {
      {"control", "u_deg", "control u after a 1 deg, 10 ms command pulse", "u (deg)"},
      {"surface", "delta_deg", "flap deflection", "δ (deg)"},
      {"rate", "delta_rate_deg_s", "flap rate", "dδ/dt (deg/s)"},
      {"sensor", "sensor", "sensor (tip acceleration)", "sensor (m/s^2)"},
  };
  for (const History& h : histories) {
    Panel p{h.name, h.title, "time t (s)", h.ylabel};
    line = 0;
    for (const auto& d : designs) {
      ++line;
      const nlohmann::json pr = d.value("pulse_response", nlohmann::json());
      if (!pr.is_object() || !pr.contains(h.key) || !pr.contains("t")) continue;
      p.curves.push_back({f.data({nums(pr["t"]), nums(pr[h.key])}), "1:2", "lines lw 1.2 lc " + std::to_string(line),
                          label(d)});
    }
    p.settings.push_back("set key top right font \",8\" samplen 2");
    p.empty_note = std::string("no '") + h.key + "' time history (no stabilizing design, or an older server)";
    f.panels.push_back(p);
  }
  f.panels.insert(f.panels.begin(), {ny, pj, pgm, ppm});
}

}  // namespace ase::plot::detail

namespace ase::plot {

GoverningMargins governing_margins(const nlohmann::json& margins) {
  GoverningMargins g{detail::kNaN, detail::kNaN};
  if (margins.is_array()) {
    for (const auto& m : margins) {
      const double v = detail::num(m.value("value", nlohmann::json()));
      if (v >= 0 && !(v >= g.positive)) g.positive = v;
      if (v < 0 && !(v <= g.negative)) g.negative = v;
    }
  }
  return g;
}

}  // namespace ase::plot
