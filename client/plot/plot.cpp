#include "plot/plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/errors.h"

extern char** environ;

namespace ase::plot {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

// A number of the document: JSON numbers, the strings "inf", "-inf" and
// "nan" the documents use for non-finite values; anything else is NaN.
double num(const nlohmann::json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
  }
  return kNaN;
}

std::vector<double> nums(const nlohmann::json& j) {
  std::vector<double> v;
  if (j.is_array()) {
    for (const auto& x : j) v.push_back(num(x));
  }
  return v;
}

// Positive values only (log axes): the rest become NaN, which gnuplot skips.
std::vector<double> positive(std::vector<double> v) {
  for (double& x : v) {
    if (!(x > 0) || !std::isfinite(x)) x = kNaN;
  }
  return v;
}

bool any_finite(const std::vector<double>& v) {
  return std::any_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

// %.4g for labels and legends.
std::string g4(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", x);
  return b;
}

// The inside of a gnuplot double-quoted string.
std::string quote(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out;
}

const nlohmann::json& field(const nlohmann::json& doc, const std::string& key, const std::string& kind) {
  if (!doc.is_object() || !doc.contains(key)) {
    throw InvalidInput("plot: the " + kind + " document lacks '" + key + "'");
  }
  return doc.at(key);
}

// One curve of a panel: a data block, its using clause, style and legend.
struct Curve {
  std::string block, columns, style, title;
};

struct Panel {
  Panel(std::string name_, std::string title_, std::string xlabel_, std::string ylabel_, bool logx_ = false,
        bool logy_ = false)
      : name(std::move(name_)), title(std::move(title_)), xlabel(std::move(xlabel_)), ylabel(std::move(ylabel_)),
        logx(logx_), logy(logy_) {}
  std::string name, title, xlabel, ylabel;
  bool logx = false, logy = false, square = false;
  std::vector<std::string> settings;  // extra gnuplot commands
  std::vector<Curve> curves;
  std::string empty_note;  // drawn when there is no curve
};

// Inline data blocks ($d1, $d2, ...) and the panels that use them.
class Figure {
 public:
  // A block of equally long columns; non-finite values are written NaN.
  std::string data(const std::vector<std::vector<double>>& columns) {
    const std::string name = "$d" + std::to_string(++blocks_);
    data_ << name << " << EOD\n";
    const size_t rows = columns.empty() ? 0 : columns[0].size();
    for (size_t i = 0; i < rows; ++i) {
      for (size_t c = 0; c < columns.size(); ++c) {
        const double x = i < columns[c].size() ? columns[c][i] : kNaN;
        char b[32];
        if (std::isfinite(x)) {
          std::snprintf(b, sizeof b, "%.10g", x);
        } else {
          std::snprintf(b, sizeof b, "NaN");
        }
        data_ << (c ? " " : "") << b;
      }
      data_ << "\n";
    }
    data_ << "EOD\n";
    return name;
  }
  std::vector<Panel> panels;
  std::string title;
  std::string data_text() const { return data_.str(); }

 private:
  int blocks_ = 0;
  std::ostringstream data_;
};

// A vertical marker line at x from y0 to y1, as a curve (so autoscale and
// the legend include it).
Curve vertical(Figure& f, double x, double y0, double y1, const std::string& title, const std::string& color) {
  return {f.data({{x, x}, {y0, y1}}), "1:2", "lines dt 2 lw 1.5 lc rgb \"" + color + "\"", title};
}

Curve horizontal(Figure& f, double x0, double x1, double y, const std::string& title, const std::string& color) {
  return {f.data({{x0, x1}, {y, y}}), "1:2", "lines dt 3 lw 2 lc rgb \"" + color + "\"", title};
}

std::pair<double, double> finite_range(const std::vector<double>& v) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double x : v) {
    if (std::isfinite(x)) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  }
  return {lo, hi};
}

std::string header_title(const nlohmann::json& r, const std::string& what) {
  std::string t;
  if (r.contains("model") && r["model"].is_object() && r["model"].contains("name") &&
      r["model"]["name"].is_string() && !r["model"]["name"].get<std::string>().empty()) {
    t = r["model"]["name"].get<std::string>() + ": ";
  }
  t += what;
  if (r.contains("job_id") && r["job_id"].is_string()) t += "  (job " + r["job_id"].get<std::string>().substr(0, 8);
  if (r.contains("server") && r["server"].is_string()) {
    t += std::string(r.contains("job_id") ? ", " : "  (") + "server " + r["server"].get<std::string>();
  }
  if (r.contains("job_id") || r.contains("server")) t += ")";
  return t;
}

// ---------------------------------------------------------------- reduce

void reduce_figure(const nlohmann::json& r, Figure& f) {
  const std::vector<double> hsv = nums(field(r, "hsv", "reduce"));
  const int order = r.value("order", 0);
  const double bound = num(r.value("error_bound", nlohmann::json()));
  const int n = r.contains("model") ? r["model"].value("n", static_cast<int>(hsv.size())) : static_cast<int>(hsv.size());
  f.title = header_title(r, "balanced truncation, " + std::to_string(n) + " -> " + std::to_string(order) +
                                " states (" + r.value("method", std::string("?")) + ", alpha " +
                                g4(num(r.value("alpha", nlohmann::json()))) + ")");

  Panel p{"hsv", "Hankel singular values", "index i", "σ_i", false, true};
  std::vector<double> idx, kept, cut;
  for (size_t i = 0; i < hsv.size(); ++i) {
    idx.push_back(static_cast<double>(i + 1));
    kept.push_back(static_cast<int>(i) < order ? hsv[i] : kNaN);
    cut.push_back(static_cast<int>(i) < order ? kNaN : hsv[i]);
  }
  kept = positive(kept);
  cut = positive(cut);
  auto [lo, hi] = finite_range(positive(hsv));
  if (any_finite(kept)) p.curves.push_back({f.data({idx, kept}), "1:2", "linespoints pt 7 ps 0.8 lw 1.5 lc rgb \"#0060ad\"",
                                             "kept (" + std::to_string(order) + ")"});
  if (any_finite(cut)) p.curves.push_back({f.data({idx, cut}), "1:2", "linespoints pt 6 ps 0.8 lw 1 lc rgb \"#909090\"",
                                            "truncated (" + std::to_string(hsv.size() - std::min<size_t>(order, hsv.size())) + ")"});
  if (std::isfinite(lo) && order > 0 && order < static_cast<int>(hsv.size())) {
    p.curves.push_back(vertical(f, order + 0.5, lo, hi, "order r = " + std::to_string(order), "#404040"));
  }
  if (bound > 0 && std::isfinite(bound) && !hsv.empty()) {
    p.curves.push_back(horizontal(f, 1, static_cast<double>(hsv.size()), bound,
                                  "2 Σ_{i>r} σ_i = " + g4(bound), "#c00000"));
  }
  p.settings.push_back("set key bottom left");
  p.empty_note = "no positive Hankel singular values";
  f.panels.push_back(p);

  Panel mag{"magnitude", "frequency response: largest singular value", "ω (rad/s)",
            "σ_{max}", true, true};
  Panel ph{"phase", "phase of the (1,1) entry", "ω (rad/s)", "phase (deg)", true, false};
  if (r.contains("frequency_response") && r["frequency_response"].is_object()) {
    const nlohmann::json& fr = r["frequency_response"];
    const std::vector<double> w = positive(nums(fr.value("omega", nlohmann::json())));
    const std::vector<double> full = positive(nums(fr.value("sigma_max_full", nlohmann::json())));
    const std::vector<double> red = positive(nums(fr.value("sigma_max_reduced", nlohmann::json())));
    const std::vector<double> err = positive(nums(fr.value("sigma_max_error", nlohmann::json())));
    if (any_finite(full)) mag.curves.push_back({f.data({w, full}), "1:2", "lines lw 2 lc rgb \"#0060ad\"",
                                                "G, full (" + std::to_string(n) + " states)"});
    if (any_finite(red)) mag.curves.push_back({f.data({w, red}), "1:2", "lines lw 1.5 dt 2 lc rgb \"#dd181f\"",
                                               "G_r, reduced (" + std::to_string(order) + ")"});
    if (any_finite(err)) mag.curves.push_back({f.data({w, err}), "1:2", "lines lw 1.5 lc rgb \"#00a000\"",
                                               "|G - G_r|"});
    auto [w0, w1] = finite_range(w);
    if (bound > 0 && std::isfinite(bound) && std::isfinite(w0)) {
      mag.curves.push_back(horizontal(f, w0, w1, bound, "bound 2 Σ tail = " + g4(bound), "#c00000"));
    }
    const std::vector<double> pf = nums(fr.value("phase_11_full_deg", nlohmann::json()));
    const std::vector<double> pr = nums(fr.value("phase_11_reduced_deg", nlohmann::json()));
    if (any_finite(pf)) ph.curves.push_back({f.data({w, pf}), "1:2", "lines lw 2 lc rgb \"#0060ad\"", "G_{11}, full"});
    if (any_finite(pr)) ph.curves.push_back({f.data({w, pr}), "1:2", "lines lw 1.5 dt 2 lc rgb \"#dd181f\"",
                                             "G_{r,11}, reduced"});
    mag.settings.push_back("set key bottom left");
    ph.settings.push_back("set key bottom left");
  }
  const std::string none = r.contains("frequency_response_note")
                               ? r["frequency_response_note"].get<std::string>()
                               : "no frequency samples in this document";
  mag.empty_note = ph.empty_note = none;
  f.panels.push_back(mag);
  f.panels.push_back(ph);
}

// ---------------------------------------------------------------- sweep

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

// ---------------------------------------------------------------- analyze

void analyze_figure(const nlohmann::json& r, Figure& f) {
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
  f.title = header_title(r, what);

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
  f.panels.push_back(pg);
  f.panels.push_back(pf);
  f.panels.push_back(pl);
}

// ---------------------------------------------------------------- synthesize

// The finite governing margins (positive first), for markers.
std::vector<double> governing(const nlohmann::json& margins) {
  const GoverningMargins g = governing_margins(margins);
  std::vector<double> out;
  for (double v : {g.positive, g.negative}) {
    if (std::isfinite(v)) out.push_back(v);
  }
  return out;
}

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

void build(const nlohmann::json& r, Figure& f) {
  if (!r.is_object() || !r.contains("job") || !r["job"].is_string()) {
    throw InvalidInput("plot: not a result document (no \"job\" kind; expected the --json output of sweep, reduce, "
                       "analyze or synthesize)");
  }
  const std::string kind = r["job"].get<std::string>();
  if (kind == "reduce") {
    reduce_figure(r, f);
  } else if (kind == "sweep") {
    sweep_figure(r, f);
  } else if (kind == "analyze") {
    analyze_figure(r, f);
  } else if (kind == "synthesize") {
    synthesize_figure(r, f);
  } else {
    throw InvalidInput("plot: unknown job kind '" + kind + "' (plots exist for sweep, reduce, analyze, synthesize)");
  }
}

void write_panel(std::ostream& s, const Panel& p) {
  s << "\n# panel: " << p.name << "\n"
    << "unset logscale; unset arrow; unset label; unset object; unset colorbox; unset xzeroaxis\n"
    << "set autoscale; set offsets 0, 0, 0, 0; set format x \"% h\"; set format y \"% h\"; set size noratio\n"
    << "set xtics autofreq; set ytics autofreq\n"
    << "set key default; set key box opaque; set grid lc rgb \"#d0d0d0\"\n"
    << "set title \"" << quote(p.title) << "\"\n"
    << "set xlabel \"" << quote(p.xlabel) << "\"\n"
    << "set ylabel \"" << quote(p.ylabel) << "\"\n";
  if (p.logx) s << "set logscale x; set format x \"10^{%L}\"\n";
  if (p.logy) s << "set logscale y; set format y \"10^{%L}\"\n";
  if (p.square) s << "set size ratio -1\n";
  for (const std::string& c : p.settings) s << c << "\n";
  if (p.curves.empty()) {
    s << "unset logscale; unset colorbox; set xrange [0:1]; set yrange [0:1]; unset key\n"
      << "set label 1 \"" << quote(p.empty_note) << "\" at 0.5, 0.5 center noenhanced\n"
      << "plot 2 notitle\n";
    return;
  }
  s << "plot ";
  for (size_t i = 0; i < p.curves.size(); ++i) {
    const Curve& c = p.curves[i];
    s << (i ? ", \\\n     " : "") << c.block << " using " << c.columns << " with " << c.style << " "
      << (c.title.empty() ? std::string("notitle") : "title \"" + quote(c.title) + "\"");
  }
  s << "\n";
}

}  // namespace

Format format_of(const std::string& path) {
  const auto dot = path.find_last_of('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == "svg") return Format::kSvg;
  if (ext == "png") return Format::kPng;
  if (ext == "pdf") return Format::kPdf;
  throw InvalidInput("plot: cannot tell the figure format of '" + path + "' (extension '" + ext +
                     "'; use .svg, .png or .pdf)");
}

std::vector<std::string> panel_names(const nlohmann::json& result) {
  Figure f;
  build(result, f);
  std::vector<std::string> names;
  for (const Panel& p : f.panels) names.push_back(p.name);
  return names;
}

std::string gnuplot_script(const nlohmann::json& result, const std::string& out_path, const PlotOptions& o) {
  const Format format = format_of(out_path);
  Figure f;
  build(result, f);
  if (!o.panel.empty()) {
    std::string names;
    for (const Panel& p : f.panels) names += (names.empty() ? "" : ", ") + p.name;
    const auto it = std::find_if(f.panels.begin(), f.panels.end(), [&](const Panel& p) { return p.name == o.panel; });
    if (it == f.panels.end()) {
      throw InvalidInput("plot: no panel '" + o.panel + "' in a " + result["job"].get<std::string>() +
                         " figure (panels: " + names + ")");
    }
    const Panel chosen = *it;
    f.panels = {chosen};
  }
  const int n = static_cast<int>(f.panels.size());
  const int rows = n <= 3 ? 1 : 2;
  const int cols = (n + rows - 1) / rows;
  const int panel_w = cols >= 4 ? 450 : cols == 2 ? 640 : 540;
  const int width = o.width > 0 ? o.width : panel_w * cols;
  const int height = o.height > 0 ? o.height : 440 * rows + 40;
  std::ostringstream s;
  s << "# ase-client plot: " << f.title << "\n"
    << "# Redraw with: gnuplot THIS_FILE (the data are inline below).\n"
    << "set encoding utf8\n";
  switch (format) {
    case Format::kSvg:
      s << "set terminal svg size " << width << "," << height
        << " dynamic enhanced font \"DejaVu Sans,11\" background rgb \"white\"\n";
      break;
    case Format::kPng:
      s << "set terminal pngcairo size " << width << "," << height
        << " enhanced font \"DejaVu Sans,10\" background rgb \"white\"\n";
      break;
    case Format::kPdf:
      s << "set terminal pdfcairo size " << width / 100.0 << "in," << height / 100.0
        << "in enhanced font \"DejaVu Sans,9\"\n";
      break;
  }
  s << "set output \"" << quote(out_path) << "\"\n" << f.data_text();
  s << "set multiplot layout " << rows << "," << cols << " title \"" << quote(f.title)
    << "\" noenhanced font \",12\"\n";
  for (const Panel& p : f.panels) write_panel(s, p);
  s << "unset multiplot\nset output\n";
  return s.str();
}

void render(const std::string& script, const std::string& out_path) {
  char script_path[] = "/tmp/ase-plot-XXXXXX";
  const int fd = mkstemp(script_path);
  if (fd < 0) throw std::runtime_error("plot: cannot create a temporary script file in /tmp");
  char err_path[] = "/tmp/ase-plot-err-XXXXXX";
  const int efd = mkstemp(err_path);
  if (efd < 0) {
    close(fd);
    unlink(script_path);
    throw std::runtime_error("plot: cannot create a temporary file in /tmp");
  }
  const bool written = ::write(fd, script.data(), script.size()) == static_cast<ssize_t>(script.size());
  close(fd);
  struct Cleanup {
    const char* a;
    const char* b;
    int fd;
    ~Cleanup() {
      close(fd);
      unlink(a);
      unlink(b);
    }
  } cleanup{script_path, err_path, efd};
  if (!written) throw std::runtime_error("plot: cannot write the script to " + std::string(script_path));
  unlink(out_path.c_str());  // a failed render must not leave an old figure behind

  const char* env = std::getenv("ASE_GNUPLOT");
  const std::string program = env && *env ? env : "gnuplot";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, efd, 1);
  posix_spawn_file_actions_adddup2(&actions, efd, 2);
  std::vector<char*> argv = {const_cast<char*>(program.c_str()), script_path, nullptr};
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw std::runtime_error("plot: cannot run '" + program + "' (" + std::string(std::strerror(rc)) +
                             "); install gnuplot (Debian: apt-get install gnuplot-nox) or set ASE_GNUPLOT");
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  std::ifstream ef(err_path);
  std::stringstream errors;
  errors << ef.rdbuf();
  const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  struct stat st {};
  if (!ok) {
    throw std::runtime_error("plot: " + program + " failed (" +
                             (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                                : "signal " + std::to_string(WTERMSIG(status))) +
                             "): " + errors.str());
  }
  if (stat(out_path.c_str(), &st) != 0 || st.st_size == 0) {
    throw std::runtime_error("plot: " + program + " wrote no figure to " + out_path + " " + errors.str());
  }
}

std::vector<std::string> plot_result(const nlohmann::json& result, const std::string& out_path,
                                     const PlotOptions& options) {
  render(gnuplot_script(result, out_path, options), out_path);
  if (!options.panel.empty()) return {options.panel};
  return panel_names(result);
}

GoverningMargins governing_margins(const nlohmann::json& margins) {
  GoverningMargins g{kNaN, kNaN};
  if (margins.is_array()) {
    for (const auto& m : margins) {
      const double v = num(m.value("value", nlohmann::json()));
      if (v >= 0 && !(v >= g.positive)) g.positive = v;
      if (v < 0 && !(v <= g.negative)) g.negative = v;
    }
  }
  return g;
}

nlohmann::json read_result_document(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InvalidInput("plot: cannot read '" + path + "'");
  nlohmann::json doc;
  try {
    in >> doc;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("plot: '" + path + "' is not JSON (" + e.what() + ")");
  }
  if (doc.is_object() && doc.contains("job")) return doc;
  if (doc.is_object() && doc.contains("metadata") && doc["metadata"].is_object() &&
      doc["metadata"].contains("reduction") && doc["metadata"]["reduction"].is_object()) {
    nlohmann::json r = doc["metadata"]["reduction"];
    r["job"] = "reduce";
    return r;
  }
  throw InvalidInput("plot: '" + path + "' is neither a result document (the --json output of a job) nor a "
                     "reduced model with metadata.reduction (reduce -o FILE.json)");
}

}  // namespace ase::plot
