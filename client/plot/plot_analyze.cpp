// The figure of an analyze document (flutter): damping and frequency of the
// tracked modes against airspeed or dynamic pressure (the flutter or
// divergence point in the title), and their root locus. Calls figure.h only.
// An analyze study's figure (plot_study.cpp) draws each Mach model's V-g
// diagram with analyze_panels.
#include "plot/figure.h"
#include "plot/plot.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace ase::plot::detail {

AnalyzePanels analyze_panels(const nlohmann::json& r, Figure& f) {
  const nlohmann::json& points = field(r, "points", "analyze");
  const std::string variable = r.contains("sweep") ? r["sweep"].value("variable", std::string("V")) : "V";
  const bool by_q = variable == "q";
  const std::string xlabel = by_q ? "dynamic pressure q (Pa)" : "airspeed V (m/s)";
  const std::string x_name = by_q ? "q" : "V";
  size_t branches = std::numeric_limits<size_t>::max();
  std::vector<double> x;
  for (const auto& pt : points) {
    x.push_back(num(pt.value("value", nlohmann::json())));
    branches = std::min(branches, pt.value("modes", nlohmann::json::array()).size());
  }
  if (points.empty()) branches = 0;
  std::string what = "flutter analysis over " + x_name + " = " + g4(x.empty() ? kNaN : x.front()) + " .. " +
                     g4(x.empty() ? kNaN : x.back());
  const nlohmann::json fl = r.value("flutter", nlohmann::json());
  const bool has_flutter = fl.is_object() && fl.contains("speed");
  const double x_f = has_flutter ? num(fl.value(by_q ? "dynamic_pressure" : "speed", nlohmann::json())) : kNaN;
  const double w_f = has_flutter ? num(fl.value("frequency", nlohmann::json())) : kNaN;
  if (has_flutter) {
    what += fl.value("divergence", false) ? ": divergence at " : ": flutter at ";
    what += x_name + " = " + g4(x_f) + (by_q ? " Pa" : " m/s") + ", " + g4(w_f / (2 * kPi)) + " Hz";
  } else {
    what += ": no flutter in the range";
  }

  Panel pg{"damping", x_name + "-g diagram", xlabel, "g = -2ζ  (> 0: unstable)"};
  Panel pf{"frequency", x_name + "-f diagram", xlabel, "frequency (Hz)"};
  Panel pl{"root-locus", "root locus of the tracked modes", "Re λ (1/s)", "Im λ (rad/s)"};
  pl.settings.push_back("set cblabel \"" + xlabel + "\"");
  pl.settings.push_back("set colorbox");
  pl.settings.push_back("set palette rgb 33,13,10");
  pg.settings.push_back("set xzeroaxis lt -1 lw 1");
  pl.settings.push_back("set arrow from 0, graph 0 to 0, graph 1 nohead dt 2 lc rgb \"#404040\"");
  for (size_t b = 0; b < branches; ++b) {
    std::vector<double> g, hz, re, im;
    for (const auto& pt : points) {
      const nlohmann::json& m = pt["modes"][b];
      g.push_back(-2 * num(m.value("damping", nlohmann::json())));
      hz.push_back(num(m.value("frequency", nlohmann::json())) / (2 * kPi));
      re.push_back(num(m.value("re", nlohmann::json())));
      im.push_back(num(m.value("im", nlohmann::json())));
    }
    const std::string label = "mode " + std::to_string(b + 1) + " (" + g4(hz.empty() ? kNaN : hz.front()) + " Hz)";
    const std::string style = "linespoints pt 7 ps 0.5 lw 1.5 lc " + std::to_string(b + 1);
    pg.curves.push_back({f.data({x, g}), "1:2", style, label});
    pf.curves.push_back({f.data({x, hz}), "1:2", style, label});
    pl.curves.push_back({f.data({re, im, x}), "1:2:3", "linespoints pt 7 ps 0.6 lw 1 lc palette",
                         b == 0 ? "tracked modes, coloured by " + x_name : ""});
  }
  if (has_flutter && std::isfinite(x_f)) {
    const std::string mark = "points pt 7 ps 1.6 lc rgb \"#c00000\"";
    const std::string label = (fl.value("divergence", false) ? "divergence " : "flutter ") + x_name + " = " + g4(x_f);
    pg.curves.push_back({f.data({{x_f}, {0.0}}), "1:2", mark, label});
    if (std::isfinite(w_f)) {
      pf.curves.push_back({f.data({{x_f}, {w_f / (2 * kPi)}}), "1:2", mark, label});
      pl.curves.push_back({f.data({{0.0}, {w_f}}), "1:2", mark, label});
    }
  }
  pg.settings.push_back("set key bottom left font \",9\"");
  pf.settings.push_back("set key top left font \",9\"");
  pl.settings.push_back("set key top left font \",9\"");
  pg.empty_note = pf.empty_note = pl.empty_note = "no tracked modes in this document";
  return {what, pg, pf, pl};
}

void analyze_figure(const nlohmann::json& r, Figure& f) {
  AnalyzePanels a = analyze_panels(r, f);
  f.title = header_title(r, a.what);
  f.panels.push_back(std::move(a.damping));
  f.panels.push_back(std::move(a.frequency));
  f.panels.push_back(std::move(a.locus));
}

}  // namespace ase::plot::detail
