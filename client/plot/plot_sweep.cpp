// The figure of a sweep document (time-scaling alphas): conditioning and
// error bounds against alpha; for the low-rank sweep, ADI iterations and
// residuals. Calls figure.h only.
#include "plot/figure.h"
#include "plot/plot.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace ase::plot::detail {

// The low-rank sweep ranks alphas by ADI iterations (no cond(A~) there).
void lowrank_sweep_figure(const nlohmann::json& r, Figure& f) {
  const nlohmann::json& points = r.at("points");
  std::vector<double> alpha, its_c, its_o, res_c, res_o;
  for (const auto& pt : points) {
    alpha.push_back(num(pt.value("alpha", nlohmann::json())));
    its_c.push_back(num(pt.value("adi_iterations_c", nlohmann::json())));
    its_o.push_back(num(pt.value("adi_iterations_o", nlohmann::json())));
    res_c.push_back(num(pt.value("residual_c", nlohmann::json())));
    res_o.push_back(num(pt.value("residual_o", nlohmann::json())));
  }
  alpha = positive(alpha);
  const double best = num(r.value("recommended_alpha", nlohmann::json()));
  f.title = header_title(r, "low-rank alpha sweep, " + std::to_string(points.size()) +
                                " alphas, recommended alpha " + g4(best));
  Panel pi{"iterations", "low-rank ADI iterations to the tolerance", "α", "ADI iterations", true, false};
  Panel pr{"residuals", "final relative Lyapunov residuals", "α", "relative residual", true, true};
  pi.curves.push_back({f.data({alpha, its_c}), "1:2", "linespoints pt 7 lw 1.5 lc rgb \"#0060ad\"", "controllability"});
  pi.curves.push_back({f.data({alpha, its_o}), "1:2", "linespoints pt 5 lw 1.5 lc rgb \"#dd181f\"", "observability"});
  const std::vector<double> rc = positive(res_c), ro = positive(res_o);
  if (any_finite(rc)) pr.curves.push_back({f.data({alpha, rc}), "1:2", "linespoints pt 7 lw 1.5 lc rgb \"#0060ad\"",
                                           "controllability"});
  if (any_finite(ro)) pr.curves.push_back({f.data({alpha, ro}), "1:2", "linespoints pt 5 lw 1.5 lc rgb \"#dd181f\"",
                                           "observability"});
  if (best > 0 && std::isfinite(best)) {
    std::vector<double> all = its_c;
    all.insert(all.end(), its_o.begin(), its_o.end());
    auto [i0, i1] = finite_range(all);
    if (std::isfinite(i0)) pi.curves.push_back(vertical(f, best, i0, i1, "recommended α = " + g4(best), "#c00000"));
  }
  pi.empty_note = pr.empty_note = "no sweep points";
  f.panels.push_back(pi);
  f.panels.push_back(pr);
}

void sweep_figure(const nlohmann::json& r, Figure& f) {
  const nlohmann::json& points = field(r, "points", "sweep");
  if (r.value("path", std::string()) == "lowrank") return lowrank_sweep_figure(r, f);
  std::vector<double> alpha, cond, eps_c;
  std::map<std::string, std::vector<double>> eps_o;
  for (const auto& pt : points) {
    alpha.push_back(num(pt.value("alpha", nlohmann::json())));
    cond.push_back(num(pt.value("cond_A_tilde", nlohmann::json())));
    eps_c.push_back(num(pt.value("eps_c", nlohmann::json())));
    const nlohmann::json eo = pt.value("eps_o", nlohmann::json());
    if (eo.is_object()) {
      for (auto it = eo.begin(); it != eo.end(); ++it) {
        auto& v = eps_o[it.key()];
        v.resize(alpha.size() - 1, kNaN);
        v.push_back(num(it.value()));
      }
    } else if (eo.is_number()) {
      auto& v = eps_o["output"];
      v.resize(alpha.size() - 1, kNaN);
      v.push_back(num(eo));
    }
  }
  alpha = positive(alpha);
  const double best = num(r.value("recommended_alpha", nlohmann::json()));
  f.title = header_title(r, "alpha sweep ([H] sec. V), " + std::to_string(points.size()) +
                                " alphas, recommended alpha " + g4(best));

  Panel pc{"conditioning", "conditioning of the time-scaled model", "α", "cond(Ã)", true, true};
  const std::vector<double> cpos = positive(cond);
  if (any_finite(cpos)) pc.curves.push_back({f.data({alpha, cpos}), "1:2", "linespoints pt 7 ps 0.8 lw 1.5 lc rgb \"#0060ad\"",
                                             "cond(Ã), [H] Figs. 3-5"});
  Panel pe{"errors", "Lyapunov error bounds", "α", "relative error bound ([H] eqs 71-72)", true, true};
  std::vector<double> all;
  const std::vector<double> ec = positive(eps_c);
  if (any_finite(ec)) pe.curves.push_back({f.data({alpha, ec}), "1:2", "linespoints pt 7 ps 0.8 lw 1.5 lc rgb \"#0060ad\"",
                                           "ε_c (controllability)"});
  all.insert(all.end(), ec.begin(), ec.end());
  const char* colors[] = {"#dd181f", "#00a000", "#9400d3", "#ff8c00"};
  int c = 0;
  for (auto& [kind, v] : eps_o) {
    v.resize(alpha.size(), kNaN);
    const std::vector<double> vp = positive(v);
    if (!any_finite(vp)) continue;
    pe.curves.push_back({f.data({alpha, vp}), "1:2",
                         std::string("linespoints pt 5 ps 0.8 lw 1.5 lc rgb \"") + colors[c++ % 4] + "\"",
                         "ε_o (" + kind + " output)"});
    all.insert(all.end(), vp.begin(), vp.end());
  }
  if (best > 0 && std::isfinite(best)) {
    auto [c0, c1] = finite_range(cpos);
    if (std::isfinite(c0)) pc.curves.push_back(vertical(f, best, c0, c1, "recommended α = " + g4(best), "#c00000"));
    auto [e0, e1] = finite_range(all);
    if (std::isfinite(e0)) pe.curves.push_back(vertical(f, best, e0, e1, "recommended α = " + g4(best), "#c00000"));
  }
  pc.settings.push_back("set key bottom left");
  pe.settings.push_back("set key top right");
  pc.empty_note = pe.empty_note = "no sweep points with positive values";
  f.panels.push_back(pc);
  f.panels.push_back(pe);
}

}  // namespace ase::plot::detail
