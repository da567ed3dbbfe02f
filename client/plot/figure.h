#pragma once
// Private to ase_plot (client/plot/*.cpp): the figure a result document
// becomes before it is a gnuplot script (panels of curves over inline data
// blocks), and the readers the kinds' figures share (numbers of a document,
// required fields, titles, marker curves). gnuplot.cpp writes the script;
// each plot_<kind>.cpp fills a Figure from its kind's document. Calls the
// standard library and nlohmann::json only.

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace ase::plot::detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kPi = 3.14159265358979323846;

/// A number of the document: JSON numbers, the strings "inf", "-inf" and
/// "nan" the documents use for non-finite values; anything else is NaN.
double num(const nlohmann::json& j);
/// An array of numbers (num of each); empty for a non-array.
std::vector<double> nums(const nlohmann::json& j);
/// Positive values only (log axes): the rest become NaN, which gnuplot skips.
std::vector<double> positive(std::vector<double> v);
bool any_finite(const std::vector<double>& v);
/// %.4g for labels and legends.
std::string g4(double x);
/// doc[key]. @throws InvalidInput "plot: the <kind> document lacks '<key>'".
const nlohmann::json& field(const nlohmann::json& doc, const std::string& key, const std::string& kind);
/// The smallest and largest finite values (+inf, -inf when none).
std::pair<double, double> finite_range(const std::vector<double>& v);
/// "<model name>: <what>  (job <8 chars>, server <id>)", as far as known.
std::string header_title(const nlohmann::json& r, const std::string& what);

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

/// A vertical marker line at x from y0 to y1, as a curve (so autoscale and
/// the legend include it).
Curve vertical(Figure& f, double x, double y0, double y1, const std::string& title, const std::string& color);
/// A horizontal marker line at y from x0 to x1, as a curve.
Curve horizontal(Figure& f, double x0, double x1, double y, const std::string& title, const std::string& color);

/// An analyze document's panels (damping, frequency, root-locus) and what
/// its title says (the sweep, the flutter or divergence point).
struct AnalyzePanels {
  std::string what;
  Panel damping, frequency, locus;
};
AnalyzePanels analyze_panels(const nlohmann::json& r, Figure& f);  // plot_analyze.cpp

/// The panels of each kind's figure (plot.h's table), one file each.
void reduce_figure(const nlohmann::json& r, Figure& f);     // plot_reduce.cpp
void sweep_figure(const nlohmann::json& r, Figure& f);      // plot_sweep.cpp
void analyze_figure(const nlohmann::json& r, Figure& f);    // plot_analyze.cpp
void synthesize_figure(const nlohmann::json& r, Figure& f); // plot_synthesis.cpp
void study_figure(const nlohmann::json& r, Figure& f);      // plot_study.cpp

}  // namespace ase::plot::detail
