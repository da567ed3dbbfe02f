// The figure of a study document (ase-client study --json, common/jobs/
// study_job.h). A reduce study: the points' Hankel singular values over the
// envelope, the errors over it (each point's own truncation bound and error,
// the family's error at the points, the interpolants' at the held-out
// midpoints) and the least-damped mode of the cubic interpolant against the
// full model's at the midpoints. An analyze study over a Mach axis: the
// flutter boundary and each Mach model's V-g diagram (analyze_panels).
// Calls figure.h only.
#include "plot/figure.h"
#include "plot/plot.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace ase::plot::detail {

namespace {

struct Axis {
  bool by_q;
  std::string name, label, unit;
};

Axis axis_of(const nlohmann::json& r) {
  const bool by_q = r.value("variable", std::string("V")) == "q";
  return {by_q, by_q ? "q" : "V", by_q ? "dynamic pressure q (Pa)" : "airspeed V (m/s)", by_q ? " Pa" : " m/s"};
}

// Column `key` of an array of objects (NaN where absent).
std::vector<double> column(const nlohmann::json& rows, const char* key) {
  std::vector<double> out;
  for (const auto& row : rows) out.push_back(row.is_object() ? num(row.value(key, nlohmann::json())) : kNaN);
  return out;
}

// Column `key` of each row's object `sub` (NaN where absent).
std::vector<double> column(const nlohmann::json& rows, const char* sub, const char* key) {
  std::vector<double> out;
  for (const auto& row : rows) {
    const bool has = row.is_object() && row.contains(sub) && row[sub].is_object();
    out.push_back(has ? num(row[sub].value(key, nlohmann::json())) : kNaN);
  }
  return out;
}

// A second y axis on the right for the curves drawn "axes x1y2".
void right_axis(Panel& p, const std::string& label) {
  p.settings.push_back("set ytics nomirror");
  p.settings.push_back("set y2tics");
  p.settings.push_back("set y2label \"" + label + "\"");
}

void analyze_study_figure(const nlohmann::json& r, Figure& f) {
  const Axis ax = axis_of(r);
  const std::vector<double> mach = nums(field(r, "mach", "study"));
  const nlohmann::json& boundary = field(r, "boundary", "study");
  const nlohmann::json& analyses = field(r, "analyses", "study");
  std::vector<double> x_f, hz_f;
  for (const auto& b : boundary) {
    const nlohmann::json fl = b.is_object() ? b.value("flutter", nlohmann::json()) : nlohmann::json();
    const bool has = fl.is_object();
    x_f.push_back(has ? num(fl.value(ax.by_q ? "dynamic_pressure" : "speed", nlohmann::json())) : kNaN);
    hz_f.push_back(has ? num(fl.value("frequency", nlohmann::json())) / (2 * kPi) : kNaN);
  }
  const std::vector<double> bm = column(boundary, "mach");
  int found = 0;
  for (double x : x_f) found += std::isfinite(x) ? 1 : 0;
  f.title = header_title(r, "flutter boundary over " + std::to_string(mach.size()) + " Mach models (" +
                                std::to_string(found) + " with flutter in the sweep)");

  Panel pb{"boundary", "flutter boundary: " + ax.name + "_f against Mach", "Mach number M",
           "flutter " + (ax.by_q ? std::string("dynamic pressure q_f (Pa)") : std::string("speed V_f (m/s)"))};
  if (any_finite(x_f)) {
    pb.curves.push_back({f.data({bm, x_f}), "1:2", "linespoints pt 7 ps 1.2 lw 2 lc rgb \"#0060ad\"",
                         ax.name + "_f (each Mach model's own analyze job)"});
    pb.curves.push_back({f.data({bm, hz_f}), "1:2 axes x1y2", "linespoints pt 5 ps 1 lw 1.5 dt 2 lc rgb \"#dd181f\"",
                         "flutter frequency (Hz, right axis)"});
    // With an order: the reduced family's flutter point at each Mach.
    const std::vector<double> x_fam = column(boundary, "family", "value");
    if (any_finite(x_fam)) {
      pb.curves.push_back({f.data({bm, x_fam}), "1:2", "points pt 6 ps 2 lw 2 lc rgb \"#00a000\"",
                           ax.name + "_f of the reduced family (order " + std::to_string(r.value("order", 0)) +
                               ", cubic interpolant)"});
    }
    right_axis(pb, "flutter frequency (Hz)");
    pb.settings.push_back("set offsets graph 0.05, graph 0.05, graph 0.1, graph 0.1");
    pb.settings.push_back("set key below font \",9\"");
    for (size_t k = 0; k < bm.size() && k < x_f.size(); ++k) {
      if (!std::isfinite(x_f[k])) continue;
      pb.settings.push_back("set label " + std::to_string(k + 1) + " \"" + g4(x_f[k]) + ax.unit + "\" at " +
                            g4(bm[k]) + ", " + g4(x_f[k]) + " offset 0.8, 0.8 font \",9\"");
    }
  }
  pb.empty_note = "no Mach model flutters in the sweep";
  f.panels.push_back(pb);
  for (size_t k = 0; k < analyses.size(); ++k) {
    AnalyzePanels a = analyze_panels(analyses[k], f);
    const double m = k < mach.size() ? mach[k] : kNaN;
    a.damping.name = "vg-M" + g4(m);
    a.damping.title = ax.name + "-g diagram at M = " + g4(m) + (k < x_f.size() && std::isfinite(x_f[k])
                                                                    ? ": flutter at " + ax.name + " = " + g4(x_f[k]) + ax.unit
                                                                    : ": no flutter in the sweep");
    f.panels.push_back(std::move(a.damping));
  }
}

// The panels of one reduce study (one Mach number's points and midpoints
// when `suffix` names it), appended to f; the figure's title when `title`.
void reduce_study_panels(const nlohmann::json& r, Figure& f, const std::string& suffix, bool title) {
  const Axis ax = axis_of(r);
  const nlohmann::json& points = field(r, "points", "study");
  const nlohmann::json& midpoints = field(r, "midpoints", "study");
  const int order = r.value("order", 0);
  const std::vector<double> x = column(points, "value");
  const std::vector<double> xm = column(midpoints, "value");
  auto [x0, x1] = finite_range(x);
  const nlohmann::json fl = r.value("flutter", nlohmann::json());
  const double full_f = fl.is_object() && fl.contains("full") ? num(fl["full"].value("value", nlohmann::json())) : kNaN;
  const double family_f =
      fl.is_object() && fl.contains("family") ? num(fl["family"].value("value", nlohmann::json())) : kNaN;
  const bool aligned = r.contains("basis") && r["basis"].value("kind", "global") == "aligned";
  const std::string family_name = aligned ? "the family (aligned local truncations)" : "the family (one basis)";
  std::string what = "envelope study, " + std::to_string(points.size()) + " points " + ax.name + " = " + g4(x0) +
                     " .. " + g4(x1) + (aligned ? ", aligned local truncations" : ", one basis") + " of order " +
                     std::to_string(order);
  if (std::isfinite(full_f)) {
    what += "; flutter " + ax.name + " = " + g4(full_f) + " (full), " + g4(family_f) + " (family)";
  }
  if (title) f.title = header_title(r, what);
  const std::string at = suffix.empty() ? std::string() : " at M = " + suffix;
  auto name = [&](const std::string& base) { return suffix.empty() ? base : base + "-M" + suffix; };

  // 1. Hankel singular values over the envelope: sigma_1 .. sigma_r kept,
  // sigma_{r+1} the first one the order discards.
  Panel ph{name("hsv"), "Hankel singular values over the envelope" + at, ax.label,
           "σ_i", false, true};
  size_t rows = points.empty() ? 0 : std::numeric_limits<size_t>::max();
  for (const auto& p : points) rows = std::min(rows, p.value("hsv", nlohmann::json::array()).size());
  for (size_t i = 0; i < rows; ++i) {
    std::vector<double> s;
    for (const auto& p : points) s.push_back(num(p["hsv"][i]));
    s = positive(s);
    if (!any_finite(s)) continue;
    const bool cut = static_cast<int>(i) >= order;
    std::string title;
    if (i == 0) title = "σ_1";
    if (static_cast<int>(i) == order - 1) title = "σ_r, r = " + std::to_string(order);
    if (cut) title = "σ_{r+1} (first truncated)";
    ph.curves.push_back({f.data({x, s}), "1:2",
                         cut ? "linespoints pt 6 ps 0.7 lw 2 dt 2 lc rgb \"#c00000\""
                             : "linespoints pt 7 ps 0.4 lw 1 lc rgb \"#0060ad\"",
                         title});
  }
  ph.settings.push_back("set key bottom left font \",9\"");
  ph.empty_note = "no positive Hankel singular values";

  // 2. Errors over the envelope, relative to ||G||inf at each condition.
  Panel pe{name("errors"), "relative H-infinity errors over the envelope" + at,
           ax.label, "||G - G_r||_∞ / ||G||_∞", false, true};
  struct Series {
    std::vector<double> xs, ys;
    std::string style, title;
  };
  const std::vector<Series> series = {
      {x, column(points, "relative_bound"), "lines lw 2.5 dt 3 lc rgb \"#c00000\"",
       "bound 2 Σ_{i>r} σ_i / ||G||, each point's own truncation"},
      {x, column(points, "local_error"), "linespoints pt 6 ps 0.8 lw 1 lc rgb \"#909090\"",
       "each point's own truncation"},
      {x, column(points, "error"), "linespoints pt 7 ps 0.8 lw 2 lc rgb \"#0060ad\"", family_name + ", at the points"},
      {xm, column(midpoints, "projection_error"), "points pt 4 ps 1 lc rgb \"#0060ad\"",
       "one global basis projected at the midpoints"},
      {xm, column(midpoints, "linear_error"), "linespoints pt 9 ps 0.9 lw 1 lc rgb \"#e69f00\"",
       "linear interpolation, at the midpoints"},
      {xm, column(midpoints, "cubic_error"), "linespoints pt 5 ps 0.9 lw 1.5 lc rgb \"#00a000\"",
       "cubic interpolation, at the midpoints"},
  };
  std::vector<double> all;
  for (const Series& s : series) {
    const std::vector<double> y = positive(s.ys);
    if (!any_finite(y)) continue;
    pe.curves.push_back({f.data({s.xs, y}), "1:2", s.style, s.title});
    all.insert(all.end(), y.begin(), y.end());
  }
  auto [lo, hi] = finite_range(all);
  if (std::isfinite(full_f) && std::isfinite(lo)) {
    pe.curves.push_back(vertical(f, full_f, lo, hi, "flutter " + ax.name + " = " + g4(full_f) + " (full model)", "#404040"));
  }
  if (std::isfinite(lo) && hi > lo) {
    // The upper third of the decades for the key, clear of the data.
    pe.settings.push_back("set yrange [" + g4(lo / 2) + ":" + g4(hi * std::pow(hi / lo, 0.6)) + "]");
  }
  pe.settings.push_back("set key top left font \",9\"");
  pe.empty_note = "no errors in this document";
  f.panels.push_back(ph);
  f.panels.push_back(pe);

  // 3. The least-damped mode at the midpoints, the cubic interpolant against
  // the full model assembled there (near flutter the relative H-infinity
  // error is that mode's), with both flutter points.
  const std::vector<double> zf = column(midpoints, "full_mode", "damping");
  const std::vector<double> zc = column(midpoints, "cubic_mode", "damping");
  if (any_finite(zf)) {
    Panel pm{name("flutter-mode"),
             "least-damped mode at the midpoints: full model against the cubic interpolant" + at, ax.label,
             "damping ratio ζ"};
    std::vector<double> hz_f = column(midpoints, "full_mode", "frequency"),
                        hz_c = column(midpoints, "cubic_mode", "frequency");
    for (double& h : hz_f) h /= 2 * kPi;
    for (double& h : hz_c) h /= 2 * kPi;
    pm.curves.push_back({f.data({xm, zf}), "1:2", "linespoints pt 7 ps 1 lw 2 lc rgb \"#0060ad\"", "ζ, full model"});
    pm.curves.push_back({f.data({xm, zc}), "1:2", "linespoints pt 6 ps 1.4 lw 1.5 dt 2 lc rgb \"#00a000\"",
                         "ζ, cubic interpolant"});
    pm.curves.push_back({f.data({xm, hz_f}), "1:2 axes x1y2", "linespoints pt 5 ps 0.8 lw 1 lc rgb \"#909090\"",
                         "Hz, full (right)"});
    pm.curves.push_back({f.data({xm, hz_c}), "1:2 axes x1y2", "points pt 4 ps 1.3 lc rgb \"#e69f00\"",
                         "Hz, cubic (right)"});
    const std::string mark = "points pt 7 ps 1.6 lc rgb \"#c00000\"";
    if (std::isfinite(full_f)) pm.curves.push_back({f.data({{full_f}, {0.0}}), "1:2", mark, "flutter, full model"});
    if (std::isfinite(family_f)) {
      pm.curves.push_back({f.data({{family_f}, {0.0}}), "1:2", "points pt 6 ps 2.2 lw 2 lc rgb \"#00a000\"",
                           "flutter, family"});
    }
    pm.settings.push_back("set xzeroaxis lt -1 lw 1");
    right_axis(pm, "frequency (Hz)");
    pm.settings.push_back("set key bottom left width -4 font \",9\"");
    f.panels.push_back(pm);
  }
}

}  // namespace

void study_figure(const nlohmann::json& r, Figure& f) {
  if (r.value("do", std::string("reduce")) == "analyze") {
    analyze_study_figure(r, f);
    return;
  }
  const std::vector<double> mach = r.contains("mach") ? nums(r["mach"]) : std::vector<double>{};
  if (mach.size() <= 1) {
    reduce_study_panels(r, f, "", true);
    return;
  }
  // Over a Mach axis: each Mach number's points, midpoints and flutter as a
  // study of its own, its panels named "-M<mach>".
  const nlohmann::json& points = field(r, "points", "study");
  const nlohmann::json& midpoints = field(r, "midpoints", "study");
  for (size_t k = 0; k < mach.size(); ++k) {
    nlohmann::json slice = r;
    slice.erase("mach");
    slice["points"] = nlohmann::json::array();
    slice["midpoints"] = nlohmann::json::array();
    for (const auto& p : points) if (num(p.value("mach", nlohmann::json())) == mach[k]) slice["points"].push_back(p);
    for (const auto& m : midpoints) if (num(m.value("mach", nlohmann::json())) == mach[k]) slice["midpoints"].push_back(m);
    if (r.contains("flutter_by_mach") && k < r["flutter_by_mach"].size()) slice["flutter"] = r["flutter_by_mach"][k];
    reduce_study_panels(slice, f, g4(mach[k]), false);
  }
  f.title = header_title(r, "envelope study over " + std::to_string(mach.size()) + " Mach numbers, " +
                                std::to_string(points.size()) + " points, order " + std::to_string(r.value("order", 0)));
}

}  // namespace ase::plot::detail
