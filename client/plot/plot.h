#pragma once
// Figures of result documents: every job kind's document (the --json output,
// or a reduced model file written by reduce -o .json, which carries the
// document under metadata.reduction) becomes one multi-panel figure, drawn
// by gnuplot (Debian's gnuplot-nox: cairo PNG and PDF, native SVG whose
// text stays text).
//
// Why gnuplot and not PLplot: one script serves the three formats and is a
// file a user can keep and edit (--script), as engineers do with MATLAB
// figures; gnuplot's SVG terminal writes labels and legends as <text>
// elements (cairo's SVG surface, PLplot's svgcairo device, outlines glyphs
// as paths); and multi-panel layouts, log axes, legends and colour maps are
// one line each (PLplot's pllegend alone takes 28 arguments). The price is a
// child process per figure, which a command line can pay (docs/benchmarks.md: timings).
//
// Panels, by kind:
//   reduce      hsv, magnitude, phase
//   sweep       conditioning, errors
//   analyze     damping, frequency, root-locus
//   synthesize  nyquist, cost, gain-margins, phase-margins, control, surface,
//               rate, sensor
//   study       reduce: hsv, errors, flutter-mode (when the midpoints carry
//               modes); analyze over Mach: boundary, vg-M<mach> per model

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace ase::plot {

enum class Format { kSvg, kPng, kPdf };

/// The format from the file name's extension (.svg, .png, .pdf).
/// @throws ase::InvalidInput naming the extension otherwise.
Format format_of(const std::string& path);

struct PlotOptions {
  /// Draw this panel alone ("" = every panel of the kind).
  std::string panel;
  /// Figure size in pixels (PDF: at 100 pixels per inch); 0 = by the layout.
  int width = 0, height = 0;
};

/// The panels a document of this kind has (see the table above).
/// @throws ase::InvalidInput when the document has no known "job" kind.
std::vector<std::string> panel_names(const nlohmann::json& result);

/// The gnuplot script drawing `result` into `out_path` (format by its
/// extension), data inline. Pure: no file is written.
/// @throws ase::InvalidInput for an unknown kind, an unknown panel (listing
/// the kind's panels), a document that lacks what the panels need (naming
/// the field), or an unknown extension.
std::string gnuplot_script(const nlohmann::json& result, const std::string& out_path,
                           const PlotOptions& options = {});

/// Runs gnuplot (ASE_GNUPLOT, else `gnuplot` on PATH) on the script.
/// @throws std::runtime_error when gnuplot cannot be started (naming the
/// package) or exits non-zero (with its error output), or when the figure
/// file is missing or empty afterwards.
void render(const std::string& script, const std::string& out_path);

/// gnuplot_script + render. Returns the panels drawn.
std::vector<std::string> plot_result(const nlohmann::json& result, const std::string& out_path,
                                     const PlotOptions& options = {});

/// The governing margins of a list of {value, frequency} ([N] Tables I-II
/// give both signs): the negative value closest to zero and the smallest
/// non-negative one; NaN where the list has none.
struct GoverningMargins {
  double negative, positive;
};
GoverningMargins governing_margins(const nlohmann::json& margins);

/// A result document from a file: a result document (--json output) or a
/// reduced model file with metadata.reduction (reduce -o FILE.json).
/// @throws ase::InvalidInput for an unreadable file or one that is neither.
nlohmann::json read_result_document(const std::string& path);

}  // namespace ase::plot
