// The figure of a reduce document (balanced truncation): the Hankel singular
// values with the order kept and the error bound, and the frequency response
// (magnitude and phase). Calls figure.h only.
#include "plot/figure.h"
#include "plot/plot.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace ase::plot::detail {

void reduce_figure(const nlohmann::json& r, Figure& f) {
  const std::vector<double> hsv = nums(field(r, "hsv", "reduce"));
  const int order = r.value("order", 0);
  const double bound = num(r.value("error_bound", nlohmann::json()));
  const int n = r.contains("model") ? r["model"].value("n", static_cast<int>(hsv.size())) : static_cast<int>(hsv.size());
  const bool band = r.contains("frequency_limited");
  f.title = header_title(r, std::string(band ? "frequency-limited " : "") + "balanced truncation, " + std::to_string(n) +
                                " -> " + std::to_string(order) + " states (" + r.value("method", std::string("?")) +
                                ", alpha " + g4(num(r.value("alpha", nlohmann::json()))) + ")");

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
    // The low-rank path samples the full model through its rank-K balanced
    // realization (reduce_job.cpp): the legend says so.
    const std::string full_label =
        fr.contains("full_model_states")
            ? "G, full (" + std::to_string(n) + " states, by its rank-" +
                  std::to_string(fr["full_model_states"].get<int>()) + " realization)"
            : "G, full (" + std::to_string(n) + " states)";
    if (any_finite(full)) mag.curves.push_back({f.data({w, full}), "1:2", "lines lw 2 lc rgb \"#0060ad\"", full_label});
    if (any_finite(red)) mag.curves.push_back({f.data({w, red}), "1:2", "lines lw 1.5 dt 2 lc rgb \"#dd181f\"",
                                               "G_r, reduced (" + std::to_string(order) + ")"});
    if (any_finite(err)) mag.curves.push_back({f.data({w, err}), "1:2", "lines lw 1.5 lc rgb \"#00a000\"",
                                               "|G - G_r|"});
    auto [w0, w1] = finite_range(w);
    // (The frequency-limited model has no a-priori bound: error_bound is
    // ordinary balanced truncation's, drawn in the HSV panel only.)
    if (!band && bound > 0 && std::isfinite(bound) && std::isfinite(w0)) {
      mag.curves.push_back(horizontal(f, w0, w1, bound, "bound 2 Σ tail = " + g4(bound), "#c00000"));
    }
    const std::vector<double> pf = nums(fr.value("phase_11_full_deg", nlohmann::json()));
    const std::vector<double> pr = nums(fr.value("phase_11_reduced_deg", nlohmann::json()));
    if (any_finite(pf)) ph.curves.push_back({f.data({w, pf}), "1:2", "lines lw 2 lc rgb \"#0060ad\"", "G_{11}, full"});
    if (any_finite(pr)) ph.curves.push_back({f.data({w, pr}), "1:2", "lines lw 1.5 dt 2 lc rgb \"#dd181f\"",
                                             "G_{r,11}, reduced"});
    mag.settings.push_back("set key bottom left");
    ph.settings.push_back("set key bottom left");
    // reduce --band: the bands shaded (from the first sample when a band
    // starts at 0, which a log axis cannot show).
    if (band && std::isfinite(w0)) {
      int object = 1;
      for (const auto& b : r["frequency_limited"]["bands"]) {
        const double lo = std::max(w0, num(b[0]));
        const double hi = b[1].is_number() ? std::min(w1, num(b[1])) : w1;
        if (!(hi > lo)) continue;
        for (Panel* panel : {&mag, &ph}) {
          panel->settings.push_back("set object " + std::to_string(object) + " rect from " + g4(lo) +
                                    ", graph 0 to " + g4(hi) +
                                    ", graph 1 behind fc rgb \"#e6edf8\" fs solid 1.0 noborder");
        }
        ++object;
      }
      mag.title += " (shaded: the frequency-limited band)";
    }
  }
  const std::string none = r.contains("frequency_response_note")
                               ? r["frequency_response_note"].get<std::string>()
                               : "no frequency samples in this document";
  mag.empty_note = ph.empty_note = none;
  f.panels.push_back(mag);
  f.panels.push_back(ph);
}

}  // namespace ase::plot::detail
